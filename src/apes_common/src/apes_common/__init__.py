"""apes_common: the vocabulary every APES package shares (plain Python, no rospy).

- geometry: viewing directions (pan, tilt) on the sphere, the pinhole camera, head-angle history;
- params: strict parameter resolution (unknown keys and wrong kinds are one-line errors), dataclasses as defaults;
- image_conversion: sensor_msgs/Image <-> numpy without cv_bridge;
- ros_msgs: Image, CameraInfo and JointState helpers (message classes only);
- files: atomic file writes (nothing half-written under a final name).
"""
