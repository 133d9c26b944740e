<launch>
  <!-- The rehearsal of the robot's own launch file (spm explore_place.launch) on the simulated robot, with a
       scripted operator (apes_eval/rehearsal_operator) that gives the go on mission/next after each merge, writes
       out_dir/rehearsal.json and then ends the launch. `./apes rehearse` runs this, in an out_dir it empties first:
       by hand, give an out_dir without a places.db (its stored mission would be over already, nothing explored). -->
  <arg name="scene" default="lab"/>
  <arg name="base_points" default="[0, 1]"/>
  <arg name="out_dir" default="$(env PWD)/out/rehearsal"/>
  <arg name="head" default="simavr" doc="simavr | ideal"/>
  <arg name="camera_width" default="0"/>
  <arg name="camera_rate" default="0.0"/>
  <arg name="record_image_rate_hz" default="5.0"/>
  <arg name="max_movements" default="0"/>
  <arg name="record" default="false"/>
  <arg name="rviz" default="false"/>
  <arg name="settle_s" default="5.0" doc="after the last merge, how long the operator watches before it ends"/>

  <include file="$(find spm)/launch/explore_place.launch">
    <arg name="sim" value="true"/>
    <arg name="scene" value="$(arg scene)"/>
    <arg name="sim_base_point" value="$(eval eval(arg('base_points'))[0])"/>
    <arg name="head" value="$(arg head)"/>
    <arg name="camera_width" value="$(arg camera_width)"/>
    <arg name="camera_rate" value="$(arg camera_rate)"/>
    <arg name="record_image_rate_hz" value="$(arg record_image_rate_hz)"/>
    <arg name="max_movements" value="$(arg max_movements)"/>
    <arg name="base_points" value="$(arg base_points)"/>
    <arg name="place" value="rehearsal"/>
    <arg name="database" value="$(arg out_dir)/places.db"/>
    <arg name="prompt" value="topic"/>
    <arg name="record" value="$(arg record)"/>
    <arg name="rviz" value="$(arg rviz)"/>
    <arg name="bag" value="$(arg out_dir)/mission.bag"/>
  </include>
  <node pkg="apes_eval" type="rehearsal_operator" name="rehearsal_operator" required="true" output="screen">
    <rosparam param="base_points" subst_value="true">$(arg base_points)</rosparam>
    <param name="summary" value="$(arg out_dir)/rehearsal.json"/>
    <param name="settle_s" value="$(arg settle_s)"/>
  </node>
</launch>
