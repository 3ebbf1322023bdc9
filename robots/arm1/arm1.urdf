<?xml version="1.0"?>
<!--
  arm1: the one-DOF arm of Vuong, Ang, Lim, Lim, "An Analysis of the Operational Space
  Control of Robots", Fig. 1 and eq. (24), whose task output is y = l sin(q).

  Units: m, kg, kg*m^2, rad, rad/s, N*m.  Frames: world = base_link (x forward, z up;
  symosc's gravity is along world -z).

  Geometry: one revolute joint `joint1` at the world origin rotating about world +z, so
  the arm moves in the horizontal x-y plane and gravity does no work on q (the paper's
  model (1) has no gravity term).  The link points along its local +x; the task frame
  `tip` sits at (l, 0, 0) in `link1`, hence in world axes
      p_tip(q) = (l cos q, l sin q, 0),   y = l sin q,   dy/dq = l cos q,
  with l = 0.5 m.  All frame rotations are the identity (exact 0/1 entries).

  Masses (the paper gives none; chosen, see robot.toml provenance):
    link1: light uniform rod, 0.1 kg, 0.5 m long, thin cylinder of radius 5 mm, COM at l/2;
    tip:   point-like tip mass, 1.0 kg solid sphere of radius 20 mm centred on the tip.
  Joint-space inertia (constant):
    A = Izz_rod + m_rod (l/2)^2 + I_sphere + m_tip l^2
      = 0.002084 + 0.00625 + 0.00016 + 0.25 = 0.258494 kg*m^2.
-->
<robot name="arm1">
  <link name="base_link"/>

  <joint name="joint1" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="base_link"/>
    <child link="link1"/>
    <axis xyz="0 0 1"/>
    <!-- |q| < pi/2 keeps the task Jacobian l cos q away from zero -->
    <limit lower="-1.5" upper="1.5" velocity="10.0" effort="20.0"/>
  </joint>

  <link name="link1">
    <!-- uniform rod: m = 0.1 kg, L = 0.5 m, r = 0.005 m (about its COM):
         Ixx = m r^2 / 2 = 1.25e-6, Iyy = Izz = m (3 r^2 + L^2) / 12 = 0.002084 (rounded) -->
    <inertial>
      <origin xyz="0.25 0 0" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="0.00000125" ixy="0" ixz="0" iyy="0.002084" iyz="0" izz="0.002084"/>
    </inertial>
    <visual>
      <origin xyz="0.25 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.005" length="0.5"/></geometry>
    </visual>
  </link>

  <joint name="tip_joint" type="fixed">
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
    <parent link="link1"/>
    <child link="tip"/>
  </joint>

  <link name="tip">
    <!-- tip mass: solid sphere m = 1.0 kg, r = 0.02 m: I = 2/5 m r^2 = 0.00016 -->
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.00016" ixy="0" ixz="0" iyy="0.00016" iyz="0" izz="0.00016"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.02"/></geometry>
    </visual>
  </link>
</robot>
