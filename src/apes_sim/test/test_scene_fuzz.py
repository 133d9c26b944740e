"""A scene with any one field of a bundled scene replaced by a value of any kind (hypothesis) loads, or is one
SceneError line: never another exception (the bad-input corpus of scene files)."""

import copy

import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from apes_sim.scene import SCENES_DIR, SceneError, parse_scene

BASE = yaml.safe_load((SCENES_DIR / "lab.yaml").read_text())
LEAVES = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(10**6), 10**6),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=8),
)
VALUES = st.recursive(
    LEAVES,
    lambda c: st.one_of(st.lists(c, max_size=4), st.dictionaries(st.text(max_size=6), c, max_size=3)),
    max_leaves=8,
)


def paths(d, prefix=()):
    items = d.items() if isinstance(d, dict) else enumerate(d) if isinstance(d, list) else ()
    for k, v in items:
        yield (*prefix, k)
        yield from paths(v, (*prefix, k))


@settings(max_examples=300, deadline=None, suppress_health_check=list(HealthCheck))
@given(path=st.sampled_from(list(paths(BASE))), value=VALUES)
def test_any_field_of_any_kind_loads_or_is_one_error_line(path, value):
    data = copy.deepcopy(BASE)
    node = data
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    try:
        parse_scene(data, "fuzzed.yaml", SCENES_DIR)
    except SceneError as err:
        assert "\n" not in str(err) and str(err).startswith("fuzzed.yaml")
