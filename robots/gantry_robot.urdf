<?xml version="1.0"?>
<robot name="gantry_robot">
  <material name="orange"><color rgba="0.96 0.45 0.05 1"/></material>
  <material name="grey"><color rgba="0.35 0.35 0.38 1"/></material>
  <material name="steel"><color rgba="0.6 0.62 0.66 1"/></material>
  <material name="black"><color rgba="0.08 0.08 0.1 1"/></material>
  <link name="gantry_root"/>
  <link name="gantry_bridge">
    <visual><origin xyz="0 0 0.2" rpy="0 0 0"/><geometry><box size="0.25 3.2 0.25"/></geometry><material name="steel"/></visual>
  </link>
  <joint name="gantry_x" type="prismatic"><parent link="gantry_root"/><child link="gantry_bridge"/><origin xyz="0 0 3.3" rpy="0 0 0"/><axis xyz="1 0 0"/><limit lower="0.3" upper="2.2" effort="2000" velocity="0.6"/></joint>
  <link name="gantry_carriage">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.4 0.4 0.2"/></geometry><material name="steel"/></visual>
  </link>
  <joint name="gantry_y" type="prismatic"><parent link="gantry_bridge"/><child link="gantry_carriage"/><origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-1.2" upper="1.2" effort="2000" velocity="0.6"/></joint>
  <link name="gantry_column">
    <visual><origin xyz="0 0 0.65" rpy="0 0 0"/><geometry><box size="0.22 0.22 1.3"/></geometry><material name="steel"/></visual>
    <collision><origin xyz="0 0 0.65" rpy="0 0 0"/><geometry><box size="0.22 0.22 1.3"/></geometry></collision>
  </link>
  <joint name="gantry_z" type="prismatic"><parent link="gantry_carriage"/><child link="gantry_column"/><origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 -1"/><limit lower="0" upper="1.5" effort="2000" velocity="0.6"/></joint>
  <link name="gr_base_link">
    <visual><origin xyz="0 0 0.15" rpy="0 0 0"/><geometry><cylinder radius="0.22" length="0.3"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0.15" rpy="0 0 0"/><geometry><cylinder radius="0.22" length="0.3"/></geometry></collision>
  </link>
  <link name="gr_link_1">
    <visual><origin xyz="0.075 0 -0.12" rpy="0 0 0"/><geometry><box size="0.55 0.4 0.4"/></geometry><material name="orange"/></visual>
    <collision><origin xyz="0.075 0 -0.12" rpy="0 0 0"/><geometry><box size="0.55 0.4 0.4"/></geometry></collision>
  </link>
  <joint name="gr_a1" type="revolute"><parent link="gr_base_link"/><child link="gr_link_1"/><origin xyz="0 0 0.675" rpy="0 0 0"/><axis xyz="0 0 -1"/><limit lower="-3.22885911618951" upper="3.22885911618951" effort="600" velocity="2.72271363311115"/></joint>
  <link name="gr_link_2">
    <visual><origin xyz="0.34 0 0" rpy="0 0 0"/><geometry><box size="0.84 0.2 0.22"/></geometry><material name="orange"/></visual>
    <collision><origin xyz="0.34 0 0" rpy="0 0 0"/><geometry><box size="0.84 0.2 0.22"/></geometry></collision>
  </link>
  <joint name="gr_a2" type="revolute"><parent link="gr_link_1"/><child link="gr_link_2"/><origin xyz="0.26 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-2.70526034059121" upper="0.610865238198015" effort="600" velocity="2.72271363311115"/></joint>
  <link name="gr_link_3">
    <visual><origin xyz="0.27 0 -0.02" rpy="0 0 0"/><geometry><box size="0.84 0.18 0.2"/></geometry><material name="orange"/></visual>
    <collision><origin xyz="0.27 0 -0.02" rpy="0 0 0"/><geometry><box size="0.84 0.18 0.2"/></geometry></collision>
  </link>
  <joint name="gr_a3" type="revolute"><parent link="gr_link_2"/><child link="gr_link_3"/><origin xyz="0.68 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-2.26892802759263" upper="2.68780704807127" effort="300" velocity="2.72271363311115"/></joint>
  <link name="gr_link_4"/>
  <joint name="gr_a4" type="revolute"><parent link="gr_link_3"/><child link="gr_link_4"/><origin xyz="0.67 0 -0.035" rpy="0 0 0"/><axis xyz="-1 0 0"/><limit lower="-6.10865238198015" upper="6.10865238198015" effort="100" velocity="5.75958653158129"/></joint>
  <link name="gr_link_5">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.075"/></geometry><material name="orange"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.075"/></geometry></collision>
  </link>
  <joint name="gr_a5" type="revolute"><parent link="gr_link_4"/><child link="gr_link_5"/><origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-2.26892802759263" upper="2.26892802759263" effort="100" velocity="5.75958653158129"/></joint>
  <link name="gr_link_6">
    <visual><origin xyz="0.079 0 0" rpy="0 1.5707963267949 0"/><geometry><cylinder radius="0.05" length="0.158"/></geometry><material name="orange"/></visual>
    <collision><origin xyz="0.079 0 0" rpy="0 1.5707963267949 0"/><geometry><cylinder radius="0.05" length="0.158"/></geometry></collision>
  </link>
  <joint name="gr_a6" type="revolute"><parent link="gr_link_5"/><child link="gr_link_6"/><origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="-1 0 0"/><limit lower="-6.10865238198015" upper="6.10865238198015" effort="60" velocity="10.7337748997651"/></joint>
  <link name="gr_flange"/>
  <joint name="gr_a6_flange" type="fixed"><parent link="gr_link_6"/><child link="gr_flange"/><origin xyz="0.158 0 0" rpy="0 1.5707963267949 0"/></joint>
  <joint name="gantry_column_gr_base" type="fixed"><parent link="gantry_column"/><child link="gr_base_link"/><origin xyz="0 0 0" rpy="3.14159265358979 0 0"/></joint>
  <link name="tool_changer">
    <visual><origin xyz="0 0 0.02" rpy="0 0 0"/><geometry><cylinder radius="0.07" length="0.04"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0.02" rpy="0 0 0"/><geometry><cylinder radius="0.07" length="0.04"/></geometry></collision>
  </link>
  <joint name="flange_tool_changer" type="fixed"><parent link="gr_flange"/><child link="tool_changer"/><origin xyz="0 0 0" rpy="0 0 0"/></joint>
  <link name="tool"/>
  <joint name="tool_changer_tool" type="fixed"><parent link="tool_changer"/><child link="tool"/><origin xyz="0 0 0.04" rpy="0 0 0"/></joint>
</robot>
