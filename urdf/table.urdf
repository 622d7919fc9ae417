<?xml version="1.0"?>
<robot name="table">
  <material name="table_wood"><color rgba="0.6 0.45 0.3 1"/></material>
  <link name="table">
    <inertial>
      <origin xyz="0 0 -0.02" rpy="0 0 0"/>
      <mass value="20"/>
      <inertia ixx="1.66933333" ixy="0" ixz="0" iyy="0.819333333" iyz="0" izz="2.48333333"/>
    </inertial>
    <visual><origin xyz="0 0 -0.02" rpy="0 0 0"/><geometry><box size="0.7 1 0.04"/></geometry><material name="table_wood"/></visual>
    <collision><origin xyz="0 0 -0.02" rpy="0 0 0"/><geometry><box size="0.7 1 0.04"/></geometry></collision>
    <visual><origin xyz="-0.325 -0.475 -0.395" rpy="0 0 0"/><geometry><box size="0.05 0.05 0.71"/></geometry><material name="table_wood"/></visual>
    <collision><origin xyz="-0.325 -0.475 -0.395" rpy="0 0 0"/><geometry><box size="0.05 0.05 0.71"/></geometry></collision>
    <visual><origin xyz="-0.325 0.475 -0.395" rpy="0 0 0"/><geometry><box size="0.05 0.05 0.71"/></geometry><material name="table_wood"/></visual>
    <collision><origin xyz="-0.325 0.475 -0.395" rpy="0 0 0"/><geometry><box size="0.05 0.05 0.71"/></geometry></collision>
    <visual><origin xyz="0.325 -0.475 -0.395" rpy="0 0 0"/><geometry><box size="0.05 0.05 0.71"/></geometry><material name="table_wood"/></visual>
    <collision><origin xyz="0.325 -0.475 -0.395" rpy="0 0 0"/><geometry><box size="0.05 0.05 0.71"/></geometry></collision>
    <visual><origin xyz="0.325 0.475 -0.395" rpy="0 0 0"/><geometry><box size="0.05 0.05 0.71"/></geometry><material name="table_wood"/></visual>
    <collision><origin xyz="0.325 0.475 -0.395" rpy="0 0 0"/><geometry><box size="0.05 0.05 0.71"/></geometry></collision>
  </link>
</robot>
