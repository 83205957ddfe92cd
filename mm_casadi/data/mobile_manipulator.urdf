<?xml version="1.0" encoding="utf-8"?>
<!-- A whole mobile manipulator in the style its vendor publishes it (our own file, TIAGo-like layout):
     a differential base (base_footprint, base_link, covers, a laser and an IMU), two driven wheels whose
     joint frames are mirrored (the left wheel's axis points the other way: the same joint value rolls it
     backwards), four passive casters (swivel + spin), a prismatic torso lift, a two-joint head with a
     camera, a 7-joint arm and a two-finger hand whose second finger is a <mimic> of the first.
     Meshes are package:// paths (never loaded by mm_casadi). -->
<robot name="mobile_manipulator">
  <link name="base_footprint"/>
  <joint name="base_footprint_joint" type="fixed">
    <parent link="base_footprint"/>
    <child link="base_link"/>
    <origin xyz="0 0 0.0985" rpy="0 0 0"/>
  </joint>
  <link name="base_link">
    <visual><geometry><mesh filename="package://mobile_manipulator_description/meshes/base/base.stl"/></geometry></visual>
    <collision><origin xyz="0 0 0.06" rpy="0 0 0"/><geometry><cylinder radius="0.265" length="0.276"/></geometry></collision>
    <inertial>
      <origin xyz="-0.0262 0.0 0.0622" rpy="0 0 0"/>
      <mass value="28.26649"/>
      <inertia ixx="0.465408937" ixy="0.002160024" ixz="-0.001760255" iyy="0.483193291" iyz="-0.000655952" izz="0.550939703"/>
    </inertial>
  </link>
  <joint name="base_cover_joint" type="fixed">
    <parent link="base_link"/>
    <child link="base_cover_link"/>
    <origin xyz="0 0 0.043" rpy="0 0 0"/>
  </joint>
  <link name="base_cover_link">
    <visual><geometry><mesh filename="package://mobile_manipulator_description/meshes/base/base_ring.stl"/></geometry></visual>
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.0088" ixy="0" ixz="0" iyy="0.0088" iyz="0" izz="0.0175"/>
    </inertial>
  </link>
  <joint name="base_laser_joint" type="fixed">
    <parent link="base_link"/>
    <child link="base_laser_link"/>
    <origin xyz="0.202 0.0 -0.004" rpy="0 0 0"/>
  </joint>
  <link name="base_laser_link">
    <visual><geometry><mesh filename="package://mobile_manipulator_description/meshes/sensors/laser.stl"/></geometry></visual>
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.16"/>
      <inertia ixx="5.0e-05" ixy="0" ixz="0" iyy="5.0e-05" iyz="0" izz="4.0e-05"/>
    </inertial>
  </link>
  <joint name="base_imu_joint" type="fixed">
    <parent link="base_link"/>
    <child link="base_imu_link"/>
    <origin xyz="0.1343 0.0 0.0" rpy="0 0 0"/>
  </joint>
  <link name="base_imu_link"/>
  <joint name="wheel_right_joint" type="continuous">
    <parent link="base_link"/>
    <child link="wheel_right_link"/>
    <origin xyz="0 -0.2022 0" rpy="-1.570796327 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="12.0" velocity="10.15"/>
    <safety_controller k_velocity="10.0"/>
  </joint>
  <link name="wheel_right_link">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="package://mobile_manipulator_description/meshes/wheels/wheel.stl"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0985" length="0.040"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.82"/>
      <inertia ixx="0.004657" ixy="0" ixz="0" iyy="0.004657" iyz="0" izz="0.008829"/>
    </inertial>
  </link>
  <transmission name="wheel_right_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="wheel_right_joint"><hardwareInterface>hardware_interface/VelocityJointInterface</hardwareInterface></joint>
    <actuator name="wheel_right_motor"><mechanicalReduction>1.0</mechanicalReduction></actuator>
  </transmission>
  <gazebo reference="wheel_right_link"><mu1>1.0</mu1><mu2>1.0</mu2><kp>1000000.0</kp><kd>100.0</kd></gazebo>
  <joint name="wheel_left_joint" type="continuous">
    <parent link="base_link"/>
    <child link="wheel_left_link"/>
    <origin xyz="0 0.2022 0" rpy="1.570796327 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="12.0" velocity="10.15"/>
    <safety_controller k_velocity="10.0"/>
  </joint>
  <link name="wheel_left_link">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="package://mobile_manipulator_description/meshes/wheels/wheel.stl"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0985" length="0.040"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.82"/>
      <inertia ixx="0.004657" ixy="0" ixz="0" iyy="0.004657" iyz="0" izz="0.008829"/>
    </inertial>
  </link>
  <transmission name="wheel_left_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="wheel_left_joint"><hardwareInterface>hardware_interface/VelocityJointInterface</hardwareInterface></joint>
    <actuator name="wheel_left_motor"><mechanicalReduction>1.0</mechanicalReduction></actuator>
  </transmission>
  <gazebo reference="wheel_left_link"><mu1>1.0</mu1><mu2>1.0</mu2><kp>1000000.0</kp><kd>100.0</kd></gazebo>
  <joint name="caster_front_right_1_joint" type="continuous">
    <parent link="base_link"/>
    <child link="caster_front_right_1_link"/>
    <origin xyz="0.1695 -0.102 -0.0335" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <dynamics damping="1.0" friction="1.0"/>
  </joint>
  <link name="caster_front_right_1_link">
    <visual><geometry><mesh filename="package://mobile_manipulator_description/meshes/wheels/caster_1.stl"/></geometry></visual>
    <inertial>
      <origin xyz="-0.006 0 -0.02" rpy="0 0 0"/>
      <mass value="0.051"/>
      <inertia ixx="2.1e-05" ixy="0" ixz="2.0e-06" iyy="2.3e-05" iyz="0" izz="1.1e-05"/>
    </inertial>
  </link>
  <joint name="caster_front_right_2_joint" type="continuous">
    <parent link="caster_front_right_1_link"/>
    <child link="caster_front_right_2_link"/>
    <origin xyz="-0.016 0 -0.040" rpy="-1.570796327 0 0"/>
    <axis xyz="0 0 1"/>
    <dynamics damping="1.0" friction="1.0"/>
  </joint>
  <link name="caster_front_right_2_link">
    <visual><geometry><mesh filename="package://mobile_manipulator_description/meshes/wheels/caster_2.stl"/></geometry></visual>
    <collision><geometry><cylinder radius="0.025" length="0.015"/></geometry></collision>
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.088"/>
      <inertia ixx="1.5e-05" ixy="0" ixz="0" iyy="1.5e-05" iyz="0" izz="2.75e-05"/>
    </inertial>
  </link>
  <gazebo reference="caster_front_right_2_link"><mu1>0.0</mu1><mu2>0.0</mu2></gazebo>
  <joint name="caster_front_left_1_joint" type="continuous">
    <parent link="base_link"/>
    <child link="caster_front_left_1_link"/>
    <origin xyz="0.1695 0.102 -0.0335" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <dynamics damping="1.0" friction="1.0"/>
  </joint>
  <link name="caster_front_left_1_link">
    <visual><geometry><mesh filename="package://mobile_manipulator_description/meshes/wheels/caster_1.stl"/></geometry></visual>
    <inertial>
      <origin xyz="-0.006 0 -0.02" rpy="0 0 0"/>
      <mass value="0.051"/>
      <inertia ixx="2.1e-05" ixy="0" ixz="2.0e-06" iyy="2.3e-05" iyz="0" izz="1.1e-05"/>
    </inertial>
  </link>
  <joint name="caster_front_left_2_joint" type="continuous">
    <parent link="caster_front_left_1_link"/>
    <child link="caster_front_left_2_link"/>
    <origin xyz="-0.016 0 -0.040" rpy="-1.570796327 0 0"/>
    <axis xyz="0 0 1"/>
    <dynamics damping="1.0" friction="1.0"/>
  </joint>
  <link name="caster_front_left_2_link">
    <visual><geometry><mesh filename="package://mobile_manipulator_description/meshes/wheels/caster_2.stl"/></geometry></visual>
    <collision><geometry><cylinder radius="0.025" length="0.015"/></geometry></collision>
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.088"/>
      <inertia ixx="1.5e-05" ixy="0" ixz="0" iyy="1.5e-05" iyz="0" izz="2.75e-05"/>
    </inertial>
  </link>
  <gazebo reference="caster_front_left_2_link"><mu1>0.0</mu1><mu2>0.0</mu2></gazebo>
  <joint name="caster_back_right_1_joint" type="continuous">
    <parent link="base_link"/>
    <child link="caster_back_right_1_link"/>
    <origin xyz="-0.1735 -0.102 -0.0335" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <dynamics damping="1.0" friction="1.0"/>
  </joint>
  <link name="caster_back_right_1_link">
    <visual><geometry><mesh filename="package://mobile_manipulator_description/meshes/wheels/caster_1.stl"/></geometry></visual>
    <inertial>
      <origin xyz="-0.006 0 -0.02" rpy="0 0 0"/>
      <mass value="0.051"/>
      <inertia ixx="2.1e-05" ixy="0" ixz="2.0e-06" iyy="2.3e-05" iyz="0" izz="1.1e-05"/>
    </inertial>
  </link>
  <joint name="caster_back_right_2_joint" type="continuous">
    <parent link="caster_back_right_1_link"/>
    <child link="caster_back_right_2_link"/>
    <origin xyz="-0.016 0 -0.040" rpy="-1.570796327 0 0"/>
    <axis xyz="0 0 1"/>
    <dynamics damping="1.0" friction="1.0"/>
  </joint>
  <link name="caster_back_right_2_link">
    <visual><geometry><mesh filename="package://mobile_manipulator_description/meshes/wheels/caster_2.stl"/></geometry></visual>
    <collision><geometry><cylinder radius="0.025" length="0.015"/></geometry></collision>
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.088"/>
      <inertia ixx="1.5e-05" ixy="0" ixz="0" iyy="1.5e-05" iyz="0" izz="2.75e-05"/>
    </inertial>
  </link>
  <gazebo reference="caster_back_right_2_link"><mu1>0.0</mu1><mu2>0.0</mu2></gazebo>
  <joint name="caster_back_left_1_joint" type="continuous">
    <parent link="base_link"/>
    <child link="caster_back_left_1_link"/>
    <origin xyz="-0.1735 0.102 -0.0335" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <dynamics damping="1.0" friction="1.0"/>
  </joint>
  <link name="caster_back_left_1_link">
    <visual><geometry><mesh filename="package://mobile_manipulator_description/meshes/wheels/caster_1.stl"/></geometry></visual>
    <inertial>
      <origin xyz="-0.006 0 -0.02" rpy="0 0 0"/>
      <mass value="0.051"/>
      <inertia ixx="2.1e-05" ixy="0" ixz="2.0e-06" iyy="2.3e-05" iyz="0" izz="1.1e-05"/>
    </inertial>
  </link>
  <joint name="caster_back_left_2_joint" type="continuous">
    <parent link="caster_back_left_1_link"/>
    <child link="caster_back_left_2_link"/>
    <origin xyz="-0.016 0 -0.040" rpy="-1.570796327 0 0"/>
    <axis xyz="0 0 1"/>
    <dynamics damping="1.0" friction="1.0"/>
  </joint>
  <link name="caster_back_left_2_link">
    <visual><geometry><mesh filename="package://mobile_manipulator_description/meshes/wheels/caster_2.stl"/></geometry></visual>
    <collision><geometry><cylinder radius="0.025" length="0.015"/></geometry></collision>
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.088"/>
      <inertia ixx="1.5e-05" ixy="0" ixz="0" iyy="1.5e-05" iyz="0" izz="2.75e-05"/>
    </inertial>
  </link>
  <gazebo reference="caster_back_left_2_link"><mu1>0.0</mu1><mu2>0.0</mu2></gazebo>

  <joint name="torso_fixed_joint" type="fixed">
    <parent link="base_link"/>
    <child link="torso_fixed_link"/>
    <origin xyz="-0.062 0 0.193" rpy="0 0 0"/>
  </joint>
  <link name="torso_fixed_link">
    <visual><geometry><mesh filename="package://mobile_manipulator_description/meshes/torso/torso_fix.stl"/></geometry></visual>
    <inertial>
      <origin xyz="-0.0102 0.0 0.2161" rpy="0 0 0"/>
      <mass value="14.0"/>
      <inertia ixx="0.1573" ixy="0.0" ixz="0.0091" iyy="0.1602" iyz="0.0" izz="0.0681"/>
    </inertial>
  </link>
  <joint name="torso_lift_joint" type="prismatic">
    <parent link="torso_fixed_link"/>
    <child link="torso_lift_link"/>
    <origin xyz="0 0 0.597" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0.0" upper="0.35" effort="2000" velocity="0.07"/>
    <dynamics damping="1000"/>
  </joint>
  <link name="torso_lift_link">
    <visual><geometry><mesh filename="package://mobile_manipulator_description/meshes/torso/torso_lift.stl"/></geometry></visual>
    <inertial>
      <origin xyz="0.0438 0.0 -0.1278" rpy="0 0 0"/>
      <mass value="6.1"/>
      <inertia ixx="0.0638" ixy="0.0" ixz="0.0042" iyy="0.0528" iyz="0.0" izz="0.0397"/>
    </inertial>
  </link>
  <joint name="head_1_joint" type="revolute">
    <parent link="torso_lift_link"/>
    <child link="head_1_link"/>
    <origin xyz="0.182 0.0 0.0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.309" upper="1.309" effort="5.197" velocity="3.0"/>
  </joint>
  <link name="head_1_link">
    <visual><geometry><mesh filename="package://mobile_manipulator_description/meshes/head/head_1.stl"/></geometry></visual>
    <inertial>
      <origin xyz="-0.0051 0.0 0.0484" rpy="0 0 0"/>
      <mass value="0.622"/>
      <inertia ixx="0.00122" ixy="0" ixz="0" iyy="0.00114" iyz="0" izz="0.00089"/>
    </inertial>
  </link>
  <joint name="head_2_joint" type="revolute">
    <parent link="head_1_link"/>
    <child link="head_2_link"/>
    <origin xyz="0.005 0 0.098" rpy="1.570796327 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.0734" upper="0.7854" effort="2.77" velocity="3.0"/>
  </joint>
  <link name="head_2_link">
    <visual><geometry><mesh filename="package://mobile_manipulator_description/meshes/head/head_2.stl"/></geometry></visual>
    <inertial>
      <origin xyz="0.0512 0.0528 0.0" rpy="0 0 0"/>
      <mass value="0.666"/>
      <inertia ixx="0.0030" ixy="0.0004" ixz="0" iyy="0.0029" iyz="0" izz="0.0030"/>
    </inertial>
  </link>
  <joint name="head_camera_joint" type="fixed">
    <parent link="head_2_link"/>
    <child link="head_camera_link"/>
    <origin xyz="0.107 0.0802 0.0" rpy="-1.570796327 0 0"/>
  </joint>
  <link name="head_camera_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="1.0e-05" ixy="0" ixz="0" iyy="1.0e-05" iyz="0" izz="1.0e-05"/>
    </inertial>
  </link>
  <joint name="arm_mount_joint" type="fixed">
    <parent link="torso_lift_link"/>
    <child link="arm_mount_link"/>
    <origin xyz="0.15 0.0 -0.35" rpy="0 0 0"/>
  </joint>
  <link name="arm_mount_link"/>
  <joint name="arm_1_joint" type="revolute">
    <parent link="arm_mount_link"/>
    <child link="arm_1_link"/>
    <origin xyz="0 0 0.333" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" effort="87" velocity="2.175"/>
    <safety_controller k_position="100.0" k_velocity="40.0" soft_lower_limit="-2.8473" soft_upper_limit="2.8473"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
  <link name="arm_1_link">
    <visual><geometry><mesh filename="package://seven_axis_description/meshes/visual/link1.dae"/></geometry></visual>
    <collision><geometry><mesh filename="package://seven_axis_description/meshes/collision/link1.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0.003875 0.002081 -0.175" rpy="0 0 0"/>
      <mass value="4.97"/>
      <inertia ixx="0.7034" ixy="-0.000139" ixz="0.006772" iyy="0.7066" iyz="0.019169" izz="0.009117"/>
    </inertial>
  </link>
  <joint name="arm_2_joint" type="revolute">
    <parent link="arm_1_link"/>
    <child link="arm_2_link"/>
    <origin xyz="0 0 0" rpy="-1.570796327 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.7628" upper="1.7628" effort="87" velocity="2.175"/>
    <safety_controller k_position="100.0" k_velocity="40.0" soft_lower_limit="-1.7128" soft_upper_limit="1.7128"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
  <link name="arm_2_link">
    <visual><geometry><mesh filename="package://seven_axis_description/meshes/visual/link2.dae"/></geometry></visual>
    <collision><geometry><mesh filename="package://seven_axis_description/meshes/collision/link2.stl"/></geometry></collision>
    <inertial>
      <origin xyz="-0.003141 -0.02872 0.003495" rpy="0 0 0"/>
      <mass value="0.6469"/>
      <inertia ixx="0.007962" ixy="-0.003925" ixz="0.010254" iyy="0.02811" iyz="0.000704" izz="0.025995"/>
    </inertial>
  </link>
  <joint name="arm_3_joint" type="revolute">
    <parent link="arm_2_link"/>
    <child link="arm_3_link"/>
    <origin xyz="0 -0.316 0" rpy="1.570796327 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" effort="87" velocity="2.175"/>
    <safety_controller k_position="100.0" k_velocity="40.0" soft_lower_limit="-2.8473" soft_upper_limit="2.8473"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
  <link name="arm_3_link">
    <visual><geometry><mesh filename="package://seven_axis_description/meshes/visual/link3.dae"/></geometry></visual>
    <collision><geometry><mesh filename="package://seven_axis_description/meshes/collision/link3.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0.027518 0.039252 -0.066502" rpy="0 0 0"/>
      <mass value="3.2286"/>
      <inertia ixx="0.037242" ixy="-0.004761" ixz="-0.011396" iyy="0.036155" iyz="-0.012805" izz="0.01083"/>
    </inertial>
  </link>
  <joint name="arm_4_joint" type="revolute">
    <parent link="arm_3_link"/>
    <child link="arm_4_link"/>
    <origin xyz="0.0825 0 0" rpy="1.570796327 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0718" upper="-0.0698" effort="87" velocity="2.175"/>
    <safety_controller k_position="100.0" k_velocity="40.0" soft_lower_limit="-3.0218" soft_upper_limit="-0.1198"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
  <link name="arm_4_link">
    <visual><geometry><mesh filename="package://seven_axis_description/meshes/visual/link4.dae"/></geometry></visual>
    <collision><geometry><mesh filename="package://seven_axis_description/meshes/collision/link4.stl"/></geometry></collision>
    <inertial>
      <origin xyz="-0.05317 0.104419 0.027454" rpy="0 0 0"/>
      <mass value="3.5879"/>
      <inertia ixx="0.025853" ixy="0.007796" ixz="-0.001332" iyy="0.019552" iyz="0.008641" izz="0.028323"/>
    </inertial>
  </link>
  <joint name="arm_5_joint" type="revolute">
    <parent link="arm_4_link"/>
    <child link="arm_5_link"/>
    <origin xyz="-0.0825 0.384 0" rpy="-1.570796327 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" effort="12" velocity="2.61"/>
    <safety_controller k_position="100.0" k_velocity="40.0" soft_lower_limit="-2.8473" soft_upper_limit="2.8473"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
  <link name="arm_5_link">
    <visual><geometry><mesh filename="package://seven_axis_description/meshes/visual/link5.dae"/></geometry></visual>
    <collision><geometry><mesh filename="package://seven_axis_description/meshes/collision/link5.stl"/></geometry></collision>
    <inertial>
      <origin xyz="-0.011953 0.041065 -0.038437" rpy="0 0 0"/>
      <mass value="1.2259"/>
      <inertia ixx="0.035549" ixy="-0.002117" ixz="-0.004037" iyy="0.029474" iyz="0.000229" izz="0.008627"/>
    </inertial>
  </link>
  <joint name="arm_6_joint" type="revolute">
    <parent link="arm_5_link"/>
    <child link="arm_6_link"/>
    <origin xyz="0 0 0" rpy="1.570796327 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.0175" upper="3.7525" effort="12" velocity="2.61"/>
    <safety_controller k_position="100.0" k_velocity="40.0" soft_lower_limit="0.0325" soft_upper_limit="3.7025"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
  <link name="arm_6_link">
    <visual><geometry><mesh filename="package://seven_axis_description/meshes/visual/link6.dae"/></geometry></visual>
    <collision><geometry><mesh filename="package://seven_axis_description/meshes/collision/link6.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0.060149 -0.014117 -0.010517" rpy="0 0 0"/>
      <mass value="1.6666"/>
      <inertia ixx="0.001964" ixy="0.000109" ixz="-0.001158" iyy="0.004354" iyz="0.000341" izz="0.005433"/>
    </inertial>
  </link>
  <joint name="arm_7_joint" type="revolute">
    <parent link="arm_6_link"/>
    <child link="arm_7_link"/>
    <origin xyz="0.088 0 0" rpy="1.570796327 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" effort="12" velocity="2.61"/>
    <safety_controller k_position="100.0" k_velocity="40.0" soft_lower_limit="-2.8473" soft_upper_limit="2.8473"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
  <link name="arm_7_link">
    <visual><geometry><mesh filename="package://seven_axis_description/meshes/visual/link7.dae"/></geometry></visual>
    <collision><geometry><mesh filename="package://seven_axis_description/meshes/collision/link7.stl"/></geometry></collision>
    <inertial>
      <origin xyz="0.010517 -0.004252 0.061597" rpy="0 0 0"/>
      <mass value="0.7355"/>
      <inertia ixx="0.012516" ixy="-0.000428" ixz="-0.001196" iyy="0.010027" iyz="-0.000741" izz="0.004815"/>
    </inertial>
  </link>
  <joint name="arm_flange_joint" type="fixed">
    <parent link="arm_7_link"/>
    <child link="arm_flange"/>
    <origin xyz="0 0 0.107" rpy="0 0 0"/>
  </joint>
  <link name="arm_flange"/>
  <joint name="hand_joint" type="fixed">
    <parent link="arm_flange"/>
    <child link="hand_link"/>
    <origin xyz="0 0 0" rpy="0 0 -0.785398163"/>
  </joint>
  <link name="hand_link">
    <visual><geometry><mesh filename="package://seven_axis_description/meshes/visual/hand.dae"/></geometry></visual>
    <inertial>
      <origin xyz="-0.01 0 0.03" rpy="0 0 0"/>
      <mass value="0.73"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.0025" iyz="0" izz="0.0017"/>
    </inertial>
  </link>
  <joint name="hand_tcp_joint" type="fixed">
    <parent link="hand_link"/>
    <child link="hand_tcp"/>
    <origin xyz="0 0 0.1034" rpy="0 0 0"/>
  </joint>
  <link name="hand_tcp"/>
  <joint name="hand_finger_joint1" type="prismatic">
    <parent link="hand_link"/>
    <child link="hand_leftfinger"/>
    <origin xyz="0 0 0.0584" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0.0" upper="0.04" effort="100" velocity="0.2"/>
  </joint>
  <link name="hand_leftfinger">
    <visual><geometry><mesh filename="package://seven_axis_description/meshes/visual/finger.dae"/></geometry></visual>
    <inertial>
      <origin xyz="0 0.01 0.02" rpy="0 0 0"/>
      <mass value="0.015"/>
      <inertia ixx="2.375e-06" ixy="0" ixz="0" iyy="2.375e-06" iyz="0" izz="7.5e-07"/>
    </inertial>
  </link>
  <joint name="hand_finger_joint2" type="prismatic">
    <parent link="hand_link"/>
    <child link="hand_rightfinger"/>
    <origin xyz="0 0 0.0584" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0.0" upper="0.04" effort="100" velocity="0.2"/>
    <mimic joint="hand_finger_joint1" multiplier="1" offset="0"/>
  </joint>
  <link name="hand_rightfinger">
    <visual><geometry><mesh filename="package://seven_axis_description/meshes/visual/finger.dae"/></geometry></visual>
    <inertial>
      <origin xyz="0 -0.01 0.02" rpy="0 0 0"/>
      <mass value="0.015"/>
      <inertia ixx="2.375e-06" ixy="0" ixz="0" iyy="2.375e-06" iyz="0" izz="7.5e-07"/>
    </inertial>
  </link>
  <transmission name="arm_1_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="arm_1_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="arm_1_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="arm_2_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="arm_2_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="arm_2_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="arm_3_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="arm_3_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="arm_3_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="arm_4_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="arm_4_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="arm_4_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="arm_5_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="arm_5_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="arm_5_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="arm_6_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="arm_6_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="arm_6_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="arm_7_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="arm_7_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="arm_7_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="torso_lift_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="torso_lift_joint"><hardwareInterface>hardware_interface/PositionJointInterface</hardwareInterface></joint>
    <actuator name="torso_lift_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <gazebo>
    <plugin name="diff_drive_controller" filename="libgazebo_ros_diff_drive.so">
      <leftJoint>wheel_left_joint</leftJoint>
      <rightJoint>wheel_right_joint</rightJoint>
      <wheelSeparation>0.4044</wheelSeparation>
      <wheelDiameter>0.197</wheelDiameter>
    </plugin>
  </gazebo>
  <gazebo reference="base_link"><material>Gazebo/White</material></gazebo>
</robot>
