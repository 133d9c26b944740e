<launch>
  <!-- The APES robot explores a place: over each base point, explore, label, build the SSM, merge it into the
       place's SPM, store it, then the operator moves the robot to the next base point (Enter on this terminal, or
       `rostopic pub -1 /mission/next std_msgs/UInt32 <b>` from anywhere on the ROS network, or a navigation
       stack's message). The head on the Arduino's serial port; any camera driver's topics by remapping (the thesis
       used openni2_launch: camera/rgb/image_raw and camera/rgb/camera_info); recognition on another ROS host with
       recognition_machine:=NAME (declare <machine name="NAME" address="..." env-loader="..."/> in a launch file
       that includes this one).
       roslaunch spm explore_place.launch place:=lab base_points:=[0,1,2] port:=/dev/serial/by-id/... -->
  <arg name="place" default="default" doc="the place: its stored SPM is continued, a new name starts empty"/>
  <arg name="base_points" default="[0, 1]" doc="the base points, in the order the robot visits them"/>
  <arg name="database" default="~/.ros/apes/places.db"/>
  <arg name="port" default="/dev/ttyACM0" doc="serial port of the head's Arduino (prefer /dev/serial/by-id/...)"/>
  <arg name="sim" default="false"
       doc="true: rehearse this launch file on the simulated robot (scene:=): the simulated camera on the Xtion's
            topics, the head's firmware in simavr, the base moved to each base point mission/next names"/>
  <arg name="scene" default="lab" doc="with sim: bundled scene name or scene file"/>
  <arg name="sim_base_point" default="0" doc="with sim: the base point the simulated robot stands at at launch"/>
  <arg name="camera_width" default="0" doc="with sim: image width (same optics); 0 = the scene's"/>
  <arg name="camera_rate" default="0.0" doc="with sim: camera rate in Hz; 0 = the scene's"/>
  <arg name="max_movements" default="0" doc="fixations per base point; 0 = the exploration's configured value"/>
  <arg name="rviz" default="false" doc="true: rviz with the shipped configuration (apes_head rviz.launch)"/>
  <arg name="head" default="$(eval 'simavr' if arg('sim') else 'serial')" doc="serial | simavr | ideal"/>
  <arg name="camera" default="none"
       doc="none: the camera driver runs on its own (any driver, by remapping image/camera_info/depth); openni2: the
            Asus Xtion through openni2_launch (built from source: README), depth registered in the camera"/>
  <arg name="image" default="camera/rgb/image_raw" doc="the camera driver's colour image"/>
  <arg name="camera_info" default="camera/rgb/camera_info" doc="its camera_info"/>
  <arg name="depth" default="camera/depth_registered/image_raw" doc="the depth image registered to it (ranges)"/>
  <arg name="bundle" default="" doc="recognition model bundle; empty = the shipped default"/>
  <arg name="recognition_machine" default="" doc="a declared machine to run the recogniser on; empty = here"/>
  <arg name="prompt" default="console" doc="console | topic (mission/next only)"/>
  <arg name="record" default="false" doc="true: record the mission to bag (rosbag, lz4)"/>
  <arg name="learning" default="false" doc="true: the learner turns unknown candidates into new classes (~/.ros/apes/unknown, ~/.ros/apes/learning)"/>
  <arg name="record_depth" default="true"
       doc="with record: the depth image too (./apes eval discovery --bag then cuts at range jumps as the node did)"/>
  <arg name="bag" default="$(env HOME)/apes_$(arg place).bag" doc="the bag record:=true writes"/>
  <arg name="record_image_rate_hz" default="5.0"
       doc="with record: the camera's images at most this often (0: every frame; the Xtion's 30 Hz is ~1 GB/min)"/>

  <include file="$(find apes_head)/launch/head.launch">
    <arg name="head" value="$(arg head)"/>
    <arg name="port" value="$(arg port)"/>
  </include>
  <!-- openni2_launch's own image pipeline (rgbd_launch's rectification, point clouds) is left out: discovery reads
       the raw colour image and the depth image the Xtion registers itself -->
  <include if="$(eval arg('camera') == 'openni2')" file="$(find openni2_launch)/launch/openni2.launch">
    <arg name="depth_registration" value="true"/>
    <arg name="rgb_processing" value="false"/>
    <arg name="ir_processing" value="false"/>
    <arg name="depth_processing" value="false"/>
    <arg name="depth_registered_processing" value="false"/>
    <arg name="disparity_processing" value="false"/>
    <arg name="disparity_registered_processing" value="false"/>
  </include>
  <!-- the rehearsal: the simulated robot stands in for the Xtion and the base (nothing of it without sim:=true) -->
  <include if="$(arg sim)" file="$(find apes_sim)/launch/robot_standin.launch">
    <arg name="scene" value="$(arg scene)"/>
    <arg name="base_point" value="$(arg sim_base_point)"/>
    <arg name="camera_width" value="$(arg camera_width)"/>
    <arg name="camera_rate" value="$(arg camera_rate)"/>
  </include>
  <include file="$(find attentive_robot)/launch/discovery.launch">
    <arg name="image" value="$(arg image)"/>
    <arg name="camera_info" value="$(arg camera_info)"/>
    <arg name="depth" value="$(arg depth)"/>
  </include>
  <include file="$(find attentive_robot)/launch/exploration.launch">
    <arg name="image" value="$(arg image)"/>
    <arg name="camera_info" value="$(arg camera_info)"/>
  </include>
  <param if="$(eval arg('max_movements') != 0)" name="exploration/max_movements" value="$(arg max_movements)"/>
  <include file="$(find object_recognition)/launch/recognition.launch">
    <arg name="bundle" value="$(arg bundle)"/>
    <arg name="machine" value="$(arg recognition_machine)"/>
  </include>
  <include if="$(arg learning)" file="$(find object_recognition)/launch/clustering.launch">
    <arg name="bundle" value="$(arg bundle)"/>
  </include>
  <include file="$(find spm)/launch/spm.launch">
    <arg name="bundle" value="$(arg bundle)"/>
    <arg name="place" value="$(arg place)"/>
    <arg name="database" value="$(arg database)"/>
  </include>
  <!-- The recording: spm/config/recorded_topics.yaml's topics (the camera's as remapped here), with
       apes/mission_info; ./apes eval and replay.launch read it. -->
  <node if="$(arg record)" pkg="spm" type="record_mission" name="record" output="log">
    <param name="bag" value="$(arg bag)"/>
    <param name="depth" value="$(arg record_depth)"/>
    <param name="image_rate_hz" value="$(arg record_image_rate_hz)"/>
    <remap from="camera/rgb/image_raw" to="$(arg image)"/>
    <remap from="camera/rgb/camera_info" to="$(arg camera_info)"/>
    <remap from="camera/depth_registered/image_raw" to="$(arg depth)"/>
  </node>
  <include if="$(arg rviz)" file="$(find apes_head)/launch/rviz.launch"/>
  <node pkg="spm" type="place_mission" name="place_mission" respawn="true" output="screen">
    <rosparam command="load" file="$(find spm)/config/place_mission.yaml"/>
    <rosparam param="base_points" subst_value="true">$(arg base_points)</rosparam>
    <param name="prompt" value="$(arg prompt)"/>
    <param name="place" value="$(arg place)"/>
    <param name="database" value="$(arg database)"/>
  </node>
</launch>
