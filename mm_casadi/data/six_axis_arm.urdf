<?xml version="1.0" encoding="utf-8"?>
<!-- A 6-joint industrial arm in the style its vendors publish (our own numbers, UR5-like geometry):
     a fixed base with an inertia link, six revolute joints, a flange and tool0 frame, and a
     two-finger parallel gripper whose second finger is a <mimic> of the first.
     Meshes are referenced with package:// paths as vendors do; mm_casadi never loads them. -->
<robot name="six_axis_arm" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <material name="grey"><color rgba="0.7 0.7 0.7 1.0"/></material>

  <link name="world_mount"/>
  <joint name="mount_joint" type="fixed">
    <parent link="world_mount"/>
    <child link="base_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>

  <link name="base_link">
    <visual>
      <geometry><mesh filename="package://six_axis_description/meshes/visual/base.dae"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <geometry><mesh filename="package://six_axis_description/meshes/collision/base.stl"/></geometry>
    </collision>
  </link>
  <joint name="base_link-base_link_inertia" type="fixed">
    <parent link="base_link"/>
    <child link="base_link_inertia"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="base_link_inertia">
    <inertial>
      <mass value="4.0"/>
      <origin xyz="0 0 0.025" rpy="0 0 0"/>
      <inertia ixx="0.00443" ixy="0.0" ixz="0.0" iyy="0.00443" iyz="0.0" izz="0.0072"/>
    </inertial>
  </link>

  <joint name="shoulder_pan_joint" type="revolute">
    <parent link="base_link_inertia"/>
    <child link="shoulder_link"/>
    <origin xyz="0 0 0.089159" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307" upper="6.283185307" effort="150.0" velocity="3.15"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
  <link name="shoulder_link">
    <visual><geometry><mesh filename="package://six_axis_description/meshes/visual/shoulder.dae"/></geometry></visual>
    <collision><geometry><mesh filename="package://six_axis_description/meshes/collision/shoulder.stl"/></geometry></collision>
    <inertial>
      <mass value="3.7"/>
      <origin xyz="0 0.00193 -0.02561" rpy="0 0 0"/>
      <inertia ixx="0.010267" ixy="0.0" ixz="0.0" iyy="0.010267" iyz="0.0004" izz="0.00666"/>
    </inertial>
  </link>

  <joint name="shoulder_lift_joint" type="revolute">
    <parent link="shoulder_link"/>
    <child link="upper_arm_link"/>
    <origin xyz="0 0.13585 0" rpy="0 1.570796327 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-6.283185307" upper="6.283185307" effort="150.0" velocity="3.15"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
  <link name="upper_arm_link">
    <visual><geometry><mesh filename="package://six_axis_description/meshes/visual/upperarm.dae"/></geometry></visual>
    <collision><geometry><mesh filename="package://six_axis_description/meshes/collision/upperarm.stl"/></geometry></collision>
    <inertial>
      <mass value="8.393"/>
      <origin xyz="0 -0.024201 0.2125" rpy="0 0 0"/>
      <inertia ixx="0.13389" ixy="0.0" ixz="0.0021" iyy="0.13389" iyz="0.0" izz="0.0151074"/>
    </inertial>
  </link>

  <joint name="elbow_joint" type="revolute">
    <parent link="upper_arm_link"/>
    <child link="forearm_link"/>
    <origin xyz="0 -0.1197 0.425" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.14159265" upper="3.14159265" effort="150.0" velocity="3.15"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
  <link name="forearm_link">
    <visual><geometry><mesh filename="package://six_axis_description/meshes/visual/forearm.dae"/></geometry></visual>
    <collision><geometry><mesh filename="package://six_axis_description/meshes/collision/forearm.stl"/></geometry></collision>
    <inertial>
      <mass value="2.275"/>
      <origin xyz="0 0.0265 0.11993" rpy="0 0 0"/>
      <inertia ixx="0.0311796" ixy="0.0" ixz="0.0" iyy="0.0311796" iyz="-0.0006" izz="0.004095"/>
    </inertial>
  </link>

  <joint name="wrist_1_joint" type="revolute">
    <parent link="forearm_link"/>
    <child link="wrist_1_link"/>
    <origin xyz="0 0 0.39225" rpy="0 1.570796327 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-6.283185307" upper="6.283185307" effort="28.0" velocity="3.2"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
  <link name="wrist_1_link">
    <visual><geometry><mesh filename="package://six_axis_description/meshes/visual/wrist1.dae"/></geometry></visual>
    <inertial>
      <mass value="1.219"/>
      <origin xyz="0 0.110949 0.01634" rpy="0 0 0"/>
      <inertia ixx="0.0025599" ixy="0.0" ixz="0.0" iyy="0.0021942" iyz="0.0" izz="0.0025599"/>
    </inertial>
  </link>

  <joint name="wrist_2_joint" type="revolute">
    <parent link="wrist_1_link"/>
    <child link="wrist_2_link"/>
    <origin xyz="0 0.093 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307" upper="6.283185307" effort="28.0" velocity="3.2"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
  <link name="wrist_2_link">
    <visual><geometry><mesh filename="package://six_axis_description/meshes/visual/wrist2.dae"/></geometry></visual>
    <inertial>
      <mass value="1.219"/>
      <origin xyz="0 0.0018 0.11099" rpy="0 0 0"/>
      <inertia ixx="0.0025599" ixy="0.0" ixz="0.0" iyy="0.0025599" iyz="0.0" izz="0.0021942"/>
    </inertial>
  </link>

  <joint name="wrist_3_joint" type="revolute">
    <parent link="wrist_2_link"/>
    <child link="wrist_3_link"/>
    <origin xyz="0 0 0.09465" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-6.283185307" upper="6.283185307" effort="28.0" velocity="3.2"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
  <link name="wrist_3_link">
    <visual><geometry><mesh filename="package://six_axis_description/meshes/visual/wrist3.dae"/></geometry></visual>
    <inertial>
      <mass value="0.1879"/>
      <origin xyz="0 0.06547 0" rpy="0 0 0"/>
      <inertia ixx="8.469e-05" ixy="0.0" ixz="0.0" iyy="0.0001321" iyz="0.0" izz="8.469e-05"/>
    </inertial>
  </link>

  <joint name="flange_joint" type="fixed">
    <parent link="wrist_3_link"/>
    <child link="flange"/>
    <origin xyz="0 0.0823 0" rpy="0 0 1.570796327"/>
  </joint>
  <link name="flange"/>
  <joint name="flange-tool0" type="fixed">
    <parent link="flange"/>
    <child link="tool0"/>
    <origin xyz="0 0 0" rpy="1.570796327 0 1.570796327"/>
  </joint>
  <link name="tool0"/>

  <!-- parallel gripper on the flange: body, two fingers (finger_right mimics finger_left) -->
  <joint name="gripper_mount_joint" type="fixed">
    <parent link="tool0"/>
    <child link="gripper_body"/>
    <origin xyz="0 0 0.0" rpy="0 0 0"/>
  </joint>
  <link name="gripper_body">
    <visual><geometry><mesh filename="package://six_axis_gripper/meshes/body.stl"/></geometry></visual>
    <inertial>
      <mass value="0.45"/>
      <origin xyz="0 0 0.035" rpy="0 0 0"/>
      <inertia ixx="0.00045" ixy="0.0" ixz="0.0" iyy="0.0004" iyz="0.0" izz="0.0003"/>
    </inertial>
  </link>
  <joint name="gripper_tcp_joint" type="fixed">
    <parent link="gripper_body"/>
    <child link="gripper_tcp"/>
    <origin xyz="0 0 0.12" rpy="0 0 0"/>
  </joint>
  <link name="gripper_tcp"/>
  <joint name="finger_left_joint" type="prismatic">
    <parent link="gripper_body"/>
    <child link="finger_left_link"/>
    <origin xyz="0 0.01 0.08" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0.0" upper="0.04" effort="40.0" velocity="0.1"/>
  </joint>
  <link name="finger_left_link">
    <visual><geometry><mesh filename="package://six_axis_gripper/meshes/finger.stl"/></geometry></visual>
    <inertial>
      <mass value="0.05"/>
      <origin xyz="0 0.005 0.02" rpy="0 0 0"/>
      <inertia ixx="1.2e-05" ixy="0.0" ixz="0.0" iyy="1.0e-05" iyz="0.0" izz="4.0e-06"/>
    </inertial>
  </link>
  <joint name="finger_right_joint" type="prismatic">
    <parent link="gripper_body"/>
    <child link="finger_right_link"/>
    <origin xyz="0 -0.01 0.08" rpy="0 0 3.141592654"/>
    <axis xyz="0 1 0"/>
    <limit lower="0.0" upper="0.04" effort="40.0" velocity="0.1"/>
    <mimic joint="finger_left_joint" multiplier="1.0" offset="0.0"/>
  </joint>
  <link name="finger_right_link">
    <visual><geometry><mesh filename="package://six_axis_gripper/meshes/finger.stl"/></geometry></visual>
    <inertial>
      <mass value="0.05"/>
      <origin xyz="0 0.005 0.02" rpy="0 0 0"/>
      <inertia ixx="1.2e-05" ixy="0.0" ixz="0.0" iyy="1.0e-05" iyz="0.0" izz="4.0e-06"/>
    </inertial>
  </link>

  <transmission name="shoulder_pan_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="shoulder_pan_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="shoulder_pan_motor"><mechanicalReduction>101</mechanicalReduction></actuator>
  </transmission>
  <transmission name="shoulder_lift_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="shoulder_lift_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="shoulder_lift_motor"><mechanicalReduction>101</mechanicalReduction></actuator>
  </transmission>
  <transmission name="elbow_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="elbow_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="elbow_motor"><mechanicalReduction>101</mechanicalReduction></actuator>
  </transmission>
  <transmission name="wrist_1_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="wrist_1_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="wrist_1_motor"><mechanicalReduction>101</mechanicalReduction></actuator>
  </transmission>
  <transmission name="wrist_2_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="wrist_2_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="wrist_2_motor"><mechanicalReduction>101</mechanicalReduction></actuator>
  </transmission>
  <transmission name="wrist_3_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="wrist_3_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="wrist_3_motor"><mechanicalReduction>101</mechanicalReduction></actuator>
  </transmission>

  <gazebo reference="shoulder_link"><selfCollide>false</selfCollide></gazebo>
  <gazebo reference="finger_left_link"><mu1>1.0</mu1><mu2>1.0</mu2></gazebo>
  <gazebo reference="finger_right_link"><mu1>1.0</mu1><mu2>1.0</mu2></gazebo>
  <gazebo>
    <plugin name="gazebo_ros_control" filename="libgazebo_ros_control.so">
      <robotNamespace>/six_axis_arm</robotNamespace>
    </plugin>
  </gazebo>
</robot>
