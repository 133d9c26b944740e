"""Every package's config YAML holds exactly its library's parameters with the thesis defaults of DESIGN.md."""

from pathlib import Path

import pytest
import yaml

from attentive_robot.params import dataclass_defaults
from object_recognition.params import RecognitionParams
from spm.params import SpmParams

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize(
    "yaml_path,cls",
    [("src/spm/config/spm.yaml", SpmParams), ("src/object_recognition/config/recognition.yaml", RecognitionParams)],
)
def test_yaml_equals_the_dataclass_defaults(yaml_path, cls):
    given = yaml.safe_load((ROOT / yaml_path).read_text())
    assert given == dataclass_defaults(cls)


def test_thesis_values_of_the_design_table():
    spm = SpmParams()
    assert (spm.edge_radius_deg, spm.max_edges, spm.label_coherence) == (15.0, 4, 4)
    assert spm.match_weights == (1.0, 0.2, 0.2) and spm.match_threshold == 2.0
    rec = RecognitionParams()
    assert (rec.cluster_threshold, rec.cluster_min_size, rec.unknown_label) == (10.0, 150, "unknown")
    head = yaml.safe_load((ROOT / "src/apes_head/config/head.yaml").read_text())
    assert head["pan_limits_deg"] == [-90.0, 90.0] and head["tilt_limits_deg"] == [-90.0, 90.0]
    disc = yaml.safe_load((ROOT / "src/attentive_robot/config/discovery.yaml").read_text())
    assert (disc["seg_sigma"], disc["seg_k"], disc["seg_min_size"]) == (0.7, 150.0, 1000)
    assert disc["sig_weights"] == [0.8, 0.7, 0.5, 0.0]
    assert (disc["track_window"], disc["coherence_lifespan"]) == (10, 5)


@pytest.mark.parametrize(
    "cls,bad",
    [
        (SpmParams, {"max_edges": 0}),
        (SpmParams, {"match_weights": (1.0, 2.0)}),
        (RecognitionParams, {"cluster_min_size": 0}),
    ],
)
def test_invalid_values_are_rejected(cls, bad):
    with pytest.raises(ValueError):
        cls(**bad)
