"""Mission recordings (spm.recording): the topic list, a bad list, the bag's mission_info."""

import hashlib

import pytest

from spm.recording import RateLimit, bundle_identity, mission_info, recorded_topics, throttled_topics


def test_a_list_with_an_unknown_key_or_no_names_is_refused(tmp_path):
    bad = tmp_path / "topics.yaml"
    bad.write_text("topics: [a, b]\nextra: [c]\n")
    with pytest.raises(ValueError, match="unknown keys \\['extra'\\]"):
        recorded_topics(path=bad)
    bad.write_text("topics: [a, '~private']\n")
    with pytest.raises(ValueError, match="topics must be a list of topic names"):
        recorded_topics(path=bad)
    bad.write_text("topics: [a]\nthrottled: [a]\n")
    with pytest.raises(ValueError, match="throttled must map topic names to message types"):
        recorded_topics(path=bad)
    bad.write_text("topics: [a, b]\ndepth: [d]\n")
    assert recorded_topics(path=bad) == ["a", "b", "d"] and recorded_topics(False, bad) == ["a", "b"]


def test_mission_info_names_the_bundle_by_its_files_digests(tmp_path):
    (tmp_path / "labels.txt").write_text("chair\nmug\n")
    (tmp_path / "classifier.pt").write_bytes(b"\x00weights")
    info = mission_info(
        {"spm": {"max_edges": 4}}, {"camera/rgb/image_raw": "/xtion/rgb/image_raw"}, tmp_path, place="lab"
    )
    assert info["place"] == "lab" and info["parameters"]["spm"]["max_edges"] == 4
    assert info["topics"] == {"camera/rgb/image_raw": "/xtion/rgb/image_raw"}
    want = hashlib.sha256(b"\x00weights").hexdigest()[:16]
    assert info["bundle"]["sha256"] == {"classifier.pt": want, "labels.txt": info["bundle"]["sha256"]["labels.txt"]}
    assert info["revision"] and info["started"]
    assert "error" in bundle_identity(tmp_path / "missing")


def test_the_camera_images_are_the_throttled_ones():
    throttled = throttled_topics()
    assert throttled["camera/rgb/image_raw"] == "sensor_msgs/Image" and set(throttled) <= set(recorded_topics(True))
    assert "exploration/fixation" not in throttled  # every fixation's own image is kept


def test_the_rate_limit_keeps_frames_at_least_a_period_apart_by_stamp():
    limit = RateLimit(5.0)  # 0.2 s
    stamps = [0.0, 0.033, 0.1, 0.199, 0.2, 0.25, 0.41, 0.6, 0.62]
    assert [s for s in stamps if limit.keep(s)] == [0.0, 0.2, 0.41, 0.62]
    assert limit.keep(0.1)  # the clock went back (a replay): starts again
    every = RateLimit(0.0)
    assert all(every.keep(s) for s in stamps)
