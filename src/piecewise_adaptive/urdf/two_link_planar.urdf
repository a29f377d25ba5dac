<?xml version="1.0"?>
<!-- The planar elbow arm of the thesis, ch. 3.2.2, in its vertical plane.
     The arm moves in the x-z plane; both joint axes are -y, so q = 0 points the link along +x
     (horizontal) and a positive angle lifts it: the potential energy is m g lc sin(q), as in
     (3.42), under the default gravity (0, 0, -g).
     Mode "3 kg" of the thesis: m1 = 1 kg, l1 = 1 m, lc1 = 0.5 m, I1 = 1/12 kg m^2,
     m2 = 3 kg, lc2 = 1 m, I2 = 2/5 kg m^2. l2 = 2 m does not enter the dynamics.
     The inertias I1, I2 are about each link's centre of mass and about the joint axis (iyy);
     izz = iyy and ixx = 1e-3 keep each link a physically consistent slender body. -->
<robot name="two_link_planar">
  <link name="base"/>
  <joint name="joint1" type="revolute">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="10000" velocity="100"/>
  </joint>
  <link name="link1">
    <inertial>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.08333333333333333" iyz="0" izz="0.08333333333333333"/>
    </inertial>
    <visual>
      <origin xyz="0.5 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.04" length="1.0"/></geometry>
    </visual>
  </link>
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="1.0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="10000" velocity="100"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="1.0 0 0" rpy="0 0 0"/>
      <mass value="3.0"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.4" iyz="0" izz="0.4"/>
    </inertial>
    <visual>
      <origin xyz="1.0 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.03" length="2.0"/></geometry>
    </visual>
  </link>
  <joint name="tool_joint" type="fixed">
    <parent link="link2"/>
    <child link="tool"/>
    <origin xyz="2.0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="tool"/>
</robot>
