"""apes_eval: the evaluation harness. It stands above perception and the simulated robot and imports both:
ground truth flows from apes_sim into here, never into perception.

- discovery: discovery scored against ground truth (Table 2.1) on scenes, stability on real video;
- discovery_bench: discovery frame rate on rendered frames against segmentation alone;
- exploration: the closed-loop exploration of a base point (the robot's gaze loop on the simulated head and camera),
  scored against the shortest path and raster / random baselines (Fig. 2.6);
- stitching, mission_report: panoramas and the outputs of a mission on the simulated robot.
"""
