"""A scene with any one field of a bundled scene replaced by a value of any kind (hypothesis) loads, or is one
SceneError line: never another exception (the bad-input corpus of scene files)."""

import yaml
from hypothesis import HealthCheck, given, settings

from apes_common.fuzzing import mutations
from apes_sim.scene import SCENES_DIR, SceneError, parse_scene

BASE = yaml.safe_load((SCENES_DIR / "lab.yaml").read_text())


@settings(max_examples=300, deadline=None, suppress_health_check=list(HealthCheck))
@given(data=mutations(BASE))
def test_any_field_of_any_kind_loads_or_is_one_error_line(data):
    try:
        parse_scene(data, "fuzzed.yaml", SCENES_DIR)
    except SceneError as err:
        assert "\n" not in str(err) and str(err).startswith("fuzzed.yaml")
