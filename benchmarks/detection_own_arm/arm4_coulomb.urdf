<?xml version="1.0"?>
<!-- our own 4-joint arm with a light wrist and viscous and Coulomb joint friction (detection, issue 36) -->
<robot name="arm4_coulomb">
  <link name="base"><inertial><mass value="5"/><inertia ixx="0.05" iyy="0.05" izz="0.05" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="link1"><inertial><origin xyz="0 0 0.15"/><mass value="3.0"/><inertia ixx="0.0226" iyy="0.0226" izz="0.00302" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="link1"/><origin xyz="0 0 0.1"/><axis xyz="0 0 1"/><limit lower="-2.8" upper="2.8" effort="120" velocity="3"/><dynamics damping="0.8" friction="1.5"/></joint>
  <link name="link2"><inertial><origin xyz="0 0 0.175"/><mass value="2.5"/><inertia ixx="0.0256208" iyy="0.0256208" izz="0.00252" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="j2" type="revolute"><parent link="link1"/><child link="link2"/><origin xyz="0 0 0.3"/><axis xyz="0 1 0"/><limit lower="-2.8" upper="2.8" effort="120" velocity="3"/><dynamics damping="0.6" friction="1.2"/></joint>
  <link name="link3"><inertial><origin xyz="0 0 0.15"/><mass value="1.5"/><inertia ixx="0.01135" iyy="0.01135" izz="0.00152" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="j3" type="revolute"><parent link="link2"/><child link="link3"/><origin xyz="0 0 0.35"/><axis xyz="0 1 0"/><limit lower="-2.8" upper="2.8" effort="120" velocity="3"/><dynamics damping="0.4" friction="0.8"/></joint>
  <link name="wrist"><inertial><origin xyz="0 0 0.03"/><mass value="0.25"/><inertia ixx="0.000175" iyy="0.000175" izz="0.00027" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="j4" type="revolute"><parent link="link3"/><child link="wrist"/><origin xyz="0 0 0.3"/><axis xyz="1 0 0"/><limit lower="-2.8" upper="2.8" effort="120" velocity="3"/><dynamics damping="0.05" friction="0.1"/></joint>
  <link name="tool"/>
  <joint name="tool_joint" type="fixed"><parent link="wrist"/><child link="tool"/><origin xyz="0 0 0.06"/></joint>
</robot>
