<?xml version="1.0"?>
<!-- The long, slippery table of FetchSlide (gymnasium-robotics fetch/slide.xml): 1.25 x 0.9 x 0.4 m,
     2000 kg, centred at (1.32441906, 0.75018422, 0.2). Friction 0.1. -->
<robot name="slide_table">
  <link name="table">
    <inertial><mass value="2000"/><inertia ixx="161.7" ixy="0" ixz="0" iyy="287.1" iyz="0" izz="395.4"/></inertial>
    <visual><geometry><box size="1.25 0.9 0.4"/></geometry><material name="table_mat"><color rgba="0.93 0.93 0.93 1"/></material></visual>
    <collision><geometry><box size="1.25 0.9 0.4"/></geometry></collision>
  </link>
</robot>
