<launch>
  <!-- Replay a recorded mission (./apes demo's OUT/mission.bag, demo.launch record:=true) through the downstream
       nodes, in simulated time: the bag plays the fixations and the exploration's state and done (and the camera,
       the head and the ground truth, for rviz and the harness); recognition labels the fixations again and the
       place model merges them into its own database. What the mission's recogniser and spm node published is left
       out of the play, so the replayed nodes' outputs are the only ones on those topics.
       roslaunch apes_eval replay.launch bag:=out/demo/mission.bag [out_dir:=out/replay] [bundle:=DIR] [rate:=1]
       A replay with another bundle or other spm parameters is how a recorded experiment is re-evaluated. -->
  <arg name="bag" doc="the recorded mission"/>
  <arg name="out_dir" default="$(env PWD)/out/replay"/>
  <arg name="database" default="$(arg out_dir)/places.db"/>
  <arg name="place" default="replay" doc="the place the replayed mission builds"/>
  <arg name="bundle" default="" doc="recognition model bundle; empty = the shipped default"/>
  <arg name="rate" default="1.0" doc="playback speed"/>
  <arg name="delay" default="0.5" doc="seconds after each advertise of the player, for subscribers to connect"/>
  <arg name="rviz" default="false" doc="true: rviz with the shipped configuration, on the replayed mission"/>
  <param name="use_sim_time" value="true"/>
  <include if="$(arg rviz)" file="$(find apes_head)/launch/rviz.launch"/>

  <node pkg="rosbag" type="play" name="play" output="log"
        args="--clock --pause --delay $(arg delay) --rate $(arg rate) $(arg bag) --topics /exploration/fixation /exploration/state
              /exploration/done /camera/rgb/image_raw /camera/rgb/camera_info /joint_states /discovery/candidates
              /ground_truth/objects /ground_truth/instances /apes/mission_info"/>
  <!-- The bag starts paused: replay_start un-pauses it once the recogniser has loaded its model and the place
       model serves, however long that takes on this machine (a fixation played before would be lost). -->
  <node pkg="apes_eval" type="replay_start" name="replay_start" output="screen">
    <rosparam command="load" file="$(find apes_eval)/config/replay_start.yaml"/>
  </node>
  <include file="$(find object_recognition)/launch/recognition.launch">
    <arg name="bundle" value="$(arg bundle)"/>
  </include>
  <include file="$(find spm)/launch/spm.launch">
    <arg name="bundle" value="$(arg bundle)"/>
    <arg name="database" value="$(arg database)"/>
    <arg name="place" value="$(arg place)"/>
  </include>
</launch>
