<?xml version="1.0"?>
<!-- The APES robot: a kobuki base carrying a pan-tilt head (two DC gear motors driven by an Arduino Uno with a Motor
     Shield) with an Asus Xtion. The optical centre lies on both head axes, so every pixel is a direction on one
     viewing sphere (docs/design.md, "Frames and units"). Pan: yaw about base z, positive left. Tilt: elevation, positive up. -->
<robot name="apes">
  <material name="dark"><color rgba="0.15 0.15 0.15 1"/></material>
  <material name="grey"><color rgba="0.6 0.6 0.6 1"/></material>

  <link name="base_footprint"/>
  <joint name="base_footprint_joint" type="fixed">
    <parent link="base_footprint"/>
    <child link="base_link"/>
    <origin xyz="0 0 0.0102" rpy="0 0 0"/>
  </joint>

  <!-- Kobuki base: 0.354 m diameter. -->
  <link name="base_link">
    <visual>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <geometry><cylinder radius="0.177" length="0.09"/></geometry>
      <material name="dark"/>
    </visual>
  </link>

  <!-- Mast up to the pan axis; the head height is 0.6 m above the floor (the simulated scenes use the same). -->
  <link name="mast_link">
    <visual>
      <origin xyz="0 0 0.25" rpy="0 0 0"/>
      <geometry><box size="0.04 0.04 0.5"/></geometry>
      <material name="grey"/>
    </visual>
  </link>
  <joint name="mast_joint" type="fixed">
    <parent link="base_link"/>
    <child link="mast_link"/>
    <origin xyz="0 0 0.0398" rpy="0 0 0"/>
  </joint>

  <link name="head_pan_link">
    <visual>
      <origin xyz="0 0 0.02" rpy="0 0 0"/>
      <geometry><cylinder radius="0.03" length="0.04"/></geometry>
      <material name="dark"/>
    </visual>
  </link>
  <joint name="head_pan_joint" type="revolute">
    <parent link="mast_link"/>
    <child link="head_pan_link"/>
    <origin xyz="0 0 0.5" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" effort="2.0" velocity="3.14"/>
  </joint>

  <link name="head_tilt_link">
    <visual>
      <geometry><box size="0.04 0.06 0.04"/></geometry>
      <material name="grey"/>
    </visual>
  </link>
  <!-- Axis -y: a positive tilt raises the optical axis (elevation up). -->
  <joint name="head_tilt_joint" type="revolute">
    <parent link="head_pan_link"/>
    <child link="head_tilt_link"/>
    <origin xyz="0 0 0.05" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" effort="2.0" velocity="3.14"/>
  </joint>

  <!-- Asus Xtion: x forward, y left, z up; the optical centre on the head axes. -->
  <link name="camera_link">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.035 0.18 0.025"/></geometry>
      <material name="dark"/>
    </visual>
  </link>
  <joint name="camera_joint" type="fixed">
    <parent link="head_tilt_link"/>
    <child link="camera_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>

  <!-- REP 103 optical frame: z forward, x right, y down. -->
  <link name="camera_optical_frame"/>
  <joint name="camera_optical_joint" type="fixed">
    <parent link="camera_link"/>
    <child link="camera_optical_frame"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 -1.5707963267948966"/>
  </joint>
</robot>
