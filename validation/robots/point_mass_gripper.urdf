<?xml version="1.0"?>
<!-- point_mass_gripper.urdf: a 6-joint, 1.2 m arm whose gripper is written the way Baxter's
     `left_gripper` and `right_gripper` are: links that are point masses (0.1 g, an all-zero
     <inertia>) on fixed joints, beside a camera that is a 50 g point mass on the forearm and a
     thin rod (zero moment about its own axis) on the upper arm. Point masses and rods are
     physical parts (positive semi-definite); they merge into the body their fixed joint joins.
     Axes are 3-D (z, y, y, a tilted x, y, z), limits those of a real arm. Used by
     tests/suite/urdf.rs (the raw links' mass properties against the model's, the URDF's own
     forward kinematics against the re-rooted chain) through point_mass_gripper.toml; grasp link
     `tool0`. -->
<robot name="point_mass_gripper">
  <link name="base_link">
    <inertial><origin xyz="0 0 0.05"/><mass value="3.0"/>
      <inertia ixx="0.012" iyy="0.012" izz="0.015" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.05"/><geometry><cylinder radius="0.1" length="0.1"/></geometry></visual>
  </link>
  <joint name="j1" type="revolute"><parent link="base_link"/><child link="link1"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" effort="100" velocity="1.5"/></joint>
  <link name="link1">
    <inertial><origin xyz="0 0 0.08"/><mass value="2.5"/>
      <inertia ixx="0.009" iyy="0.009" izz="0.006" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="j2" type="revolute"><parent link="link1"/><child link="link2"/>
    <origin xyz="0 0.08 0.16" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.0" upper="2.0" effort="100" velocity="1.5"/></joint>
  <link name="link2">
    <inertial><origin xyz="0 0 0.25"/><mass value="4.0"/>
      <inertia ixx="0.085" iyy="0.085" izz="0.008" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.25"/><geometry><cylinder radius="0.05" length="0.5"/></geometry></visual>
  </link>
  <!-- A cable duct: a 0.4 kg thin rod, no moment about its own (x) axis, turned off every axis. -->
  <joint name="duct_mount" type="fixed"><parent link="link2"/><child link="duct"/>
    <origin xyz="0.06 0 0.2" rpy="0.3 -0.2 0.5"/></joint>
  <link name="duct">
    <inertial><origin xyz="0.1 0 0"/><mass value="0.4"/>
      <inertia ixx="0" iyy="0.0053" izz="0.0053" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="j3" type="revolute"><parent link="link2"/><child link="link3"/>
    <origin xyz="0 -0.06 0.5" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.6" upper="2.6" effort="60" velocity="1.5"/></joint>
  <link name="link3">
    <inertial><origin xyz="0 0 0.2"/><mass value="2.0"/>
      <inertia ixx="0.028" iyy="0.028" izz="0.003" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.2"/><geometry><cylinder radius="0.04" length="0.4"/></geometry></visual>
  </link>
  <!-- A camera: a 50 g point mass, no inertia of its own. -->
  <joint name="camera_mount" type="fixed"><parent link="link3"/><child link="camera"/>
    <origin xyz="0.05 0.03 0.3" rpy="0 0.4 0"/></joint>
  <link name="camera">
    <inertial><origin xyz="0 0 0"/><mass value="0.05"/>
      <inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="j4" type="revolute"><parent link="link3"/><child link="link4"/>
    <origin xyz="0 0 0.4" rpy="0 0 0"/><axis xyz="0.8 0 0.6"/>
    <limit lower="-2.9" upper="2.9" effort="20" velocity="2.5"/></joint>
  <link name="link4">
    <inertial><origin xyz="0 0 0.04"/><mass value="0.9"/>
      <inertia ixx="0.0011" iyy="0.0011" izz="0.0007" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="j5" type="revolute"><parent link="link4"/><child link="link5"/>
    <origin xyz="0 0 0.08" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.0" upper="2.0" effort="20" velocity="2.5"/></joint>
  <link name="link5">
    <inertial><origin xyz="0 0 0.03"/><mass value="0.6"/>
      <inertia ixx="0.0005" iyy="0.0005" izz="0.0004" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="j6" type="revolute"><parent link="link5"/><child link="palm"/>
    <origin xyz="0 0 0.06" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" effort="20" velocity="2.5"/></joint>
  <link name="palm">
    <inertial><origin xyz="0 0 0.02"/><mass value="0.4"/>
      <inertia ixx="0.0003" iyy="0.0002" izz="0.0004" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.02"/><geometry><box size="0.08 0.12 0.04"/></geometry></visual>
  </link>
  <!-- Baxter-style gripper links: 0.1 g point masses with an all-zero inertia. -->
  <joint name="left_gripper_mount" type="fixed"><parent link="palm"/><child link="left_gripper"/>
    <origin xyz="0 0.04 0.08" rpy="0 0 0"/></joint>
  <link name="left_gripper">
    <inertial><origin xyz="0 0 0"/><mass value="0.0001"/>
      <inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="right_gripper_mount" type="fixed"><parent link="palm"/><child link="right_gripper"/>
    <origin xyz="0 -0.04 0.08" rpy="0 0 0"/></joint>
  <link name="right_gripper">
    <inertial><origin xyz="0 0 0"/><mass value="0.0001"/>
      <inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="palm_to_tool0" type="fixed"><parent link="palm"/><child link="tool0"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/></joint>
  <link name="tool0"/>
</robot>
