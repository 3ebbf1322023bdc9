<?xml version="1.0"?>
<!--
  exo4: the 4-DOF upper-limb exoskeleton of "Simplified Stable Admittance Control Using
  End-Effector Orientations" (Fig. 3, Fig. 5, eqs. (10), (11), (44), (45)).

  Units: m, kg, kg*m^2, rad, rad/s, N*m.  World = base_link, origin at the shoulder
  centre: x forward, y to the wearer's left, z up; gravity along world -z.  At q = 0 the
  arm hangs straight down along world -z.

  Kinematics, built so that the angular-velocity Jacobian of frame `ee` in world axes is
  exactly eq. (44) (s_i = sin q_i, c_i = cos q_i):
      J_gw(q) = [[0,  s1, -c1 s2,  c1 c2 s3 + c3 s1],
                 [0, -c1, -s1 s2,  c2 s1 s3 - c1 c3],
                 [1,  0,   c2,     s2 s3          ]]
  With R1 = Rz(q1), R2 = R1 Ry(-q2), R3 = R2 Rz(q3) (rotation about -y by q = Ry(-q)):
    shoulder_yaw  (q1): axis +z of base_link    -> (0, 0, 1)
    shoulder_flex (q2): axis -y of link1        -> R1 (0,-1,0) = (s1, -c1, 0)
    upperarm_rot  (q3): axis +z of link2        -> R2 (0, 0,1) = (-c1 s2, -s1 s2, c2)
    elbow_flex    (q4): axis -y of link3        -> R3 (0,-1,0) = (c1 c2 s3 + c3 s1,
                                                                 c2 s1 s3 - c1 c3, s2 s3)
  Column 4 is the elbow axis itself, which is carried by q1..q3 only: it does not depend
  on q4 (checked by the tests).  All joint frames have the identity rotation at q = 0
  (exact 0/+-1 entries).  Positive q2 swings the arm forward (shoulder flexion), positive
  q4 bends the elbow forward (elbow flexion).  The world rotation of `ee` is
      R(q) = Rz(q1) Ry(-q2) Rz(q3) Ry(-q4);
  at q3 = 0 its Z-Y-X Euler angles are (0, -q2 - q4, q1): eq. (10) beta = -q2 - q4 and
  gamma = q1 (the paper's alpha = pi/2 - q3 is its linearised orientation model with a
  constant pi/2 roll offset of its end-effector frame, left out here).

  Rank: the 3x3 minors of eq. (44) are -s2, c2 s3, s2 c3, -s3, so it loses rank exactly
  where sin q2 = sin q3 = 0; inside the joint limits only at q2 = q3 = 0 (arm hanging,
  shoulder yaw and upper-arm rotation axes aligned).

  Dimensions and masses are not given in the paper; chosen human-arm-like (adult upper
  arm ~0.30 m, elbow-to-grip ~0.28 m), exoskeleton segments only (see robot.toml):
    link1 shoulder-yaw bracket 1.2 kg, link2 shoulder-flexion bracket 1.0 kg,
    link3 upper-arm segment 2.0 kg, link4 forearm segment 1.2 kg,
    ee force/torque sensor with handle 0.3 kg.
  Efforts are the maximum torques of the actuator modules of robot.toml's armature
  (Harmonic Drive FHA-17C-50: 39 N m; FHA-14C-50: 18 N m).
-->
<robot name="exo4">
  <link name="base_link"/>

  <joint name="shoulder_yaw" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="base_link"/>
    <child link="link1"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.2" upper="1.2" velocity="3.0" effort="39.0"/>
  </joint>

  <link name="link1">
    <!-- bracket above the shoulder, 1.2 kg, box 0.12 x 0.08 x 0.06 m, COM 0.06 m above
         the shoulder: Ixx = m(b^2+c^2)/12 = 0.001, Iyy = m(a^2+c^2)/12 = 0.0018,
         Izz = m(a^2+b^2)/12 = 0.00208 -->
    <inertial>
      <origin xyz="0 0 0.06" rpy="0 0 0"/>
      <mass value="1.2"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.0018" iyz="0" izz="0.00208"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.06" rpy="0 0 0"/>
      <geometry><box size="0.12 0.08 0.06"/></geometry>
    </visual>
  </link>

  <joint name="shoulder_flex" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="link1"/>
    <child link="link2"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.7" upper="2.0" velocity="3.0" effort="39.0"/>
  </joint>

  <link name="link2">
    <!-- shoulder-flexion bracket down to the upper-arm rotation bearing, 1.0 kg, solid
         cylinder r = 0.05 m, h = 0.10 m along z, COM 0.05 m below the shoulder:
         Ixx = Iyy = m(3r^2+h^2)/12 = 0.0014583, Izz = m r^2/2 = 0.00125 (rounded) -->
    <inertial>
      <origin xyz="0 0 -0.05" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.0014583" ixy="0" ixz="0" iyy="0.0014583" iyz="0" izz="0.00125"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.05" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.1"/></geometry>
    </visual>
  </link>

  <joint name="upperarm_rot" type="revolute">
    <origin xyz="0 0 -0.1" rpy="0 0 0"/>
    <parent link="link2"/>
    <child link="link3"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.2" upper="1.2" velocity="3.0" effort="18.0"/>
  </joint>

  <link name="link3">
    <!-- upper-arm segment (cuff, rotation bearing, elbow motor), 2.0 kg, solid cylinder
         r = 0.05 m, h = 0.20 m, COM midway to the elbow:
         Ixx = Iyy = m(3r^2+h^2)/12 = 0.0079167, Izz = m r^2/2 = 0.0025 (rounded) -->
    <inertial>
      <origin xyz="0 0 -0.1" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.0079167" ixy="0" ixz="0" iyy="0.0079167" iyz="0" izz="0.0025"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.2"/></geometry>
    </visual>
  </link>

  <joint name="elbow_flex" type="revolute">
    <!-- elbow 0.30 m below the shoulder -->
    <origin xyz="0 0 -0.2" rpy="0 0 0"/>
    <parent link="link3"/>
    <child link="link4"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0.0" upper="2.3" velocity="3.0" effort="18.0"/>
  </joint>

  <link name="link4">
    <!-- forearm segment, 1.2 kg, solid cylinder r = 0.04 m, h = 0.26 m, COM 0.13 m
         below the elbow: Ixx = Iyy = m(3r^2+h^2)/12 = 0.00724, Izz = m r^2/2 = 0.00096 -->
    <inertial>
      <origin xyz="0 0 -0.13" rpy="0 0 0"/>
      <mass value="1.2"/>
      <inertia ixx="0.00724" ixy="0" ixz="0" iyy="0.00724" iyz="0" izz="0.00096"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.13" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.26"/></geometry>
    </visual>
  </link>

  <joint name="ee_joint" type="fixed">
    <!-- grip / force-torque sensor 0.28 m from the elbow -->
    <origin xyz="0 0 -0.28" rpy="0 0 0"/>
    <parent link="link4"/>
    <child link="ee"/>
  </joint>

  <link name="ee">
    <!-- force/torque sensor with handle, 0.3 kg, solid cylinder r = 0.04 m, h = 0.04 m
         along z: Ixx = Iyy = m(3r^2+h^2)/12 = 0.00016, Izz = m r^2/2 = 0.00024 -->
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.00016" ixy="0" ixz="0" iyy="0.00016" iyz="0" izz="0.00024"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.04"/></geometry>
    </visual>
  </link>
</robot>
