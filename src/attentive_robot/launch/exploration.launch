<launch>
  <!-- Visual exploration (APF gaze): candidates from discovery, LookAt goals to the head, fixations out. -->
  <arg name="autostart" default="false" doc="start exploring base_point at launch"/>
  <arg name="base_point" default="0"/>
  <arg name="candidates" default="discovery/candidates"/>
  <arg name="image" default="camera/rgb/image_raw"/>
  <arg name="camera_info" default="camera/rgb/camera_info"/>
  <node pkg="attentive_robot" type="exploration" name="exploration" respawn="true" output="screen">
    <rosparam command="load" file="$(find attentive_robot)/config/exploration.yaml"/>
    <param name="autostart" value="$(arg autostart)"/>
    <param name="base_point" value="$(arg base_point)"/>
    <remap from="discovery/candidates" to="$(arg candidates)"/>
    <remap from="camera/rgb/image_raw" to="$(arg image)"/>
    <remap from="camera/rgb/camera_info" to="$(arg camera_info)"/>
  </node>
</launch>
