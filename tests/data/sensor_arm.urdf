<?xml version="1.0"?>
<!-- Semi-definite and zero inertia that leaves M(q) positive definite (symosc accepts it):
     a dummy base link (1e-6 kg, zero rotational inertia, like anymal/go1 on a fixed base),
     an optical frame fused by a fixed joint (0.01 kg, zero rotational inertia, like Talos'
     rgbd_optical_frame), a massless foot that carries rotational inertia only (bolt's feet),
     a rod (rank-2 inertia) on a joint perpendicular to it, a massless tool frame, and a
     gimbal of massless links (M is singular only at gimbal lock). -->
<robot name="sensor_arm">
  <link name="base"><inertial><mass value="1e-6"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>
  <link name="antenna"><inertial><mass value="1e-6"/><inertia ixx="2e-8" ixy="6e-8" ixz="1e-8" iyy="3e-8" iyz="0" izz="4e-8"/></inertial></link>
  <link name="upper">
    <inertial><origin xyz="0 0 0.2"/><mass value="2"/><inertia ixx="0.03" ixy="0" ixz="0" iyy="0.03" iyz="0" izz="0.004"/></inertial>
  </link>
  <link name="rod">
    <inertial><origin xyz="0.15 0 0"/><mass value="0.5"/><inertia ixx="0" ixy="0" ixz="0" iyy="0.004" iyz="0" izz="0.004"/></inertial>
  </link>
  <link name="camera"><inertial><origin xyz="0.3 0 0.02"/><mass value="0.01"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>
  <link name="foot"><inertial><origin xyz="0.3 0 0"/><mass value="0"/><inertia ixx="5e-7" ixy="0" ixz="0" iyy="8e-7" iyz="0" izz="5e-7"/></inertial></link>
  <link name="gimbal_1"/>
  <link name="gimbal_2"/>
  <link name="hand">
    <inertial><origin xyz="0.02 0.01 0"/><mass value="0.3"/><inertia ixx="0.001" ixy="0.0001" ixz="0" iyy="0.002" iyz="0" izz="0.0015"/></inertial>
  </link>
  <link name="tool"/>
  <joint name="antenna_mount" type="fixed"><parent link="base"/><child link="antenna"/><origin xyz="0 0.1 0.05"/></joint>
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="upper"/><origin xyz="0 0 0.1"/>
    <axis xyz="0 0 1"/><limit lower="-2" upper="2" effort="10" velocity="1"/></joint>
  <joint name="elbow" type="revolute"><parent link="upper"/><child link="rod"/><origin xyz="0 0 0.4" rpy="0 0.3 0"/>
    <axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="10" velocity="1"/></joint>
  <joint name="camera_mount" type="fixed"><parent link="rod"/><child link="camera"/><origin xyz="0 0 0.03"/></joint>
  <joint name="ankle" type="fixed"><parent link="rod"/><child link="foot"/><origin xyz="0 0 -0.03"/></joint>
  <joint name="wrist_z" type="revolute"><parent link="rod"/><child link="gimbal_1"/><origin xyz="0.3 0 0"/>
    <axis xyz="0 0 1"/><limit lower="-2" upper="2" effort="10" velocity="1"/></joint>
  <joint name="wrist_y" type="revolute"><parent link="gimbal_1"/><child link="gimbal_2"/>
    <axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="10" velocity="1"/></joint>
  <joint name="wrist_x" type="revolute"><parent link="gimbal_2"/><child link="hand"/>
    <axis xyz="1 0 0"/><limit lower="-2" upper="2" effort="10" velocity="1"/></joint>
  <joint name="tool_mount" type="fixed"><parent link="hand"/><child link="tool"/><origin xyz="0.1 0 0"/></joint>
</robot>
