<?xml version="1.0"?>
<!-- HalfCheetah, transcribed from gymnasium 1.4.0 envs/mujoco/assets/half_cheetah.xml (MIT; model from OpenAI gym
     and DeepMind MuJoCo). Masses, centres of mass and principal inertias are the values MuJoCo computes from the
     capsules at density 1000 scaled to settotalmass="14" (read off the compiled model, tests/data/mujoco/facts.json).
     Capsules: <capsule length> is the cylinder part (2 x MuJoCo half-length), along the collision frame z axis as
     MuJoCo's. Joint <limit effort> is the motor gear (ctrlrange [-1, 1], so gear = peak torque, N m).
     MuJoCo joint fields URDF lacks (stiffness, armature, spring reference 0) are comments on each joint; sim/src/cheetah.rs
     holds them in its JOINT_PASSIVE table. The planar root (MuJoCo rootx/rootz/rooty slides and hinge at the torso
     origin) is the chain world -> rootx_link -> rootz_link -> torso through two massless links. -->
<robot name="half_cheetah">
  <link name="world"/>
  <joint name="rootx" type="prismatic"><parent link="world"/><child link="rootx_link"/><origin xyz="0 0 0.7" rpy="0 0 0"/><axis xyz="1 0 0"/><limit lower="-1000" upper="1000" effort="0" velocity="1000"/><dynamics damping="0"/><!-- stiffness 0, armature 0 --></joint>
  <link name="rootx_link"><inertial><mass value="0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>
  <joint name="rootz" type="prismatic"><parent link="rootx_link"/><child link="rootz_link"/><origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-1000" upper="1000" effort="0" velocity="1000"/><dynamics damping="0"/><!-- stiffness 0, armature 0 --></joint>
  <link name="rootz_link"><inertial><mass value="0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>
  <joint name="rooty" type="continuous"><parent link="rootz_link"/><child link="torso"/><origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/><dynamics damping="0"/><!-- stiffness 0, armature 0 --></joint>
  <link name="torso">
    <inertial><origin xyz="0.152389878163 0 0.025398313027" rpy="1.478935640064 0 1.570796326795"/><mass value="6.250209205021"/><inertia ixx="0.897117688112" ixy="0" ixz="0" iyy="0.885655452235" iyz="0" izz="0.017960923408"/></inertial>
    <visual name="torso"><origin xyz="0 0 0" rpy="0 -1.570796326795 0"/><geometry><capsule radius="0.046" length="1"/></geometry><material name="torso_mat"><color rgba="0.8 0.6 0.4 1"/></material></visual>
    <collision name="torso"><origin xyz="0 0 0" rpy="0 -1.570796326795 0"/><geometry><capsule radius="0.046" length="1"/></geometry></collision>
    <visual name="head"><origin xyz="0.6 0 0.1" rpy="0 0.87 0"/><geometry><capsule radius="0.046" length="0.3"/></geometry><material name="head_mat"><color rgba="0.8 0.6 0.4 1"/></material></visual>
    <collision name="head"><origin xyz="0.6 0 0.1" rpy="0 0.87 0"/><geometry><capsule radius="0.046" length="0.3"/></geometry></collision>
  </link>
  <joint name="bthigh" type="revolute"><parent link="torso"/><child link="bthigh"/><origin xyz="-0.5 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-0.52" upper="1.05" effort="120" velocity="100"/><dynamics damping="6"/><!-- stiffness 240, spring reference 0, armature 0.1, gear 120 --></joint>
  <link name="bthigh">
    <inertial><origin xyz="0.1 0 -0.13" rpy="0 -3.8 0"/><mass value="1.543514644351"/><inertia ixx="0.016844339582" ixy="0" ixz="0" iyy="0.016844339582" iyz="0" izz="0.00157602159"/></inertial>
    <visual name="bthigh"><origin xyz="0.1 0 -0.13" rpy="0 -3.8 0"/><geometry><capsule radius="0.046" length="0.29"/></geometry><material name="bthigh_mat"><color rgba="0.8 0.6 0.4 1"/></material></visual>
    <collision name="bthigh"><origin xyz="0.1 0 -0.13" rpy="0 -3.8 0"/><geometry><capsule radius="0.046" length="0.29"/></geometry></collision>
  </link>
  <joint name="bshin" type="revolute"><parent link="bthigh"/><child link="bshin"/><origin xyz="0.16 0 -0.25" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-0.785" upper="0.785" effort="90" velocity="100"/><dynamics damping="4.5"/><!-- stiffness 180, spring reference 0, armature 0.1, gear 90 --></joint>
  <link name="bshin">
    <inertial><origin xyz="-0.14 0 -0.07" rpy="0 -2.03 0"/><mass value="1.587447698745"/><inertia ixx="0.018267419079" ixy="0" ixz="0" iyy="0.018267419079" iyz="0" izz="0.001622502762"/></inertial>
    <visual name="bshin"><origin xyz="-0.14 0 -0.07" rpy="0 -2.03 0"/><geometry><capsule radius="0.046" length="0.3"/></geometry><material name="bshin_mat"><color rgba="0.9 0.6 0.6 1"/></material></visual>
    <collision name="bshin"><origin xyz="-0.14 0 -0.07" rpy="0 -2.03 0"/><geometry><capsule radius="0.046" length="0.3"/></geometry></collision>
  </link>
  <joint name="bfoot" type="revolute"><parent link="bshin"/><child link="bfoot"/><origin xyz="-0.28 0 -0.14" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-0.4" upper="0.785" effort="60" velocity="100"/><dynamics damping="3"/><!-- stiffness 120, spring reference 0, armature 0.1, gear 60 --></joint>
  <link name="bfoot">
    <inertial><origin xyz="0.03 0 -0.097" rpy="0 -0.27 0"/><mass value="1.09539748954"/><inertia ixx="0.006352423264" ixy="0" ixz="0" iyy="0.006352423264" iyz="0" izz="0.00110191364"/></inertial>
    <visual name="bfoot"><origin xyz="0.03 0 -0.097" rpy="0 -0.27 0"/><geometry><capsule radius="0.046" length="0.188"/></geometry><material name="bfoot_mat"><color rgba="0.9 0.6 0.6 1"/></material></visual>
    <collision name="bfoot"><origin xyz="0.03 0 -0.097" rpy="0 -0.27 0"/><geometry><capsule radius="0.046" length="0.188"/></geometry></collision>
  </link>
  <joint name="fthigh" type="revolute"><parent link="torso"/><child link="fthigh"/><origin xyz="0.5 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-1" upper="0.7" effort="120" velocity="100"/><dynamics damping="4.5"/><!-- stiffness 180, spring reference 0, armature 0.1, gear 120 --></joint>
  <link name="fthigh">
    <inertial><origin xyz="-0.07 0 -0.12" rpy="0 0.52 0"/><mass value="1.438075313808"/><inertia ixx="0.013739643347" ixy="0" ixz="0" iyy="0.013739643347" iyz="0" izz="0.001464466778"/></inertial>
    <visual name="fthigh"><origin xyz="-0.07 0 -0.12" rpy="0 0.52 0"/><geometry><capsule radius="0.046" length="0.266"/></geometry><material name="fthigh_mat"><color rgba="0.8 0.6 0.4 1"/></material></visual>
    <collision name="fthigh"><origin xyz="-0.07 0 -0.12" rpy="0 0.52 0"/><geometry><capsule radius="0.046" length="0.266"/></geometry></collision>
  </link>
  <joint name="fshin" type="revolute"><parent link="fthigh"/><child link="fshin"/><origin xyz="-0.14 0 -0.24" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-1.2" upper="0.87" effort="60" velocity="100"/><dynamics damping="3"/><!-- stiffness 120, spring reference 0, armature 0.1, gear 60 --></joint>
  <link name="fshin">
    <inertial><origin xyz="0.065 0 -0.09" rpy="0 -0.6 0"/><mass value="1.200836820084"/><inertia ixx="0.008222108619" ixy="0" ixz="0" iyy="0.008222108619" iyz="0" izz="0.001213468452"/></inertial>
    <visual name="fshin"><origin xyz="0.065 0 -0.09" rpy="0 -0.6 0"/><geometry><capsule radius="0.046" length="0.212"/></geometry><material name="fshin_mat"><color rgba="0.9 0.6 0.6 1"/></material></visual>
    <collision name="fshin"><origin xyz="0.065 0 -0.09" rpy="0 -0.6 0"/><geometry><capsule radius="0.046" length="0.212"/></geometry></collision>
  </link>
  <joint name="ffoot" type="revolute"><parent link="fshin"/><child link="ffoot"/><origin xyz="0.13 0 -0.18" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-0.5" upper="0.5" effort="30" velocity="100"/><dynamics damping="1.5"/><!-- stiffness 60, spring reference 0, armature 0.1, gear 30 --></joint>
  <link name="ffoot">
    <inertial><origin xyz="0.045 0 -0.07" rpy="0 -0.6 0"/><mass value="0.884518828452"/><inertia ixx="0.003529109456" ixy="0" ixz="0" iyy="0.003529109456" iyz="0" izz="0.000878804017"/></inertial>
    <visual name="ffoot"><origin xyz="0.045 0 -0.07" rpy="0 -0.6 0"/><geometry><capsule radius="0.046" length="0.14"/></geometry><material name="ffoot_mat"><color rgba="0.9 0.6 0.6 1"/></material></visual>
    <collision name="ffoot"><origin xyz="0.045 0 -0.07" rpy="0 -0.6 0"/><geometry><capsule radius="0.046" length="0.14"/></geometry></collision>
  </link>
</robot>
