<?xml version="1.0"?>
<robot name="floor_robot">
  <material name="orange"><color rgba="0.96 0.45 0.05 1"/></material>
  <material name="grey"><color rgba="0.35 0.35 0.38 1"/></material>
  <material name="steel"><color rgba="0.6 0.62 0.66 1"/></material>
  <material name="black"><color rgba="0.08 0.08 0.1 1"/></material>
  <link name="fr_base_link">
    <visual><origin xyz="0 0 0.15" rpy="0 0 0"/><geometry><cylinder radius="0.22" length="0.3"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0.15" rpy="0 0 0"/><geometry><cylinder radius="0.22" length="0.3"/></geometry></collision>
  </link>
  <link name="fr_link_1">
    <visual><origin xyz="0.075 0 -0.12" rpy="0 0 0"/><geometry><box size="0.55 0.4 0.4"/></geometry><material name="orange"/></visual>
    <collision><origin xyz="0.075 0 -0.12" rpy="0 0 0"/><geometry><box size="0.55 0.4 0.4"/></geometry></collision>
  </link>
  <joint name="fr_a1" type="revolute"><parent link="fr_base_link"/><child link="fr_link_1"/><origin xyz="0 0 0.675" rpy="0 0 0"/><axis xyz="0 0 -1"/><limit lower="-3.22885911618951" upper="3.22885911618951" effort="600" velocity="2.72271363311115"/></joint>
  <link name="fr_link_2">
    <visual><origin xyz="0.34 0 0" rpy="0 0 0"/><geometry><box size="0.84 0.2 0.22"/></geometry><material name="orange"/></visual>
    <collision><origin xyz="0.34 0 0" rpy="0 0 0"/><geometry><box size="0.84 0.2 0.22"/></geometry></collision>
  </link>
  <joint name="fr_a2" type="revolute"><parent link="fr_link_1"/><child link="fr_link_2"/><origin xyz="0.26 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-2.70526034059121" upper="0.610865238198015" effort="600" velocity="2.72271363311115"/></joint>
  <link name="fr_link_3">
    <visual><origin xyz="0.27 0 -0.02" rpy="0 0 0"/><geometry><box size="0.84 0.18 0.2"/></geometry><material name="orange"/></visual>
    <collision><origin xyz="0.27 0 -0.02" rpy="0 0 0"/><geometry><box size="0.84 0.18 0.2"/></geometry></collision>
  </link>
  <joint name="fr_a3" type="revolute"><parent link="fr_link_2"/><child link="fr_link_3"/><origin xyz="0.68 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-2.26892802759263" upper="2.68780704807127" effort="300" velocity="2.72271363311115"/></joint>
  <link name="fr_link_4"/>
  <joint name="fr_a4" type="revolute"><parent link="fr_link_3"/><child link="fr_link_4"/><origin xyz="0.67 0 -0.035" rpy="0 0 0"/><axis xyz="-1 0 0"/><limit lower="-6.10865238198015" upper="6.10865238198015" effort="100" velocity="5.75958653158129"/></joint>
  <link name="fr_link_5">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.075"/></geometry><material name="orange"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.075"/></geometry></collision>
  </link>
  <joint name="fr_a5" type="revolute"><parent link="fr_link_4"/><child link="fr_link_5"/><origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-2.26892802759263" upper="2.26892802759263" effort="100" velocity="5.75958653158129"/></joint>
  <link name="fr_link_6">
    <visual><origin xyz="0.079 0 0" rpy="0 1.5707963267949 0"/><geometry><cylinder radius="0.05" length="0.158"/></geometry><material name="orange"/></visual>
    <collision><origin xyz="0.079 0 0" rpy="0 1.5707963267949 0"/><geometry><cylinder radius="0.05" length="0.158"/></geometry></collision>
  </link>
  <joint name="fr_a6" type="revolute"><parent link="fr_link_5"/><child link="fr_link_6"/><origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="-1 0 0"/><limit lower="-6.10865238198015" upper="6.10865238198015" effort="60" velocity="10.7337748997651"/></joint>
  <link name="fr_flange"/>
  <joint name="fr_a6_flange" type="fixed"><parent link="fr_link_6"/><child link="fr_flange"/><origin xyz="0.158 0 0" rpy="0 1.5707963267949 0"/></joint>
  <link name="camera_body">
    <visual><origin xyz="0 0 0.045" rpy="0 0 0"/><geometry><box size="0.1 0.26 0.09"/></geometry><material name="black"/></visual>
    <collision><origin xyz="0 0 0.045" rpy="0 0 0"/><geometry><box size="0.1 0.26 0.09"/></geometry></collision>
  </link>
  <joint name="flange_camera_body" type="fixed"><parent link="fr_flange"/><child link="camera_body"/><origin xyz="0 0 0.015" rpy="0 0 0"/></joint>
  <link name="camera"/>
  <joint name="camera_body_camera" type="fixed"><parent link="camera_body"/><child link="camera"/><origin xyz="0 0 0.095" rpy="0 0 -1.5707963267949"/></joint>
</robot>
