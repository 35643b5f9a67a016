<?xml version="1.0"?>
<!-- The pen-wiggling hand and its pen (study section 2, Table 1), written by pen_common.core.urdf
     from config/pen_hand.yaml: do not edit, regenerate (python -m pen_common.core.urdf). -->
<robot name="pen_hand">
  <material name="base"><color rgba="0.35 0.35 0.4 1"/></material>
  <material name="wrist"><color rgba="0.5 0.5 0.55 1"/></material>
  <material name="finger"><color rgba="0.8 0.65 0.5 1"/></material>
  <material name="fingertip"><color rgba="0.95 0.75 0.6 1"/></material>
  <material name="pen"><color rgba="0.1 0.3 0.9 1"/></material>
  <link name="world"/>
  <link name="base_link">
    <visual>
      <origin xyz="0.0 0.0 -0.02389" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.02" length="0.01"/></geometry>
      <material name="base"/>
    </visual>
  </link>
  <link name="hand">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.1587"/>
      <inertia ixx="1.7584e-05" ixy="0" ixz="0" iyy="1.7584e-05" iyz="0" izz="1.7584e-05"/>
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 -0.01389" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.006" length="0.01"/></geometry>
      <material name="wrist"/>
    </visual>
  </link>
  <link name="upper_finger">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.0163"/>
      <inertia ixx="1.6517e-06" ixy="0" ixz="0" iyy="1.6517e-06" iyz="0" izz="1.6517e-06"/>
    </inertial>
    <visual>
      <origin xyz="0.0 0.015 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><box size="0.00889 0.03 0.00889"/></geometry>
      <material name="finger"/>
    </visual>
  </link>
  <link name="lower_finger">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.0163"/>
      <inertia ixx="1.6517e-06" ixy="0" ixz="0" iyy="1.6517e-06" iyz="0" izz="1.6517e-06"/>
    </inertial>
    <visual>
      <origin xyz="0.0 -0.015 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><box size="0.00889 0.03 0.00889"/></geometry>
      <material name="finger"/>
    </visual>
  </link>
  <link name="upper_fingertip">
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.00889"/></geometry>
      <material name="fingertip"/>
    </visual>
    <collision>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.00889"/></geometry>
    </collision>
  </link>
  <link name="lower_fingertip">
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.00889"/></geometry>
      <material name="fingertip"/>
    </visual>
    <collision>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.00889"/></geometry>
    </collision>
  </link>
  <link name="pen">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.0045"/>
      <inertia ixx="3.6000000000000005e-08" ixy="0" ixz="0" iyy="7.0999e-06" iyz="0" izz="7.0999e-06"/>
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 1.5707963267948966 0.0"/>
      <geometry><cylinder radius="0.004" length="0.132"/></geometry>
      <material name="pen"/>
    </visual>
    <collision>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 1.5707963267948966 0.0"/>
      <geometry><cylinder radius="0.004" length="0.132"/></geometry>
    </collision>
  </link>
  <joint name="world_to_base" type="fixed">
    <parent link="world"/>
    <child link="base_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <joint name="wrist_joint" type="continuous">
    <parent link="base_link"/>
    <child link="hand"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit effort="10.0" velocity="10.0"/>
  </joint>
  <joint name="upper_finger_joint" type="prismatic">
    <parent link="hand"/>
    <child link="upper_finger"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit lower="0.0" upper="0.07" effort="1000.0" velocity="10.0"/>
  </joint>
  <joint name="lower_finger_joint" type="prismatic">
    <parent link="hand"/>
    <child link="lower_finger"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0.0 -1.0 0.0"/>
    <limit lower="0.0" upper="0.07" effort="1000.0" velocity="10.0"/>
  </joint>
  <joint name="upper_fingertip_joint" type="fixed">
    <parent link="upper_finger"/>
    <child link="upper_fingertip"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <joint name="lower_fingertip_joint" type="fixed">
    <parent link="lower_finger"/>
    <child link="lower_fingertip"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <joint name="pen_joint" type="planar">
    <parent link="world"/>
    <child link="pen"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0.0 0.0 1.0"/>
  </joint>
</robot>
