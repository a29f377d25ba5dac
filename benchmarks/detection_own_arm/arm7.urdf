<?xml version="1.0"?>
<!-- An independent check's own 7-joint arm (issue 36): axes z, y, z, y, z, y, z; a 0.3 kg last link -->
<robot name="my_arm7">
  <link name="base"><inertial><origin xyz="0 0 0.05"/><mass value="5.0"/><inertia ixx="0.03" iyy="0.03" izz="0.03" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><origin xyz="0 0 0.2" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-2.8" upper="2.8" velocity="2.0" effort="150"/></joint>
  <link name="l1"><inertial><origin xyz="0 0 0.08" rpy="0 0 0"/><mass value="4.2"/><inertia ixx="0.03" iyy="0.03" izz="0.012" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0 0 0.16" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-1.8" upper="1.8" velocity="2.0" effort="150"/></joint>
  <link name="l2"><inertial><origin xyz="0.0 0.02 0.16" rpy="0 0 0"/><mass value="3.6"/><inertia ixx="0.045" iyy="0.043" izz="0.008" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="j3" type="revolute"><parent link="l2"/><child link="l3"/><origin xyz="0 0 0.34" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-2.8" upper="2.8" velocity="2.3" effort="80"/></joint>
  <link name="l3"><inertial><origin xyz="0 0 0.09" rpy="0 0 0"/><mass value="2.4"/><inertia ixx="0.018" iyy="0.018" izz="0.005" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="j4" type="revolute"><parent link="l3"/><child link="l4"/><origin xyz="0 0 0.18" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-2.2" upper="2.2" velocity="2.3" effort="80"/></joint>
  <link name="l4"><inertial><origin xyz="0.01 0 0.14" rpy="0 0 0"/><mass value="1.9"/><inertia ixx="0.02" iyy="0.019" izz="0.003" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="j5" type="revolute"><parent link="l4"/><child link="l5"/><origin xyz="0 0 0.3" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-2.8" upper="2.8" velocity="2.8" effort="30"/></joint>
  <link name="l5"><inertial><origin xyz="0 0 0.06" rpy="0 0 0"/><mass value="1.1"/><inertia ixx="0.004" iyy="0.004" izz="0.0015" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="j6" type="revolute"><parent link="l5"/><child link="l6"/><origin xyz="0 0 0.12" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-2.0" upper="2.0" velocity="2.8" effort="30"/></joint>
  <link name="l6"><inertial><origin xyz="0 0.005 0.03" rpy="0 0 0"/><mass value="0.7"/><inertia ixx="0.0012" iyy="0.0011" izz="0.0006" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="j7" type="revolute"><parent link="l6"/><child link="l7"/><origin xyz="0 0 0.07" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-2.9" upper="2.9" velocity="3.2" effort="12"/></joint>
  <link name="l7"><inertial><origin xyz="0 0 0.02" rpy="0 0 0"/><mass value="0.3"/><inertia ixx="0.00025" iyy="0.00025" izz="0.0002" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="tool_joint" type="fixed"><parent link="l7"/><child link="tool0"/><origin xyz="0 0 0.04"/></joint>
  <link name="tool0"/>
</robot>
