<launch>
  <!-- The pan-tilt head: head:=simavr (the real firmware in simavr, default in simulation), serial (the robot's
       Arduino on `port`), or ideal (a kinematic head, for fast tests). -->
  <arg name="head" default="simavr" doc="simavr | serial | ideal"/>
  <arg name="port" default="/dev/ttyACM0" doc="serial port of the Arduino (prefer /dev/serial/by-id/...)"/>
  <arg name="rtf" default="1.0" doc="simavr real-time factor"/>
  <arg name="description" default="true" doc="also publish the URDF and TF"/>

  <include if="$(arg description)" file="$(find apes_head)/launch/description.launch"/>

  <node pkg="apes_head" type="head_controller" name="head_controller" respawn="true" output="screen">
    <rosparam command="load" file="$(find apes_head)/config/head.yaml"/>
    <param name="backend" value="ideal" if="$(eval head == 'ideal')"/>
    <param name="backend" value="firmware" unless="$(eval head == 'ideal')"/>
  </node>

  <include unless="$(eval head == 'ideal')" file="$(find apes_arduino)/launch/arduino.launch">
    <arg name="sim" value="$(eval head == 'simavr')"/>
    <arg name="port" value="$(arg port)"/>
    <arg name="rtf" value="$(arg rtf)"/>
  </include>
</launch>
