"""Every node's config YAML holds exactly the defaults of the parameter dataclasses it resolves (one source for each
default), and the thesis values of docs/design.md's parameter table are those defaults where the thesis gives one."""

from pathlib import Path

import pytest
import yaml

from apes_arduino.node_params import BridgeParams, SimavrHeadParams
from apes_common.params import dataclass_defaults
from apes_eval.node_params import DemoMissionParams, ReplayStartParams
from apes_head.gaze import GazeParams
from apes_head.node_params import HeadParams
from apes_sim.node_params import SimCameraParams
from attentive_robot.discovery.pipeline import DiscoveryParams
from attentive_robot.exploration.explorer import ExplorerParams
from attentive_robot.exploration.gaze_loop import GazeLoopParams
from attentive_robot.node_params import DiscoveryNodeParams, ExplorationNodeParams
from object_recognition.node_params import LearnerNodeParams, RecognizerNodeParams
from object_recognition.params import RecognitionParams
from spm.mission import MissionParams
from spm.node_params import PlaceMissionParams, SpmNodeParams
from spm.params import SpmParams

ROOT = Path(__file__).resolve().parents[1]

# config file -> the dataclasses its node resolves (apes_common.params.resolve_dataclasses)
CONFIGS = {
    "src/apes_arduino/config/arduino.yaml": (BridgeParams,),
    "src/apes_arduino/config/simavr_head.yaml": (SimavrHeadParams,),
    "src/apes_head/config/head.yaml": (HeadParams, GazeParams),
    "src/attentive_robot/config/discovery.yaml": (DiscoveryParams, DiscoveryNodeParams),
    "src/attentive_robot/config/exploration.yaml": (ExplorerParams, GazeLoopParams, ExplorationNodeParams),
    "src/apes_sim/config/sim.yaml": (SimCameraParams,),
    "src/apes_eval/config/demo_mission.yaml": (DemoMissionParams, MissionParams),
    "src/apes_eval/config/replay_start.yaml": (ReplayStartParams,),
    "src/object_recognition/config/recognition.yaml": (RecognitionParams, RecognizerNodeParams),
    "src/object_recognition/config/learning.yaml": (LearnerNodeParams,),
    "src/spm/config/spm.yaml": (SpmParams, SpmNodeParams),
    "src/spm/config/place_mission.yaml": (PlaceMissionParams, MissionParams),
}


# config files that are data, not a node's parameters -> what reads them
DATA = {"src/spm/config/recorded_topics.yaml": "spm.recording.recorded_topics: the one list of recorded topics"}


def test_every_config_file_is_checked():
    found = sorted(str(p.relative_to(ROOT)) for p in ROOT.glob("src/*/config/*.yaml"))
    assert found == sorted([*CONFIGS, *DATA])


def test_the_recorded_topics_are_read_and_the_depth_image_is_optional():
    from spm.recording import recorded_topics

    every, without = recorded_topics(depth=True), recorded_topics(depth=False)
    assert set(without) < set(every) and "camera/depth_registered/image_raw" in set(every) - set(without)
    assert len(set(every)) == len(every) and "apes/mission_info" in without


@pytest.mark.parametrize("yaml_path", sorted(CONFIGS))
def test_yaml_equals_the_dataclass_defaults(yaml_path):
    given = yaml.safe_load((ROOT / yaml_path).read_text())
    want = {}
    for cls in CONFIGS[yaml_path]:
        want.update(dataclass_defaults(cls))
    # A default of None means "unset" (derived at run time); ROS parameters cannot hold None, so the YAML omits it.
    want = {k: v for k, v in want.items() if v is not None}
    assert given == want


def test_thesis_values_of_the_design_table():
    spm = SpmParams.thesis()
    assert (spm.edge_radius_deg, spm.max_edges, spm.label_coherence) == (15.0, 4, 4)
    assert spm.match_weights == (1.0, 0.2, 0.2) and spm.match_threshold == 2.0 and spm.literal_label_term
    shipped = SpmParams()  # measured deviations, documented in SpmParams
    assert (shipped.label_coherence, shipped.match_threshold, shipped.literal_label_term) == (2, 1.0, False)
    head = GazeParams()
    assert head.pan_limits_deg == (-90.0, 90.0) and head.tilt_limits_deg == (-90.0, 90.0)
    disc = DiscoveryParams()
    assert (disc.seg_sigma, disc.seg_k, disc.seg_min_size) == (0.7, 150.0, 1000)
    assert disc.sig_weights == (0.8, 0.7, 0.5, 0.0)
    assert (disc.track_window, disc.coherence_lifespan) == (10, 5)
    for explorer in (ExplorerParams(), ExplorerParams.thesis()):
        assert (explorer.inhibition_radius_deg, explorer.max_movements) == (25.0, 49)


@pytest.mark.parametrize(
    "cls,bad",
    [
        (SpmParams, {"max_edges": 0}),
        (SpmParams, {"match_weights": (1.0, 2.0)}),
        (RecognitionParams, {"threads": 0}),
        (RecognitionParams, {"runtime": "tensorrt"}),
        (HeadParams, {"backend": "servo"}),
        (GazeLoopParams, {"dwell_s": -1.0}),
        (ExplorationNodeParams, {"image_buffer": 0}),
        (LearnerNodeParams, {"max_below_floor_m": -0.1}),
        (BridgeParams, {"retry_s": 0.0}),
        (DemoMissionParams, {"base_points": (0, -1)}),
        (DemoMissionParams, {"base_points": (0.5,)}),
        (PlaceMissionParams, {"base_points": ()}),
        (MissionParams, {"merge_wait_s": 0.0}),
        (SimCameraParams, {"width": -1}),
    ],
)
def test_invalid_values_are_rejected(cls, bad):
    with pytest.raises(ValueError):
        cls(**bad)
