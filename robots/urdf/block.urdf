<?xml version="1.0"?>
<!-- The block of FetchPush/PickAndPlace (gymnasium-robotics fetch/pick_and_place.xml): a 5 cm cube of 2 kg.
     Friction 1 (MuJoCo default); free joint damping 0.01. -->
<robot name="block">
  <link name="object0">
    <inertial><mass value="2"/><inertia ixx="8.333e-4" ixy="0" ixz="0" iyy="8.333e-4" iyz="0" izz="8.333e-4"/></inertial>
    <visual><geometry><box size="0.05 0.05 0.05"/></geometry><material name="block_mat"><color rgba="0.2 0.2 0.2 1"/></material></visual>
    <collision><geometry><box size="0.05 0.05 0.05"/></geometry></collision>
  </link>
</robot>
