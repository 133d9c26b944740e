<?xml version="1.0"?>
<package format="3">
  <name>object_recognition</name>
  <version>0.1.0</version>
  <description>CNN labelling and features of object candidates, fine-tuning, incremental clustering of unknowns.</description>
  <maintainer email="developers@apes.invalid">APES developers</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>catkin</buildtool_depend>
  <build_depend>message_generation</build_depend>
  <depend>apes_common</depend>
  <depend>attentive_robot</depend>
  <depend>diagnostic_msgs</depend>
  <depend>rospy</depend>
  <depend>sensor_msgs</depend>
  <depend>std_msgs</depend>
  <exec_depend>message_runtime</exec_depend>
  <exec_depend>tf2_ros</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-opencv</exec_depend>
  <test_depend>rostest</test_depend>
  <test_depend>python3-pytest</test_depend>
</package>
