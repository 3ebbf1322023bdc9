<?xml version="1.0"?>
<!--
  pa10: Mitsubishi PA10-7C, the 7-DOF arm of the experiment in Vuong, Ang, Lim, Lim,
  "An Analysis of the Operational Space Control of Robots" (Sec. III).

  Units: m, kg, kg*m^2, rad, rad/s, N*m.  World = base_link, origin on the mounting
  plane: x forward, y left, z up; gravity along world -z.

  Kinematics (published PA10-7C link lengths, see robot.toml provenance):
    shoulder height d1 = 0.317, upper arm d3 = 0.450, forearm d5 = 0.480,
    wrist (W1 axis) to tool flange d7 = 0.070  ->  flange at z = 1.317 in the zero pose.
  Zero pose: arm straight up.  Joint axes at q = 0, all expressed in world axes:
    S1 +z, S2 +y, S3 +z, E1 +y, E2 +z, W1 +y, W2 +z
  (the standard DH table with alpha = -90, +90, -90, +90, -90, +90, 0 deg gives +y for
  every pitch axis).  Every link frame is parallel to the world frame at q = 0 (identity
  rotations, exact 0/1 entries); the pitch axes pass through z = 0.317 (S2), 0.767 (E1),
  1.247 (W1).  The roll joints S3, E2, W2 sit on their own axis, so where along it they
  are placed has no kinematic effect; they are placed to split the links as in the
  OpenHRP/Choreonoid PA10 model: S3 0.280 above S2, E2 0.250 above E1, W2 0.040 above W1.

  Inertia: link masses from the OpenHRP/Choreonoid PA10 sample model (9.78, 8.41, 3.52,
  4.31, 3.45, 1.46, 0.24 kg); centres of mass at the segment midpoints on the link axis
  and inertias of solid cylinders (values rounded), since that model lists only
  placeholder inertias.  The 0.24 kg of the last body is split into link7 (0.20 kg) and
  the `tool` flange plate (0.04 kg).  Motor rotor inertias are not modelled.
-->
<robot name="pa10">
  <link name="base_link">
    <!-- fixed base (does not move), 3.04 kg -->
    <inertial>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <mass value="3.04"/>
      <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/>
    </inertial>
  </link>

  <!-- S1: base rotation about z (placed at the top of the 0.2 m base) -->
  <joint name="S1" type="revolute">
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <parent link="base_link"/>
    <child link="link1"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0892327760299634" upper="3.0892327760299634" velocity="1.0" effort="232.0"/>
  </joint>
  <link name="link1">
    <!-- 9.78 kg, cylinder r = 0.10, h = 0.117 -->
    <inertial>
      <origin xyz="0 0 0.0585" rpy="0 0 0"/>
      <mass value="9.78"/>
      <inertia ixx="0.0356065" ixy="0" ixz="0" iyy="0.0356065" iyz="0" izz="0.0489"/>
    </inertial>
  </link>

  <!-- S2: shoulder pitch about y, 0.317 m above the mounting plane -->
  <joint name="S2" type="revolute">
    <origin xyz="0 0 0.117" rpy="0 0 0"/>
    <parent link="link1"/>
    <child link="link2"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.6406094968746698" upper="1.6406094968746698" velocity="1.0" effort="232.0"/>
  </joint>
  <link name="link2">
    <!-- 8.41 kg, cylinder r = 0.06, h = 0.28 -->
    <inertial>
      <origin xyz="0 0 0.14" rpy="0 0 0"/>
      <mass value="8.41"/>
      <inertia ixx="0.0625143" ixy="0" ixz="0" iyy="0.0625143" iyz="0" izz="0.015138"/>
    </inertial>
  </link>

  <!-- S3: upper-arm roll about z -->
  <joint name="S3" type="revolute">
    <origin xyz="0 0 0.28" rpy="0 0 0"/>
    <parent link="link2"/>
    <child link="link3"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.036872898470133" upper="3.036872898470133" velocity="2.0" effort="100.0"/>
  </joint>
  <link name="link3">
    <!-- 3.52 kg, cylinder r = 0.06, h = 0.17 -->
    <inertial>
      <origin xyz="0 0 0.085" rpy="0 0 0"/>
      <mass value="3.52"/>
      <inertia ixx="0.0116453" ixy="0" ixz="0" iyy="0.0116453" iyz="0" izz="0.006336"/>
    </inertial>
  </link>

  <!-- E1: elbow pitch about y, 0.450 m above S2 -->
  <joint name="E1" type="revolute">
    <origin xyz="0 0 0.17" rpy="0 0 0"/>
    <parent link="link3"/>
    <child link="link4"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.3911010752322315" upper="2.3911010752322315" velocity="2.0" effort="100.0"/>
  </joint>
  <link name="link4">
    <!-- 4.31 kg, cylinder r = 0.05, h = 0.25 -->
    <inertial>
      <origin xyz="0 0 0.125" rpy="0 0 0"/>
      <mass value="4.31"/>
      <inertia ixx="0.0251417" ixy="0" ixz="0" iyy="0.0251417" iyz="0" izz="0.0053875"/>
    </inertial>
  </link>

  <!-- E2: forearm roll about z -->
  <joint name="E2" type="revolute">
    <origin xyz="0 0 0.25" rpy="0 0 0"/>
    <parent link="link4"/>
    <child link="link5"/>
    <axis xyz="0 0 1"/>
    <limit lower="-4.4505895925855405" upper="4.4505895925855405" velocity="6.283185307179586" effort="14.5"/>
  </joint>
  <link name="link5">
    <!-- 3.45 kg, cylinder r = 0.05, h = 0.23 -->
    <inertial>
      <origin xyz="0 0 0.115" rpy="0 0 0"/>
      <mass value="3.45"/>
      <inertia ixx="0.017365" ixy="0" ixz="0" iyy="0.017365" iyz="0" izz="0.0043125"/>
    </inertial>
  </link>

  <!-- W1: wrist pitch about y, 0.480 m above E1 -->
  <joint name="W1" type="revolute">
    <origin xyz="0 0 0.23" rpy="0 0 0"/>
    <parent link="link5"/>
    <child link="link6"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.8797932657906435" upper="2.8797932657906435" velocity="6.283185307179586" effort="14.5"/>
  </joint>
  <link name="link6">
    <!-- 1.46 kg, cylinder r = 0.04, h = 0.04 -->
    <inertial>
      <origin xyz="0 0 0.02" rpy="0 0 0"/>
      <mass value="1.46"/>
      <inertia ixx="0.000778667" ixy="0" ixz="0" iyy="0.000778667" iyz="0" izz="0.001168"/>
    </inertial>
  </link>

  <!-- W2: flange roll about z -->
  <joint name="W2" type="revolute">
    <origin xyz="0 0 0.04" rpy="0 0 0"/>
    <parent link="link6"/>
    <child link="link7"/>
    <axis xyz="0 0 1"/>
    <limit lower="-4.4505895925855405" upper="4.4505895925855405" velocity="6.283185307179586" effort="14.5"/>
  </joint>
  <link name="link7">
    <!-- 0.20 kg, cylinder r = 0.04, h = 0.02 -->
    <inertial>
      <origin xyz="0 0 0.01" rpy="0 0 0"/>
      <mass value="0.2"/>
      <inertia ixx="0.0000866667" ixy="0" ixz="0" iyy="0.0000866667" iyz="0" izz="0.00016"/>
    </inertial>
  </link>

  <!-- tool flange: 0.070 m above W1, axes parallel to the world at q = 0 -->
  <joint name="tool_joint" type="fixed">
    <origin xyz="0 0 0.03" rpy="0 0 0"/>
    <parent link="link7"/>
    <child link="tool"/>
  </joint>
  <link name="tool">
    <!-- flange plate 0.04 kg, disc r = 0.04, h = 0.01, centred 5 mm below the flange face -->
    <inertial>
      <origin xyz="0 0 -0.005" rpy="0 0 0"/>
      <mass value="0.04"/>
      <inertia ixx="0.0000163333" ixy="0" ixz="0" iyy="0.0000163333" iyz="0" izz="0.000032"/>
    </inertial>
  </link>
</robot>
