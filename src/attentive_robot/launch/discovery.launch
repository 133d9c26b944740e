<launch>
  <!-- Object discovery on the camera stream (topics remappable: image, camera_info, joint_states). -->
  <arg name="image" default="camera/rgb/image_raw"/>
  <arg name="camera_info" default="camera/rgb/camera_info"/>
  <node pkg="attentive_robot" type="discovery" name="discovery" respawn="true" output="screen">
    <rosparam command="load" file="$(find attentive_robot)/config/discovery.yaml"/>
    <remap from="camera/rgb/image_raw" to="$(arg image)"/>
    <remap from="camera/rgb/camera_info" to="$(arg camera_info)"/>
  </node>
</launch>
