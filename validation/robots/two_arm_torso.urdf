<?xml version="1.0"?>
<!-- two_arm_torso.urdf: one torso (a 300 kg bus-like body) with two 3-joint arms, Baxter's
     layout in small: at q = 0 the hands sit at (0, +-1.05, 0.4) m in the torso frame, facing
     the same way. Holding one object with both hands closes a chain through the object, which
     is no tree rooted at the object: two [[robot]] entries of this file whose torsos fall at
     one pose (left_hand at [0, 0.5, 0] and right_hand at [0, -1.6, 0] on the object, no
     rotation) are refused, naming both entries and the ways out (lock one arm; or model the
     two arms as two robots). Used by tests/suite/urdf.rs and urdf_links.rs. -->
<robot name="two_arm_torso">
  <link name="torso">
    <inertial><origin xyz="0 0 0"/><mass value="300"/>
      <inertia ixx="40" iyy="35" izz="30" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><geometry><box size="0.6 0.5 1.0"/></geometry></visual>
  </link>
  <joint name="left_shoulder" type="revolute"><parent link="torso"/><child link="left_upper"/>
    <origin xyz="0 0.3 0.4"/><axis xyz="0 0 1"/>
    <limit lower="-1.7" upper="1.7" effort="50" velocity="1.5"/></joint>
  <link name="left_upper">
    <inertial><origin xyz="0 0.175 0"/><mass value="5"/>
      <inertia ixx="0.053" iyy="0.008" izz="0.053" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="left_elbow" type="revolute"><parent link="left_upper"/><child link="left_fore"/>
    <origin xyz="0 0.35 0"/><axis xyz="1 0 0"/>
    <limit lower="-2.5" upper="2.5" effort="30" velocity="1.5"/></joint>
  <link name="left_fore">
    <inertial><origin xyz="0 0.15 0"/><mass value="3"/>
      <inertia ixx="0.023" iyy="0.004" izz="0.023" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="left_wrist" type="revolute"><parent link="left_fore"/><child link="left_palm"/>
    <origin xyz="0 0.3 0"/><axis xyz="0 0.6 0.8"/>
    <limit lower="-3.0" upper="3.0" effort="10" velocity="2.0"/></joint>
  <link name="left_palm">
    <inertial><origin xyz="0 0.05 0"/><mass value="1"/>
      <inertia ixx="0.001" iyy="0.001" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="left_hand_mount" type="fixed"><parent link="left_palm"/><child link="left_hand"/>
    <origin xyz="0 0.1 0"/></joint>
  <link name="left_hand"/>
  <joint name="right_shoulder" type="revolute"><parent link="torso"/><child link="right_upper"/>
    <origin xyz="0 -0.3 0.4"/><axis xyz="0 0 1"/>
    <limit lower="-1.7" upper="1.7" effort="50" velocity="1.5"/></joint>
  <link name="right_upper">
    <inertial><origin xyz="0 -0.175 0"/><mass value="5"/>
      <inertia ixx="0.053" iyy="0.008" izz="0.053" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="right_elbow" type="revolute"><parent link="right_upper"/><child link="right_fore"/>
    <origin xyz="0 -0.35 0"/><axis xyz="1 0 0"/>
    <limit lower="-2.5" upper="2.5" effort="30" velocity="1.5"/></joint>
  <link name="right_fore">
    <inertial><origin xyz="0 -0.15 0"/><mass value="3"/>
      <inertia ixx="0.023" iyy="0.004" izz="0.023" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="right_wrist" type="revolute"><parent link="right_fore"/><child link="right_palm"/>
    <origin xyz="0 -0.3 0"/><axis xyz="0 -0.6 0.8"/>
    <limit lower="-3.0" upper="3.0" effort="10" velocity="2.0"/></joint>
  <link name="right_palm">
    <inertial><origin xyz="0 -0.05 0"/><mass value="1"/>
      <inertia ixx="0.001" iyy="0.001" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="right_hand_mount" type="fixed"><parent link="right_palm"/><child link="right_hand"/>
    <origin xyz="0 -0.1 0"/></joint>
  <link name="right_hand"/>
</robot>
