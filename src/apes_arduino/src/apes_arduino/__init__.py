"""APES pan-tilt head: serial protocol codec, simavr harness helper, benchmark.

Pure Python (no rospy), so it can be used from ROS nodes and plain tests alike.
"""
