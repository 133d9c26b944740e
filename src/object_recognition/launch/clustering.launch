<launch>
  <!-- The learner (thesis ch. 4, "clustering"): recognition/labelled_candidates and exploration/fixation in; the
       unknown candidates clustered on disk, a complete cluster learned as a new class and swapped into the
       recogniser through its load_bundle service; learning/events and learning/renamed out; service
       learner/rename names a learned class. -->
  <arg name="bundle" default="" doc="the bundle the recogniser starts with; empty = the shipped default"/>
  <arg name="store" default="~/.ros/apes/unknown" doc="the store of unknown candidates"/>
  <arg name="learning" default="~/.ros/apes/learning" doc="learned bundles and the ledger"/>
  <arg name="fixations" default="exploration/fixation"/>
  <arg name="labelled_candidates" default="recognition/labelled_candidates"/>
  <node pkg="object_recognition" type="learner" name="learner" respawn="true" output="screen">
    <rosparam command="load" file="$(find object_recognition)/config/learning.yaml"/>
    <param name="bundle" value="$(arg bundle)"/>
    <param name="store" value="$(arg store)"/>
    <param name="learning" value="$(arg learning)"/>
    <remap from="exploration/fixation" to="$(arg fixations)"/>
    <remap from="recognition/labelled_candidates" to="$(arg labelled_candidates)"/>
  </node>
</launch>
