<?xml version="1.0"?>
<robot name="newuser_arm5">
  <link name="base_link">
    <inertial><origin xyz="0 0 0.05"/><mass value="5.0"/>
      <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.025"/></inertial>
  </link>
  <link name="link1">
    <inertial><origin xyz="0 0 0.08"/><mass value="3.0"/>
      <inertia ixx="0.012" ixy="0" ixz="0" iyy="0.012" iyz="0" izz="0.006"/></inertial>
  </link>
  <link name="link2">
    <inertial><origin xyz="0 0 0.18"/><mass value="2.5"/>
      <inertia ixx="0.030" ixy="0" ixz="0" iyy="0.030" iyz="0" izz="0.004"/></inertial>
  </link>
  <link name="link3">
    <inertial><origin xyz="0 0 0.14"/><mass value="1.5"/>
      <inertia ixx="0.012" ixy="0" ixz="0" iyy="0.012" iyz="0" izz="0.0015"/></inertial>
  </link>
  <link name="link4">
    <inertial><origin xyz="0 0 0.04"/><mass value="0.6"/>
      <inertia ixx="0.0008" ixy="0" ixz="0" iyy="0.0008" iyz="0" izz="0.0004"/></inertial>
  </link>
  <link name="link5">
    <inertial><origin xyz="0 0 0.02"/><mass value="0.3"/>
      <inertia ixx="0.0002" ixy="0" ixz="0" iyy="0.0002" iyz="0" izz="0.00015"/></inertial>
  </link>
  <link name="tool"/>
  <joint name="j1_base_yaw" type="revolute">
    <parent link="base_link"/><child link="link1"/><origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>
    <limit lower="-2.8" upper="2.8" effort="80" velocity="2.0"/>
  </joint>
  <joint name="j2_shoulder" type="revolute">
    <parent link="link1"/><child link="link2"/><origin xyz="0 0 0.15"/><axis xyz="0 1 0"/>
    <limit lower="-1.8" upper="1.8" effort="80" velocity="2.0"/>
  </joint>
  <joint name="j3_elbow" type="revolute">
    <parent link="link2"/><child link="link3"/><origin xyz="0 0 0.35"/><axis xyz="0 1 0"/>
    <limit lower="-2.4" upper="2.4" effort="40" velocity="2.5"/>
  </joint>
  <joint name="j4_wrist_pitch" type="revolute">
    <parent link="link3"/><child link="link4"/><origin xyz="0 0 0.28"/><axis xyz="0 1 0"/>
    <limit lower="-2.0" upper="2.0" effort="15" velocity="3.0"/>
  </joint>
  <joint name="j5_wrist_roll" type="revolute">
    <parent link="link4"/><child link="link5"/><origin xyz="0 0 0.08"/><axis xyz="0 0 1"/>
    <limit lower="-3.0" upper="3.0" effort="10" velocity="3.0"/>
  </joint>
  <joint name="tool_joint" type="fixed">
    <parent link="link5"/><child link="tool"/><origin xyz="0 0 0.05"/>
  </joint>
</robot>
