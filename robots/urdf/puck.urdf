<?xml version="1.0"?>
<!-- The puck of FetchSlide (gymnasium-robotics fetch/slide.xml): a cylinder of radius 0.025 m and height
     0.04 m, 2 kg. Friction 0.1. -->
<robot name="puck">
  <link name="object0">
    <inertial><mass value="2"/><inertia ixx="5.792e-4" ixy="0" ixz="0" iyy="5.792e-4" iyz="0" izz="6.25e-4"/></inertial>
    <visual><geometry><cylinder radius="0.025" length="0.04"/></geometry><material name="puck_mat"><color rgba="0.2 0.2 0.2 1"/></material></visual>
    <collision><geometry><cylinder radius="0.025" length="0.04"/></geometry></collision>
  </link>
</robot>
