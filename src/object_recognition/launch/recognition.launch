<launch>
  <!-- The recogniser: exploration/fixation in, recognition/labelled_candidates out (topics remappable). Runs on
       another ROS host with machine:=NAME (declare the <machine> in the including launch file:
       second_host_example.launch shows how, with tools/env-loader.sh). -->
  <arg name="bundle" default="" doc="model bundle folder; empty = the shipped default"/>
  <arg name="fixations" default="exploration/fixation"/>
  <arg name="machine" default="" doc="name of a machine tag (declared by the including launch file) to run on; empty = this host"/>
  <node pkg="object_recognition" type="recognizer" name="recognizer" respawn="true" output="screen"
        machine="$(arg machine)">
    <rosparam command="load" file="$(find object_recognition)/config/recognition.yaml"/>
    <param name="bundle" value="$(arg bundle)"/>
    <remap from="exploration/fixation" to="$(arg fixations)"/>
  </node>
</launch>
