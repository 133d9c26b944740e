"""Visual scene exploration (thesis ch. 2.2): the APF, inhibition of return, the per-base-point explorer,
scanpath measures and baseline strategies. Plain Python, no ROS."""

from attentive_robot.exploration.apf import (
    AscentResult,
    Candidates,
    PotentialField,
    candidate_weights,
    inhibited_mask,
)
from attentive_robot.exploration.baselines import (
    movements_until,
    objects_found,
    random_saccades,
    raster_grid,
    raster_scan,
)
from attentive_robot.exploration.explorer import CoverageGrid, Explorer, ExplorerParams, Fixation
from attentive_robot.exploration.scanpath import (
    distance_matrix,
    path_length,
    path_ratio,
    shortest_open_path,
)

__all__ = [
    "AscentResult",
    "Candidates",
    "CoverageGrid",
    "Explorer",
    "ExplorerParams",
    "Fixation",
    "PotentialField",
    "candidate_weights",
    "distance_matrix",
    "inhibited_mask",
    "movements_until",
    "objects_found",
    "path_length",
    "path_ratio",
    "random_saccades",
    "raster_grid",
    "raster_scan",
    "shortest_open_path",
]
