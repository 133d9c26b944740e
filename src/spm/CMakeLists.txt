cmake_minimum_required(VERSION 3.0.2)
project(spm)

find_package(catkin REQUIRED COMPONENTS rospy std_msgs geometry_msgs visualization_msgs message_generation)

catkin_python_setup()

add_message_files(DIRECTORY msg)
add_service_files(DIRECTORY srv)
generate_messages(DEPENDENCIES std_msgs geometry_msgs)

catkin_package(CATKIN_DEPENDS rospy std_msgs geometry_msgs visualization_msgs diagnostic_msgs message_runtime)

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
