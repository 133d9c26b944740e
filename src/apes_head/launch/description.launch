<launch>
  <!-- The APES robot description on /robot_description, TF from /joint_states through robot_state_publisher. -->
  <arg name="urdf" default="$(find apes_head)/urdf/apes.urdf"/>
  <arg name="publish_default_joint_states" default="false"
       doc="publish zero head joint states (no head node running)"/>
  <param name="robot_description" textfile="$(arg urdf)"/>
  <node pkg="robot_state_publisher" type="robot_state_publisher" name="robot_state_publisher" respawn="true">
    <param name="publish_frequency" value="50.0"/>
  </node>
  <node if="$(arg publish_default_joint_states)" pkg="rostopic" type="rostopic" name="head_zero_joint_states"
        args="pub -r 10 /joint_states sensor_msgs/JointState
              '{name: [head_pan_joint, head_tilt_joint], position: [0.0, 0.0]}'"/>
</launch>
