<?xml version="1.0"?>
<!-- Test robot: a branched tree with a continuous joint, a prismatic joint, an unaligned
     revolute axis, a fixed link and a massless virtual link. SI units. -->
<robot name="branchy">
  <!-- The base link is welded to the world on a fixed base; on a free flyer its inertia keeps M
       positive definite (a massless base behind the one "yaw" joint would make M singular). -->
  <link name="base">
    <inertial><origin xyz="0 0 0.1" rpy="0 0 0"/><mass value="4.0"/>
      <inertia ixx="0.06" ixy="0" ixz="0" iyy="0.05" iyz="0" izz="0.04"/></inertial>
  </link>
  <link name="torso">
    <inertial><origin xyz="0 0 0.1" rpy="0 0 0"/><mass value="3.0"/>
      <inertia ixx="0.05" ixy="0.001" ixz="0" iyy="0.04" iyz="0" izz="0.03"/></inertial>
  </link>
  <joint name="yaw" type="continuous">
    <parent link="base"/><child link="torso"/><origin xyz="0 0 0.3" rpy="0 0 0"/><axis xyz="0 0 1"/>
  </joint>
  <link name="left_upper">
    <inertial><origin xyz="0 0.1 0" rpy="0.1 0.2 0.3"/><mass value="1.2"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.008" iyz="0" izz="0.011"/></inertial>
  </link>
  <joint name="left_shoulder" type="revolute">
    <parent link="torso"/><child link="left_upper"/><origin xyz="0 0.15 0.2" rpy="0.3 0 0"/>
    <axis xyz="0 0.6 0.8"/><limit lower="-2" upper="2" effort="50" velocity="3"/>
  </joint>
  <link name="left_slide">
    <inertial><origin xyz="0.05 0 0" rpy="0 0 0"/><mass value="0.8"/>
      <inertia ixx="0.004" ixy="0" ixz="0" iyy="0.005" iyz="0" izz="0.006"/></inertial>
  </link>
  <joint name="left_prismatic" type="prismatic">
    <parent link="left_upper"/><child link="left_slide"/><origin xyz="0 0.25 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/><limit lower="-0.1" upper="0.2" effort="100" velocity="1"/>
  </joint>
  <link name="left_tool"/>
  <joint name="left_tool_joint" type="fixed">
    <parent link="left_slide"/><child link="left_tool"/><origin xyz="0.1 0 0.02" rpy="0 1.5707963267948966 0"/>
  </joint>
  <link name="right_upper">
    <inertial><origin xyz="0 -0.1 0" rpy="0 0 0"/><mass value="1.1"/>
      <inertia ixx="0.01" ixy="0.0005" ixz="0" iyy="0.009" iyz="0" izz="0.012"/></inertial>
  </link>
  <joint name="right_shoulder" type="revolute">
    <parent link="torso"/><child link="right_upper"/><origin xyz="0 -0.15 0.2" rpy="0 0 0"/>
    <axis xyz="1 0 0"/><limit lower="-2" upper="2" effort="50" velocity="3"/>
  </joint>
  <link name="right_fore">
    <inertial><origin xyz="0 -0.1 0" rpy="0 0 0"/><mass value="0.7"/>
      <inertia ixx="0.004" ixy="0" ixz="0" iyy="0.003" iyz="0" izz="0.005"/></inertial>
  </link>
  <joint name="right_elbow" type="revolute">
    <parent link="right_upper"/><child link="right_fore"/><origin xyz="0 -0.25 0" rpy="0 0 0.4"/>
    <axis xyz="0 0 1"/><limit lower="-2" upper="2" effort="30" velocity="3"/>
  </joint>
  <link name="right_hand">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.3"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
  </link>
  <joint name="right_wrist" type="fixed">
    <parent link="right_fore"/><child link="right_hand"/><origin xyz="0 -0.2 0" rpy="0 0 0"/>
  </joint>
</robot>
