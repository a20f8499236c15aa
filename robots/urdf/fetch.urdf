<?xml version="1.0"?>
<!-- Fetch arm transcribed from gymnasium-robotics envs/assets/fetch/robot.xml (MIT); see robots/README.md. Collision meshes: the convex hulls MuJoCo collides with, robots/meshes. -->
<robot name="fetch">
  <link name="base_link">
    <inertial><origin xyz="-0.0036 0 0.0014" rpy="-0.0281556 0.0079888 1.41295"/><mass value="70.1294"/><inertia ixx="1.2869" ixy="0" ixz="0" iyy="1.2236" iyz="0" izz="0.9868"/></inertial>
    <visual><origin xyz="-0.000234753 -6.55651e-07 0.179457"/><geometry><box size="0.573269 0.528285 0.358912"/></geometry><material name="base_link_mat"><color rgba="0.356 0.361 0.376 1"/></material></visual>
    <collision><geometry><mesh filename="meshes/base_link.obj"/></geometry></collision>
  </link>
  <joint name="torso_lift_joint" type="prismatic"><parent link="base_link"/><child link="torso_lift_link"/><origin xyz="-0.0869 0 0.3774" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="0.0386" upper="0.3861" effort="100000" velocity="10"/><dynamics damping="1e+07"/><!-- armature 1 --></joint>
  <link name="torso_lift_link">
    <inertial><origin xyz="-0.0013 -0.0009 0.2935" rpy="4.41365e-05 0.0672209 0.0370232"/><mass value="10.7796"/><inertia ixx="0.3365" ixy="0" ixz="0" iyy="0.3354" iyz="0" izz="0.0943"/></inertial>
    <visual><origin xyz="-0.0068088 4.39584e-07 0.315752"/><geometry><box size="0.35681 0.341677 0.574504"/></geometry><material name="torso_lift_link_mat"><color rgba="1 1 1 1"/></material></visual>
    <collision><geometry><mesh filename="meshes/torso_lift_link.obj"/></geometry></collision>
  </link>
  <joint name="head_pan_joint" type="revolute"><parent link="torso_lift_link"/><child link="head_pan_link"/><origin xyz="0.0531 0 0.603" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-1.57" upper="1.57" effort="1000" velocity="10"/><dynamics damping="50"/><!-- armature 1 --></joint>
  <link name="head_pan_link">
    <inertial><origin xyz="0.0321 0.0161 0.039" rpy="1.60868 -1.44611 0.0218373"/><mass value="2.2556"/><inertia ixx="0.0185" ixy="0" ixz="0" iyy="0.0128" iyz="0" izz="0.0095"/></inertial>
    <visual><origin xyz="0.0363018 0 0.0549986"/><geometry><box size="0.322396 0.286005 0.116"/></geometry><material name="head_pan_link_mat"><color rgba="0.356 0.361 0.376 1"/></material></visual>
    <collision><geometry><mesh filename="meshes/head_pan_link.obj"/></geometry></collision>
  </link>
  <joint name="head_tilt_joint" type="revolute"><parent link="head_pan_link"/><child link="head_tilt_link"/><origin xyz="0.1425 0 0.058" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-0.76" upper="1.45" effort="1000" velocity="10"/><dynamics damping="1000"/><!-- armature 1 --></joint>
  <link name="head_tilt_link">
    <inertial><origin xyz="0.0081 0.0025 0.0113" rpy="1.60101 -0.78782 -0.0203705"/><mass value="0.9087"/><inertia ixx="0.0063" ixy="0" ixz="0" iyy="0.0059" iyz="0" izz="0.0014"/></inertial>
    <visual><origin xyz="4.50015e-06 0 2.98023e-08"/><geometry><box size="0.109921 0.21 0.11"/></geometry><material name="head_tilt_link_mat"><color rgba="0.086 0.506 0.767 1"/></material></visual>
    <collision><geometry><mesh filename="meshes/head_tilt_link.obj"/></geometry></collision>
  </link>
  <joint name="shoulder_pan_joint" type="revolute"><parent link="torso_lift_link"/><child link="shoulder_pan_link"/><origin xyz="0.1195 0 0.3486" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-1.6056" upper="1.6056" effort="1000" velocity="10"/><dynamics damping="50"/><!-- armature 1 --></joint>
  <link name="shoulder_pan_link">
    <inertial><origin xyz="0.0927 -0.0056 0.0564" rpy="-2.05728 -1.1019 -1.1131"/><mass value="2.5587"/><inertia ixx="0.009" ixy="0" ixz="0" iyy="0.0086" iyz="0" izz="0.0041"/></inertial>
    <visual><origin xyz="0.0627455 -0.01125 0.0362466"/><geometry><box size="0.229491 0.1265 0.168493"/></geometry><material name="shoulder_pan_link_mat"><color rgba="1 1 1 1"/></material></visual>
    <collision><geometry><mesh filename="meshes/shoulder_pan_link.obj"/></geometry></collision>
  </link>
  <joint name="shoulder_lift_joint" type="revolute"><parent link="shoulder_pan_link"/><child link="shoulder_lift_link"/><origin xyz="0.117 0 0.06" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-1.221" upper="1.518" effort="1000" velocity="10"/><dynamics damping="50"/><!-- armature 1 --></joint>
  <link name="shoulder_lift_link">
    <inertial><origin xyz="0.1432 0.0072 -0.0001" rpy="1.5708 0 1.80492"/><mass value="2.6615"/><inertia ixx="0.0116" ixy="0" ixz="0" iyy="0.0112" iyz="0" izz="0.0023"/></inertial>
    <visual><origin xyz="0.056 0.00925 0"/><geometry><box size="0.232 0.1225 0.119343"/></geometry><material name="shoulder_lift_link_mat"><color rgba="0.086 0.506 0.767 1"/></material></visual>
    <collision><geometry><mesh filename="meshes/shoulder_lift_link.obj"/></geometry></collision>
  </link>
  <joint name="upperarm_roll_joint" type="continuous"><parent link="shoulder_lift_link"/><child link="upperarm_roll_link"/><origin xyz="0.219 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/><dynamics damping="50"/><!-- armature 1 --></joint>
  <link name="upperarm_roll_link">
    <inertial><origin xyz="0.1165 0.0014 0" rpy="0 -1.5708 0"/><mass value="2.3311"/><inertia ixx="0.0047" ixy="0" ixz="0" iyy="0.0045" iyz="0" izz="0.0019"/></inertial>
    <visual><origin xyz="0.0685 -0.00925 0"/><geometry><box size="0.233 0.1225 0.104"/></geometry><material name="upperarm_roll_link_mat"><color rgba="1 1 1 1"/></material></visual>
    <collision><geometry><mesh filename="meshes/upperarm_roll_link.obj"/></geometry></collision>
  </link>
  <joint name="elbow_flex_joint" type="revolute"><parent link="upperarm_roll_link"/><child link="elbow_flex_link"/><origin xyz="0.133 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-2.251" upper="2.251" effort="1000" velocity="10"/><dynamics damping="50"/><!-- armature 1 --></joint>
  <link name="elbow_flex_link">
    <inertial><origin xyz="0.1279 0.0073 0" rpy="1.5708 0 1.82286"/><mass value="2.1299"/><inertia ixx="0.0086" ixy="0" ixz="0" iyy="0.0084" iyz="0" izz="0.002"/></inertial>
    <visual><origin xyz="0.057 0.00925 0"/><geometry><box size="0.218 0.1225 0.104"/></geometry><material name="elbow_flex_link_mat"><color rgba="0.086 0.506 0.767 1"/></material></visual>
    <collision><geometry><mesh filename="meshes/elbow_flex_link.obj"/></geometry></collision>
  </link>
  <joint name="forearm_roll_joint" type="continuous"><parent link="elbow_flex_link"/><child link="forearm_roll_link"/><origin xyz="0.197 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/><dynamics damping="3.5247"/><!-- armature 2.7538 --></joint>
  <link name="forearm_roll_link">
    <inertial><origin xyz="0.1097 -0.0266 0" rpy="0 -1.5708 0"/><mass value="1.6563"/><inertia ixx="0.0035" ixy="0" ixz="0" iyy="0.0031" iyz="0" izz="0.0015"/></inertial>
    <visual><origin xyz="0.07225 -0.0175 0"/><geometry><box size="0.2085 0.139 0.104"/></geometry><material name="forearm_roll_link_mat"><color rgba="1 1 1 1"/></material></visual>
    <collision><geometry><mesh filename="meshes/forearm_roll_link.obj"/></geometry></collision>
  </link>
  <joint name="wrist_flex_joint" type="revolute"><parent link="forearm_roll_link"/><child link="wrist_flex_link"/><origin xyz="0.1245 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-2.16" upper="2.16" effort="1000" velocity="10"/><dynamics damping="50"/><!-- armature 1 --></joint>
  <link name="wrist_flex_link">
    <inertial><origin xyz="0.0882 0.0009 -0.0001" rpy="1.5708 0 1.6124"/><mass value="1.725"/><inertia ixx="0.0042" ixy="0" ixz="0" iyy="0.0042" iyz="0" izz="0.0018"/></inertial>
    <visual><origin xyz="0.03225 0.0065 0"/><geometry><box size="0.1685 0.121 0.104"/></geometry><material name="wrist_flex_link_mat"><color rgba="0.086 0.506 0.767 1"/></material></visual>
    <collision><geometry><mesh filename="meshes/wrist_flex_link.obj"/></geometry></collision>
  </link>
  <joint name="wrist_roll_joint" type="continuous"><parent link="wrist_flex_link"/><child link="wrist_roll_link"/><origin xyz="0.1385 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/><dynamics damping="50"/><!-- armature 1 --></joint>
  <link name="wrist_roll_link">
    <inertial><origin xyz="0.0095 0.0004 -0.0002" rpy="0 0 0"/><mass value="0.1354"/><inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.0001"/></inertial>
    <visual><origin xyz="-0.00175 0 0"/><geometry><box size="0.0425 0.103894 0.103927"/></geometry><material name="wrist_roll_link_mat"><color rgba="1 1 1 1"/></material></visual>
    <collision><geometry><mesh filename="meshes/wrist_roll_link.obj"/></geometry></collision>
  </link>
  <joint name="gripper_link_fixed" type="fixed"><parent link="wrist_roll_link"/><child link="gripper_link"/><origin xyz="0.1664 0 0" rpy="0 0 0"/></joint>
  <link name="gripper_link">
    <inertial><origin xyz="-0.09 -0.0001 -0.0017" rpy="3.14159 -1.5708 3.14159"/><mass value="1.5175"/><inertia ixx="0.0024" ixy="0" ixz="0" iyy="0.0019" iyz="0" izz="0.0013"/></inertial>
    <visual><origin xyz="-0.093 0 -0.000129173"/><geometry><box size="0.12195 0.126075 0.0794583"/></geometry><material name="gripper_link_mat"><color rgba="1 1 1 1"/></material></visual>
    <collision><geometry><mesh filename="meshes/gripper_link.obj"/></geometry></collision>
  </link>
  <joint name="r_gripper_finger_joint" type="prismatic"><parent link="gripper_link"/><child link="r_gripper_finger_link"/><origin xyz="0 0.0159 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="0" upper="0.05" effort="100000" velocity="10"/><dynamics damping="1000"/><!-- armature 100 --></joint>
  <link name="r_gripper_finger_link">
    <inertial><origin xyz="-0.01 0 0" rpy="0 0 0"/><mass value="4"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial>
    <visual><origin xyz="0 -0.008 0"/><geometry><box size="0.077 0.014 0.027"/></geometry><material name="r_gripper_finger_link_mat"><color rgba="0.356 0.361 0.376 1"/></material></visual>
    <collision><origin xyz="0 -0.008 0"/><geometry><box size="0.077 0.014 0.027"/></geometry></collision>
  </link>
  <joint name="l_gripper_finger_joint" type="prismatic"><parent link="gripper_link"/><child link="l_gripper_finger_link"/><origin xyz="0 -0.0159 0" rpy="0 0 0"/><axis xyz="0 -1 0"/><limit lower="0" upper="0.05" effort="100000" velocity="10"/><dynamics damping="1000"/><!-- armature 100 --></joint>
  <link name="l_gripper_finger_link">
    <inertial><origin xyz="-0.01 0 0" rpy="0 0 0"/><mass value="4"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial>
    <visual><origin xyz="0 0.008 0"/><geometry><box size="0.077 0.014 0.027"/></geometry><material name="l_gripper_finger_link_mat"><color rgba="0.356 0.361 0.376 1"/></material></visual>
    <collision><origin xyz="0 0.008 0"/><geometry><box size="0.077 0.014 0.027"/></geometry></collision>
  </link>
  <joint name="estop_link_fixed" type="fixed"><parent link="base_link"/><child link="estop_link"/><origin xyz="-0.1246 0.2389 0.3113" rpy="1.5708 0 0"/></joint>
  <link name="estop_link">
    <inertial><origin xyz="0.0024 -0.0033 0.0067" rpy="0.122033 0.443855 2.37321"/><mass value="0.002"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>
    <visual><origin xyz="0.00201278 -0.00321175 0.00716706"/><geometry><box size="0.0387395 0.0413233 0.0432761"/></geometry><material name="estop_link_mat"><color rgba="0.8 0 0 1"/></material></visual>
    <collision><geometry><mesh filename="meshes/estop_link.obj"/></geometry></collision>
  </link>
  <joint name="laser_link_fixed" type="fixed"><parent link="base_link"/><child link="laser_link"/><origin xyz="0.235 0 0.2878" rpy="3.14159 0 0"/></joint>
  <link name="laser_link">
    <inertial><origin xyz="-0.0306 0.0007 0.0552" rpy="1.5622 -1.2963 -0.105847"/><mass value="0.0083"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>
    <visual><origin xyz="-0.00960041 -9.31323e-10 0.0482726"/><geometry><box size="0.0753821 0.0377025 0.0267626"/></geometry><material name="laser_link_mat"><color rgba="0.7922 0.8196 0.9333 1"/></material></visual>
    <collision><geometry><mesh filename="meshes/laser_link.obj"/></geometry></collision>
  </link>
  <joint name="torso_fixed_link_fixed" type="fixed"><parent link="base_link"/><child link="torso_fixed_link"/><origin xyz="-0.0869 0 0.3774" rpy="0 0 0"/></joint>
  <link name="torso_fixed_link">
    <inertial><origin xyz="-0.0722 0.0057 0.2656" rpy="0.0502133 0.0348396 0.0228851"/><mass value="13.2775"/><inertia ixx="0.3865" ixy="0" ixz="0" iyy="0.3394" iyz="0" izz="0.1009"/></inertial>
    <visual><origin xyz="-0.100176 0 0.212368"/><geometry><box size="0.136223 0.3107 0.461875"/></geometry><material name="torso_fixed_link_mat"><color rgba="0.086 0.506 0.767 1"/></material></visual>
    <collision><geometry><mesh filename="meshes/torso_fixed_link.obj"/></geometry></collision>
  </link>
  <link name="grip"/>
  <joint name="grip_site" type="fixed"><parent link="gripper_link"/><child link="grip"/><origin xyz="0.02 0 0"/></joint>
</robot>
