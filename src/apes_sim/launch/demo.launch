<launch>
  <!-- The whole mission on the simulated robot: `roslaunch apes_sim demo.launch scene:=S`. The mission itself
       (sim, head, discovery, exploration, recognition, the place model, demo_mission writing the report) is the
       evaluation harness's apes_eval/launch/demo.launch, included here as it is: the harness stands above the
       simulator, so this is a run-time include, not a package dependency. -->
  <arg name="scene" default="lab" doc="a bundled scene's name or a scene YAML file"/>
  <arg name="head" default="simavr" doc="simavr (the head firmware in simavr) | ideal"/>
  <arg name="out_dir" default="$(env PWD)/out/demo" doc="report.html, the place database and the bag go here"/>
  <arg name="base_points" default="[]" doc="base points to explore, in order; [] = every base point of the scene"/>
  <arg name="gui" default="false" doc="true: rviz with the shipped config"/>
  <arg name="record" default="true" doc="true: record the mission to out_dir/mission.bag"/>
  <arg name="database" default="$(arg out_dir)/places.db"/>
  <arg name="hold_s" default="0.0" doc="once the outputs are written, keep everything (rviz too) up this long"/>

  <include file="$(find apes_eval)/launch/demo.launch">
    <arg name="scene" value="$(arg scene)"/>
    <arg name="head" value="$(arg head)"/>
    <arg name="out_dir" value="$(arg out_dir)"/>
    <arg name="base_points" value="$(arg base_points)"/>
    <arg name="gui" value="$(arg gui)"/>
    <arg name="record" value="$(arg record)"/>
    <arg name="database" value="$(arg database)"/>
    <arg name="hold_s" value="$(arg hold_s)"/>
  </include>
</launch>
