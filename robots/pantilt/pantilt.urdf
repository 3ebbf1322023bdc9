<?xml version="1.0"?>
<!--
  pantilt: the 2-DOF pan-and-tilt robot of "Simplified Stable Admittance Control Using
  End-Effector Orientations" (Fig. 2, Fig. 4, eqs. (9), (42), (43)).

  Units: m, kg, kg*m^2, rad, rad/s, N*m.  World = base_link: x forward, y left, z up;
  gravity along world -z.

  Kinematics, built so that the angular-velocity Jacobian of frame `ee` in world axes is
  exactly eq. (42):
      J_gw(q) = [[0,  sin q1],
                 [0, -cos q1],
                 [1,  0     ]]
    pan  (joint `pan`):  axis +z of base_link        -> column 1 = (0, 0, 1)
    tilt (joint `tilt`): axis -y of pan_link         -> column 2 = Rz(q1) (0, -1, 0)
                                                      = (sin q1, -cos q1, 0)
  Every joint frame (and the `ee` frame) has the identity rotation at q = 0 (exact 0/+-1
  entries).  Positive tilt raises the front (+x) of the head: the world rotation of the
  head and of `ee` is
      R(q) = Rz(q1) Ry(-q2),
  so its Z-Y-X Euler angles (roll, pitch, yaw) are (0, -q2, q1): the paper's eq. (9)
  beta = -q2 (about world y) and gamma = q1 (about world z) exactly.  The paper's constant
  alpha = pi/2 is only the roll offset of its end-effector frame convention; it is left
  out here to keep every rotation exact (a constant offset changes no Jacobian).

  Dimensions and masses are not given in the paper; they are chosen for a compact
  pan-tilt unit carrying a force/torque sensor with a handle (see robot.toml provenance):
    pan axis 0.10 m above the mounting plane, tilt axis 0.08 m above the pan bearing,
    `ee` (sensor/handle centre) 0.10 m in front of the tilt axis.
-->
<robot name="pantilt">
  <link name="base_link">
    <!-- fixed housing (does not move; listed for completeness), 1.5 kg -->
    <inertial>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.004" ixy="0" ixz="0" iyy="0.004" iyz="0" izz="0.004"/>
    </inertial>
  </link>

  <joint name="pan" type="revolute">
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
    <parent link="base_link"/>
    <child link="pan_link"/>
    <axis xyz="0 0 1"/>
    <!-- +-1.4 rad keeps |cos q1| >= 0.17: the world (beta, gamma) task rows
         [[0, -cos q1], [1, 0]] stay regular (singular at q1 = +-pi/2) -->
    <limit lower="-1.4" upper="1.4" velocity="3.0" effort="11.0"/>
  </joint>

  <link name="pan_link">
    <!-- U-shaped yoke, 0.8 kg, box 0.10 x 0.10 x 0.08 m about its COM:
         Ixx = m (b^2 + c^2)/12 = 0.0010933, Izz = m (a^2 + b^2)/12 = 0.0013333 (rounded) -->
    <inertial>
      <origin xyz="0 0 0.04" rpy="0 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="0.0010933" ixy="0" ixz="0" iyy="0.0010933" iyz="0" izz="0.0013333"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.04" rpy="0 0 0"/>
      <geometry><box size="0.1 0.1 0.08"/></geometry>
    </visual>
  </link>

  <joint name="tilt" type="revolute">
    <origin xyz="0 0 0.08" rpy="0 0 0"/>
    <parent link="pan_link"/>
    <child link="tilt_link"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-1.2" upper="1.2" velocity="3.0" effort="11.0"/>
  </joint>

  <link name="tilt_link">
    <!-- tilt head (motor housing and sensor flange), 0.6 kg, box 0.10 x 0.08 x 0.06 m,
         COM 0.04 m in front of the tilt axis (so gravity loads the tilt joint):
         Ixx = m (b^2 + c^2)/12 = 0.0005, Iyy = m (a^2 + c^2)/12 = 0.00068,
         Izz = m (a^2 + b^2)/12 = 0.00082 -->
    <inertial>
      <origin xyz="0.04 0 0" rpy="0 0 0"/>
      <mass value="0.6"/>
      <inertia ixx="0.0005" ixy="0" ixz="0" iyy="0.00068" iyz="0" izz="0.00082"/>
    </inertial>
    <visual>
      <origin xyz="0.04 0 0" rpy="0 0 0"/>
      <geometry><box size="0.1 0.08 0.06"/></geometry>
    </visual>
  </link>

  <joint name="ee_joint" type="fixed">
    <origin xyz="0.1 0 0" rpy="0 0 0"/>
    <parent link="tilt_link"/>
    <child link="ee"/>
  </joint>

  <link name="ee">
    <!-- force/torque sensor with handle, 0.3 kg, solid cylinder r = 0.04 m, h = 0.04 m,
         cylinder axis along the local x (pointing forward):
         Ixx = m r^2/2 = 0.00024, Iyy = Izz = m (3 r^2 + h^2)/12 = 0.00016 -->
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
