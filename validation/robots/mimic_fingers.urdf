<?xml version="1.0"?>
<!-- mimic_fingers.urdf: a 4-joint wrist (1.3 kg) carrying a parallel gripper whose right
     finger follows the left one through <mimic multiplier="-1"> (the fingers close towards each
     other, as Baxter's, Franka's and Robotiq's do). freefloat refuses an unlocked mimic joint
     by name (it cannot yet couple two coordinates) and takes a locked one as rigid, with no
     warning: lock = { right_finger_joint = ... } (and the left one too, to hold the gripper).
     The wrist's base `mount` (a 20 g flange) is the URDF root; the grasp link is `mount` for a
     scenario that holds the gripper by its flange, or `left_finger` for one that grasps with a
     finger. Used by tests/suite/urdf.rs (mimic refused unless locked). -->
<robot name="mimic_fingers">
  <link name="mount">
    <inertial><origin xyz="0 0 0.005"/><mass value="0.02"/>
      <inertia ixx="2e-6" iyy="2e-6" izz="3e-6" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="w1" type="revolute"><parent link="mount"/><child link="wrist1"/>
    <origin xyz="0 0 0.01"/><axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" effort="10" velocity="2.0"/></joint>
  <link name="wrist1">
    <inertial><origin xyz="0 0 0.04"/><mass value="0.4"/>
      <inertia ixx="0.0003" iyy="0.0003" izz="0.0002" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="w2" type="revolute"><parent link="wrist1"/><child link="wrist2"/>
    <origin xyz="0 0 0.08"/><axis xyz="0 1 0"/>
    <limit lower="-2.0" upper="2.0" effort="10" velocity="2.0"/></joint>
  <link name="wrist2">
    <inertial><origin xyz="0 0 0.04"/><mass value="0.35"/>
      <inertia ixx="0.00025" iyy="0.00025" izz="0.00015" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="w3" type="revolute"><parent link="wrist2"/><child link="palm"/>
    <origin xyz="0 0 0.08" rpy="0 0 0.3"/><axis xyz="0.6 0.8 0"/>
    <limit lower="-2.9" upper="2.9" effort="10" velocity="2.0"/></joint>
  <link name="palm">
    <inertial><origin xyz="0 0 0.03"/><mass value="0.5"/>
      <inertia ixx="0.0006" iyy="0.0004" izz="0.0007" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.03"/><geometry><box size="0.06 0.14 0.06"/></geometry></visual>
  </link>
  <joint name="left_finger_joint" type="prismatic"><parent link="palm"/><child link="left_finger"/>
    <origin xyz="0 0.01 0.09"/><axis xyz="0 1 0"/>
    <limit lower="0" upper="0.04" effort="20" velocity="0.1"/></joint>
  <link name="left_finger">
    <inertial><origin xyz="0 0 0.02"/><mass value="0.05"/>
      <inertia ixx="8e-6" iyy="8e-6" izz="2e-6" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.02"/><geometry><box size="0.02 0.01 0.04"/></geometry></visual>
  </link>
  <joint name="right_finger_joint" type="prismatic"><parent link="palm"/><child link="right_finger"/>
    <origin xyz="0 -0.01 0.09"/><axis xyz="0 1 0"/>
    <limit lower="-0.04" upper="0" effort="20" velocity="0.1"/>
    <mimic joint="left_finger_joint" multiplier="-1" offset="0"/></joint>
  <link name="right_finger">
    <inertial><origin xyz="0 0 0.02"/><mass value="0.05"/>
      <inertia ixx="8e-6" iyy="8e-6" izz="2e-6" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.02"/><geometry><box size="0.02 0.01 0.04"/></geometry></visual>
  </link>
</robot>
