<?xml version="1.0"?>
<robot name="affordance_cell">
  <material name="bar_grey"><color rgba="0.5 0.5 0.55 1"/></material>
  <material name="motoman_blue"><color rgba="0.15 0.3 0.75 1"/></material>
  <material name="hand_silver"><color rgba="0.8 0.8 0.82 1"/></material>
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.55" rpy="0 0 0"/>
      <mass value="30"/>
      <inertia ixx="3.073" ixy="0" ixz="0" iyy="3.073" iyz="0" izz="0.096"/>
    </inertial>
    <visual><origin xyz="0 0 0.55" rpy="0 0 0"/><geometry><cylinder radius="0.08" length="1.1"/></geometry><material name="bar_grey"/></visual>
    <collision><origin xyz="0 0 0.55" rpy="0 0 0"/><geometry><cylinder radius="0.08" length="1.1"/></geometry></collision>
  </link>
  <joint name="arm_joint_1" type="revolute">
    <parent link="base_link"/>
    <child link="arm_link_1"/>
    <origin xyz="0 0 1.1" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.14159265" upper="3.14159265" effort="150" velocity="2.26892803"/>
    <dynamics damping="0.5" friction="0"/>
  </joint>
  <link name="arm_link_1">
    <inertial>
      <origin xyz="0 0 0.075" rpy="0 0 0"/>
      <mass value="6"/>
      <inertia ixx="0.0196875" ixy="0" ixz="0" iyy="0.0196875" iyz="0" izz="0.016875"/>
    </inertial>
    <visual><origin xyz="0 0 0.075" rpy="0 0 0"/><geometry><cylinder radius="0.075" length="0.15"/></geometry><material name="motoman_blue"/></visual>
    <collision><origin xyz="0 0 0.075" rpy="0 0 0"/><geometry><cylinder radius="0.075" length="0.15"/></geometry></collision>
  </link>
  <joint name="arm_joint_2" type="revolute">
    <parent link="arm_link_1"/>
    <child link="arm_link_2"/>
    <origin xyz="0 0 0.15" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.91986218" upper="1.91986218" effort="150" velocity="2.26892803"/>
    <dynamics damping="0.5" friction="0"/>
  </joint>
  <link name="arm_link_2">
    <inertial>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <mass value="4"/>
      <inertia ixx="0.0175583333" ixy="0" ixz="0" iyy="0.0175583333" iyz="0" izz="0.00845"/>
    </inertial>
    <visual><origin xyz="0 0 0.1" rpy="0 0 0"/><geometry><cylinder radius="0.065" length="0.2"/></geometry><material name="motoman_blue"/></visual>
    <collision><origin xyz="0 0 0.1" rpy="0 0 0"/><geometry><cylinder radius="0.065" length="0.2"/></geometry></collision>
  </link>
  <joint name="arm_joint_3" type="revolute">
    <parent link="arm_link_2"/>
    <child link="arm_link_3"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.96705973" upper="2.96705973" effort="80" velocity="2.96705973"/>
    <dynamics damping="0.5" friction="0"/>
  </joint>
  <link name="arm_link_3">
    <inertial>
      <origin xyz="0 0 0.125" rpy="0 0 0"/>
      <mass value="4"/>
      <inertia ixx="0.0244333333" ixy="0" ixz="0" iyy="0.0244333333" iyz="0" izz="0.0072"/>
    </inertial>
    <visual><origin xyz="0 0 0.125" rpy="0 0 0"/><geometry><cylinder radius="0.06" length="0.25"/></geometry><material name="motoman_blue"/></visual>
    <collision><origin xyz="0 0 0.125" rpy="0 0 0"/><geometry><cylinder radius="0.06" length="0.25"/></geometry></collision>
  </link>
  <joint name="arm_joint_4" type="revolute">
    <parent link="arm_link_3"/>
    <child link="arm_link_4"/>
    <origin xyz="0 0 0.25" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.35619449" upper="2.35619449" effort="80" velocity="2.26892803"/>
    <dynamics damping="0.5" friction="0"/>
  </joint>
  <link name="arm_link_4">
    <inertial>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <mass value="3"/>
      <inertia ixx="0.01226875" ixy="0" ixz="0" iyy="0.01226875" iyz="0" izz="0.0045375"/>
    </inertial>
    <visual><origin xyz="0 0 0.1" rpy="0 0 0"/><geometry><cylinder radius="0.055" length="0.2"/></geometry><material name="motoman_blue"/></visual>
    <collision><origin xyz="0 0 0.1" rpy="0 0 0"/><geometry><cylinder radius="0.055" length="0.2"/></geometry></collision>
  </link>
  <joint name="arm_joint_5" type="revolute">
    <parent link="arm_link_4"/>
    <child link="arm_link_5"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.14159265" upper="3.14159265" effort="40" velocity="3.4906585"/>
    <dynamics damping="0.5" friction="0"/>
  </joint>
  <link name="arm_link_5">
    <inertial>
      <origin xyz="0 0 0.125" rpy="0 0 0"/>
      <mass value="3"/>
      <inertia ixx="0.0175" ixy="0" ixz="0" iyy="0.0175" iyz="0" izz="0.00375"/>
    </inertial>
    <visual><origin xyz="0 0 0.125" rpy="0 0 0"/><geometry><cylinder radius="0.05" length="0.25"/></geometry><material name="motoman_blue"/></visual>
    <collision><origin xyz="0 0 0.125" rpy="0 0 0"/><geometry><cylinder radius="0.05" length="0.25"/></geometry></collision>
  </link>
  <joint name="arm_joint_6" type="revolute">
    <parent link="arm_link_5"/>
    <child link="arm_link_6"/>
    <origin xyz="0 0 0.25" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.91986218" upper="1.91986218" effort="30" velocity="3.4906585"/>
    <dynamics damping="0.5" friction="0"/>
  </joint>
  <link name="arm_link_6">
    <inertial>
      <origin xyz="0 0 0.04" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.001559375" ixy="0" ixz="0" iyy="0.001559375" iyz="0" izz="0.00151875"/>
    </inertial>
    <visual><origin xyz="0 0 0.04" rpy="0 0 0"/><geometry><cylinder radius="0.045" length="0.08"/></geometry><material name="motoman_blue"/></visual>
    <collision><origin xyz="0 0 0.04" rpy="0 0 0"/><geometry><cylinder radius="0.045" length="0.08"/></geometry></collision>
  </link>
  <joint name="arm_joint_7" type="revolute">
    <parent link="arm_link_6"/>
    <child link="arm_link_7"/>
    <origin xyz="0 0 0.08" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.14159265" upper="3.14159265" effort="20" velocity="3.4906585"/>
    <dynamics damping="0.5" friction="0"/>
  </joint>
  <link name="arm_link_7">
    <inertial>
      <origin xyz="0 0 0.01" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.000216666667" ixy="0" ixz="0" iyy="0.000216666667" iyz="0" izz="0.0004"/>
    </inertial>
    <visual><origin xyz="0 0 0.01" rpy="0 0 0"/><geometry><cylinder radius="0.04" length="0.02"/></geometry><material name="motoman_blue"/></visual>
    <collision><origin xyz="0 0 0.01" rpy="0 0 0"/><geometry><cylinder radius="0.04" length="0.02"/></geometry></collision>
  </link>
  <joint name="palm_joint" type="fixed">
    <parent link="arm_link_7"/>
    <child link="palm"/>
    <origin xyz="0 0 0.02" rpy="0 0 0"/>
  </joint>
  <link name="palm">
    <inertial>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.000739333333" ixy="0" ixz="0" iyy="0.000454166667" iyz="0" izz="0.000360166667"/>
    </inertial>
    <visual><origin xyz="0 0 0.05" rpy="0 0 0"/><geometry><box size="0.03 0.088 0.1"/></geometry><material name="hand_silver"/></visual>
    <collision><origin xyz="0 0 0.05" rpy="0 0 0"/><geometry><box size="0.03 0.088 0.1"/></geometry></collision>
  </link>
  <joint name="palm_center_joint" type="fixed">
    <parent link="palm"/>
    <child link="palm_center"/>
    <origin xyz="0.015 0 0.05" rpy="0 -1.57079633 -3.14159265"/>
  </joint>
  <link name="palm_center">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.001"/>
      <inertia ixx="1e-08" ixy="0" ixz="0" iyy="1e-08" iyz="0" izz="1e-08"/>
    </inertial>
  </link>
  <joint name="index_joint_1" type="revolute">
    <parent link="palm"/>
    <child link="index_link_1"/>
    <origin xyz="0 0.033 0.1" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="1.6" effort="1" velocity="6"/>
    <dynamics damping="0.01" friction="0"/>
  </joint>
  <link name="index_link_1">
    <inertial>
      <origin xyz="0 0 0.0225" rpy="0 0 0"/>
      <mass value="0.04"/>
      <inertia ixx="7.83e-06" ixy="0" ixz="0" iyy="7.60333333e-06" iyz="0" izz="1.93333333e-06"/>
    </inertial>
    <visual><origin xyz="0 0 0.0225" rpy="0 0 0"/><geometry><box size="0.016 0.018 0.045"/></geometry><material name="hand_silver"/></visual>
    <collision><origin xyz="0 0 0.0225" rpy="0 0 0"/><geometry><box size="0.016 0.018 0.045"/></geometry></collision>
  </link>
  <joint name="index_joint_2" type="revolute">
    <parent link="index_link_1"/>
    <child link="index_link_2"/>
    <origin xyz="0 0 0.045" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="1.6" effort="1" velocity="6"/>
    <dynamics damping="0.01" friction="0"/>
  </joint>
  <link name="index_link_2">
    <inertial>
      <origin xyz="0 0 0.02" rpy="0 0 0"/>
      <mass value="0.04"/>
      <inertia ixx="6.41333333e-06" ixy="0" ixz="0" iyy="6.18666667e-06" iyz="0" izz="1.93333333e-06"/>
    </inertial>
    <visual><origin xyz="0 0 0.02" rpy="0 0 0"/><geometry><box size="0.016 0.018 0.04"/></geometry><material name="hand_silver"/></visual>
    <collision><origin xyz="0 0 0.02" rpy="0 0 0"/><geometry><box size="0.016 0.018 0.04"/></geometry></collision>
  </link>
  <joint name="index_joint_3" type="revolute">
    <parent link="index_link_2"/>
    <child link="index_link_3"/>
    <origin xyz="0 0 0.04" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="1.6" effort="1" velocity="6"/>
    <dynamics damping="0.01" friction="0"/>
  </joint>
  <link name="index_link_3">
    <inertial>
      <origin xyz="0 0 0.0175" rpy="0 0 0"/>
      <mass value="0.04"/>
      <inertia ixx="5.16333333e-06" ixy="0" ixz="0" iyy="4.93666667e-06" iyz="0" izz="1.93333333e-06"/>
    </inertial>
    <visual><origin xyz="0 0 0.0175" rpy="0 0 0"/><geometry><box size="0.016 0.018 0.035"/></geometry><material name="hand_silver"/></visual>
    <collision><origin xyz="0 0 0.0175" rpy="0 0 0"/><geometry><box size="0.016 0.018 0.035"/></geometry></collision>
  </link>
  <joint name="middle_joint_1" type="revolute">
    <parent link="palm"/>
    <child link="middle_link_1"/>
    <origin xyz="0 0.011 0.1" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="1.6" effort="1" velocity="6"/>
    <dynamics damping="0.01" friction="0"/>
  </joint>
  <link name="middle_link_1">
    <inertial>
      <origin xyz="0 0 0.025" rpy="0 0 0"/>
      <mass value="0.04"/>
      <inertia ixx="9.41333333e-06" ixy="0" ixz="0" iyy="9.18666667e-06" iyz="0" izz="1.93333333e-06"/>
    </inertial>
    <visual><origin xyz="0 0 0.025" rpy="0 0 0"/><geometry><box size="0.016 0.018 0.05"/></geometry><material name="hand_silver"/></visual>
    <collision><origin xyz="0 0 0.025" rpy="0 0 0"/><geometry><box size="0.016 0.018 0.05"/></geometry></collision>
  </link>
  <joint name="middle_joint_2" type="revolute">
    <parent link="middle_link_1"/>
    <child link="middle_link_2"/>
    <origin xyz="0 0 0.05" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="1.6" effort="1" velocity="6"/>
    <dynamics damping="0.01" friction="0"/>
  </joint>
  <link name="middle_link_2">
    <inertial>
      <origin xyz="0 0 0.0225" rpy="0 0 0"/>
      <mass value="0.04"/>
      <inertia ixx="7.83e-06" ixy="0" ixz="0" iyy="7.60333333e-06" iyz="0" izz="1.93333333e-06"/>
    </inertial>
    <visual><origin xyz="0 0 0.0225" rpy="0 0 0"/><geometry><box size="0.016 0.018 0.045"/></geometry><material name="hand_silver"/></visual>
    <collision><origin xyz="0 0 0.0225" rpy="0 0 0"/><geometry><box size="0.016 0.018 0.045"/></geometry></collision>
  </link>
  <joint name="middle_joint_3" type="revolute">
    <parent link="middle_link_2"/>
    <child link="middle_link_3"/>
    <origin xyz="0 0 0.045" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="1.6" effort="1" velocity="6"/>
    <dynamics damping="0.01" friction="0"/>
  </joint>
  <link name="middle_link_3">
    <inertial>
      <origin xyz="0 0 0.0175" rpy="0 0 0"/>
      <mass value="0.04"/>
      <inertia ixx="5.16333333e-06" ixy="0" ixz="0" iyy="4.93666667e-06" iyz="0" izz="1.93333333e-06"/>
    </inertial>
    <visual><origin xyz="0 0 0.0175" rpy="0 0 0"/><geometry><box size="0.016 0.018 0.035"/></geometry><material name="hand_silver"/></visual>
    <collision><origin xyz="0 0 0.0175" rpy="0 0 0"/><geometry><box size="0.016 0.018 0.035"/></geometry></collision>
  </link>
  <joint name="ring_joint_1" type="revolute">
    <parent link="palm"/>
    <child link="ring_link_1"/>
    <origin xyz="0 -0.011 0.1" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="1.6" effort="1" velocity="6"/>
    <dynamics damping="0.01" friction="0"/>
  </joint>
  <link name="ring_link_1">
    <inertial>
      <origin xyz="0 0 0.0225" rpy="0 0 0"/>
      <mass value="0.04"/>
      <inertia ixx="7.83e-06" ixy="0" ixz="0" iyy="7.60333333e-06" iyz="0" izz="1.93333333e-06"/>
    </inertial>
    <visual><origin xyz="0 0 0.0225" rpy="0 0 0"/><geometry><box size="0.016 0.018 0.045"/></geometry><material name="hand_silver"/></visual>
    <collision><origin xyz="0 0 0.0225" rpy="0 0 0"/><geometry><box size="0.016 0.018 0.045"/></geometry></collision>
  </link>
  <joint name="ring_joint_2" type="revolute">
    <parent link="ring_link_1"/>
    <child link="ring_link_2"/>
    <origin xyz="0 0 0.045" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="1.6" effort="1" velocity="6"/>
    <dynamics damping="0.01" friction="0"/>
  </joint>
  <link name="ring_link_2">
    <inertial>
      <origin xyz="0 0 0.02" rpy="0 0 0"/>
      <mass value="0.04"/>
      <inertia ixx="6.41333333e-06" ixy="0" ixz="0" iyy="6.18666667e-06" iyz="0" izz="1.93333333e-06"/>
    </inertial>
    <visual><origin xyz="0 0 0.02" rpy="0 0 0"/><geometry><box size="0.016 0.018 0.04"/></geometry><material name="hand_silver"/></visual>
    <collision><origin xyz="0 0 0.02" rpy="0 0 0"/><geometry><box size="0.016 0.018 0.04"/></geometry></collision>
  </link>
  <joint name="ring_joint_3" type="revolute">
    <parent link="ring_link_2"/>
    <child link="ring_link_3"/>
    <origin xyz="0 0 0.04" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="1.6" effort="1" velocity="6"/>
    <dynamics damping="0.01" friction="0"/>
  </joint>
  <link name="ring_link_3">
    <inertial>
      <origin xyz="0 0 0.0175" rpy="0 0 0"/>
      <mass value="0.04"/>
      <inertia ixx="5.16333333e-06" ixy="0" ixz="0" iyy="4.93666667e-06" iyz="0" izz="1.93333333e-06"/>
    </inertial>
    <visual><origin xyz="0 0 0.0175" rpy="0 0 0"/><geometry><box size="0.016 0.018 0.035"/></geometry><material name="hand_silver"/></visual>
    <collision><origin xyz="0 0 0.0175" rpy="0 0 0"/><geometry><box size="0.016 0.018 0.035"/></geometry></collision>
  </link>
  <joint name="little_joint_1" type="revolute">
    <parent link="palm"/>
    <child link="little_link_1"/>
    <origin xyz="0 -0.033 0.1" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="1.6" effort="1" velocity="6"/>
    <dynamics damping="0.01" friction="0"/>
  </joint>
  <link name="little_link_1">
    <inertial>
      <origin xyz="0 0 0.02" rpy="0 0 0"/>
      <mass value="0.04"/>
      <inertia ixx="6.41333333e-06" ixy="0" ixz="0" iyy="6.18666667e-06" iyz="0" izz="1.93333333e-06"/>
    </inertial>
    <visual><origin xyz="0 0 0.02" rpy="0 0 0"/><geometry><box size="0.016 0.018 0.04"/></geometry><material name="hand_silver"/></visual>
    <collision><origin xyz="0 0 0.02" rpy="0 0 0"/><geometry><box size="0.016 0.018 0.04"/></geometry></collision>
  </link>
  <joint name="little_joint_2" type="revolute">
    <parent link="little_link_1"/>
    <child link="little_link_2"/>
    <origin xyz="0 0 0.04" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="1.6" effort="1" velocity="6"/>
    <dynamics damping="0.01" friction="0"/>
  </joint>
  <link name="little_link_2">
    <inertial>
      <origin xyz="0 0 0.0175" rpy="0 0 0"/>
      <mass value="0.04"/>
      <inertia ixx="5.16333333e-06" ixy="0" ixz="0" iyy="4.93666667e-06" iyz="0" izz="1.93333333e-06"/>
    </inertial>
    <visual><origin xyz="0 0 0.0175" rpy="0 0 0"/><geometry><box size="0.016 0.018 0.035"/></geometry><material name="hand_silver"/></visual>
    <collision><origin xyz="0 0 0.0175" rpy="0 0 0"/><geometry><box size="0.016 0.018 0.035"/></geometry></collision>
  </link>
  <joint name="little_joint_3" type="revolute">
    <parent link="little_link_2"/>
    <child link="little_link_3"/>
    <origin xyz="0 0 0.035" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="1.6" effort="1" velocity="6"/>
    <dynamics damping="0.01" friction="0"/>
  </joint>
  <link name="little_link_3">
    <inertial>
      <origin xyz="0 0 0.015" rpy="0 0 0"/>
      <mass value="0.04"/>
      <inertia ixx="4.08e-06" ixy="0" ixz="0" iyy="3.85333333e-06" iyz="0" izz="1.93333333e-06"/>
    </inertial>
    <visual><origin xyz="0 0 0.015" rpy="0 0 0"/><geometry><box size="0.016 0.018 0.03"/></geometry><material name="hand_silver"/></visual>
    <collision><origin xyz="0 0 0.015" rpy="0 0 0"/><geometry><box size="0.016 0.018 0.03"/></geometry></collision>
  </link>
  <joint name="thumb_joint_1" type="revolute">
    <parent link="palm"/>
    <child link="thumb_base_link"/>
    <origin xyz="0 0.044 0.015" rpy="0 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="0" upper="1.6" effort="1" velocity="6"/>
    <dynamics damping="0.01" friction="0"/>
  </joint>
  <link name="thumb_base_link">
    <inertial>
      <origin xyz="0 0.01 0" rpy="0 0 0"/>
      <mass value="0.04"/>
      <inertia ixx="2.41333333e-06" ixy="0" ixz="0" iyy="1.93333333e-06" iyz="0" izz="2.18666667e-06"/>
    </inertial>
    <visual><origin xyz="0 0.01 0" rpy="0 0 0"/><geometry><box size="0.016 0.02 0.018"/></geometry><material name="hand_silver"/></visual>
    <collision><origin xyz="0 0.01 0" rpy="0 0 0"/><geometry><box size="0.016 0.02 0.018"/></geometry></collision>
  </link>
  <joint name="thumb_joint_2" type="revolute">
    <parent link="thumb_base_link"/>
    <child link="thumb_link_1"/>
    <origin xyz="0 0.02 0" rpy="-1.22079633 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.4" effort="1" velocity="6"/>
    <dynamics damping="0.01" friction="0"/>
  </joint>
  <link name="thumb_link_1">
    <inertial>
      <origin xyz="0 0 0.0225" rpy="0 0 0"/>
      <mass value="0.04"/>
      <inertia ixx="7.83e-06" ixy="0" ixz="0" iyy="7.60333333e-06" iyz="0" izz="1.93333333e-06"/>
    </inertial>
    <visual><origin xyz="0 0 0.0225" rpy="0 0 0"/><geometry><box size="0.016 0.018 0.045"/></geometry><material name="hand_silver"/></visual>
    <collision><origin xyz="0 0 0.0225" rpy="0 0 0"/><geometry><box size="0.016 0.018 0.045"/></geometry></collision>
  </link>
  <joint name="thumb_joint_3" type="revolute">
    <parent link="thumb_link_1"/>
    <child link="thumb_link_2"/>
    <origin xyz="0 0 0.045" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.4" effort="1" velocity="6"/>
    <dynamics damping="0.01" friction="0"/>
  </joint>
  <link name="thumb_link_2">
    <inertial>
      <origin xyz="0 0 0.0175" rpy="0 0 0"/>
      <mass value="0.04"/>
      <inertia ixx="5.16333333e-06" ixy="0" ixz="0" iyy="4.93666667e-06" iyz="0" izz="1.93333333e-06"/>
    </inertial>
    <visual><origin xyz="0 0 0.0175" rpy="0 0 0"/><geometry><box size="0.016 0.018 0.035"/></geometry><material name="hand_silver"/></visual>
    <collision><origin xyz="0 0 0.0175" rpy="0 0 0"/><geometry><box size="0.016 0.018 0.035"/></geometry></collision>
  </link>
  <joint name="thumb_joint_4" type="revolute">
    <parent link="thumb_link_2"/>
    <child link="thumb_link_3"/>
    <origin xyz="0 0 0.035" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.4" effort="1" velocity="6"/>
    <dynamics damping="0.01" friction="0"/>
  </joint>
  <link name="thumb_link_3">
    <inertial>
      <origin xyz="0 0 0.015" rpy="0 0 0"/>
      <mass value="0.04"/>
      <inertia ixx="4.08e-06" ixy="0" ixz="0" iyy="3.85333333e-06" iyz="0" izz="1.93333333e-06"/>
    </inertial>
    <visual><origin xyz="0 0 0.015" rpy="0 0 0"/><geometry><box size="0.016 0.018 0.03"/></geometry><material name="hand_silver"/></visual>
    <collision><origin xyz="0 0 0.015" rpy="0 0 0"/><geometry><box size="0.016 0.018 0.03"/></geometry></collision>
  </link>
  <joint name="table_top_joint" type="fixed">
    <parent link="base_link"/>
    <child link="table_top"/>
    <origin xyz="0.75 0 0.75" rpy="0 0 0"/>
  </joint>
  <link name="table_top">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.001"/>
      <inertia ixx="1e-08" ixy="0" ixz="0" iyy="1e-08" iyz="0" izz="1e-08"/>
    </inertial>
  </link>
  <joint name="camera_joint" type="fixed">
    <parent link="base_link"/>
    <child link="camera_link"/>
    <origin xyz="1.85 0 2" rpy="0 0.785398163 3.14159265"/>
  </joint>
  <link name="camera_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.001"/>
      <inertia ixx="1e-08" ixy="0" ixz="0" iyy="1e-08" iyz="0" izz="1e-08"/>
    </inertial>
  </link>
  <joint name="camera_optical_joint" type="fixed">
    <parent link="camera_link"/>
    <child link="camera_optical_frame"/>
    <origin xyz="0 0 0" rpy="-1.57079633 0 -1.57079633"/>
  </joint>
  <link name="camera_optical_frame">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.001"/>
      <inertia ixx="1e-08" ixy="0" ixz="0" iyy="1e-08" iyz="0" izz="1e-08"/>
    </inertial>
  </link>
</robot>
