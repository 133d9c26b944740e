<launch>
  <!-- rviz with the one shipped configuration (rviz/apes.rviz): fixed frame `place` (the place model's, which the
       spm node puts on tf at the base's estimated pose), the robot, the camera, discovery's candidates, the APF,
       the exploration's markers, the place model, the current base point's scene model and the last merge's
       matches. Included with rviz:=true by spm explore_place.launch, apes_eval demo.launch and replay.launch. -->
  <node pkg="rviz" type="rviz" name="rviz" args="-d $(find apes_head)/rviz/apes.rviz"/>
</launch>
