"""The fault-injection run's schedule and its record comparison (apes_eval.faults), by hand on real databases."""

from collections import Counter

import numpy as np
import pytest

from apes_eval.faults import KINDS, NODES, STALLS, compare, schedule
from spm.database import PlaceDatabase
from spm.graph import SceneGraph


def graph(n):
    d = np.column_stack([np.linspace(-1, 1, n), np.zeros(n)])
    labels = [f"l{k}" for k in range(n)]
    return SceneGraph(d, labels, [1] * n, [Counter({x: 1}) for x in labels], [0.9] * n, None, set())


def test_the_schedule_holds_every_live_kind_and_node_once_seeded_and_spaced():
    faults = schedule(3, (25.0, 300.0))
    assert faults == schedule(3, (25.0, 300.0)) and faults != schedule(4, (25.0, 300.0))
    kinds = Counter(f.kind for f in faults)
    assert kinds["node_killed"] == 2 * len(NODES)  # every node once in each of the two rounds
    assert Counter(f.target for f in faults if f.kind == "node_killed") == Counter({n: 2 for n in NODES})
    assert set(kinds) == set(KINDS) - {"corrupt_bag"} and all(kinds[k] == 1 for k in STALLS)
    times = [f.at_s for f in faults]
    assert times == sorted(times) and 25.0 <= times[0] and times[-1] <= 300.0
    assert min(b - a for a, b in zip(times, times[1:], strict=False)) >= 3.0  # 4 s slots, up to 1 s jitter
    assert len(faults) + 1 >= 20 and len(KINDS) >= 12  # with the offline corrupt bag: the minimums
    assert len(schedule(3, (25.0, 300.0), rounds=1)) == len(faults) - len(NODES)
    with pytest.raises(ValueError, match="holds no"):
        schedule(0, (0.0, 30.0))


def test_lost_and_corrupted_records_against_the_reference(tmp_path):
    ref, same, short = tmp_path / "ref.db", tmp_path / "same.db", tmp_path / "short.db"
    for path, base_points in ((ref, [0, 1]), (same, [0, 1]), (short, [0])):
        with PlaceDatabase(path) as db:
            for b in base_points:
                db.save("lab", graph(3 + b), base_point=b)
    assert compare(ref, same)["lost_records"] == 0 and compare(ref, same)["corrupted_records"] == 0
    assert compare(ref, short)["lost_records"] == 1  # base point 1 merged in the reference, not here
    assert compare(ref, tmp_path / "none.db")["lost_records"] == 2  # no database at all: both lost
    # pages of the file overwritten: the integrity check fails, the place does not load
    data = bytearray(same.read_bytes())
    data[4096:8192] = b"\xa5" * 4096
    same.write_bytes(bytes(data))
    assert compare(ref, same)["corrupted_records"] >= 1
