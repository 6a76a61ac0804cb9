<?xml version="1.0"?>
<!--
  Six-wheel variant of the Table A1 vehicle (not in the paper, a hypothetical 6x6 built from its
  parts): the steered, direct-driven front axle of three_wheel_ev.urdf and two rear axles of
  geared wheels like the paper's rear wheel. It measures how the cost grows with the number of
  wheels (docs/performance.md). Wheels, as numbered in six_wheel_ev.toml: 1 front-left,
  2 front-right, 3 middle-left, 4 middle-right, 5 rear-left, 6 rear-right.

  Frames as in three_wheel_ev.urdf. Axles at x = 0, -1.717 and -2.8 m; track 1.10 m.
  Chassis: 420 kg, a 3.3 m x 1.2 m x 0.8 m box (Ixx = 72.8, Iyy = 403.6, Izz = 431.6 kg m^2),
  centre of mass 1.3 m behind the front axle, 0.43 m above the axle plane. Total mass 490 kg.
-->
<robot name="six_wheel_ev">
  <link name="chassis">
    <inertial>
      <origin xyz="-1.3 0 0.43" rpy="0 0 0"/>
      <mass value="420.0"/>
      <inertia ixx="72.8" ixy="0" ixz="0" iyy="403.6" iyz="0" izz="431.6"/>
    </inertial>
    <visual>
      <origin xyz="-1.4 0 0.40" rpy="0 0 0"/>
      <geometry><box size="3.3 1.2 0.8"/></geometry>
    </visual>
  </link>
  <link name="knuckle_fl">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="3.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
    </inertial>
  </link>
  <link name="wheel_fl">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="12.0"/>
      <inertia ixx="0.34235" ixy="0" ixz="0" iyy="0.6847" iyz="0" izz="0.34235"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.27" length="0.16"/></geometry>
    </collision>
  </link>
  <link name="knuckle_fr">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="3.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
    </inertial>
  </link>
  <link name="wheel_fr">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="12.0"/>
      <inertia ixx="0.34235" ixy="0" ixz="0" iyy="0.6847" iyz="0" izz="0.34235"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.27" length="0.16"/></geometry>
    </collision>
  </link>
  <link name="wheel_ml">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="10.0"/>
      <inertia ixx="0.5275" ixy="0" ixz="0" iyy="1.055" iyz="0" izz="0.5275"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.27" length="0.18"/></geometry>
    </collision>
  </link>
  <link name="wheel_mr">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="10.0"/>
      <inertia ixx="0.5275" ixy="0" ixz="0" iyy="1.055" iyz="0" izz="0.5275"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.27" length="0.18"/></geometry>
    </collision>
  </link>
  <link name="wheel_rl">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="10.0"/>
      <inertia ixx="0.5275" ixy="0" ixz="0" iyy="1.055" iyz="0" izz="0.5275"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.27" length="0.18"/></geometry>
    </collision>
  </link>
  <link name="wheel_rr">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="10.0"/>
      <inertia ixx="0.5275" ixy="0" ixz="0" iyy="1.055" iyz="0" izz="0.5275"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.27" length="0.18"/></geometry>
    </collision>
  </link>

  <!-- Front: steering about z (rigid at 0 unless physics.steering = "servo"), then spin. -->
  <joint name="steer_fl" type="revolute">
    <parent link="chassis"/>
    <child link="knuckle_fl"/>
    <origin xyz="0 0.55 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.6" upper="0.6" effort="500" velocity="5"/>
  </joint>
  <joint name="spin_fl" type="continuous">
    <parent link="knuckle_fl"/>
    <child link="wheel_fl"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>
  <joint name="steer_fr" type="revolute">
    <parent link="chassis"/>
    <child link="knuckle_fr"/>
    <origin xyz="0 -0.55 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.6" upper="0.6" effort="500" velocity="5"/>
  </joint>
  <joint name="spin_fr" type="continuous">
    <parent link="knuckle_fr"/>
    <child link="wheel_fr"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>
  <joint name="spin_ml" type="continuous">
    <parent link="chassis"/>
    <child link="wheel_ml"/>
    <origin xyz="-1.717 0.55 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>
  <joint name="spin_mr" type="continuous">
    <parent link="chassis"/>
    <child link="wheel_mr"/>
    <origin xyz="-1.717 -0.55 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>
  <joint name="spin_rl" type="continuous">
    <parent link="chassis"/>
    <child link="wheel_rl"/>
    <origin xyz="-2.8 0.55 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>
  <joint name="spin_rr" type="continuous">
    <parent link="chassis"/>
    <child link="wheel_rr"/>
    <origin xyz="-2.8 -0.55 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>
</robot>
