cmake_minimum_required(VERSION 3.0.2)
project(apes_common)

# The shared vocabulary of the workspace: a plain Python library, no messages, no nodes.
find_package(catkin REQUIRED)

catkin_python_setup()

catkin_package()
