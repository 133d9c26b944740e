<?xml version="1.0"?>
<package format="3">
  <name>spm</name>
  <version>0.1.0</version>
  <description>Semantic scene and place models: temporary SSM -> SSM -> SPM, place database, markers, reports.</description>
  <maintainer email="developers@apes.invalid">APES developers</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>catkin</buildtool_depend>
  <build_depend>message_generation</build_depend>
  <depend>apes_common</depend>
  <depend>rospy</depend>
  <depend>std_msgs</depend>
  <depend>visualization_msgs</depend>
  <depend>geometry_msgs</depend>
  <exec_depend>tf2_ros</exec_depend>
  <depend>diagnostic_msgs</depend>
  <exec_depend>message_runtime</exec_depend>
  <exec_depend>object_recognition</exec_depend>
  <exec_depend>attentive_robot</exec_depend>
  <exec_depend>apes_head</exec_depend>
  <exec_depend>rosbag</exec_depend>
  <exec_depend>roslib</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-networkx</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <test_depend>rostest</test_depend>
  <test_depend>python3-pytest</test_depend>
</package>
