<?xml version="1.0"?>
<package format="3">
  <name>apes_common</name>
  <version>0.1.0</version>
  <description>The vocabulary every APES package shares: viewing-direction geometry and the pinhole camera, strict
    parameter resolution, Image and CameraInfo conversions, joint-state helpers, atomic file writes.
    Depends on no other package of the workspace.</description>
  <maintainer email="developers@apes.invalid">APES developers</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>catkin</buildtool_depend>
  <exec_depend>rospy</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>diagnostic_updater</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <test_depend>python3-pytest</test_depend>
</package>
