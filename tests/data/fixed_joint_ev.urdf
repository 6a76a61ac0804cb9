<?xml version="1.0"?>
<!--
  Test fixture (tests/validation.rs): the Table A1 vehicle of models/three_wheel_ev.urdf with
  frames that exercise the merging of rigid links into rapier bodies. The rear wheel hangs from
  an 8 kg bracket on a URDF fixed joint (offset, turned 90 degrees about z, with an offset and
  tilted inertia), so its spin axis is its link's x; the left knuckle's frame is yawed by 0.3 rad
  and its spin joint's origin turns the wheel back straight. Wheel positions and the rear axle
  are those of the preset. Parameters: fixed_joint_ev.toml.
-->
<robot name="fixed_joint_ev">
  <link name="chassis">
    <inertial>
      <origin xyz="-0.710097 0 0.429032" rpy="0 0 0"/>
      <mass value="310.0"/>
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

  <link name="bracket">
    <inertial>
      <origin xyz="0.1 0.05 0.2" rpy="0.3 0 0"/>
      <mass value="8.0"/>
      <inertia ixx="0.2" ixy="0" ixz="0" iyy="0.4" iyz="0" izz="0.3"/>
    </inertial>
  </link>
  <link name="wheel_rear">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="10.0"/>
      <inertia ixx="1.055" ixy="0" ixz="0" iyy="0.5275" iyz="0" izz="0.5275"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.27" length="0.18"/></geometry>
    </collision>
  </link>

  <!-- Front-left: steering about z (held at 0 for longitudinal work), then the spin joint. -->
  <joint name="steer_fl" type="revolute">
    <parent link="chassis"/>
    <child link="knuckle_fl"/>
    <origin xyz="0 0.55 0" rpy="0 0 0.3"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.6" upper="0.6" effort="500" velocity="5"/>
  </joint>
  <joint name="spin_fl" type="continuous">
    <parent link="knuckle_fl"/>
    <child link="wheel_fl"/>
    <origin xyz="0 0 0" rpy="0 0 -0.3"/>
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

  <joint name="bracket_fix" type="fixed">
    <parent link="chassis"/>
    <child link="bracket"/>
    <origin xyz="-1.6 0 0.1" rpy="0 0 1.5707963267948966"/>
  </joint>
  <joint name="spin_rear" type="continuous">
    <parent link="bracket"/>
    <child link="wheel_rear"/>
    <origin xyz="0 0.117 -0.1" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
  </joint>
</robot>
