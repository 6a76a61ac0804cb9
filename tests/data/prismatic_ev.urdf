<?xml version="1.0"?>
<!--
  Four-wheel variant of the Table A1 vehicle (not in the paper): the three-wheel EV's chassis and
  steered, direct-driven front axle, with its single rear wheel replaced by a rear axle of two
  geared wheels, each like the paper's rear wheel. It shows that nothing in evsim is specific to
  three wheels, and measures how the cost grows with the number of wheels (docs/performance.md).
  Wheels, as numbered in four_wheel_ev.toml: 1 front-left, 2 front-right, 3 rear-left, 4 rear-right.

  Frames and conventions as in three_wheel_ev.urdf (ISO 8855; chassis frame at the middle of the
  front axle, at wheel-centre height). Chassis, knuckles and front wheels are those of
  three_wheel_ev.urdf; the rear wheels (10 kg, J_w = 1.055 kg m^2 each) sit at x = -1.717 m,
  y = +/-0.55 m. Total mass 360 kg.

  tests/data/prismatic_ev.urdf: models/four_wheel_ev.urdf with each wheel (its knuckle, for the
  front ones) on an upright of 1 kg that slides on a vertical URDF prismatic joint (susp_fl,
  susp_fr, susp_rl, susp_rr; limits -0.10 to 0.08 m), the chassis 4 kg lighter: the URDF's own
  suspension joints (tests/suspension.rs).
-->
<robot name="prismatic_ev">
  <link name="chassis">
    <inertial>
      <origin xyz="-0.710097 0 0.429032" rpy="0 0 0"/>
      <mass value="306.0"/>
      <inertia ixx="53.7" ixy="0" ixz="0" iyy="141.6" iyz="0" izz="162.2"/>
    </inertial>
    <visual>
      <origin xyz="-0.85 0 0.40" rpy="0 0 0"/>
      <geometry><box size="2.2 1.2 0.8"/></geometry>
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

  <link name="upright_fl">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.005" ixy="0" ixz="0" iyy="0.005" iyz="0" izz="0.005"/>
    </inertial>
  </link>
  <link name="upright_fr">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.005" ixy="0" ixz="0" iyy="0.005" iyz="0" izz="0.005"/>
    </inertial>
  </link>
  <link name="upright_rl">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.005" ixy="0" ixz="0" iyy="0.005" iyz="0" izz="0.005"/>
    </inertial>
  </link>
  <link name="upright_rr">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.005" ixy="0" ixz="0" iyy="0.005" iyz="0" izz="0.005"/>
    </inertial>
  </link>
  <!-- Front: steering about z (rigid at 0 unless physics.steering = "servo"), then spin. -->
  <joint name="steer_fl" type="revolute">
    <parent link="upright_fl"/>
    <child link="knuckle_fl"/>
    <origin xyz=" 0 0 0" rpy="0 0 0"/>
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
    <parent link="upright_fr"/>
    <child link="knuckle_fr"/>
    <origin xyz=" 0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.6" upper="0.6" effort="500" velocity="5"/>
  </joint>
  <joint name="spin_fr" type="continuous">
    <parent link="knuckle_fr"/>
    <child link="wheel_fr"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>
  <joint name="spin_rl" type="continuous">
    <parent link="upright_rl"/>
    <child link="wheel_rl"/>
    <origin xyz=" 0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>
  <joint name="spin_rr" type="continuous">
    <parent link="upright_rr"/>
    <child link="wheel_rr"/>
    <origin xyz=" 0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>
  <joint name="susp_fl" type="prismatic">
    <parent link="chassis"/>
    <child link="upright_fl"/>
    <origin xyz="0 0.55 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.10" upper="0.08" effort="5000" velocity="5"/>
  </joint>
  <joint name="susp_fr" type="prismatic">
    <parent link="chassis"/>
    <child link="upright_fr"/>
    <origin xyz="0 -0.55 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.10" upper="0.08" effort="5000" velocity="5"/>
  </joint>
  <joint name="susp_rl" type="prismatic">
    <parent link="chassis"/>
    <child link="upright_rl"/>
    <origin xyz="-1.717 0.55 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.10" upper="0.08" effort="5000" velocity="5"/>
  </joint>
  <joint name="susp_rr" type="prismatic">
    <parent link="chassis"/>
    <child link="upright_rr"/>
    <origin xyz="-1.717 -0.55 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.10" upper="0.08" effort="5000" velocity="5"/>
  </joint>
</robot>
