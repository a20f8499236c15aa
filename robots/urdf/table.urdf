<?xml version="1.0"?>
<!-- The table of FetchReach/Push/PickAndPlace (gymnasium-robotics fetch/{reach,push,pick_and_place}.xml):
     a 0.5 x 0.7 x 0.4 m box, 2000 kg, centred at (1.3, 0.75, 0.2) in the world. Friction 1 (MuJoCo default). -->
<robot name="table">
  <link name="table">
    <inertial><mass value="2000"/><inertia ixx="108.3" ixy="0" ixz="0" iyy="68.3" iyz="0" izz="123.3"/></inertial>
    <visual><geometry><box size="0.5 0.7 0.4"/></geometry><material name="table_mat"><color rgba="0.93 0.93 0.93 1"/></material></visual>
    <collision><geometry><box size="0.5 0.7 0.4"/></geometry></collision>
  </link>
</robot>
