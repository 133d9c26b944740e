"""Parameters of the semantic scene and place models (thesis ch. 3; DESIGN.md parameter table and items 4-5)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class SpmParams:
    """Thesis defaults. Angles in degrees as in the thesis's Table A.2; code converts to radians at use."""

    edge_radius_deg: float = 15.0  # tau_d: max angular distance of an SSM edge
    max_edges: int = 4  # N_r: max spatial relations per node
    label_coherence: int = 4  # tau_j: consecutive temporary SSMs a label must persist
    match_weights: tuple[float, float, float] = (1.0, 0.2, 0.2)  # alpha_1..3 of eq. 3.1
    match_threshold: float = 2.0  # tau_m (ch. 3): max SSM-SPM matching cost
    literal_label_term: bool = False  # eq. 3.1's third term as printed (DESIGN.md item 4) instead of the corrected one
    database: str = "~/.ros/apes/places.db"  # SQLite place database (WAL)

    def __post_init__(self):
        if self.edge_radius_deg <= 0 or self.max_edges < 1 or self.label_coherence < 1 or self.match_threshold <= 0:
            raise ValueError(f"invalid SPM parameters: {self}")
        if len(self.match_weights) != 3 or any(w < 0 for w in self.match_weights):
            raise ValueError(f"match_weights must be 3 non-negative numbers, got {self.match_weights}")
