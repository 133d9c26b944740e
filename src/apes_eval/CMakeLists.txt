cmake_minimum_required(VERSION 3.0.2)
project(apes_eval)

# The evaluation harness: evaluations against simulator ground truth, benchmarks that need a scene, the demo mission.
find_package(catkin REQUIRED COMPONENTS rospy)

catkin_python_setup()

catkin_package(CATKIN_DEPENDS rospy)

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
