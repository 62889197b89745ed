<?xml version="1.0"?>
<robot name="process_structure">
  <material name="orange"><color rgba="0.96 0.45 0.05 1"/></material>
  <material name="grey"><color rgba="0.35 0.35 0.38 1"/></material>
  <material name="steel"><color rgba="0.6 0.62 0.66 1"/></material>
  <material name="black"><color rgba="0.08 0.08 0.1 1"/></material>
  <link name="structure"/>
  <link name="skid">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.9 1.8 0.2"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.9 1.8 0.2"/></geometry></collision>
  </link>
  <joint name="structure_skid" type="fixed"><parent link="structure"/><child link="skid"/><origin xyz="0.4 0 0.1" rpy="0 0 0"/></joint>
  <link name="back_wall">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.06 1.8 1.6"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.06 1.8 1.6"/></geometry></collision>
  </link>
  <joint name="structure_back_wall" type="fixed"><parent link="structure"/><child link="back_wall"/><origin xyz="0.8 0 1" rpy="0 0 0"/></joint>
  <link name="column_left">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.08" length="1.5"/></geometry><material name="steel"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.08" length="1.5"/></geometry></collision>
  </link>
  <joint name="structure_column_left" type="fixed"><parent link="structure"/><child link="column_left"/><origin xyz="0.15 -0.7 0.95" rpy="0 0 0"/></joint>
  <link name="column_right">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.08" length="1.5"/></geometry><material name="steel"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.08" length="1.5"/></geometry></collision>
  </link>
  <joint name="structure_column_right" type="fixed"><parent link="structure"/><child link="column_right"/><origin xyz="0.15 0.7 0.95" rpy="0 0 0"/></joint>
  <link name="pipe_low">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.1" length="1.4"/></geometry><material name="steel"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.1" length="1.4"/></geometry></collision>
  </link>
  <joint name="structure_pipe_low" type="fixed"><parent link="structure"/><child link="pipe_low"/><origin xyz="0.1 0 0.8" rpy="1.5707963267949 0 0"/></joint>
  <link name="pipe_high">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.07" length="1.4"/></geometry><material name="steel"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.07" length="1.4"/></geometry></collision>
  </link>
  <joint name="structure_pipe_high" type="fixed"><parent link="structure"/><child link="pipe_high"/><origin xyz="0.2 0 1.3" rpy="1.5707963267949 0 0"/></joint>
  <link name="valve_1_body">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.22 0.16 0.26"/></geometry><material name="orange"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.22 0.16 0.26"/></geometry></collision>
  </link>
  <joint name="structure_valve_1_body" type="fixed"><parent link="structure"/><child link="valve_1_body"/><origin xyz="0.04 -0.3 0.8" rpy="0 0 0"/></joint>
  <link name="valve_1_wheel">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.12" length="0.03"/></geometry><material name="black"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.12" length="0.03"/></geometry></collision>
  </link>
  <joint name="structure_valve_1_wheel" type="fixed"><parent link="structure"/><child link="valve_1_wheel"/><origin xyz="-0.1 -0.3 0.8" rpy="0 1.5707963267949 0"/></joint>
  <link name="valve_2_body">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.22 0.16 0.26"/></geometry><material name="orange"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.22 0.16 0.26"/></geometry></collision>
  </link>
  <joint name="structure_valve_2_body" type="fixed"><parent link="structure"/><child link="valve_2_body"/><origin xyz="0.04 0.35 0.8" rpy="0 0 0"/></joint>
  <link name="valve_2_wheel">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.12" length="0.03"/></geometry><material name="black"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.12" length="0.03"/></geometry></collision>
  </link>
  <joint name="structure_valve_2_wheel" type="fixed"><parent link="structure"/><child link="valve_2_wheel"/><origin xyz="-0.1 0.35 0.8" rpy="0 1.5707963267949 0"/></joint>
  <link name="gauge_panel">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.04 0.5 0.26"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.04 0.5 0.26"/></geometry></collision>
  </link>
  <joint name="structure_gauge_panel" type="fixed"><parent link="structure"/><child link="gauge_panel"/><origin xyz="0.12 0 1.07" rpy="0 0 0"/></joint>
  <link name="gauge_1">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.05" length="0.03"/></geometry><material name="black"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.05" length="0.03"/></geometry></collision>
  </link>
  <joint name="structure_gauge_1" type="fixed"><parent link="structure"/><child link="gauge_1"/><origin xyz="0.085 -0.12 1.07" rpy="0 1.5707963267949 0"/></joint>
  <link name="gauge_2">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.05" length="0.03"/></geometry><material name="black"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.05" length="0.03"/></geometry></collision>
  </link>
  <joint name="structure_gauge_2" type="fixed"><parent link="structure"/><child link="gauge_2"/><origin xyz="0.085 0.12 1.07" rpy="0 1.5707963267949 0"/></joint>
</robot>
