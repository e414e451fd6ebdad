<?xml version="1.0"?>
<!-- mesh_arm.urdf: a 3-joint arm drawn with STL meshes only, one per link, as arms from public
     descriptions are (a UR10's or Baxter's meshes come to tens of MB). The mesh files are not
     shipped (they would be large binaries): tests/suite/urdf.rs writes meshes/m0.stl ..
     meshes/m3.stl beside a copy of this file at run time (four 13 MB files, 52 MB in all) and
     checks that the log stores each once and that `inspect` reads the log back. To use it
     yourself, put any STL files at those paths. Grasp link: `hand` (its mesh joins the
     object's visuals). -->
<robot name="mesh_arm">
  <link name="base_link">
    <inertial><origin xyz="0 0 0.05"/><mass value="20"/>
      <inertia ixx="0.2" iyy="0.2" izz="0.3" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><geometry><mesh filename="meshes/m0.stl"/></geometry></visual>
  </link>
  <joint name="shoulder" type="revolute"><parent link="base_link"/><child link="upper"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>
    <limit lower="-3.0" upper="3.0" effort="50" velocity="1.5"/></joint>
  <link name="upper">
    <inertial><origin xyz="0.25 0 0"/><mass value="4"/>
      <inertia ixx="0.005" iyy="0.085" izz="0.085" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><geometry><mesh filename="meshes/m1.stl" scale="0.001 0.001 0.001"/></geometry></visual>
  </link>
  <joint name="elbow" type="revolute"><parent link="upper"/><child link="fore"/>
    <origin xyz="0.5 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.6" upper="2.6" effort="30" velocity="1.5"/></joint>
  <link name="fore">
    <inertial><origin xyz="0.2 0 0"/><mass value="2.5"/>
      <inertia ixx="0.003" iyy="0.035" izz="0.035" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><geometry><mesh filename="meshes/m2.stl" scale="0.001 0.001 0.001"/></geometry></visual>
  </link>
  <joint name="wrist" type="revolute"><parent link="fore"/><child link="hand"/>
    <origin xyz="0.4 0 0"/><axis xyz="1 0 1"/>
    <limit lower="-3.0" upper="3.0" effort="10" velocity="2.0"/></joint>
  <link name="hand">
    <inertial><origin xyz="0.05 0 0"/><mass value="1"/>
      <inertia ixx="0.001" iyy="0.001" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><geometry><mesh filename="meshes/m3.stl" scale="0.001 0.001 0.001"/></geometry></visual>
  </link>
</robot>
