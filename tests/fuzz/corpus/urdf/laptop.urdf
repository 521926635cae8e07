<?xml version="1.0" ?>
<robot name="laptop">
  <link name="base"/>
  <link name="link_0">
    <visual name="screen"><origin xyz="0 0.01 -0.2" rpy="0 0 0"/>
      <geometry><mesh filename="textured_objs/original-1.obj" scale="1 1 1"/></geometry></visual>
    <visual name="screen_2"><geometry><mesh filename="textured_objs/original-2.obj"/></geometry></visual>
  </link>
  <link name="link_1">
    <visual name="keyboard"><origin xyz="0 0 0"/>
      <geometry><mesh filename="textured_objs/original-3.obj"/></geometry></visual>
  </link>
  <joint name="joint_0" type="revolute">
    <origin xyz="0 -0.01 0.2"/><axis xyz="-1 0 0"/>
    <child link="link_0"/><parent link="link_1"/>
    <limit lower="-0.0" upper="+1.9198621771937625"/>
  </joint>
  <joint name="joint_1" type="fixed">
    <origin rpy="1.570796326794897 0 -1.570796326794897" xyz="0 0 0"/>
    <child link="link_1"/><parent link="base"/>
  </joint>
</robot>
