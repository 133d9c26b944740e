<launch>
  <!-- The spm node: recognition/labelled_candidates and exploration/done in; spm/graph, spm/ssm, spm/markers out.
       Services in the node's namespace (not private): spm/list_places, spm/load_place, spm/save_place,
       spm/reset_place, spm/export_place (default path: $ROS_HOME/apes/exports/PLACE.FORMAT), spm/where_is.
       Topics are remappable with the args below. -->
  <arg name="place" default="default" doc="the place merged into at start-up"/>
  <arg name="database" default="~/.ros/apes/places.db" doc="SQLite place database (~ is expanded)"/>
  <arg name="bundle" default="" doc="the recogniser's model bundle (its class sizes); empty = the shipped default"/>
  <arg name="labelled_candidates" default="recognition/labelled_candidates"/>
  <arg name="done" default="exploration/done"/>
  <node pkg="spm" type="spm_node" name="spm" respawn="true" output="screen">
    <rosparam command="load" file="$(find spm)/config/spm.yaml"/>
    <param name="place" value="$(arg place)"/>
    <param name="database" value="$(arg database)"/>
    <param name="bundle" value="$(arg bundle)"/>
    <remap from="recognition/labelled_candidates" to="$(arg labelled_candidates)"/>
    <remap from="exploration/done" to="$(arg done)"/>
  </node>
</launch>
