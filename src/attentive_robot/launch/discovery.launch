<launch>
  <!-- Object discovery on the camera stream (topics remappable: image, camera_info, depth, joint_states). depth: the
       depth image registered to the colour camera (openni2_launch depth_registration:=true); without it candidates
       have no range and the place model works on directions alone. -->
  <arg name="image" default="camera/rgb/image_raw"/>
  <arg name="camera_info" default="camera/rgb/camera_info"/>
  <arg name="depth" default="camera/depth_registered/image_raw"/>
  <!-- true: the head angles come from the image motion, not from joint_states (a camera without the head) -->
  <arg name="head_from_images" default="false"/>
  <node pkg="attentive_robot" type="discovery" name="discovery" respawn="true" output="screen">
    <rosparam command="load" file="$(find attentive_robot)/config/discovery.yaml"/>
    <param name="head_from_images" value="$(arg head_from_images)"/>
    <remap from="camera/rgb/image_raw" to="$(arg image)"/>
    <remap from="camera/rgb/camera_info" to="$(arg camera_info)"/>
    <remap from="camera/depth_registered/image_raw" to="$(arg depth)"/>
  </node>
</launch>
