<?xml version="1.0"?>
<!-- Every joint type Pinocchio builds from a URDF: planar (x, y, cos, sin), floating below
     the root (free flyer), continuous, prismatic and revolute about unaligned axes. -->
<robot name="joint_types">
  <link name="base"/>
  <link name="cart"><inertial><origin xyz="0.1 0.2 0.05"/><mass value="1"/><inertia ixx="0.1" ixy="0.01" ixz="0" iyy="0.2" iyz="0" izz="0.15"/></inertial></link>
  <link name="float"><inertial><origin xyz="0.1 0 0.3"/><mass value="2"/><inertia ixx="0.1" ixy="0" ixz="0.02" iyy="0.2" iyz="0" izz="0.15"/></inertial></link>
  <link name="wheel"><inertial><origin xyz="0 0.05 0"/><mass value="0.5"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.015"/></inertial></link>
  <link name="slider"><inertial><origin xyz="0 0 0.1"/><mass value="0.4"/><inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.001"/></inertial></link>
  <link name="hand"><inertial><origin xyz="0.05 0 0"/><mass value="0.3"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.0015"/></inertial></link>
  <link name="tip"/>
  <joint name="plane" type="planar"><parent link="base"/><child link="cart"/><origin xyz="0 0 0.5" rpy="0.1 0.2 0.3"/><axis xyz="0 0 1"/></joint>
  <joint name="float" type="floating"><parent link="cart"/><child link="float"/><origin xyz="0.3 0 0"/></joint>
  <joint name="spin" type="continuous"><parent link="float"/><child link="wheel"/><origin xyz="0 0 0.4"/><axis xyz="0 0 1"/></joint>
  <joint name="slide" type="prismatic"><parent link="float"/><child link="slider"/><origin xyz="0.2 0 0" rpy="0 0.5 0"/>
    <axis xyz="0.6 0 0.8"/><limit lower="-0.5" upper="0.5" effort="1" velocity="1"/></joint>
  <joint name="twist" type="revolute"><parent link="slider"/><child link="hand"/><origin xyz="0 0 0.2"/>
    <axis xyz="0 0.6 0.8"/><limit lower="-2" upper="2" effort="1" velocity="1"/></joint>
  <joint name="tip_mount" type="fixed"><parent link="hand"/><child link="tip"/><origin xyz="0.1 0 0"/></joint>
</robot>
