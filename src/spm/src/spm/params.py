"""Parameters of the semantic scene and place models (thesis ch. 3; docs/design.md, "Parameters" and gaps 4-5)."""

from __future__ import annotations

from dataclasses import dataclass, replace


@dataclass(frozen=True)
class SpmParams:
    """The shipped values; SpmParams.thesis() is the thesis's (Table A.2). Angles in degrees as in the thesis;
    code converts to radians at use.

    Where the shipped values differ (label_coherence 2, match_threshold 1.0) and what the thesis lacks
    (match_radius_deg, use_ranges, match_distance_m, upright_join_m, track_range_ratio, min_size_fraction), the
    reasons are in docs/place_models.md, "The values that differ from the thesis", and the measurements in
    docs/results.md (P15, P10, P33, P36).
    """

    edge_radius_deg: float = 15.0  # tau_d: max angular distance of an SSM edge
    max_edges: int = 4  # N_r: max spatial relations per node
    label_coherence: int = 2  # tau_j: consecutive observations a label must persist (thesis 4)
    match_weights: tuple[float, float, float] = (1.0, 0.2, 0.2)  # alpha_1..3 of eq. 3.1
    match_threshold: float = 1.0  # tau_m (ch. 3): max SSM-SPM matching cost (thesis 2)
    match_radius_deg: float = 25.0  # registered SSM and SPM nodes farther apart on the sphere are not one object
    use_ranges: bool = True  # nodes' ranges: planar registration, distance gates (spm.registration, rule 4)
    match_distance_m: float = 0.6  # with ranges: nodes whose points are farther apart are not one object
    upright_join_m: float = 0.5  # with ranges: nodes of one label closer horizontally are one object (merge)
    track_range_ratio: float = 1.25  # with ranges: a candidate continues no track whose range is this many times
    # its own or more, or a fraction 1 / this or less (spm.scene_model rule 1); 0 switches the gate off
    min_size_fraction: float = 0.5  # with ranges: an SSM node smaller than this fraction of its class's typical
    # view size (the bundle's class_sizes_m) is a fragment and does not enter (spm.scene_model rule 7); 0 off
    literal_label_term: bool = False  # eq. 3.1's third term as printed (docs/design.md, gap 4), not the corrected one
    database: str = "~/.ros/apes/places.db"  # SQLite place database (WAL)

    def __post_init__(self):
        if (
            self.edge_radius_deg <= 0
            or self.max_edges < 1
            or self.label_coherence < 1
            or self.match_threshold <= 0
            or self.match_radius_deg <= 0
            or self.match_distance_m <= 0
            or self.upright_join_m < 0
            or (self.track_range_ratio != 0 and self.track_range_ratio <= 1)
            or not 0 <= self.min_size_fraction < 1
        ):
            raise ValueError(f"invalid SPM parameters: {self}")
        if len(self.match_weights) != 3 or any(w < 0 for w in self.match_weights):
            raise ValueError(f"match_weights must be 3 non-negative numbers, got {self.match_weights}")

    @classmethod
    def thesis(cls) -> SpmParams:
        """The thesis's values (Table A.2 and ch. 3), eq. 3.1's label term as printed; the registration gate
        match_radius_deg has no thesis value and keeps the shipped one; without ranges nothing has a
        size (min_size_fraction 0)."""
        thesis = {"label_coherence": 4, "match_threshold": 2.0, "literal_label_term": True, "use_ranges": False}
        return replace(cls(), **thesis, min_size_fraction=0.0)
