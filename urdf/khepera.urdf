<?xml version="1.0"?>
<!-- A Khepera I mobile robot, authored by torchgf from public K-Team figures, with primitive geometry.
     Frame: x forward, y left, z up; the base_link origin lies on the floor under the body axis.
     Body: cylinder 55 mm across, 30 mm high, 3 mm above the floor, about 80 g in all.
     Differential drive: wheel diameter 15.2 mm, wheel base 53 mm (wheel centres at y = +-26.5 mm).
     Eight infrared proximity sensors ir_0 .. ir_7 at 14.5 mm above the floor, each link's x axis
     along the sensor's facing (0 left +85 deg, 1 +45, 2 and 3 forward, 4 -45, 5 right -85,
     6 rear right and 7 rear left facing 180 deg). A small camera turret on top; the camera link's
     x axis is the optical axis, its origin on the turret's front face (x = 20 mm), inside the
     body's 27.5 mm outline, so that a board the body touches stays beyond the renderer's 5 mm near
     plane (a lens ahead of the body would see through the board it touches). -->
<robot name="khepera">
  <material name="body_grey"><color rgba="0.55 0.6 0.55 1"/></material>
  <material name="turret_grey"><color rgba="0.35 0.35 0.35 1"/></material>
  <material name="black"><color rgba="0.05 0.05 0.05 1"/></material>
  <link name="base_link">
    <inertial><origin xyz="0 0 0.018"/><mass value="0.07"/>
      <inertia ixx="1.848e-5" ixy="0" ixz="0" iyy="1.848e-5" iyz="0" izz="2.647e-5"/></inertial>
    <visual name="body"><origin xyz="0 0 0.018"/><geometry><cylinder radius="0.0275" length="0.030"/></geometry><material name="body_grey"/></visual>
    <visual name="camera_turret"><origin xyz="0.005 0 0.0405"/><geometry><box size="0.030 0.036 0.015"/></geometry><material name="turret_grey"/></visual>
    <collision name="body"><origin xyz="0 0 0.018"/><geometry><cylinder radius="0.0275" length="0.030"/></geometry></collision>
  </link>
  <link name="left_wheel">
    <inertial><origin xyz="0 0 0" rpy="1.5707963 0 0"/><mass value="0.005"/>
      <inertia ixx="7.6e-8" ixy="0" ixz="0" iyy="7.6e-8" iyz="0" izz="1.444e-7"/></inertial>
    <visual><origin xyz="0 0 0" rpy="1.5707963 0 0"/><geometry><cylinder radius="0.0076" length="0.003"/></geometry><material name="black"/></visual>
    <collision><origin xyz="0 0 0" rpy="1.5707963 0 0"/><geometry><cylinder radius="0.0076" length="0.003"/></geometry></collision>
  </link>
  <joint name="left_wheel_joint" type="continuous">
    <parent link="base_link"/><child link="left_wheel"/>
    <origin xyz="0 0.0265 0.0076"/><axis xyz="0 1 0"/>
  </joint>
  <link name="right_wheel">
    <inertial><origin xyz="0 0 0" rpy="1.5707963 0 0"/><mass value="0.005"/>
      <inertia ixx="7.6e-8" ixy="0" ixz="0" iyy="7.6e-8" iyz="0" izz="1.444e-7"/></inertial>
    <visual><origin xyz="0 0 0" rpy="1.5707963 0 0"/><geometry><cylinder radius="0.0076" length="0.003"/></geometry><material name="black"/></visual>
    <collision><origin xyz="0 0 0" rpy="1.5707963 0 0"/><geometry><cylinder radius="0.0076" length="0.003"/></geometry></collision>
  </link>
  <joint name="right_wheel_joint" type="continuous">
    <parent link="base_link"/><child link="right_wheel"/>
    <origin xyz="0 -0.0265 0.0076"/><axis xyz="0 1 0"/>
  </joint>
  <link name="ir_0">
    <inertial><mass value="0.0001"/><inertia ixx="1e-10" ixy="0" ixz="0" iyy="1e-10" iyz="0" izz="1e-10"/></inertial>
    <visual><geometry><box size="0.002 0.004 0.003"/></geometry><material name="black"/></visual>
  </link>
  <joint name="ir_0_joint" type="fixed">
    <parent link="base_link"/><child link="ir_0"/>
    <origin xyz="0.0120 0.0245 0.0145" rpy="0 0 1.4835299"/>
  </joint>
  <link name="ir_1">
    <inertial><mass value="0.0001"/><inertia ixx="1e-10" ixy="0" ixz="0" iyy="1e-10" iyz="0" izz="1e-10"/></inertial>
    <visual><geometry><box size="0.002 0.004 0.003"/></geometry><material name="black"/></visual>
  </link>
  <joint name="ir_1_joint" type="fixed">
    <parent link="base_link"/><child link="ir_1"/>
    <origin xyz="0.0210 0.0185 0.0145" rpy="0 0 0.7853982"/>
  </joint>
  <link name="ir_2">
    <inertial><mass value="0.0001"/><inertia ixx="1e-10" ixy="0" ixz="0" iyy="1e-10" iyz="0" izz="1e-10"/></inertial>
    <visual><geometry><box size="0.002 0.004 0.003"/></geometry><material name="black"/></visual>
  </link>
  <joint name="ir_2_joint" type="fixed">
    <parent link="base_link"/><child link="ir_2"/>
    <origin xyz="0.0270 0.0075 0.0145" rpy="0 0 0.0000000"/>
  </joint>
  <link name="ir_3">
    <inertial><mass value="0.0001"/><inertia ixx="1e-10" ixy="0" ixz="0" iyy="1e-10" iyz="0" izz="1e-10"/></inertial>
    <visual><geometry><box size="0.002 0.004 0.003"/></geometry><material name="black"/></visual>
  </link>
  <joint name="ir_3_joint" type="fixed">
    <parent link="base_link"/><child link="ir_3"/>
    <origin xyz="0.0270 -0.0075 0.0145" rpy="0 0 0.0000000"/>
  </joint>
  <link name="ir_4">
    <inertial><mass value="0.0001"/><inertia ixx="1e-10" ixy="0" ixz="0" iyy="1e-10" iyz="0" izz="1e-10"/></inertial>
    <visual><geometry><box size="0.002 0.004 0.003"/></geometry><material name="black"/></visual>
  </link>
  <joint name="ir_4_joint" type="fixed">
    <parent link="base_link"/><child link="ir_4"/>
    <origin xyz="0.0210 -0.0185 0.0145" rpy="0 0 -0.7853982"/>
  </joint>
  <link name="ir_5">
    <inertial><mass value="0.0001"/><inertia ixx="1e-10" ixy="0" ixz="0" iyy="1e-10" iyz="0" izz="1e-10"/></inertial>
    <visual><geometry><box size="0.002 0.004 0.003"/></geometry><material name="black"/></visual>
  </link>
  <joint name="ir_5_joint" type="fixed">
    <parent link="base_link"/><child link="ir_5"/>
    <origin xyz="0.0120 -0.0245 0.0145" rpy="0 0 -1.4835299"/>
  </joint>
  <link name="ir_6">
    <inertial><mass value="0.0001"/><inertia ixx="1e-10" ixy="0" ixz="0" iyy="1e-10" iyz="0" izz="1e-10"/></inertial>
    <visual><geometry><box size="0.002 0.004 0.003"/></geometry><material name="black"/></visual>
  </link>
  <joint name="ir_6_joint" type="fixed">
    <parent link="base_link"/><child link="ir_6"/>
    <origin xyz="-0.0260 -0.0090 0.0145" rpy="0 0 3.1415927"/>
  </joint>
  <link name="ir_7">
    <inertial><mass value="0.0001"/><inertia ixx="1e-10" ixy="0" ixz="0" iyy="1e-10" iyz="0" izz="1e-10"/></inertial>
    <visual><geometry><box size="0.002 0.004 0.003"/></geometry><material name="black"/></visual>
  </link>
  <joint name="ir_7_joint" type="fixed">
    <parent link="base_link"/><child link="ir_7"/>
    <origin xyz="-0.0260 0.0090 0.0145" rpy="0 0 3.1415927"/>
  </joint>
  <link name="camera">
    <inertial><mass value="0.0001"/><inertia ixx="1e-10" ixy="0" ixz="0" iyy="1e-10" iyz="0" izz="1e-10"/></inertial>
  </link>
  <joint name="camera_joint" type="fixed">
    <parent link="base_link"/><child link="camera"/>
    <origin xyz="0.0200 0 0.0420" rpy="0 0 0"/>
  </joint>
</robot>
