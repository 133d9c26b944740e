"""Learning a new class from a cluster's features (object_recognition.learning) on features drawn from known
Gaussians: the old rows stay, the new class is named where its features are, a cluster of an old class's features
is refused, and a rename reaches labels, meta and a saved bundle."""

import shutil
from pathlib import Path

import numpy as np
import pytest

from object_recognition.bundle import BundleError, ModelBundle, load_bundle, save_bundle
from object_recognition.learning import (
    LearningParams,
    StorageRules,
    angular_half_height,
    height_above_floor_m,
    learn_class,
    left_out,
    lower_edge_height_m,
    next_class_name,
    on_floor,
    rename_class,
    too_large,
    unsure,
)
from object_recognition.training import TrainParams, fit_hidden, fit_linear, rehearsal_set, stratified_split

F = 16
LABELS = ["a", "b", "c", "unknown"]


def gaussian(rng, centre, n, spread=0.6):
    return (np.asarray(centre, dtype=np.float32) + spread * rng.standard_normal((n, F))).astype(np.float32)


def centres(rng, k):
    return [rng.uniform(0, 1, F) * 0 + 4.0 * np.eye(F)[i] for i in range(k)]


@pytest.fixture(scope="module")
def bundle():
    """A bundle of three Gaussian classes and a broad unknown, trained as ./apes train trains (both heads), with
    its rehearsal set from the held-out split."""
    rng = np.random.default_rng(0)
    cs = centres(rng, 6)  # 0-2: the classes, 3: unknown's, 4: the new object's, 5: unused
    x = np.concatenate([gaussian(rng, cs[k], 200) for k in range(3)] + [gaussian(rng, cs[3], 400, spread=1.0)])
    y = np.repeat(np.arange(4), [200, 200, 200, 400])
    params = TrainParams(unknown_class=3, hidden=32, hidden_epochs=5)
    tr, va = stratified_split(y, 0.2, 0)
    w, b, mean, scale = fit_linear(x[tr], y[tr], 4, params)
    hidden = fit_hidden(x[tr], y[tr], 4, params, mean, scale)
    meta = {"backbone": "gauss", "input_size": 224, "unknown_threshold": 0.6, "class_sizes_m": {"a": 0.5}}
    return ModelBundle(LABELS, w, b, mean, scale, meta, hidden, rehearsal_set(x, y, va, 3, 0)), cs


def test_a_new_cluster_becomes_a_class_that_is_named_where_its_features_are(bundle):
    old, cs = bundle
    rng = np.random.default_rng(1)
    learned = learn_class(old, gaussian(rng, cs[4], 150), source={"cluster": 7})
    new = learned.bundle
    assert learned.accepted and new.labels == [*LABELS, "new_object_1"]
    np.testing.assert_array_equal(new.weight[:4], old.weight)  # the old rows are unchanged
    np.testing.assert_array_equal(new.hidden[2][:4], old.hidden[2])
    fresh = gaussian(rng, cs[4], 200)
    named = np.array(new.labels)[new.decide(new.probabilities(fresh))]
    assert np.mean(named == "new_object_1") > 0.9
    # fresh crops of the old classes keep their names, within the validation's bound and the sampling's spread:
    # the new class takes a little probability everywhere, so a few more fall below the unknown threshold
    x = np.concatenate([gaussian(rng, cs[k], 400) for k in range(3)])
    y = np.repeat(np.arange(3), 400)
    before, after = (np.mean(b.decide(b.probabilities(x)) == y) for b in (old, new))
    assert after >= before - 0.03 and np.mean(new.decide(new.probabilities(x)) == 4) < 0.01
    report = learned.report
    assert report["members"] == 150 and report["held_out"]["new"] == 38 and report["new_recall"] >= 0.9
    assert report["old_drop"] <= 0.02 and report["source"] == {"cluster": 7}
    assert new.meta["learned_classes"] == [report]
    # its rehearsal set keeps 40 of the new class, so the next class learned keeps this one
    assert int(np.sum(new.rehearsal[1] == 4)) == 40 and len(new.rehearsal[1]) == len(old.rehearsal[1]) + 40


def test_a_cluster_of_an_old_class_is_refused(bundle):
    old, cs = bundle
    rng = np.random.default_rng(2)
    learned = learn_class(old, gaussian(rng, cs[0], 150))
    # the new row can only win by taking class a's crops: the old classes' held-out accuracy falls
    assert not learned.accepted
    assert learned.report["old_drop"] > 0.02 or learned.report["new_recall"] < 0.5
    assert learned.report["accepted"] is False


def test_the_bounds_decide_exactly(bundle):
    old, cs = bundle
    rng = np.random.default_rng(3)
    feats = gaussian(rng, cs[4], 120)
    strict = learn_class(old, feats, params=LearningParams(min_new_recall=1.0))
    loose = learn_class(old, feats, params=LearningParams(min_new_recall=0.0))
    assert loose.accepted and strict.accepted == (strict.report["new_recall"] >= 1.0)
    never = learn_class(old, feats, params=LearningParams(max_old_drop=-0.0, min_new_recall=0.0))
    assert never.accepted == (never.report["old_drop"] <= 0.0)


def test_names_and_renames(bundle, tmp_path):
    old, cs = bundle
    assert next_class_name(["a", "new_object_1", "new_object_3"]) == "new_object_2"
    assert next_class_name(["a"]) == "new_object_1"
    learned = learn_class(old, gaussian(np.random.default_rng(4), cs[4], 60)).bundle
    named = rename_class(learned, "new_object_1", "kettle")
    assert named.labels == [*LABELS, "kettle"] and named.meta["learned_classes"][0]["name"] == "kettle"
    assert named.meta["class_sizes_m"] == {"a": 0.5}
    assert rename_class(named, "a", "apple").meta["class_sizes_m"] == {"apple": 0.5}
    again = load_bundle(save_bundle(named, tmp_path / "b"))
    assert again.labels == named.labels
    np.testing.assert_array_equal(again.rehearsal[1], named.rehearsal[1])
    np.testing.assert_allclose(again.rehearsal[0], named.rehearsal[0], rtol=1e-3, atol=1e-3)  # float16 on disk
    for old_name, new_name, message in [
        ("nothing", "x", "no class 'nothing'"),
        ("unknown", "x", "no class 'unknown'"),
        ("kettle", "a", "in use"),
        ("kettle", "../x", "not a plain name"),
    ]:
        with pytest.raises(BundleError, match=message):
            rename_class(named, old_name, new_name)


def test_a_bundle_without_rehearsal_or_bad_features_cannot_learn(bundle):
    old, cs = bundle
    bare = ModelBundle(old.labels, old.weight, old.bias, old.feature_mean, old.feature_scale, old.meta, old.hidden)
    with pytest.raises(BundleError, match="no rehearsal set"):
        learn_class(bare, np.zeros((10, F)))
    with pytest.raises(BundleError, match="features"):
        learn_class(old, np.zeros((10, F + 1)))
    with pytest.raises(BundleError, match="in use"):
        learn_class(old, np.zeros((10, F)), name="b")


def test_a_saved_rehearsal_set_naming_other_classes_is_refused(bundle, tmp_path):
    old, _ = bundle
    path = save_bundle(old, tmp_path / "b")
    feats = np.zeros((2, F), dtype=np.float16)
    np.savez(path / "rehearsal.npz", features=feats, labels=np.array(["a", "zebra"]))
    with pytest.raises(BundleError, match="zebra"):
        load_bundle(path)
    (path / "rehearsal.npz").write_bytes(b"garbage")
    with pytest.raises(BundleError, match="rehearsal.npz: cannot be read"):
        load_bundle(path)


def store_with_cluster(folder, centre, n, min_size, rng):
    from object_recognition.unknown_store import UnknownStore

    store = UnknownStore(folder, threshold=0.5, min_size=min_size)
    crop = np.zeros((8, 8, 3), dtype=np.uint8)
    for i, f in enumerate(gaussian(rng, centre, n, spread=0.3)):
        store.add(crop, f, f"c{i:03d}")
    return store


def test_the_loop_learns_each_complete_cluster_once_and_survives_a_restart(bundle, tmp_path):
    from object_recognition.learning import LEDGER, LearningLoop

    old, cs = bundle
    store = store_with_cluster(tmp_path / "store", cs[4], 30, 30, np.random.default_rng(5))
    loop = LearningLoop(store, tmp_path / "learning")
    assert loop.pending() == [0] and loop.serving() is None
    entry = loop.learn(0, old)
    assert entry["accepted"] and entry["name"] == "new_object_1" and entry["report"]["source"]["cluster"] == 0
    served = load_bundle(entry["bundle"])
    assert served.labels[-1] == "new_object_1" and "learned" in entry["bundle"]
    assert loop.pending() == [] and loop.serving() == entry["bundle"]
    again = LearningLoop(store, tmp_path / "learning")  # a restart: the ledger says what was done
    assert again.pending() == [] and again.serving() == entry["bundle"]
    with (tmp_path / "learning" / LEDGER).open("a") as f:
        f.write('{"cluster": 3, "na')  # a line cut short by a kill
    assert LearningLoop(store, tmp_path / "learning").entries == again.entries


def test_a_corrupt_learned_bundle_leaves_the_one_before_serving(bundle, tmp_path):
    from object_recognition.learning import LearningLoop, serving_bundle

    old, cs = bundle
    store = store_with_cluster(tmp_path / "store", cs[4], 30, 30, np.random.default_rng(7))
    for i, f in enumerate(gaussian(np.random.default_rng(8), cs[5], 30, spread=0.3)):
        store.add(np.zeros((8, 8, 3), dtype=np.uint8), f, f"d{i:03d}")  # a second object: a second cluster
    loop = LearningLoop(store, tmp_path / "learning")
    assert loop.pending() == [0, 1]
    first = loop.learn(0, old)
    second = loop.learn(1, load_bundle(first["bundle"]))
    assert first["accepted"] and second["accepted"] and loop.serving() == second["bundle"]
    (Path(second["bundle"]) / "classifier.pt").write_bytes(b"\x00" * 64)  # corrupted after it was written
    assert loop.serving() == first["bundle"] and serving_bundle(tmp_path / "learning") == first["bundle"]
    assert LearningLoop(store, tmp_path / "learning").serving() == first["bundle"]  # after a restart too
    shutil.rmtree(first["bundle"])
    assert loop.serving() is None  # the recogniser keeps the bundle it started with


def test_a_refused_class_is_kept_aside_and_not_served(bundle, tmp_path):
    from object_recognition.learning import LearningLoop

    old, cs = bundle
    store = store_with_cluster(tmp_path / "store", cs[0], 30, 30, np.random.default_rng(6))  # an old class's
    loop = LearningLoop(store, tmp_path / "learning")
    entry = loop.learn(0, old)
    assert not entry["accepted"] and "rejected" in entry["bundle"] and load_bundle(entry["bundle"])
    assert loop.serving() is None and loop.pending() == []


def test_candidate_size_is_range_times_the_angle():
    from object_recognition.learning import candidate_size_m

    # 100 px wide, 4000 px in 0.004 sr: 1e-3 rad per pixel, half-width 0.05 rad; at 3 m: 6 tan(0.05)
    assert candidate_size_m(100, 50, 4000, 0.004, 3.0) == pytest.approx(6.0 * np.tan(0.05))
    assert np.isnan(candidate_size_m(100, 50, 4000, 0.004, float("nan")))  # no range: no size
    assert np.isnan(candidate_size_m(100, 50, 0, 0.0, 2.0))


def test_the_storage_rules_hold_exactly_at_their_bounds():
    assert too_large(1.51, 1.5) and not too_large(1.5, 1.5) and not too_large(float("nan"), 1.5)
    assert not too_large(99.0, 0.0)  # 0: every size
    assert unsure(0.69, 0.7) and not unsure(0.7, 0.7) and not unsure(0.95, 0.7)
    assert not unsure(0.0, 0.0)  # 0: every one
    assert on_floor(0.049, 0.05) and not on_floor(0.05, 0.05) and not on_floor(float("nan"), 0.05)
    assert not on_floor(-1.0, 0.0)  # 0: off
    # the order of the reasons: too large, then on the floor, then unsure
    assert left_out(2.0, 0.1, 1.5, 0.7, 0.0, 0.05) == "too_large"
    assert left_out(1.0, 0.1, 1.5, 0.7, 0.0, 0.05) == "on_floor"
    assert left_out(1.0, 0.1, 1.5, 0.7, 0.3, 0.05) == "unsure"
    assert left_out(1.0, 0.9, 1.5, 0.7, 0.3, 0.05) is None
    assert left_out(1.0, 0.9, 1.5, 0.7) is None  # no height: kept
    # the lower edge: at the bound kept, below it left out, NaN kept, 0 off
    assert not on_floor(0.3, 0.05, -0.1, 0.1) and on_floor(0.3, 0.05, -0.1001, 0.1)
    assert not on_floor(0.3, 0.05, float("nan"), 0.1) and not on_floor(0.3, 0.05, -5.0, 0.0)
    assert left_out(1.0, 0.9, 1.5, 0.7, 0.3, 0.05, -0.2, 0.1) == "on_floor"
    assert left_out(2.0, 0.9, 1.5, 0.7, 0.3, 0.05, -0.2, 0.1) == "too_large"


def test_a_candidates_height_above_the_floor():
    # head 1.0 m up, looking 30 deg down at a point 2 m away: 1 - 2 sin 30 = 0 (on the floor)
    assert height_above_floor_m(2.0, -np.pi / 6, 1.0) == pytest.approx(0.0, abs=1e-12)
    assert height_above_floor_m(3.0, np.arcsin(0.1), 0.6) == pytest.approx(0.9)
    assert np.isnan(height_above_floor_m(float("nan"), 0.0, 0.6))
    assert np.isnan(height_above_floor_m(0.0, 0.0, 0.6))  # 0: no depth return


def _seen(head_h, near, far):
    """(range, tilt, half-height) of the segment between two points, near and far, each (distance along the
    floor, height): its centre direction halfway between theirs, its range where that ray meets the surface
    between them (what a median depth of its pixels gives), found by intersecting the ray with the segment."""
    a = [np.arctan2(z - head_h, d) for d, z in (near, far)]
    tilt, half = (a[0] + a[1]) / 2, abs(a[0] - a[1]) / 2
    (d0, z0), (d1, z1) = near, far
    ray = np.array([np.cos(tilt), np.sin(tilt)])
    # solve head + r ray = p0 + s (p1 - p0) for r, s
    r, _ = np.linalg.solve(np.column_stack([ray, -np.array([d1 - d0, z1 - z0])]), np.array([d0, z0 - head_h]))
    return r, tilt, half


def test_a_floor_patch_reaches_below_the_floor_an_upright_object_does_not():
    # the floor from 2 to 3 m ahead of a head 1 m up: upright at its range, its lower edge is 17 cm under the floor
    r, tilt, half = _seen(1.0, (2.0, 0.0), (3.0, 0.0))
    assert height_above_floor_m(r, tilt, 1.0) == pytest.approx(0.0, abs=1e-9)  # its centre lies on the floor
    edge = lower_edge_height_m(r, tilt, half, 1.0)
    assert edge == pytest.approx(1.0 - r * np.sin(np.arctan2(1.0, 2.0)), abs=1e-9) and edge < -0.1
    # the front of a box standing 2 m ahead, from the floor to 0.6 m up: its lower edge stays above the floor
    r, tilt, half = _seen(1.0, (2.0, 0.0), (2.0, 0.6))
    assert 0.0 <= lower_edge_height_m(r, tilt, half, 1.0) < 0.1
    # a picture on a wall 3 m away, 1.2 to 1.6 m up (the head looks up at it): well above the floor
    r, tilt, half = _seen(1.0, (3.0, 1.2), (3.0, 1.6))
    assert lower_edge_height_m(r, tilt, half, 1.0) == pytest.approx(1.2, abs=0.01)
    assert np.isnan(lower_edge_height_m(float("nan"), tilt, half, 1.0))
    assert np.isnan(lower_edge_height_m(r, tilt, float("nan"), 1.0))


def test_the_storage_rules_of_a_candidate_as_the_message_gives_it():
    rules = StorageRules(max_size_m=1.5, min_unknown_probability=0.7, min_height_m=0.05, max_below_floor_m=0.1)
    # 1e-3 rad per pixel (4000 px in 0.004 sr); 100 px high: a half-height of 0.05 rad
    assert angular_half_height(100, 4000, 0.004) == pytest.approx(0.05)
    assert np.isnan(angular_half_height(100, 0, 0.0))
    tilt = -np.arcsin(0.5)  # 2 m away, 30 deg down from 1.0 m: the centre on the floor (min_height_m)
    assert rules.why(100, 100, 4000, 0.004, 2.0, tilt, 0.9, 1.0) == "on_floor"
    # centre 0.2 m up but the lower edge 0.2 rad lower: 1 - 2.0 sin(0.4115 + 0.2) < -0.1
    tilt = -np.arcsin(0.4)
    assert 1.0 + 2.0 * np.sin(tilt - 0.2) < -0.1
    assert rules.why(100, 400, 4000, 0.004, 2.0, tilt, 0.9, 1.0) == "on_floor"
    assert rules.why(100, 100, 4000, 0.004, 2.0, tilt, 0.9, 1.0) is None  # half-height 0.05: 1 - 2 sin(0.46) > 0
    assert rules.why(100, 100, 4000, 0.004, 2.0, tilt, 0.5, 1.0) == "unsure"
    assert rules.why(2000, 100, 4000, 0.004, 2.0, tilt, 0.9, 1.0) == "too_large"
    off = StorageRules(max_size_m=1.5, min_unknown_probability=0.7, min_height_m=0.05, max_below_floor_m=0.0)
    assert off.why(100, 400, 4000, 0.004, 2.0, tilt, 0.9, 1.0) is None
    for bad in ({"max_size_m": -1.0}, {"min_height_m": np.nan}, {"max_below_floor_m": np.inf}):
        with pytest.raises(ValueError, match=f"{next(iter(bad))} must be finite and >= 0"):
            StorageRules(**{**vars(off), **bad})
    with pytest.raises(ValueError, match=r"probability in \[0, 1\]"):
        StorageRules(**{**vars(off), "min_unknown_probability": 1.5})
