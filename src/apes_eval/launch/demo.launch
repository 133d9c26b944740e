<launch>
  <!-- The APES mission on the simulated robot: sim + head (firmware in simavr) + discovery + exploration +
       recognition + the place model, driven by demo_mission, which writes the results under out_dir (the place
       database too, unless database:= says otherwise) and then ends the launch. `./apes demo` runs this. -->
  <arg name="scene" default="lab"/>
  <arg name="head" default="simavr" doc="simavr | ideal"/>
  <arg name="out_dir" default="$(env PWD)/out/demo"/>
  <arg name="base_points" default="[]" doc="base points to explore, in order; [] = every base point of the scene"/>
  <arg name="camera_width" default="0" doc="image width; 0 = the scene's (640)"/>
  <arg name="tilt_limits_deg" default="[-60.0, 60.0]" doc="exploration field: the bundled scenes' head limits"/>
  <arg name="max_movements" default="0" doc="movements per base point; 0 = the exploration's configured value"/>
  <arg name="gui" default="false"/>
  <arg name="rviz" default="$(arg gui)" doc="true: rviz with the shipped configuration (gui:=true is the same)"/>
  <arg name="database" default="$(arg out_dir)/places.db" doc="the place database the mission's place model goes to"/>
  <arg name="record" default="false" doc="true: record the mission to out_dir/mission.bag (rosbag, lz4)"/>
  <arg name="learning" default="false" doc="true: the learner turns unknown candidates into new classes (out_dir/unknown, out_dir/learning)"/>
  <arg name="cluster_min_size" default="0" doc="learning: members that make a cluster a class; 0 = learning.yaml's"/>
  <arg name="record_depth" default="true"
       doc="with record: the depth image too, so that ./apes eval discovery --bag cuts at range jumps as the node did"/>
  <arg name="hold_s" default="0.0" doc="once the outputs are written, keep everything (rviz too) up this long"/>
  <arg name="missions" default="1" doc="missions one after the other, each from an emptied place; 0 = until stopped (./apes soak)"/>

  <include file="$(find apes_sim)/launch/sim.launch">
    <arg name="scene" value="$(arg scene)"/>
    <arg name="head" value="$(arg head)"/>
    <arg name="gui" value="$(arg rviz)"/>
    <arg name="camera_width" value="$(arg camera_width)"/>
  </include>
  <include file="$(find attentive_robot)/launch/discovery.launch"/>
  <include file="$(find attentive_robot)/launch/exploration.launch"/>
  <include file="$(find object_recognition)/launch/recognition.launch"/>
  <include if="$(arg learning)" file="$(find object_recognition)/launch/clustering.launch">
    <arg name="store" value="$(arg out_dir)/unknown"/>
    <arg name="learning" value="$(arg out_dir)/learning"/>
  </include>
  <include file="$(find spm)/launch/spm.launch">
    <arg name="database" value="$(arg database)"/>
  </include>
  <rosparam param="exploration/tilt_limits_deg" subst_value="true">$(arg tilt_limits_deg)</rosparam>
  <param if="$(eval arg('max_movements') != 0)" name="exploration/max_movements" value="$(arg max_movements)"/>
  <param if="$(eval arg('cluster_min_size') != 0)" name="learner/cluster_min_size" value="$(arg cluster_min_size)"/>

  <!-- The recording: spm/config/recorded_topics.yaml's topics (ground truth included, for offline evaluation);
       /apes/mission_info comes from demo_mission (the scene, its YAML, parameters, code revision). -->
  <node if="$(arg record)" pkg="spm" type="record_mission" name="record" output="log">
    <param name="bag" value="$(arg out_dir)/mission.bag"/>
    <param name="depth" value="$(arg record_depth)"/>
    <param name="publish_info" value="false"/>
  </node>

  <node pkg="apes_eval" type="demo_mission" name="demo_mission" required="true" output="screen">
    <rosparam command="load" file="$(find apes_eval)/config/demo_mission.yaml"/>
    <param name="out_dir" value="$(arg out_dir)"/>
    <param name="scene" value="$(arg scene)"/>
    <param name="hold_s" value="$(arg hold_s)"/>
    <param name="missions" value="$(arg missions)"/>
    <rosparam param="base_points" subst_value="true">$(arg base_points)</rosparam>
  </node>
</launch>
