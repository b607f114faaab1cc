<?xml version="1.0"?>
<!--
  3R spatial elbow robot of Table 1 of the report (report.md, section 5).
  Joint 1 turns about the vertical base axis; joints 2 and 3 about horizontal
  axes, with positive angles lifting the arm:
    x = cos q1 (L2 cos q2 + L3 cos(q2+q3)), y = sin q1 (L2 cos q2 + L3 cos(q2+q3)),
    z = L1 + L2 sin q2 + L3 sin(q2+q3).
  Links are uniform solid cylinders (mass m, length L, radius r), centre of mass
  at mid-length. About the cylinder axis I = m r^2 / 2, about a transverse axis
  through the centre of mass I = m (3 r^2 + L^2) / 12.
    link1: 15 kg, L 0.5 m, r 0.2 m, along z:  Izz 0.3,  Ixx = Iyy 0.4625
    link2: 10 kg, L 0.5 m, r 0.1 m, along x:  Ixx 0.05, Iyy = Izz 0.23333...
    link3:  5 kg, L 0.4 m, r 0.1 m, along x:  Ixx 0.025, Iyy = Izz 0.0791666...
  Motor inertia, joint stiffness and friction live in elbow3r.toml beside this
  file: URDF has no place for them.
-->
<robot name="elbow3r">
  <material name="link_orange">
    <color rgba="0.95 0.45 0.10 1.0"/>
  </material>
  <material name="base_grey">
    <color rgba="0.35 0.35 0.38 1.0"/>
  </material>

  <link name="base_link">
    <visual>
      <origin xyz="0 0 -0.025" rpy="0 0 0"/>
      <geometry><cylinder radius="0.3" length="0.05"/></geometry>
      <material name="base_grey"/>
    </visual>
  </link>

  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.2832" upper="6.2832" effort="80" velocity="10"/>
  </joint>

  <link name="link1">
    <inertial>
      <origin xyz="0 0 0.25" rpy="0 0 0"/>
      <mass value="15.0"/>
      <inertia ixx="0.4625" ixy="0" ixz="0" iyy="0.4625" iyz="0" izz="0.3"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.25" rpy="0 0 0"/>
      <geometry><cylinder radius="0.2" length="0.5"/></geometry>
      <material name="link_orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.25" rpy="0 0 0"/>
      <geometry><cylinder radius="0.2" length="0.5"/></geometry>
    </collision>
  </link>

  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 0.5" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-6.2832" upper="6.2832" effort="80" velocity="10"/>
  </joint>

  <link name="link2">
    <inertial>
      <origin xyz="0.25 0 0" rpy="0 0 0"/>
      <mass value="10.0"/>
      <inertia ixx="0.05" ixy="0" ixz="0" iyy="0.23333333333333334" iyz="0" izz="0.23333333333333334"/>
    </inertial>
    <visual>
      <origin xyz="0.25 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.1" length="0.5"/></geometry>
      <material name="link_orange"/>
    </visual>
    <collision>
      <origin xyz="0.25 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.1" length="0.5"/></geometry>
    </collision>
  </link>

  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-6.2832" upper="6.2832" effort="80" velocity="10"/>
  </joint>

  <link name="link3">
    <inertial>
      <origin xyz="0.2 0 0" rpy="0 0 0"/>
      <mass value="5.0"/>
      <inertia ixx="0.025" ixy="0" ixz="0" iyy="0.07916666666666666" iyz="0" izz="0.07916666666666666"/>
    </inertial>
    <visual>
      <origin xyz="0.2 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.1" length="0.4"/></geometry>
      <material name="link_orange"/>
    </visual>
    <collision>
      <origin xyz="0.2 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.1" length="0.4"/></geometry>
    </collision>
  </link>

  <joint name="tool_tip_joint" type="fixed">
    <parent link="link3"/>
    <child link="tool_tip"/>
    <origin xyz="0.4 0 0" rpy="0 0 0"/>
  </joint>

  <link name="tool_tip"/>
</robot>
