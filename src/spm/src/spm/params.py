"""Parameters of the semantic scene and place models (thesis ch. 3; DESIGN.md parameter table and items 4-5)."""

from __future__ import annotations

from dataclasses import dataclass, replace


@dataclass(frozen=True)
class SpmParams:
    """The shipped values; SpmParams.thesis() is the thesis's (Table A.2). Angles in degrees as in the thesis;
    code converts to radians at use.

    Where the shipped values differ, measured on full simulated missions (./apes eval spm, lab and lounge; the
    office scene checked, never tuned on; README "Semantic place models"):
    - label_coherence 2, not 4. The thesis sets tau_j from "the average number of temporary SSMs in which object
      candidates appear" on its robot (4). The same rule here gives 2: this explorer's fixations are about one image
      apart (coverage cells of 40 deg), so an object is in view of 2-5 fixations, and at 4 almost no object
      becomes coherent (lab: 0 nodes).
    - match_threshold 1.0, not 2.0. With a1 = 1 a threshold of 2 admits pairs whose labels differ, which were wrong
      matches in most cases (lounge match precision 0.60 against 0.83); at 1.0 only same-label pairs, or a
      different-label pair that agrees perfectly in direction and neighbours, can match.
    - match_radius_deg 25 (the inhibition radius epsilon; the thesis has no such gate, its cost has no pan term):
      after registration a pair farther apart on the sphere is not one object. The base moves between base
      points and the registration turns the SSM by one offset only, so near objects keep a parallax of 10-25 deg:
      15 deg left them unmatched, as duplicates (lab 0.115 against 0.077, lounge 0.17 against 0.09), and no
      wrong match came with 25 then (the wrong matches since are same-label neighbours within a few degrees).
    - use_ranges, match_distance_m 0.5 (beyond the thesis, which had no depth): with the depth camera's ranges the
      base points are registered by a planar motion and registered nodes farther apart than match_distance_m are
      not one object (spm.registration). Directions only: lab / lounge match precision 0.765 / 0.913. With ranges
      (same-label rule by a fixed radius then): 0.35 m gave 0.82 (11 matches, lab duplicates 0.04) / 1.0 (16
      matches: correct pairs of large objects refused), 0.5 m 0.80 (15) / 0.952 (21), 0.75 m 0.80 (15) / 0.955
      (22): the median depth of a large object's visible part moves by up to ~0.45 m between base points.
    - track_range_ratio 1.25 (beyond the thesis): with ranges, a view continues no track of its base point whose
      range is 1.25 times its own or more, or 0.8 times or less: two objects in one direction at different depths
      are two tracks (spm.scene_model rule 1, where it is measured).
    """

    edge_radius_deg: float = 15.0  # tau_d: max angular distance of an SSM edge
    max_edges: int = 4  # N_r: max spatial relations per node
    label_coherence: int = 2  # tau_j: consecutive observations a label must persist (thesis 4)
    match_weights: tuple[float, float, float] = (1.0, 0.2, 0.2)  # alpha_1..3 of eq. 3.1
    match_threshold: float = 1.0  # tau_m (ch. 3): max SSM-SPM matching cost (thesis 2)
    match_radius_deg: float = 25.0  # registered SSM and SPM nodes farther apart on the sphere are not one object
    use_ranges: bool = True  # nodes' ranges: planar registration, distance gates (spm.registration, rule 4)
    match_distance_m: float = 0.5  # with ranges: nodes whose points are farther apart are not one object
    track_range_ratio: float = 1.25  # with ranges: a candidate continues no track whose range is this many times
    # its own or more, or a fraction 1 / this or less (spm.scene_model rule 1); 0 switches the gate off
    literal_label_term: bool = False  # eq. 3.1's third term as printed (DESIGN.md item 4) instead of the corrected one
    database: str = "~/.ros/apes/places.db"  # SQLite place database (WAL)

    def __post_init__(self):
        if (
            self.edge_radius_deg <= 0
            or self.max_edges < 1
            or self.label_coherence < 1
            or self.match_threshold <= 0
            or self.match_radius_deg <= 0
            or self.match_distance_m <= 0
            or (self.track_range_ratio != 0 and self.track_range_ratio <= 1)
        ):
            raise ValueError(f"invalid SPM parameters: {self}")
        if len(self.match_weights) != 3 or any(w < 0 for w in self.match_weights):
            raise ValueError(f"match_weights must be 3 non-negative numbers, got {self.match_weights}")

    @classmethod
    def thesis(cls) -> SpmParams:
        """The thesis's values (Table A.2 and ch. 3), eq. 3.1's label term as printed; the registration gate
        match_radius_deg has no thesis value and keeps the shipped one."""
        return replace(cls(), label_coherence=4, match_threshold=2.0, literal_label_term=True, use_ranges=False)
