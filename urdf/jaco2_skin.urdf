<?xml version="1.0"?>
<!--
  Kinova JACO2, 6 DOF (j2n6s300), with the artificial skin of Pugach et al. 2019 as a sleeve
  around the upper arm. Written for torchgf from the public numbers of the arm (joint origins,
  axes, limits, masses, centres of mass); primitive geometry only, no meshes.
  Units: metres, radians, kilograms, N*m, rad/s.

  Chain: base -> link_1 (shoulder) -> link_2 (upper arm) -> link_3 (forearm) -> link_4, link_5
  (wrist) -> hand -> end_effector. Every joint axis is its child frame's local z.
  Angles follow the Kinova convention: joint_2 = joint_3 = pi is the arm stretched straight up.

  The skin: a sleeve 320 mm long and 250 mm around (radius 0.25 / 2 pi = 0.0398 m), centred on
  the upper arm, fixed to link_2 (link "skin"). Its frame: origin at the sleeve's centre on the
  arm's axis, z along the arm from the shoulder toward the elbow, y along joint_2's axis
  (link_2's z). Under the sleeve the upper arm is a 0.038 m tube, so the sleeve is the visible,
  touchable surface. The taxels are a grid on this surface computed in code
  (torchgf.robots.jaco.taxel_grid), not links.
-->
<robot name="jaco2_skin">

  <material name="carbon">
    <color rgba="0.22 0.22 0.24 1"/>
  </material>
  <material name="aluminium">
    <color rgba="0.55 0.56 0.58 1"/>
  </material>
  <material name="fabric">
    <color rgba="0.90 0.88 0.84 1"/>
  </material>

  <!-- base: r 0.04, 0.157 along z, from the floor to joint_1 -->
  <link name="base">
    <inertial>
      <origin xyz="0 0 0.1255" rpy="0 0 0"/>
      <mass value="0.468"/>
      <inertia ixx="0.00114851" ixy="0" ixz="0" iyy="0.00114851" iyz="0" izz="0.0003744"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.0785" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.157"/></geometry>
      <material name="carbon"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.0785" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.157"/></geometry>
    </collision>
  </link>

  <joint name="joint_1" type="continuous">
    <parent link="base"/>
    <child link="link_1"/>
    <origin xyz="0 0 0.15675" rpy="0 3.14159265358979 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="40" velocity="0.6283"/>
  </joint>

  <!-- link_1, the shoulder: r 0.04, 0.119 along z (z points down in this frame) -->
  <link name="link_1">
    <inertial>
      <origin xyz="0 -0.002 -0.0605" rpy="0 0 0"/>
      <mass value="0.748"/>
      <inertia ixx="0.0011819" ixy="0" ixz="0" iyy="0.0011819" iyz="0" izz="0.0005984"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.0595" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.119"/></geometry>
      <material name="carbon"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.0595" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.119"/></geometry>
    </collision>
  </link>

  <joint name="joint_2" type="revolute">
    <parent link="link_1"/>
    <child link="link_2"/>
    <origin xyz="0 0.0016 -0.11875" rpy="-1.5707963267949 0 3.14159265358979"/>
    <axis xyz="0 0 1"/>
    <limit lower="0.8203" upper="5.4629" effort="80" velocity="0.6283"/>
  </joint>

  <!-- link_2, the upper arm: 0.41 along -y; a 0.038 tube under the skin sleeve -->
  <link name="link_2">
    <inertial>
      <origin xyz="0 -0.2065 -0.01" rpy="1.5707963267949 0 0"/>
      <mass value="0.99"/>
      <inertia ixx="0.0142642" ixy="0" ixz="0" iyy="0.0142642" iyz="0" izz="0.000792"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.205 0" rpy="1.5707963267949 0 0"/>
      <geometry><cylinder radius="0.038" length="0.41"/></geometry>
      <material name="carbon"/>
    </visual>
    <collision>
      <origin xyz="0 -0.205 0" rpy="1.5707963267949 0 0"/>
      <geometry><cylinder radius="0.038" length="0.41"/></geometry>
    </collision>
  </link>

  <!-- the skin sleeve: 320 mm along the upper arm, centred on it, 250 mm around -->
  <joint name="skin_joint" type="fixed">
    <parent link="link_2"/>
    <child link="skin"/>
    <origin xyz="0 -0.205 0" rpy="1.5707963267949 0 0"/>
  </joint>

  <link name="skin">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="0.000466" ixy="0" ixz="0" iyy="0.000466" iyz="0" izz="0.0000792"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0398" length="0.32"/></geometry>
      <material name="fabric"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0398" length="0.32"/></geometry>
    </collision>
  </link>

  <joint name="joint_3" type="revolute">
    <parent link="link_2"/>
    <child link="link_3"/>
    <origin xyz="0 -0.41 0" rpy="0 3.14159265358979 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0.3316" upper="5.9516" effort="40" velocity="0.6283"/>
  </joint>

  <!-- link_3, the forearm: r 0.03, 0.21 along +y -->
  <link name="link_3">
    <inertial>
      <origin xyz="0 0.081 -0.0086" rpy="-1.5707963267949 0 0"/>
      <mass value="0.676"/>
      <inertia ixx="0.0026364" ixy="0" ixz="0" iyy="0.0026364" iyz="0" izz="0.0003042"/>
    </inertial>
    <visual>
      <origin xyz="0 0.105 -0.0057" rpy="-1.5707963267949 0 0"/>
      <geometry><cylinder radius="0.03" length="0.21"/></geometry>
      <material name="carbon"/>
    </visual>
    <collision>
      <origin xyz="0 0.105 -0.0057" rpy="-1.5707963267949 0 0"/>
      <geometry><cylinder radius="0.03" length="0.21"/></geometry>
    </collision>
  </link>

  <joint name="joint_4" type="continuous">
    <parent link="link_3"/>
    <child link="link_4"/>
    <origin xyz="0 0.2073 -0.0114" rpy="-1.5707963267949 0 3.14159265358979"/>
    <axis xyz="0 0 1"/>
    <limit effort="20" velocity="0.8378"/>
  </joint>

  <!-- link_4, the first wrist link: r 0.035 along its offset (0, -0.03703, -0.06414) -->
  <link name="link_4">
    <inertial>
      <origin xyz="0 -0.037 -0.0642" rpy="2.61799387799149 0 0"/>
      <mass value="0.426"/>
      <inertia ixx="0.00032486" ixy="0" ixz="0" iyy="0.00032486" iyz="0" izz="0.000260925"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.018515 -0.03207" rpy="2.61799387799149 0 0"/>
      <geometry><cylinder radius="0.035" length="0.074"/></geometry>
      <material name="carbon"/>
    </visual>
    <collision>
      <origin xyz="0 -0.018515 -0.03207" rpy="2.61799387799149 0 0"/>
      <geometry><cylinder radius="0.035" length="0.074"/></geometry>
    </collision>
  </link>

  <joint name="joint_5" type="continuous">
    <parent link="link_4"/>
    <child link="link_5"/>
    <origin xyz="0 -0.03703 -0.06414" rpy="1.0471975511966 0 3.14159265358979"/>
    <axis xyz="0 0 1"/>
    <limit effort="20" velocity="0.8378"/>
  </joint>

  <!-- link_5, the second wrist link: as link_4 -->
  <link name="link_5">
    <inertial>
      <origin xyz="0 -0.037 -0.0642" rpy="2.61799387799149 0 0"/>
      <mass value="0.426"/>
      <inertia ixx="0.00032486" ixy="0" ixz="0" iyy="0.00032486" iyz="0" izz="0.000260925"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.018515 -0.03207" rpy="2.61799387799149 0 0"/>
      <geometry><cylinder radius="0.035" length="0.074"/></geometry>
      <material name="carbon"/>
    </visual>
    <collision>
      <origin xyz="0 -0.018515 -0.03207" rpy="2.61799387799149 0 0"/>
      <geometry><cylinder radius="0.035" length="0.074"/></geometry>
    </collision>
  </link>

  <joint name="joint_6" type="continuous">
    <parent link="link_5"/>
    <child link="hand"/>
    <origin xyz="0 -0.03703 -0.06414" rpy="1.0471975511966 0 3.14159265358979"/>
    <axis xyz="0 0 1"/>
    <limit effort="20" velocity="0.8378"/>
  </joint>

  <!-- hand (3 closed fingers): r 0.04, 0.12 along -z, and the fingers r 0.025 to 0.16 -->
  <link name="hand">
    <inertial>
      <origin xyz="0 0 -0.06" rpy="0 0 0"/>
      <mass value="0.99"/>
      <inertia ixx="0.001584" ixy="0" ixz="0" iyy="0.001584" iyz="0" izz="0.000792"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.06" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.12"/></geometry>
      <material name="carbon"/>
    </visual>
    <visual>
      <origin xyz="0 0 -0.14" rpy="0 0 0"/>
      <geometry><cylinder radius="0.025" length="0.04"/></geometry>
      <material name="aluminium"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.06" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.12"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 -0.14" rpy="0 0 0"/>
      <geometry><cylinder radius="0.025" length="0.04"/></geometry>
    </collision>
  </link>

  <joint name="end_effector_joint" type="fixed">
    <parent link="hand"/>
    <child link="end_effector"/>
    <origin xyz="0 0 -0.16" rpy="3.14159265358979 0 1.5707963267949"/>
  </joint>

  <!-- the tool frame between the fingertips: a point, with a token inertia for the simulators -->
  <link name="end_effector">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.001"/>
      <inertia ixx="1e-7" ixy="0" ixz="0" iyy="1e-7" iyz="0" izz="1e-7"/>
    </inertial>
  </link>

</robot>
