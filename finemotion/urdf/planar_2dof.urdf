<?xml version="1.0"?>
<!--
  The 2-DOF arm of "Adaptive Control for Robot Manipulators Executing Fine Motion Tasks", section 6.
  Vertical X-Z plane, gravity along -Z, both joints about -Y, so that positive angles raise the links
  towards +Z: the tip is at x = l1 cos q1 + l2 cos(q1+q2), z = l1 sin q1 + l2 sin(q1+q2).
  l1 = 1 m, l2 = 0.8 m, lc1 = 0.42 m, lc2 = 0.57 m, m1 = 10 kg, m2 = 7 kg,
  I1 = 0.2 kg m^2, I2 = 0.1 kg m^2 about the centre of mass and about the joint axis (Y).
  The planar motion excites only iyy; ixx and izz make each link a slender rod along X
  (izz = iyy, ixx small), a physically consistent body. No viscous damping (B0 = 0).
  Effort and velocity limits are generous bounds for documentation; finemotion's plants do not clamp.
-->
<robot name="planar_2dof">
  <material name="grey"><color rgba="0.6 0.6 0.65 1"/></material>
  <material name="orange"><color rgba="0.95 0.55 0.1 1"/></material>
  <material name="blue"><color rgba="0.2 0.4 0.8 1"/></material>

  <link name="base_link">
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.06" length="0.12"/></geometry>
      <material name="grey"/>
    </visual>
  </link>

  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="5000" velocity="10"/>
    <dynamics damping="0" friction="0"/>
  </joint>

  <link name="link1">
    <inertial>
      <origin xyz="0.42 0 0" rpy="0 0 0"/>
      <mass value="10"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.2" iyz="0" izz="0.2"/>
    </inertial>
    <visual>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <geometry><box size="1.0 0.05 0.05"/></geometry>
      <material name="orange"/>
    </visual>
  </link>

  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="1.0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="5000" velocity="10"/>
    <dynamics damping="0" friction="0"/>
  </joint>

  <link name="link2">
    <inertial>
      <origin xyz="0.57 0 0" rpy="0 0 0"/>
      <mass value="7"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/>
    </inertial>
    <visual>
      <origin xyz="0.4 0 0" rpy="0 0 0"/>
      <geometry><box size="0.8 0.04 0.04"/></geometry>
      <material name="blue"/>
    </visual>
  </link>

  <joint name="tool_joint" type="fixed">
    <parent link="link2"/>
    <child link="tool"/>
    <origin xyz="0.8 0 0" rpy="0 0 0"/>
  </joint>

  <link name="tool">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.02"/></geometry>
      <material name="grey"/>
    </visual>
  </link>
</robot>
