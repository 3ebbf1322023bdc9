<?xml version="1.0"?>
<!--
  orient6: 6-DOF arm exoskeleton whose Euler angles satisfy the admittance paper's
  eq. (14) at the reference pose q_ref = 0, and whose analytic Jacobian there is eq. (47).

  Units: m, kg, kg*m^2, rad, rad/s, N*m.  World = base_link, origin at the shoulder
  centre: x forward, y to the wearer's left, z up; gravity along world -z.  At q = 0 the
  arm is stretched forward, horizontal, along world +x (upper arm, forearm and hand in
  line).  Every joint frame has the identity rotation at q = 0 (exact 0/+-1 entries);
  the joint axes in world axes at q = 0 are
    q1 shoulder_yaw     +z  -> gamma rate  (+1)
    q2 shoulder_flex    -y  -> beta rate   (-1)
    q3 upperarm_rot     -x  -> alpha rate  (-1)  (along the upper arm)
    q4 elbow_flex       -y  -> beta rate   (-1)
    q5 wrist_deviation  +z  -> gamma rate  (+1)  (radial/ulnar deviation, palm down)
    q6 wrist_roll       -x  -> alpha rate  (-1)  (along the forearm)
  The fixed `ee` frame (F/T sensor and handle) is rolled by rpy = (pi/2, 0, 0), so that
  R_ee(0) = Rx(pi/2): O(0) = (alpha, beta, gamma) = (pi/2, 0, 0), the constant of eq. (14).
  At q = 0, T(O) = I (beta = gamma = 0), so J_aw(0) = T^-1 J_gw(0) = J_gw(0), whose
  columns are the axes above: eq. (47) exactly.  Away from q = 0, eq. (14) is a
  first-order (small-motion) model; symosc.derivations.orientation quantifies it.

  This is exo4's chain (shoulder yaw, shoulder flexion, upper-arm rotation, elbow
  flexion) with the shoulder-flexion zero at the arm held forward instead of hanging
  (in exo4's convention the forward arm has beta = -pi/2, the Euler singularity), plus
  a wrist deviation joint (q5 about z at q = 0) and a wrist roll (q6 about the
  forearm, -x at q = 0).

  Dimensions and masses are not given in the paper; chosen human-arm-like as for exo4
  (shoulder to elbow 0.30 m, elbow to wrist 0.25 m), exoskeleton segments only; the
  inertias are of solid boxes/cylinders about their COM (formulas beside each link).
-->
<robot name="orient6">
  <link name="base_link"/>

  <joint name="shoulder_yaw" type="revolute">
    <!-- FHA-17C-50 class module (39 N m maximum torque) -->
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="base_link"/>
    <child link="link1"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.2" upper="1.2" velocity="3.0" effort="39.0"/>
  </joint>

  <link name="link1">
    <!-- bracket above the shoulder, 1.2 kg, box 0.12 x 0.08 x 0.06 m, COM 0.06 m above the shoulder: Ixx = m(b^2+c^2)/12 = 0.001, Iyy = m(a^2+c^2)/12 = 0.0018, Izz = m(a^2+b^2)/12 = 0.00208 -->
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
    <!-- positive raises the arm; FHA-17C-50 class (39 N m) -->
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="link1"/>
    <child link="link2"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-1.2" upper="1.2" velocity="3.0" effort="39.0"/>
  </joint>

  <link name="link2">
    <!-- shoulder-flexion bracket out to the upper-arm rotation bearing, 1.0 kg, solid cylinder r = 0.05 m, h = 0.1 m along x, COM 0.05 m along x: Ixx = m r^2/2 = 0.00125, Iyy = Izz = m(3r^2+h^2)/12 = 0.00145833 -->
    <inertial>
      <origin xyz="0.05 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.00125" ixy="0" ixz="0" iyy="0.00145833" iyz="0" izz="0.00145833"/>
    </inertial>
    <visual>
      <origin xyz="0.05 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.05" length="0.1"/></geometry>
    </visual>
  </link>

  <joint name="upperarm_rot" type="revolute">
    <!-- rotation about the upper arm; FHA-14C-50 class (18 N m) -->
    <origin xyz="0.1 0 0" rpy="0 0 0"/>
    <parent link="link2"/>
    <child link="link3"/>
    <axis xyz="-1 0 0"/>
    <limit lower="-1.2" upper="1.2" velocity="3.0" effort="18.0"/>
  </joint>

  <link name="link3">
    <!-- upper-arm segment (cuff, rotation bearing, elbow motor), 2.0 kg, solid cylinder r = 0.05 m, h = 0.2 m along x, COM 0.1 m along x: Ixx = m r^2/2 = 0.0025, Iyy = Izz = m(3r^2+h^2)/12 = 0.00791667 -->
    <inertial>
      <origin xyz="0.1 0 0" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.0025" ixy="0" ixz="0" iyy="0.00791667" iyz="0" izz="0.00791667"/>
    </inertial>
    <visual>
      <origin xyz="0.1 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.05" length="0.2"/></geometry>
    </visual>
  </link>

  <joint name="elbow_flex" type="revolute">
    <!-- elbow 0.30 m from the shoulder; positive bends the forearm up; q = 0 (straight arm, the reference pose) is the lower limit; FHA-14C-50 class (18 N m) -->
    <origin xyz="0.2 0 0" rpy="0 0 0"/>
    <parent link="link3"/>
    <child link="link4"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0.0" upper="2.3" velocity="3.0" effort="18.0"/>
  </joint>

  <link name="link4">
    <!-- forearm segment, 1.2 kg, solid cylinder r = 0.04 m, h = 0.25 m along x, COM 0.125 m along x: Ixx = m r^2/2 = 0.00096, Iyy = Izz = m(3r^2+h^2)/12 = 0.00673 -->
    <inertial>
      <origin xyz="0.125 0 0" rpy="0 0 0"/>
      <mass value="1.2"/>
      <inertia ixx="0.00096" ixy="0" ixz="0" iyy="0.00673" iyz="0" izz="0.00673"/>
    </inertial>
    <visual>
      <origin xyz="0.125 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.04" length="0.25"/></geometry>
    </visual>
  </link>

  <joint name="wrist_deviation" type="revolute">
    <!-- wrist 0.25 m from the elbow; radial/ulnar deviation; FHA-11C-50 class (8.3 N m) -->
    <origin xyz="0.25 0 0" rpy="0 0 0"/>
    <parent link="link4"/>
    <child link="link5"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.5" upper="0.5" velocity="3.0" effort="8.3"/>
  </joint>

  <link name="link5">
    <!-- wrist-deviation module, 0.5 kg, solid cylinder r = 0.035 m, h = 0.08 m along x, COM 0.04 m along x: Ixx = m r^2/2 = 0.00030625, Iyy = Izz = m(3r^2+h^2)/12 = 0.000419792 -->
    <inertial>
      <origin xyz="0.04 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.00030625" ixy="0" ixz="0" iyy="0.000419792" iyz="0" izz="0.000419792"/>
    </inertial>
    <visual>
      <origin xyz="0.04 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.035" length="0.08"/></geometry>
    </visual>
  </link>

  <joint name="wrist_roll" type="revolute">
    <!-- roll about the forearm (pronation/supination); FHA-8C-50 class (3.3 N m) -->
    <origin xyz="0.04 0 0" rpy="0 0 0"/>
    <parent link="link5"/>
    <child link="link6"/>
    <axis xyz="-1 0 0"/>
    <limit lower="-1.4" upper="1.4" velocity="3.0" effort="3.3"/>
  </joint>

  <link name="link6">
    <!-- wrist-roll module, 0.3 kg, solid cylinder r = 0.03 m, h = 0.04 m along x, COM 0.02 m along x: Ixx = m r^2/2 = 0.000135, Iyy = Izz = m(3r^2+h^2)/12 = 0.0001075 -->
    <inertial>
      <origin xyz="0.02 0 0" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.000135" ixy="0" ixz="0" iyy="0.0001075" iyz="0" izz="0.0001075"/>
    </inertial>
    <visual>
      <origin xyz="0.02 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.03" length="0.04"/></geometry>
    </visual>
  </link>

  <joint name="ee_joint" type="fixed">
    <!-- F/T sensor and handle 0.05 m beyond the last joint; roll pi/2: O(0) = (pi/2, 0, 0) -->
    <origin xyz="0.05 0 0" rpy="1.5707963267948966 0 0"/>
    <parent link="link6"/>
    <child link="ee"/>
  </joint>

  <link name="ee">
    <!-- force/torque sensor with handle, 0.3 kg, solid cylinder r = 0.04 m, h = 0.04 m
         along x: Ixx = m r^2/2 = 0.00024, Iyy = Izz = m(3r^2+h^2)/12 = 0.00016 -->
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.00024" ixy="0" ixz="0" iyy="0.00016" iyz="0" izz="0.00016"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.04" length="0.04"/></geometry>
    </visual>
  </link>
</robot>
