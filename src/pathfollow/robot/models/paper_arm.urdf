<?xml version="1.0"?>
<!-- The 4-DOF arm of the paper's experiment (a Clearpath arm on a Husky A200).
     The paper gives no numbers: every length, mass and limit here is an assumption,
     listed with the motor model in docs/paper-robot.md. Waist convention as in the paper:
     q1 = 0 points to the vehicle's right, 90 deg straight ahead, 180 deg to its left. -->
<robot name="paper_arm">
  <link name="mount"/>
  <joint name="waist" type="revolute">
    <parent link="mount"/>
    <child link="waist_link"/>
    <origin xyz="0 0 0" rpy="0 0 -1.5707963267948966"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.349066" upper="3.490659" effort="180" velocity="1.0"/>
  </joint>
  <link name="waist_link">
    <inertial>
      <origin xyz="0 0 0.12" rpy="0 0 0"/>
      <mass value="3.0"/>
      <inertia ixx="0.020425" ixy="0" ixz="0" iyy="0.020425" iyz="0" izz="0.0096"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.125" rpy="0 0 0"/>
      <geometry><cylinder radius="0.08" length="0.25"/></geometry>
    </visual>
  </link>
  <joint name="shoulder" type="revolute">
    <parent link="waist_link"/>
    <child link="upper_arm"/>
    <origin xyz="0 0 0.25" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.174533" upper="1.745329" effort="180" velocity="1.0"/>
  </joint>
  <link name="upper_arm">
    <inertial>
      <origin xyz="0.25 0 0" rpy="0 0 0"/>
      <mass value="2.5"/>
      <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.0530833" iyz="0" izz="0.0530833"/>
    </inertial>
    <visual>
      <origin xyz="0.25 0 0" rpy="0 1.5707963 0"/>
      <geometry><cylinder radius="0.04" length="0.5"/></geometry>
    </visual>
  </link>
  <joint name="elbow" type="revolute">
    <parent link="upper_arm"/>
    <child link="forearm"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.792527" upper="0.000000" effort="180" velocity="1.0"/>
  </joint>
  <link name="forearm">
    <inertial>
      <origin xyz="0.225 0 0" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.001225" ixy="0" ixz="0" iyy="0.0343625" iyz="0" izz="0.0343625"/>
    </inertial>
    <visual>
      <origin xyz="0.225 0 0" rpy="0 1.5707963 0"/>
      <geometry><cylinder radius="0.035" length="0.45"/></geometry>
    </visual>
  </link>
  <joint name="wrist" type="revolute">
    <parent link="forearm"/>
    <child link="wrist_link"/>
    <origin xyz="0.45 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-1.745329" upper="1.745329" effort="180" velocity="1.5"/>
  </joint>
  <link name="wrist_link">
    <inertial>
      <origin xyz="0.075 0 0" rpy="0 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="0.00036" ixy="0" ixz="0" iyy="0.00168" iyz="0" izz="0.00168"/>
    </inertial>
    <visual>
      <origin xyz="0.075 0 0" rpy="0 1.5707963 0"/>
      <geometry><cylinder radius="0.03" length="0.15"/></geometry>
    </visual>
  </link>
  <joint name="tool_joint" type="fixed">
    <parent link="wrist_link"/>
    <child link="tool"/>
    <origin xyz="0.15 0 0" rpy="0 0 0"/>
  </joint>
  <link name="tool"/>
</robot>
