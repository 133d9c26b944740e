<launch>
  <!-- The simulated robot standing in for the real one's camera and base under the robot's own launch file
       (spm explore_place.launch sim:=true, the rehearsal): the scene rendered at the head's joint states on the
       Xtion's topics (camera/rgb/*, camera/depth_registered/image_raw), no ground truth (the robot has none), and
       the base moved to each base point mission/next names, as the operator moves the robot. The head is the
       robot's launch file's own (head.launch, head:=simavr). -->
  <arg name="scene" default="lab" doc="bundled scene (lab, lounge) or a scene file path"/>
  <arg name="base_point" default="0" doc="where the robot stands at launch"/>
  <arg name="camera_width" default="0" doc="image width (same optics); 0 = the scene's"/>
  <arg name="camera_rate" default="0.0" doc="camera rate in Hz; 0 = the scene's"/>
  <!-- the head where the scene's camera renders from (head.height_m): replaces head.launch's robot description -->
  <param name="robot_description"
         command="$(find apes_sim)/scripts/scene_description $(find apes_head)/urdf/apes.urdf $(arg scene)"/>
  <node pkg="apes_sim" type="sim_camera" name="sim_camera" respawn="true" output="screen">
    <rosparam command="load" file="$(find apes_sim)/config/sim.yaml"/>
    <param name="scene" value="$(arg scene)"/>
    <param name="base_point" value="$(arg base_point)"/>
    <param name="width" value="$(arg camera_width)"/>
    <param name="rate_hz" value="$(arg camera_rate)"/>
    <param name="publish_ground_truth" value="false"/>
    <param name="move_on_mission_next" value="true"/>
  </node>
</launch>
