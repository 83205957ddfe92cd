<?xml version="1.0" encoding="utf-8"?>
<!-- A 7-joint collaborative arm in the style its vendors publish (our own file; Panda-like geometry
     and inertials): a fixed base link, seven revolute joints with safety controllers, a flange, a
     hand with a TCP frame and two prismatic fingers, the second a <mimic> of the first.
     Meshes are package:// paths (never loaded by mm_casadi). -->
<robot name="seven_axis_arm">
  <link name="arm_base_link">
    <visual><geometry><mesh filename="package://seven_axis_description/meshes/visual/link0.dae"/></geometry></visual>
    <collision><geometry><mesh filename="package://seven_axis_description/meshes/collision/link0.stl"/></geometry></collision>
    <inertial>
      <origin xyz="-0.041 0.0 0.05" rpy="0 0 0"/>
      <mass value="2.81"/>
      <inertia ixx="0.0072" ixy="0" ixz="0.0012" iyy="0.0101" iyz="0" izz="0.0098"/>
    </inertial>
  </link>
  <joint name="arm_1_joint" type="revolute">
    <parent link="arm_base_link"/>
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
  <gazebo reference="hand_leftfinger"><mu1>1.2</mu1><mu2>1.2</mu2></gazebo>
  <gazebo reference="hand_rightfinger"><mu1>1.2</mu1><mu2>1.2</mu2></gazebo>
  <gazebo>
    <plugin name="gazebo_ros_control" filename="libgazebo_ros_control.so">
      <robotNamespace>/seven_axis_arm</robotNamespace>
    </plugin>
  </gazebo>
</robot>
