<?xml version="1.0"?>
<!--
  aiauv: an Eelume-like articulated intervention AUV (Basso & Pettersen, Sec. 5).
  Generated numbers, see robot.toml provenance and hydro.toml. Units: m, kg, kg*m^2, rad, N*m.
  Every link is a solid cylinder of radius 0.1 m along its +x axis, density 1025 kg/m^3
  (neutrally buoyant: mass = rho * pi r^2 L), inertia of a solid cylinder about its centre:
  Ixx = m r^2 / 2, Iyy = Izz = m (3 r^2 + L^2) / 12.
  base_link: L = 1.0 m, frame at its centre (the free-flyer frame); link1..link8: L = 0.45 m,
  frame at the joint (its rear end), centre at x = L/2. Joints alternate pitch (about y: joint1,
  3, 5, 7) and yaw (about z: joint2, 4, 6, 8). Frame `ee` at the tip of link8.
-->
<robot name="aiauv">
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="32.201324699295384"/>
      <inertia ixx="0.16100662349647693" ixy="0" ixz="0" iyy="2.7639470366895207" iyz="0" izz="2.7639470366895207"/>
    </inertial>
  </link>
  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" effort="50" velocity="1.0"/>
  </joint>
  <link name="link1">
    <inertial>
      <origin xyz="0.22500000000000001 0 0" rpy="0 0 0"/>
      <mass value="14.490596114682923"/>
      <inertia ixx="0.072452980573414622" ixy="0" ixz="0" iyy="0.28075529972198165" iyz="0" izz="0.28075529972198165"/>
    </inertial>
  </link>
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.45000000000000001 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" effort="50" velocity="1.0"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0.22500000000000001 0 0" rpy="0 0 0"/>
      <mass value="14.490596114682923"/>
      <inertia ixx="0.072452980573414622" ixy="0" ixz="0" iyy="0.28075529972198165" iyz="0" izz="0.28075529972198165"/>
    </inertial>
  </link>
  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.45000000000000001 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" effort="50" velocity="1.0"/>
  </joint>
  <link name="link3">
    <inertial>
      <origin xyz="0.22500000000000001 0 0" rpy="0 0 0"/>
      <mass value="14.490596114682923"/>
      <inertia ixx="0.072452980573414622" ixy="0" ixz="0" iyy="0.28075529972198165" iyz="0" izz="0.28075529972198165"/>
    </inertial>
  </link>
  <joint name="joint4" type="revolute">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="0.45000000000000001 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" effort="50" velocity="1.0"/>
  </joint>
  <link name="link4">
    <inertial>
      <origin xyz="0.22500000000000001 0 0" rpy="0 0 0"/>
      <mass value="14.490596114682923"/>
      <inertia ixx="0.072452980573414622" ixy="0" ixz="0" iyy="0.28075529972198165" iyz="0" izz="0.28075529972198165"/>
    </inertial>
  </link>
  <joint name="joint5" type="revolute">
    <parent link="link4"/>
    <child link="link5"/>
    <origin xyz="0.45000000000000001 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" effort="50" velocity="1.0"/>
  </joint>
  <link name="link5">
    <inertial>
      <origin xyz="0.22500000000000001 0 0" rpy="0 0 0"/>
      <mass value="14.490596114682923"/>
      <inertia ixx="0.072452980573414622" ixy="0" ixz="0" iyy="0.28075529972198165" iyz="0" izz="0.28075529972198165"/>
    </inertial>
  </link>
  <joint name="joint6" type="revolute">
    <parent link="link5"/>
    <child link="link6"/>
    <origin xyz="0.45000000000000001 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" effort="50" velocity="1.0"/>
  </joint>
  <link name="link6">
    <inertial>
      <origin xyz="0.22500000000000001 0 0" rpy="0 0 0"/>
      <mass value="14.490596114682923"/>
      <inertia ixx="0.072452980573414622" ixy="0" ixz="0" iyy="0.28075529972198165" iyz="0" izz="0.28075529972198165"/>
    </inertial>
  </link>
  <joint name="joint7" type="revolute">
    <parent link="link6"/>
    <child link="link7"/>
    <origin xyz="0.45000000000000001 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" effort="50" velocity="1.0"/>
  </joint>
  <link name="link7">
    <inertial>
      <origin xyz="0.22500000000000001 0 0" rpy="0 0 0"/>
      <mass value="14.490596114682923"/>
      <inertia ixx="0.072452980573414622" ixy="0" ixz="0" iyy="0.28075529972198165" iyz="0" izz="0.28075529972198165"/>
    </inertial>
  </link>
  <joint name="joint8" type="revolute">
    <parent link="link7"/>
    <child link="link8"/>
    <origin xyz="0.45000000000000001 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" effort="50" velocity="1.0"/>
  </joint>
  <link name="link8">
    <inertial>
      <origin xyz="0.22500000000000001 0 0" rpy="0 0 0"/>
      <mass value="14.490596114682923"/>
      <inertia ixx="0.072452980573414622" ixy="0" ixz="0" iyy="0.28075529972198165" iyz="0" izz="0.28075529972198165"/>
    </inertial>
  </link>
  <link name="ee"/>
  <joint name="ee_joint" type="fixed">
    <parent link="link8"/>
    <child link="ee"/>
    <origin xyz="0.45000000000000001 0 0" rpy="0 0 0"/>
  </joint>
</robot>
