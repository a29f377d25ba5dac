<?xml version="1.0"?>
<!-- An independent check's own 6-joint arm (stop 52 of issue 36): a 0.3 kg last link, its own geometry and masses -->
<robot name="check_arm6">
  <link name="base">
    <inertial><origin xyz="0 0 0.05"/><mass value="5.0"/>
      <inertia ixx="0.02" iyy="0.02" izz="0.02" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="l1">
    <inertial><origin xyz="0 0 0.08"/><mass value="3.2"/>
      <inertia ixx="0.012" iyy="0.012" izz="0.008" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="l2">
    <inertial><origin xyz="0.17 0 0"/><mass value="2.6"/>
      <inertia ixx="0.004" iyy="0.028" izz="0.028" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="l3">
    <inertial><origin xyz="0.14 0 0"/><mass value="1.7"/>
      <inertia ixx="0.002" iyy="0.013" izz="0.013" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="l4">
    <inertial><origin xyz="0 0 0.04"/><mass value="0.9"/>
      <inertia ixx="0.0015" iyy="0.0015" izz="0.0009" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="l5">
    <inertial><origin xyz="0.03 0 0"/><mass value="0.55"/>
      <inertia ixx="0.0005" iyy="0.0008" izz="0.0008" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="l6">
    <inertial><origin xyz="0 0 0.02"/><mass value="0.3"/>
      <inertia ixx="0.00025" iyy="0.00025" izz="0.00015" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="tool0"/>

  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.12"/><axis xyz="0 0 1"/>
    <limit lower="-2.8" upper="2.8" velocity="2.0" effort="150"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0 0 0.16"/><axis xyz="0 1 0"/>
    <limit lower="-1.9" upper="1.9" velocity="2.0" effort="150"/></joint>
  <joint name="j3" type="revolute"><parent link="l2"/><child link="l3"/>
    <origin xyz="0.34 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.4" upper="2.4" velocity="2.5" effort="80"/></joint>
  <joint name="j4" type="revolute"><parent link="l3"/><child link="l4"/>
    <origin xyz="0.28 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-2.8" upper="2.8" velocity="3.0" effort="30"/></joint>
  <joint name="j5" type="revolute"><parent link="l4"/><child link="l5"/>
    <origin xyz="0 0 0.08"/><axis xyz="0 1 0"/>
    <limit lower="-2.0" upper="2.0" velocity="3.0" effort="20"/></joint>
  <joint name="j6" type="revolute"><parent link="l5"/><child link="l6"/>
    <origin xyz="0.07 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-2.8" upper="2.8" velocity="3.5" effort="10"/></joint>
  <joint name="tool_joint" type="fixed"><parent link="l6"/><child link="tool0"/>
    <origin xyz="0.06 0 0"/></joint>
</robot>
