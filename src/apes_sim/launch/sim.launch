<launch>
  <!-- The simulated APES robot: a pybullet scene, its camera at the head's joint states, the head (by default the
       real firmware in simavr behind apes_arduino), the robot description, and rviz when gui:=true. -->
  <arg name="scene" default="lab" doc="bundled scene (lab, lounge) or a scene file path"/>
  <arg name="base_point" default="0"/>
  <arg name="gui" default="false" doc="start rviz"/>
  <arg name="head" default="simavr" doc="simavr | ideal"/>
  <arg name="rtf" default="1.0" doc="simavr real-time factor"/>
  <arg name="camera_rate" default="0.0" doc="camera rate in Hz; 0 = the scene's"/>
  <arg name="camera_width" default="0" doc="image width (same optics); 0 = the scene's"/>

  <include file="$(find apes_head)/launch/head.launch">
    <arg name="head" value="$(arg head)"/>
    <arg name="rtf" value="$(arg rtf)"/>
  </include>

  <!-- the head where the scene's camera renders from (head.height_m): replaces head.launch's robot description -->
  <param name="robot_description"
         command="$(find apes_sim)/scripts/scene_description $(find apes_head)/urdf/apes.urdf $(arg scene)"/>
  <node pkg="apes_sim" type="sim_camera" name="sim_camera" respawn="true" output="screen">
    <rosparam command="load" file="$(find apes_sim)/config/sim.yaml"/>
    <param name="scene" value="$(arg scene)"/>
    <param name="base_point" value="$(arg base_point)"/>
    <param name="rate_hz" value="$(arg camera_rate)"/>
    <param name="width" value="$(arg camera_width)"/>
  </node>

  <include if="$(arg gui)" file="$(find apes_head)/launch/rviz.launch"/>
</launch>
