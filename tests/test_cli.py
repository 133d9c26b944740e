"""The ./apes command-line contract."""

import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def apes(*args):
    return subprocess.run([str(ROOT / "apes"), *args], capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize("args", [["frobnicate"], [], ["bench", "no-such-bench"], ["eval", "nothing"]])
def test_unknown_subcommands_exit_2_with_usage(args):
    proc = apes(*args)
    assert proc.returncode == 2
    assert proc.stderr.startswith("usage: apes")
    assert proc.stdout == ""


def test_help_lists_the_subcommands():
    proc = apes("--help")
    assert proc.returncode == 0
    for name in ("demo", "bench", "eval"):
        assert name in proc.stdout
    for name in ("train", "dataset"):
        assert name in proc.stdout


@pytest.mark.parametrize(
    "args, message",
    [
        (["train", "--data", "/nonexistent/data", "--out", "/tmp/x"], "no dataset folder /nonexistent/data"),
        (["train"], "train needs --data DIR and --out BUNDLE"),
        (["eval", "recognition", "--bundle", "/nonexistent/bundle"], "no model bundle at /nonexistent/bundle"),
        (["dataset", "capture", "--scene", "no_such_scene", "--out", "/tmp/x"], "no_such_scene"),
    ],
)
def test_bad_inputs_are_one_line_errors(args, message):
    proc = apes(*args)
    assert proc.returncode != 0 and proc.stdout == ""
    lines = proc.stderr.strip().splitlines()
    assert message in lines[-1], proc.stderr[-500:]


def test_train_writes_a_bundle_from_an_imagefolder_tree(tmp_path):
    import json

    import cv2
    import numpy as np

    rng = np.random.default_rng(0)
    for name, rgb in {"red": (220, 30, 30), "blue": (30, 40, 220), "unknown": (128, 128, 128)}.items():
        (tmp_path / "data" / name).mkdir(parents=True)
        for k in range(6):
            img = np.clip(np.array(rgb) + rng.normal(0, 10, (48, 48, 3)), 0, 255).astype(np.uint8)
            cv2.imwrite(str(tmp_path / "data" / name / f"{k}.png"), img)
    proc = apes("train", "--data", str(tmp_path / "data"), "--out", str(tmp_path / "m"), "--seed", "3")
    assert proc.returncode == 0, proc.stderr[-2000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out["classes"] == 3 and out["images"] == 18 and out["train_accuracy"] == 1.0
    meta = json.loads((tmp_path / "m" / "meta.json").read_text())
    assert meta["training"]["seed"] == 3 and meta["training"]["command"].startswith("./apes train --data")
    assert meta["backbone"] == "mobilenet_v2" and meta["feature_size"] == 1280


def test_place_commands_read_the_database_without_a_master(tmp_path):
    import json
    from collections import Counter

    import numpy as np

    from spm.database import PlaceDatabase
    from spm.graph import SceneGraph

    db = tmp_path / "places.db"
    g = SceneGraph(
        directions=np.radians([[10.0, 0.0], [-20.0, 5.0]]),
        labels=["cup", "book"],
        counts=[3, 5],
        votes=[Counter(cup=3), Counter(book=5)],
        probabilities=[0.9, 0.8],
        edges={(0, 1)},
    )
    PlaceDatabase(db).save("lab", g)
    listed = json.loads(apes("place", "list", "--database", str(db)).stdout.strip().splitlines()[-1])
    assert [p["name"] for p in listed["places"]] == ["lab"] and listed["places"][0]["nodes"] == 2
    shown = json.loads(apes("place", "show", "lab", "--database", str(db)).stdout.strip().splitlines()[-1])
    assert [(n["label"], n["pan_deg"], n["observations"]) for n in shown["nodes"]] == [
        ("cup", 10.0, 3),
        ("book", -20.0, 5),
    ]
    assert shown["edges"] == [[0, 1]]
    out = tmp_path / "lab.json"
    proc = apes("place", "export", "lab", "--database", str(db), "--format", "json", "--out", str(out))
    assert proc.returncode == 0 and json.loads(out.read_text())
    proc = apes("place", "show", "kitchen", "--database", str(db))
    assert proc.returncode != 0 and proc.stdout == "" and "kitchen" in proc.stderr.strip().splitlines()[-1]
    bad = tmp_path / "bad.db"
    bad.write_bytes(b"\x00not a database" * 10)
    before = bad.read_bytes()
    proc = apes("place", "list", "--database", str(bad))
    assert proc.returncode != 0 and proc.stdout == "" and len(proc.stderr.strip().splitlines()) >= 1
    assert "bad.db" in proc.stderr.strip().splitlines()[-1] and bad.read_bytes() == before
