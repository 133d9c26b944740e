<launch>
  <!-- The pan-tilt firmware link. sim:=true runs the real firmware in simavr and connects to its pty through a stable
       link under ROS_HOME; sim:=false opens the robot's Arduino on `port`. -->
  <arg name="sim" default="false"/>
  <arg name="port" default="/dev/ttyACM0" doc="the Arduino's port (prefer /dev/serial/by-id/...)"/>
  <arg name="rtf" default="1.0" doc="simavr real-time factor"/>
  <arg name="sim_link" default="$(optenv ROS_HOME ~/.ros)/apes_head_tty"/>

  <node if="$(arg sim)" pkg="apes_arduino" type="simavr_head" name="simavr_head" respawn="true" respawn_delay="0.2"
        output="screen">
    <rosparam command="load" file="$(find apes_arduino)/config/simavr_head.yaml"/>
    <param name="rtf" value="$(arg rtf)"/>
    <param name="link" value="$(arg sim_link)"/>
  </node>

  <node pkg="apes_arduino" type="arduino_bridge" name="arduino_bridge" respawn="true" output="screen">
    <rosparam command="load" file="$(find apes_arduino)/config/arduino.yaml"/>
    <param name="port" value="$(arg sim_link)" if="$(arg sim)"/>
    <param name="port" value="$(arg port)" unless="$(arg sim)"/>
  </node>
</launch>
