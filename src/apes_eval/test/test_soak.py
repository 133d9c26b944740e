"""The soak test's sampling (apes_eval.soak) on real processes: a child that grows by a known amount of memory and
descriptors, named as roslaunch names a node, and the growth figures by hand."""

import os
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

from apes_eval.soak import ProcessSample, descendants, draw, growth, process_name, sample, sample_tree, samples_csv

CHILD = textwrap.dedent("""\
    import sys, time
    sys.stdin.readline()
    block = bytearray(64 * 2**20)  # 64 MB, touched so that it is resident
    for i in range(0, len(block), 4096):
        block[i] = 1
    files = [open(__file__) for _ in range(7)]
    print("grown", flush=True)
    sys.stdin.readline()
    """)


def test_a_childs_memory_and_descriptors_grow_by_what_it_took(tmp_path):
    script = tmp_path / "node.py"
    script.write_text(CHILD)
    # a node as roslaunch starts it: its name in __name:=
    proc = subprocess.Popen([sys.executable, str(script), "__name:=fake_node"], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, text=True)  # fmt: skip
    try:
        time.sleep(0.5)
        assert proc.pid in descendants(os.getpid())
        before = sample(proc.pid, 1.0)
        assert before is not None and before.name == "fake_node" and process_name(proc.pid) == "fake_node"
        proc.stdin.write("go\n")
        proc.stdin.flush()
        assert proc.stdout.readline().strip() == "grown"
        after = sample(proc.pid, 2.0)
        fds_seen = len(os.listdir(f"/proc/{proc.pid}/fd"))
    finally:
        proc.stdin.write("end\n")
        proc.stdin.flush()
        proc.wait(10)
    assert after.fds - before.fds == 7 and after.fds == fds_seen
    assert 60 * 2**20 <= after.rss_bytes - before.rss_bytes <= 80 * 2**20
    g = growth([before, after], since=0.0)
    assert g["fd_growth"] == 7 and g["nodes"]["fake_node"]["fds_start"] == before.fds
    assert g["rss_growth_pct"] == pytest.approx(100 * (after.rss_bytes - before.rss_bytes) / before.rss_bytes, abs=0.01)
    assert sample(proc.pid, 3.0) is None  # gone
    assert all(s.pid != proc.pid for s in sample_tree(os.getpid(), 3.0))


def test_growth_by_hand_from_the_first_sample_after_the_first_mission():
    mb = 2**20
    rows = [
        ProcessSample(0.0, "spm", 10, 50 * mb, 20),  # before the first mission ended: not the reference
        ProcessSample(10.0, "spm", 10, 100 * mb, 30),
        ProcessSample(20.0, "spm", 10, 105 * mb, 30),
        ProcessSample(10.0, "recognizer", 11, 200 * mb, 40),
        ProcessSample(15.0, "recognizer", 12, 150 * mb, 41),  # respawned: counted from its new process
        ProcessSample(20.0, "recognizer", 12, 153 * mb, 43),
    ]
    g = growth(rows, since=5.0)
    assert g["nodes"]["spm"]["rss_growth_pct"] == 5.0 and g["nodes"]["recognizer"]["rss_growth_pct"] == 2.0
    assert g["rss_growth_pct"] == 5.0 and g["fd_growth"] == 2 and g["respawned"] == ["recognizer"]
    assert growth([], since=0.0)["rss_growth_pct"] is None


def test_the_figure_and_the_csv():
    rows = [ProcessSample(60.0 * k, n, 1 + i, (50 + k) * 2**20, 10 + i) for k in range(5) for i, n in enumerate("ab")]
    img = draw(rows, marks=[120.0])
    assert img.ndim == 3 and img.shape[2] == 3 and (img < 255).any()
    assert not np.array_equal(img[30:280, 75:900], np.full_like(img[30:280, 75:900], 255))  # the lines are drawn
    lines = samples_csv(rows).splitlines()
    assert lines[0] == "t_s,name,pid,rss_mb,fds" and lines[1] == "0.0,a,1,50.00,10" and len(lines) == 11
    with pytest.raises(ValueError, match="no samples"):
        draw([])


def test_a_process_that_is_ending_is_still_named(tmp_path):
    # a fake /proc: a node (with __name:=) whose child has no command line any more (a zombie)
    from apes_eval.soak import process_name

    for pid, parent, cmd in ((10, 1, b"python3\0node\0__name:=simavr_head\0"), (11, 10, b"")):
        d = tmp_path / str(pid)
        d.mkdir()
        (d / "cmdline").write_bytes(cmd)
        (d / "stat").write_text(f"{pid} (x) S {parent} 0 0")
    assert process_name(10, tmp_path) == "simavr_head" and process_name(11, tmp_path) == "simavr_head/11"
