<launch>
  <!-- An example: the recogniser on a second computer (a desktop with a GPU, say), started from the robot.
       roslaunch object_recognition second_host_example.launch address:=192.168.1.20 [user:=apes]

       What it takes (the recogniser needs nothing else of the robot: fixations and labels travel as ROS topics,
       recognize_image as a service; each fixation's image goes over the network: tools/measure_recognition_link.py gives its size and delay):
       * The same APES checkout, built (make setup), at the same absolute path on both computers: roslaunch runs
         env_loader (tools/env-loader.sh) on the second host by that path, and it sources that host's tools/env.sh.
       * roslaunch reaches the second host over ssh (python3-paramiko on the robot) with a key, no password: on the
         robot, `ssh-copy-id USER@ADDRESS`, then `ssh USER@ADDRESS true` once so that the host key is in
         ~/.ssh/known_hosts (roslaunch refuses an unknown host unless ROSLAUNCH_SSH_UNKNOWN=1).
       * On the robot, before `source tools/env.sh`: ROS_IP=<the robot's address that the second host reaches> (or
         ROS_HOSTNAME=<a name that resolves to it there>) and ROS_MASTER_URI=http://<that address>:11311. roslaunch
         hands this ROS_MASTER_URI to the second host, so it must not say localhost.
       * On the second host, ROS_IP / ROS_HOSTNAME: tools/env-loader.sh keeps what the ssh session has set (exports
         at the top of ~/.bashrc, above its non-interactive return) and otherwise takes the address the robot's ssh
         connection came in at. tools/env.sh alone would set ROS_HOSTNAME=localhost, which the robot cannot reach.
       * Both hosts resolve each other's ROS_HOSTNAME if names are used (ROS_IP avoids that), and no firewall
         between them: ROS uses random ports for each node's XML-RPC and TCPROS servers.
       The whole mission with the recogniser there: in a copy of this file, include spm/launch/explore_place.launch
       with recognition_machine:=recognizer_host instead of recognition.launch. -->
  <arg name="address" doc="the second host's address (IP or name) as the robot reaches it"/>
  <arg name="user" default="" doc="the ssh user there; empty = the robot's user (or ~/.ssh/config)"/>
  <arg name="env_loader" default="$(find object_recognition)/../../tools/env-loader.sh"
       doc="the env-loader's path on the second host (the same checkout path: the robot's own path)"/>
  <arg name="timeout" default="20.0" doc="seconds roslaunch waits for the second host's roslaunch to answer"/>
  <arg name="bundle" default="" doc="model bundle folder on the second host; empty = the shipped default"/>
  <arg name="fixations" default="exploration/fixation"/>

  <machine name="recognizer_host" address="$(arg address)" env-loader="$(arg env_loader)" user="$(arg user)"
           timeout="$(arg timeout)"/>
  <include file="$(find object_recognition)/launch/recognition.launch">
    <arg name="machine" value="recognizer_host"/>
    <arg name="bundle" value="$(arg bundle)"/>
    <arg name="fixations" value="$(arg fixations)"/>
  </include>
</launch>
