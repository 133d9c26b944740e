cmake_minimum_required(VERSION 3.0.2)
project(attentive_robot)

find_package(catkin REQUIRED COMPONENTS actionlib diagnostic_msgs rospy sensor_msgs std_msgs visualization_msgs message_generation)

catkin_python_setup()

# Each file named: a new one changes this file, so an existing build space configures again and generates it.
add_message_files(FILES
  ExplorationCommand.msg
  ExplorationState.msg
  Fixation.msg
  LookTargets.msg
  ObjectCandidate.msg
  ObjectCandidateArray.msg
)
generate_messages(DEPENDENCIES sensor_msgs std_msgs)

catkin_package(CATKIN_DEPENDS actionlib diagnostic_msgs rospy sensor_msgs std_msgs visualization_msgs message_runtime)

file(GLOB NODES LIST_DIRECTORIES false ${CMAKE_CURRENT_SOURCE_DIR}/nodes/*)  # not a __pycache__ folder
if(NODES)
  catkin_install_python(PROGRAMS ${NODES} DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
endif()
install(DIRECTORY launch config DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})

if(CATKIN_ENABLE_TESTING)
  find_package(rostest REQUIRED)
  file(GLOB ROSTESTS ${CMAKE_CURRENT_SOURCE_DIR}/test/*.test)
  foreach(ROSTEST ${ROSTESTS})
    add_rostest(${ROSTEST})
  endforeach()
endif()
