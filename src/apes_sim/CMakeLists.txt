cmake_minimum_required(VERSION 3.0.2)
project(apes_sim)

find_package(catkin REQUIRED COMPONENTS geometry_msgs rospy sensor_msgs std_msgs message_generation)

catkin_python_setup()

add_message_files(DIRECTORY msg)
add_service_files(DIRECTORY srv)
generate_messages(DEPENDENCIES geometry_msgs sensor_msgs std_msgs)

catkin_package(CATKIN_DEPENDS geometry_msgs rospy sensor_msgs std_msgs message_runtime)

file(GLOB NODES LIST_DIRECTORIES false ${CMAKE_CURRENT_SOURCE_DIR}/nodes/*)  # not a __pycache__ folder
if(NODES)
  catkin_install_python(PROGRAMS ${NODES} DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
endif()
# scripts/: launch-time helpers, no nodes (scene_description prints the simulated robot's URDF)
catkin_install_python(PROGRAMS scripts/scene_description DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
install(DIRECTORY launch config DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})

if(CATKIN_ENABLE_TESTING)
  find_package(rostest REQUIRED)
  file(GLOB ROSTESTS ${CMAKE_CURRENT_SOURCE_DIR}/test/*.test)
  foreach(ROSTEST ${ROSTESTS})
    add_rostest(${ROSTEST})
  endforeach()
endif()
