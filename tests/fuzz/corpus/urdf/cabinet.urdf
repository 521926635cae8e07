<?xml version="1.0" ?>
<robot name="partnet_test_cabinet">
	<link name="base"/>
	<link name="link_0">
		<visual name="door-1">
			<origin xyz="0.5 1 0.05"/>
			<geometry>
				<mesh filename="textured_objs/original-1.obj"/>
			</geometry>
		</visual>
	</link>
	<link name="link_1">
		<visual name="drawer-2">
			<origin xyz="0 0.1 0" rpy="0 0 1.5707963267948966"/>
			<geometry>
				<mesh filename="textured_objs/original-2.obj"/>
			</geometry>
		</visual>
	</link>
	<link name="link_2">
		<visual name="body-3">
			<origin xyz="0 0 0"/>
			<geometry>
				<mesh filename="textured_objs/original-3.obj"/>
			</geometry>
		</visual>
	</link>
	<link name="link_3">
		<visual name="knob-4">
			<geometry>
				<mesh filename="textured_objs/original-4.obj"/>
			</geometry>
		</visual>
	</link>
	<link name="link_4">
		<visual name="button-5">
			<origin xyz="0.85 -0.85 0.475"/>
			<geometry>
				<mesh filename="textured_objs/original-5.obj"/>
			</geometry>
		</visual>
	</link>
	<link name="link_5">
		<visual name="tiny-6">
			<geometry>
				<mesh filename="textured_objs/original-6.obj"/>
			</geometry>
		</visual>
	</link>
	<joint name="joint_0" type="revolute">
		<origin xyz="1 0 0.5" rpy="0 0 1.5707963267948966"/>
		<axis xyz="1 0 0"/>
		<child link="link_0"/>
		<parent link="link_2"/>
		<limit lower="0" upper="1.5707963267948966"/>
	</joint>
	<joint name="joint_1" type="prismatic">
		<origin xyz="0 -0.5 0" rpy="1.5707963267948966 0 0"/>
		<axis xyz="0 1 0"/>
		<child link="link_1"/>
		<parent link="link_2"/>
		<limit lower="0" upper="0.8"/>
	</joint>
	<joint name="joint_2" type="fixed">
		<origin rpy="1.570796326794897 0 -1.570796326794897" xyz="0 0 0"/>
		<child link="link_2"/>
		<parent link="base"/>
	</joint>
	<joint name="joint_3" type="continuous">
		<origin xyz="0.5 1.85 0.075"/>
		<axis xyz="0 0 1"/>
		<child link="link_3"/>
		<parent link="link_0"/>
	</joint>
	<joint name="joint_4" type="prismatic">
		<origin xyz="0 0 0"/>
		<axis xyz="0 0 1"/>
		<child link="link_4"/>
		<parent link="link_2"/>
		<limit lower="0" upper="0.01"/>
	</joint>
	<joint name="joint_5" type="revolute">
		<axis xyz="0 1 0"/>
		<child link="link_5"/>
		<parent link="link_2"/>
		<limit lower="0" upper="1"/>
	</joint>
</robot>
