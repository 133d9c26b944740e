cmake_minimum_required(VERSION 3.0.2)
project(apes_head)

find_package(catkin REQUIRED COMPONENTS actionlib actionlib_msgs diagnostic_msgs rospy sensor_msgs std_msgs message_generation)

catkin_python_setup()

add_action_files(DIRECTORY action)
generate_messages(DEPENDENCIES actionlib_msgs sensor_msgs std_msgs)

catkin_package(CATKIN_DEPENDS actionlib actionlib_msgs diagnostic_msgs rospy sensor_msgs std_msgs message_runtime)

file(GLOB NODES LIST_DIRECTORIES false ${CMAKE_CURRENT_SOURCE_DIR}/nodes/*)  # not a __pycache__ folder
if(NODES)
  catkin_install_python(PROGRAMS ${NODES} DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
endif()
install(DIRECTORY launch config rviz DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})

if(CATKIN_ENABLE_TESTING)
  find_package(rostest REQUIRED)
  file(GLOB ROSTESTS ${CMAKE_CURRENT_SOURCE_DIR}/test/*.test)
  foreach(ROSTEST ${ROSTESTS})
    add_rostest(${ROSTEST})
  endforeach()
endif()
