<?xml version="1.0"?>
<package format="3">
  <name>apes_eval</name>
  <version>0.1.0</version>
  <description>The APES evaluation harness: perception and the simulated robot measured against ground truth
    (discovery, exploration), benchmarks that need a scene, panoramas, and the demo mission on the simulated robot.
    It stands above every other package and may import each of them; none of them imports it.</description>
  <maintainer email="developers@apes.invalid">APES developers</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>catkin</buildtool_depend>
  <depend>rospy</depend>
  <depend>apes_common</depend>
  <depend>apes_arduino</depend>
  <depend>apes_head</depend>
  <depend>attentive_robot</depend>
  <depend>object_recognition</depend>
  <depend>spm</depend>
  <depend>apes_sim</depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-opencv</exec_depend>
  <test_depend>rostest</test_depend>
  <test_depend>python3-pytest</test_depend>
</package>
