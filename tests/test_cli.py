"""The ./apes command-line contract."""

import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def apes(*args):
    # 300 s: on a loaded machine `train` alone (the backbone loaded, 18 crops) has taken two minutes
    return subprocess.run([str(ROOT / "apes"), *args], capture_output=True, text=True, timeout=300)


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
        (["train", "--data", "src", "--out", "src"], "--out src would replace the input src"),
        (["train", "--data", "src", "--out", "src/spm"], "--out src/spm would replace the input src"),
        (["train", "--data", "src/spm", "--out", "src"], "--out src would replace the input src/spm"),
        (["train", "--data", "src", "--out", "README.md"], "--out README.md is an existing file"),
        (["train", "--data", "src/spm", "--out", "docs"], "--out docs is a folder of something else"),
        (["soak", "--minutes", "0"], "--minutes and --sample-s must be > 0"),
        (["soak", "--minutes", "1", "--scene", "no_such_scene"], "no_such_scene: no such bundled scene"),
        (["soak", "--minutes", "1", "--out", "README.md"], "--out"),
        (["faults", "--missions", "0"], "--missions must be at least 1"),
        (["faults", "--out", "docs"], "--out docs is a folder of something else"),
        (["demo", "--base-points", "[0,99]"], "--base-points 0,99: lab has base points 0..1, not 99"),
        (["demo", "--timeout", "0"], "--timeout must be > 0 s"),
        (["eval", "recognition", "--bundle", "/nonexistent/bundle"], "no model bundle at /nonexistent/bundle"),
        (["eval", "spm", "--bundle", "/nonexistent/bundle"], "no model bundle at /nonexistent/bundle"),
        (["eval", "spm", "--scene", "lab", "--base-points", "7"], "lab has base points 0..1, not 7"),
        (["eval", "spm", "--start-pans", "0,200"], "start pan 200 deg lies outside lab's pan limits"),
        (["eval", "spm", "--start-pans", "0,left"], "--start-pans 0,left: expected comma-separated degrees"),
        (["eval", "spm", "--start-pans", "0", "--out", "/tmp/x"], "--out: one mission's files; not with --start-pans"),
        (["dataset", "capture", "--scene", "no_such_scene", "--out", "/tmp/x"], "no_such_scene"),
        (["dataset", "capture", "--out", "/tmp/x"], "dataset capture needs --scene S and --out DIR"),
        (["dataset", "sizes"], "dataset sizes needs --data DIR"),
        (["dataset", "sizes", "--data", "/nonexistent/data", "--scene", "lab"], "no capture manifest with records"),
        (["eval", "discovery", "--scene", "/nonexistent/scene.yaml", "--frames", "1"], "/nonexistent/scene.yaml"),
    ],
)
def test_bad_inputs_are_one_line_errors_with_exit_2(args, message):
    proc = apes(*args)
    assert proc.returncode == 2 and proc.stdout == ""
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
    before = {p.name: p.read_bytes() for p in (tmp_path / "m").iterdir()}
    again = apes("train", "--data", str(tmp_path / "data"), "--out", str(tmp_path / "m"))
    assert again.returncode == 2 and f"--out {tmp_path / 'm'} exists: --force replaces it" in again.stderr
    assert {p.name: p.read_bytes() for p in (tmp_path / "m").iterdir()} == before  # nothing replaced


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
        ranges=[2.25, np.nan],
    )
    PlaceDatabase(db).save("lab", g)
    listed = json.loads(apes("place", "list", "--database", str(db)).stdout.strip().splitlines()[-1])
    assert [p["name"] for p in listed["places"]] == ["lab"] and listed["places"][0]["nodes"] == 2
    shown = json.loads(apes("place", "show", "lab", "--database", str(db)).stdout.strip().splitlines()[-1])
    assert [(n["label"], n["pan_deg"], n["observations"], n["range_m"]) for n in shown["nodes"]] == [
        ("cup", 10.0, 3, 2.25),
        ("book", -20.0, 5, None),
    ]
    assert shown["edges"] == [[0, 1]]
    out = tmp_path / "lab.json"
    proc = apes("place", "export", "lab", "--database", str(db), "--format", "json", "--out", str(out))
    assert proc.returncode == 0 and json.loads(out.read_text())
    proc = apes("place", "show", "kitchen", "--database", str(db))
    assert proc.returncode == 2 and proc.stdout == "" and "kitchen" in proc.stderr.strip().splitlines()[-1]
    bad = tmp_path / "bad.db"
    bad.write_bytes(b"\x00not a database" * 10)
    before = bad.read_bytes()
    proc = apes("place", "list", "--database", str(bad))
    assert proc.returncode == 2 and proc.stdout == "" and len(proc.stderr.strip().splitlines()) >= 1
    assert "bad.db" in proc.stderr.strip().splitlines()[-1] and bad.read_bytes() == before


def test_place_recognize_names_the_place_of_a_view_from_another_base_point(tmp_path):
    """Real scene models: each bundled scene's place built by `./apes eval spm` from some base points, and the SSM of
    a base point that was not used (tests/data/places, README there)."""
    import json

    from spm.database import PlaceDatabase
    from spm.graph_file import read_graph

    data = ROOT / "tests" / "data" / "places"
    db = tmp_path / "places.db"
    with PlaceDatabase(db) as store:
        for name in ("lab", "lounge"):
            store.save(name, read_graph(data / f"{name}_place.json")[0])
    for name, other in (("lab", "lounge"), ("lounge", "lab")):
        proc = apes("place", "recognize", "--ssm", str(data / f"{name}_unseen_ssm.json"), "--database", str(db))
        assert proc.returncode == 0, proc.stderr
        out = json.loads(proc.stdout.strip().splitlines()[-1])
        assert out["place"] == name and out["margin"] > 0.1
        assert f"apes place: {name} (confidence" in proc.stderr  # the progress line, logged
        assert [s["place"] for s in out["scores"]] == [name, other]


def test_place_recognize_bad_inputs_are_one_line_errors(tmp_path):
    from spm.database import PlaceDatabase

    db = tmp_path / "places.db"
    PlaceDatabase(db).close()
    proc = apes("place", "recognize", "--database", str(db))
    assert proc.returncode == 2 and "needs --ssm" in proc.stderr.strip().splitlines()[-1]
    bad = tmp_path / "ssm.json"
    bad.write_text('{"nodes": 3}')
    proc = apes("place", "recognize", "--ssm", str(bad), "--database", str(db))
    assert proc.returncode == 2 and proc.stdout == ""
    assert "ssm.json: not a scene graph file" in proc.stderr.strip().splitlines()[-1]
    assert bad.read_text() == '{"nodes": 3}'


def test_eval_discovery_runs_on_a_scene_and_on_a_video(tmp_path):
    """The command itself (the evaluation's figures are tested in apes_eval's tests): a few frames of lab, and a
    short real video."""
    import json

    proc = apes("eval", "discovery", "--scene", "lab", "--frames", "3")
    assert proc.returncode == 0, proc.stderr[-2000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out["frames"] == 3 and {"recall", "precision", "candidates_per_frame"} <= set(out)
    proc = apes("eval", "discovery", "--video", "/nonexistent.avi")
    assert proc.returncode == 2 and "no such video file" in proc.stderr.strip().splitlines()[-1]
    # A discovery parameter set on the command line: every region held back, so no candidate at all.
    sets = ("--set", "sprawl_max_fill=1.01", "--set", "sprawl_min_gradient=-1")
    proc = apes("eval", "discovery", "--scene", "lab", "--frames", "3", *sets)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert json.loads(proc.stdout.strip().splitlines()[-1])["candidates_per_frame"] == 0
    for bad, says in (("seg_kk=3", "discovery parameter"), ("steady_lifespan=0", "steady_lifespan")):
        proc = apes("eval", "discovery", "--scene", "lab", "--frames", "3", "--set", bad)
        assert proc.returncode == 2 and says in proc.stderr.strip().splitlines()[-1], proc.stderr[-500:]
    proc = apes("eval", "recognition", "--set", "sprawl_max_fill=0.3")  # its evaluation takes no discovery parameters
    assert proc.returncode == 2 and "--set" in proc.stderr.strip().splitlines()[-1]


# -- the contract in process: tools/apes_cli.py's main and apes_eval.cli, without a process per command ----------


@pytest.fixture
def cli():
    """tools/apes_cli.py as a module, and the logging it configures put back afterwards."""
    import importlib.util
    import logging

    from apes_eval.cli import PROGRESS_LOGGERS

    root = logging.getLogger()
    handlers, levels = list(root.handlers), {n: logging.getLogger(n).level for n in PROGRESS_LOGGERS}
    spec = importlib.util.spec_from_file_location("apes_cli", ROOT / "tools" / "apes_cli.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    yield module
    root.handlers[:] = handlers
    for name, level in levels.items():
        logging.getLogger(name).setLevel(level)


def run_cli(cli, capsys, *args):
    """(exit status, stdout, stderr lines) of `./apes args` run in this process."""
    try:
        rc = cli.main(list(args))
    except SystemExit as exc:  # argparse's usage errors
        rc = exc.code
    out = capsys.readouterr()
    return rc, out.out, out.err.strip().splitlines()


def test_each_kind_of_error_has_its_exit_status(capsys):
    from apes_eval.cli import CommandFailed, UsageError, emit, run_command

    def raising(exc):
        def command():
            raise exc

        return command

    cases = [
        (UsageError("--x must be > 0"), 2),
        (ValueError("scene.yaml: no key 'room'"), 2),
        (FileNotFoundError("no such file: a.bag"), 2),
        (NotADirectoryError("out is a file"), 2),
        (CommandFailed("the mission did not finish within 10 s"), 1),
        (RuntimeError("the bench failed (rc 1)"), 1),
        (OSError("disk full"), 1),
    ]
    for exc, status in cases:
        assert run_command(raising(exc), "apes x") == status
        out = capsys.readouterr()
        assert out.out == "" and out.err == f"apes x: error: {exc}\n"
    # An error of no known kind: a failure, its traceback first for whoever debugs it, the error line last.
    assert run_command(raising(TypeError("unsupported operand")), "apes x") == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err[0].startswith("Traceback") and err[-1] == "apes x: error: unsupported operand"
    assert run_command(lambda: emit({"a": 1}), "apes x") == 0
    assert capsys.readouterr().out == '{"a": 1}\n'


def test_progress_of_the_libraries_is_logged_on_stderr_as_plain_lines(cli, capsys):
    import logging

    from apes_eval.cli import configure_logging

    configure_logging()
    configure_logging()  # again: still one line per message
    logging.getLogger("apes_eval.exploration").info("[lab] movement 1/49")
    logging.getLogger("attentive_robot.discovery").debug("not shown")
    logging.getLogger("some_library").info("not shown either")
    logging.getLogger("some_library").warning("a warning")
    out = capsys.readouterr()
    assert out.out == "" and out.err == "[lab] movement 1/49\na warning\n"


@pytest.mark.parametrize(
    "args, message",
    [
        (["bench", "head", "--scene", "lab"], "--scene is for `bench sim` only"),
        (["bench", "sim", "--rtf", "0"], "--rtf is for `bench head` only"),
        (["bench", "discovery", "--runs", "2"], "--runs is for `bench discovery --against REV`"),
        (["bench", "matching", "--nodes", "0"], "--nodes and --repeats must be >= 1"),
        (["bench", "sim", "--seconds", "0"], "--seconds must be > 0"),
        (["eval", "exploration", "--explorer", "not_a_field=1"], "not_a_field: not an exploration parameter"),
        (["eval", "exploration", "--explorer", "max_movements=0"], "max_movements: the evaluation needs at least 1"),
        (["eval", "exploration", "--explorer", "dwell_s=-1"], "dwell_s"),
        (["eval", "exploration", "--explorer", "gain"], "--explorer gain: expected KEY=VALUE"),
        (["eval", "spm", "--explorer", "gain=2"], "--explorer and --seed are for eval exploration"),
        (["eval", "exploration", "--scene", "no_such_scene_here"], "no_such_scene_here"),
        (["eval", "spm", "--scene", "lab", "--scene", "lounge"], "--scene: one scene for eval spm"),
        (["eval", "recognition", "--base-points", "0,first"], "--base-points 0,first: expected comma-separated"),
        (["dataset", "capture", "--scene", "lab", "--out", "/tmp/x", "--base-points", "a,b"], "--base-points a,b"),
        (["eval", "recognition", "--random-places", "2", "--seed", "5"], "seeds below 1000 are the training's"),
        (["eval", "exploration", "--random-places", "1", "--seed", "1000"], "--random-places is for eval recognition"),
        (["eval", "spm", "--random-places", "1"], "--random-places needs --seed S"),
        (["eval", "spm", "--random-places", "1", "--seed", "1000", "--scene", "lab"], "--scene: not with --random"),
        (["eval", "recognition", "--random-places", "0", "--seed", "1000"], "--random-places must be >= 1"),
        # --set STAGE.KEY=VALUE: an unknown stage or key, a value of the wrong type or one its dataclass refuses
        (["eval", "spm", "--set", "nostage.x=1"], "--set nostage.x=1: unknown stage 'nostage'"),
        (["eval", "spm", "--set", "spm.no_such_key=1"], "'no_such_key' is not a spm parameter"),
        (["eval", "spm", "--set", "spm.max_edges=two"], "max_edges takes an integer, got 'two'"),
        (["eval", "spm", "--set", "spm.max_edges=2.5"], "max_edges takes an integer"),
        (["eval", "spm", "--set", "spm.use_ranges=3"], "use_ranges takes true or false"),
        (["eval", "spm", "--set", "exploration.inhibition_radius_deg=wide"], "inhibition_radius_deg takes a number"),
        (["eval", "spm", "--set", "spm.max_edges=0"], "invalid SPM parameters"),
        (["eval", "spm", "--set", "exploration.coverage_order=spiral"], "coverage_order must be one of"),
        (["eval", "spm", "--set", "recognition.unknown_threshold=1.5"], "must be in [0, 1]"),
        (["eval", "spm", "--set", "recognition.backbone=googlenet"], "the bundle decides it"),
        (["eval", "spm", "--set", "spm.max_edges"], "expected STAGE.KEY=VALUE"),
        (["eval", "discovery", "--set", "spm.max_edges=2"], "spm parameters do not reach eval discovery"),
        (["eval", "recognition", "--set", "exploration.gain=2"], "exploration parameters do not reach eval recog"),
        (["eval", "spm", "--bag", "x.bag", "--set", "exploration.gain=2"], "do not reach eval spm --bag"),
        (["eval", "recognition", "--thesis"], "--thesis is for eval discovery"),
        (["sweep", "--set", "spm.max_edges=x"], "max_edges takes an integer"),
        (["sweep", "--edge-radii", "15,0"], "tau_d > 0 deg"),
        (["sweep", "--max-edges", "4,a"], "--max-edges 4,a: expected comma-separated integers"),
        (["learn", "--bag", "x.bag", "--out", "y", "--min-height-m", "-1"], "min_height_m must be finite and >= 0"),
        (["eval", "learning", "--novel", "sofa", "--max-below-floor-m", "nan"], "max_below_floor_m must be finite"),
        (["eval", "learning", "--novel", "sofa", "--min-unknown-probability", "2"], "a probability in [0, 1]"),
    ],
)
def test_usage_and_input_errors_exit_2_with_one_line(cli, capsys, args, message):
    rc, out, err = run_cli(cli, capsys, *args)
    assert rc == 2 and out == ""
    assert len(err) == 1 and err[0].startswith(f"apes {args[0]}: error: ") and message in err[0], err


@pytest.mark.parametrize("args", [["eval", "exploration", "--base-point", "first"], ["bench", "head", "--rtf", "x"]])
def test_bad_argument_types_exit_2_with_usage(cli, capsys, args):
    rc, out, err = run_cli(cli, capsys, *args)
    assert rc == 2 and out == "" and err[0].startswith("usage: apes") and "error:" in err[-1]


def test_set_values_reach_each_stage_s_params(cli, capsys, monkeypatch):
    """--set STAGE.KEY=VALUE: each value on its stage's dataclass (the rest of it the shipped one), a bare key a
    discovery key; --thesis: a second mission on the thesis's values of every stage, the same --set applied."""
    import dataclasses
    import json

    import apes_eval.place_model
    from attentive_robot.discovery.pipeline import DiscoveryParams
    from attentive_robot.exploration.explorer import ExplorerParams
    from object_recognition.params import RecognitionParams
    from spm.params import SpmParams

    calls = []

    def fake(scene, **kw):
        calls.append(kw)
        return {"scene": scene, "nodes": 10 + len(calls), "label_accuracy": 0.5, "wall_s": 1.0}

    monkeypatch.setattr(apes_eval.place_model, "eval_place_model", fake)
    sets = ["spm.max_edges=2", "exploration.inhibition_radius_deg=20", "sprawl_max_fill=0.3"]
    sets += ["discovery.steady_lifespan=5", "recognition.unknown_threshold=0.7", "recognition.min_fill=0.1"]
    rc, out, err = run_cli(cli, capsys, "eval", "spm", "--scene", "lab", *[a for s in sets for a in ("--set", s)])
    assert rc == 0, err[-3:]
    (kw,) = calls
    assert kw["params"] == dataclasses.replace(SpmParams(), max_edges=2)
    assert kw["explorer_overrides"] == {"inhibition_radius_deg": 20.0}
    assert kw["discovery_params"] == dataclasses.replace(DiscoveryParams(), sprawl_max_fill=0.3, steady_lifespan=5)
    assert kw["recognition_params"] == RecognitionParams(min_fill=0.1) and kw["unknown_threshold"] == 0.7
    assert json.loads(out.strip().splitlines()[-1])["nodes"] == 11

    calls.clear()
    rc, out, err = run_cli(cli, capsys, "eval", "spm", "--thesis", "--set", "spm.max_edges=2")
    assert rc == 0, err[-3:]
    shipped, thesis = calls
    assert shipped["params"] == dataclasses.replace(SpmParams(), max_edges=2) and shipped["discovery_params"] is None
    assert thesis["params"] == dataclasses.replace(SpmParams.thesis(), max_edges=2)
    assert thesis["discovery_params"] == DiscoveryParams.thesis()
    explorer = dataclasses.replace(ExplorerParams(), **thesis["explorer_overrides"])
    assert explorer == ExplorerParams.thesis()
    figures = json.loads(out.strip().splitlines()[-1])
    assert figures["nodes"] == 11 and figures["thesis"]["nodes"] == 12
    assert figures["thesis_compared"]["nodes"] == {"shipped": 11, "thesis": 12}
    assert figures["thesis_params"]["spm"]["max_edges"] == 2 and "exploration" in figures["thesis_params"]


def test_eval_exploration_and_sweep_take_the_staged_set(cli, capsys, monkeypatch):
    import apes_eval.exploration
    import apes_eval.sweep
    from spm.params import SpmParams

    seen = {}
    monkeypatch.setattr(apes_eval.exploration, "eval_exploration", lambda scene, **kw: seen.update(kw) or {"a": 1})
    args = ["--explorer", "max_movements=3", "--set", "exploration.inhibition_radius_deg=20", "--set", "seg_k=500"]
    rc, _, err = run_cli(cli, capsys, "eval", "exploration", *args)
    assert rc == 0, err[-3:]
    assert seen["explorer_overrides"] == {"max_movements": 3, "inhibition_radius_deg": 20.0}
    assert seen["discovery_params"].seg_k == 500

    monkeypatch.setattr(apes_eval.sweep, "run_sweep", lambda *a, **kw: seen.update(kw, args=a) or {"files": {}})
    args = ["--scene", "lab", "--max-edges", "1,4,10", "--set", "spm.label_coherence=3"]
    rc, _, err = run_cli(cli, capsys, "sweep", *args)
    assert rc == 0, err[-3:]
    assert seen["args"][2:] == ([1, 4, 10], [5.0, 15.0, 30.0, 40.0])
    assert seen["spm_params"] == SpmParams(label_coherence=3)


def test_bench_matching_takes_its_graph_size(cli, capsys):
    import json

    rc, out, _ = run_cli(cli, capsys, "bench", "matching", "--nodes", "6", "--repeats", "2")
    figures = json.loads(out.strip().splitlines()[-1])
    assert rc == 0 and figures["nodes"] == 6 and figures["repeats"] == 2 and figures["match_ms"] > 0


def test_eval_exploration_passes_the_explorer_and_loop_parameters_on(cli, capsys, tmp_path):
    """--explorer and --seed give the evaluation what the library gets from the same settings."""
    import importlib.util
    import json

    from apes_eval.exploration import RunParams, eval_exploration
    from attentive_robot.exploration.gaze_loop import GazeLoopParams

    spec = importlib.util.spec_from_file_location("tiny_scene", ROOT / "src/apes_eval/test/tiny_scene.py")
    tiny = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tiny)
    scene = tmp_path / "tiny.yaml"
    scene.write_text(tiny.TINY_SCENE)
    args = ["--scene", str(scene), "--explorer", "max_movements=3", "--explorer", "dwell_s=0.2", "--seed", "5"]
    rc, out, err = run_cli(cli, capsys, "eval", "exploration", *args)
    assert rc == 0, err[-5:]
    figures = json.loads(out.strip().splitlines()[-1])
    assert figures["max_movements"] == 3 and any("movement 1/3" in line for line in err)
    expected = eval_exploration(
        scene, seed=5, run=RunParams(loop=GazeLoopParams(dwell_s=0.2)), explorer_overrides={"max_movements": 3}
    )
    assert {k: v for k, v in figures.items() if k != "wall_time_s"} == {
        k: v for k, v in expected.items() if k != "wall_time_s"
    }


def test_bench_sim_prints_its_figures_as_the_last_stdout_line_and_progress_on_stderr():
    import json

    proc = apes("bench", "sim", "--seconds", "0.3", "--width", "64", "--height", "48")
    assert proc.returncode == 0, proc.stderr[-500:]
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    assert result["width"] == 64 and result["height"] == 48 and result["fps"] > 0
    assert "frames" in proc.stderr  # progress goes to stderr
    bad = apes("bench", "sim", "--seconds", "0.3", "--scene", "nowhere")
    assert bad.returncode == 2 and bad.stdout == ""
    assert "nowhere: no such bundled scene" in bad.stderr.strip().splitlines()[-1]


def test_scene_random_writes_a_scene_that_loads_and_refuses_a_bad_seed(tmp_path):
    import json

    from apes_sim.scene import load_scene

    out = tmp_path / "place.yaml"
    proc = apes("scene", "random", "--seed", "11", "--out", str(out))
    assert proc.returncode == 0, proc.stderr[-500:]
    summary = json.loads(proc.stdout.strip().splitlines()[-1])
    scene = load_scene(out)
    assert summary["scene"] == str(out) and summary["objects"] == len(scene.objects) == sum(summary["classes"].values())
    assert scene.name == "random_11"
    again = tmp_path / "again.yaml"
    assert apes("scene", "random", "--seed", "11", "--out", str(again)).returncode == 0
    assert again.read_text() == out.read_text()  # the same seed, the same file
    bad = apes("scene", "random", "--out", str(tmp_path / "x.yaml"))
    assert bad.returncode == 2 and bad.stdout == "" and "--seed" in bad.stderr.strip().splitlines()[-1]
    assert not (tmp_path / "x.yaml").exists()
    # an existing file is replaced only with --force
    kept = tmp_path / "notes.txt"
    kept.write_text("a user's notes\n")
    refused = apes("scene", "random", "--seed", "11", "--out", str(kept))
    assert refused.returncode == 2 and "exists: --force replaces it" in refused.stderr.strip().splitlines()[-1]
    assert kept.read_text() == "a user's notes\n"
    assert apes("scene", "random", "--seed", "11", "--out", str(kept), "--force").returncode == 0
    assert kept.read_text() == out.read_text()


@pytest.mark.parametrize(
    "args, message",
    [
        (["--base-points", "0,first"], "--base-points 0,first: expected comma-separated integers"),
        (["--base-points", ""], "--base-points '': expected comma-separated integers"),
        (["--base-points", "0,7"], "--base-points 0,7: lab has base points 0..1, not 7"),
        (["--base-points=-1"], "lab has base points 0..1, not -1"),
        (["--base-points", "1,1"], "--base-points 1,1: base point 1 given twice"),
        (["--scene", "no_such_scene_here"], "no_such_scene_here: no such bundled scene"),
        (["--max-movements", "-1"], "--max-movements must be >= 0"),
        (["--timeout", "0"], "--timeout must be > 0 s"),
    ],
)
def test_rehearse_bad_inputs_are_one_line_errors_before_any_launch(cli, capsys, monkeypatch, tmp_path, args, message):
    monkeypatch.setattr(cli, "_run_launch", lambda *a: pytest.fail("launched"))
    rc, out, err = run_cli(cli, capsys, "rehearse", "--out", str(tmp_path / "r"), *args)
    assert rc == 2 and out == ""
    assert len(err) == 1 and err[0].startswith("apes rehearse: error: ") and message in err[0], err
    assert not (tmp_path / "r").exists()


def test_help_lists_rehearse():
    proc = apes("--help")
    assert proc.returncode == 0 and "rehearse" in proc.stdout.split("positional arguments:")[0]
    assert "explore_place.launch" in proc.stdout


def test_rehearse_clears_an_earlier_run_s_files_and_reports_the_summary(cli, capsys, monkeypatch, tmp_path):
    """Without a launch (a stand-in for roslaunch): the stale summary, bag and database are gone before it starts,
    the launch gets the options, the last stdout line is rehearsal.json's keys with the command's wall time."""
    import json

    out = tmp_path / "r"
    out.mkdir()
    for name in ("rehearsal.json", "mission.bag", "places.db", "places.db-wal", "places.db-shm"):
        (out / name).write_text("stale")
    launched = []

    def launch(cmd, env, timeout):
        assert not any((out / n).exists() for n in ("rehearsal.json", "mission.bag", "places.db", "places.db-wal"))
        launched.append(cmd)
        summary = {"base_points": [1, 0], "base_points_merged": 2, "explorations_started": [1, 0], "gos": [0]}
        summary |= {"explored_without_go": 0, "place_mission_starts": 1, "wall_s": 12.5}
        (out / "rehearsal.json").write_text(json.dumps(summary))
        return 0

    monkeypatch.setattr(cli, "_run_launch", launch)
    rc, stdout, err = run_cli(cli, capsys, "rehearse", "--base-points", "1,0", "--head", "ideal", "--out", str(out))
    assert rc == 0, err
    (cmd,) = launched
    assert cmd[:2] == ["roslaunch", "-p"] and "rehearse.launch" in cmd
    assert {"base_points:=[1, 0]", "head:=ideal", f"out_dir:={out.resolve()}", "record:=false"} <= set(cmd)
    result = json.loads(stdout.strip().splitlines()[-1])
    assert result["base_points_merged"] == 2 and result["explorations_started"] == [1, 0]
    assert result["bag_replayable"] is None and result["rehearsal_wall_s"] == 12.5
    assert result["mission_status"] is None  # the stand-in wrote no database


def test_rehearse_that_runs_past_its_timeout_is_a_one_line_failure(cli, capsys, monkeypatch, tmp_path):
    monkeypatch.setattr(cli, "_run_launch", lambda cmd, env, timeout: None)
    rc, out, err = run_cli(cli, capsys, "rehearse", "--out", str(tmp_path / "r"), "--timeout", "5")
    assert rc == 1 and out == ""
    assert err[-1] == "apes rehearse: error: the rehearsal did not finish within 5 s"


def two_clusters_store(folder):
    """A store of three grey crops at 0, 3 and 90 degrees: cluster 0 (c0, c1, complete at 2) and cluster 1 (c2)."""
    import numpy as np

    from object_recognition.unknown_store import UnknownStore

    store = UnknownStore(folder, threshold=0.3, min_size=2)
    for k, (deg, value) in enumerate([(0, 40), (3, 60), (90, 200)]):
        vec = [np.cos(np.radians(deg)), np.sin(np.radians(deg))]
        store.add(np.full((20, 10, 3), value, np.uint8), vec, f"c{k}")
    return store


def test_learn_clusters_lists_a_stores_clusters_with_a_montage_of_each(cli, capsys, tmp_path):
    import json

    import cv2

    two_clusters_store(tmp_path / "unknown")
    out = tmp_path / "montages"
    rc, stdout, err = run_cli(cli, capsys, "learn", "clusters", "--store", str(tmp_path / "unknown"), "--out", str(out))
    assert rc == 0, err
    got = json.loads(stdout.strip().splitlines()[-1])
    assert [(c["cluster"], c["size"], c["status"]) for c in got["clusters"]] == [(0, 2, "complete"), (1, 1, "open")]
    assert got["threshold"] == 0.3 and got["min_size"] == 2 and got["purity"] is None
    first = cv2.imread(got["clusters"][0]["montage"])
    assert first.shape == (64, 128, 3)  # two tiles of 64 px in a row
    # each crop fills its tile's middle (aspect kept): 32 x 64 px of its own grey, black around it
    assert abs(int(first[32, 32, 0]) - 40) <= 2 and abs(int(first[32, 96, 0]) - 60) <= 2 and first[32, 2].sum() == 0
    rc, stdout, err = run_cli(cli, capsys, "learn", "clusters", "--store", str(tmp_path / "nothing"))
    assert rc == 2 and stdout == "" and "no store of unknown candidates" in err[-1]


def test_learn_export_copies_a_clusters_crops_into_a_dataset_class(cli, capsys, tmp_path):
    import json

    import cv2

    two_clusters_store(tmp_path / "unknown")
    data = tmp_path / "dataset"
    args = ["learn", "export", "0", "kettle", "--store", str(tmp_path / "unknown"), "--data", str(data)]
    rc, stdout, err = run_cli(cli, capsys, *args)
    assert rc == 0, err
    got = json.loads(stdout.strip().splitlines()[-1])
    assert (
        got["crops"] == 2
        and got["added"] == 2
        and sorted(p.name for p in (data / "kettle").iterdir())
        == [
            "c0.png",
            "c1.png",
        ]
    )
    assert int(cv2.imread(str(data / "kettle" / "c1.png"))[5, 5, 0]) == 60  # the crop itself
    rc, stdout, err = run_cli(cli, capsys, *args)
    assert rc == 0 and json.loads(stdout.strip().splitlines()[-1])["added"] == 0  # nothing twice
    for bad, message in (
        (["learn", "export", "7", "kettle"], "has clusters 0..1, not 7"),
        (["learn", "export", "x", "kettle"], "the cluster is a number"),
        (["learn", "export", "0", "../up"], "not a class name"),
        (["learn", "export", "0"], "takes a cluster and a class name"),
    ):
        rc, stdout, err = run_cli(cli, capsys, *bad, "--store", str(tmp_path / "unknown"), "--data", str(data))
        assert rc == 2 and stdout == "" and message in err[-1], err
    assert sorted(p.name for p in data.iterdir()) == ["kettle"]  # the bad ones changed nothing


def test_learn_rename_names_a_learned_class_in_the_bundle_and_the_place_database(tmp_path):
    import json
    from collections import Counter

    import numpy as np

    from object_recognition.bundle import DEFAULT_BUNDLE, load_bundle, save_bundle
    from object_recognition.learning import learn_class
    from spm.database import PlaceDatabase
    from spm.graph import SceneGraph

    shipped = load_bundle(DEFAULT_BUNDLE)
    rng = np.random.default_rng(0)
    feats = rng.normal(3.0, 0.2, (20, shipped.feature_size)).astype(np.float32)
    bundle = save_bundle(learn_class(shipped, feats).bundle, tmp_path / "learned")
    db = tmp_path / "places.db"
    with PlaceDatabase(db) as d:
        votes = [Counter(new_object_1=3), Counter(chair=2)]
        d.save("kitchen", SceneGraph([[0.0, 0.0], [0.5, 0.0]], ["new_object_1", "chair"], [3, 2], votes, [0.9, 0.8]))
    args = ["learn", "rename", "new_object_1", "kettle", "--bundle", str(bundle), "--database", str(db)]
    proc = apes(*args)
    assert proc.returncode == 0, proc.stderr[-800:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out["nodes_renamed"] == 1 and out["new"] == "kettle"
    assert load_bundle(bundle).labels[-1] == "kettle"
    with PlaceDatabase(db) as d:
        assert list(d.load("kitchen").labels) == ["kettle", "chair"]
    again = apes(*args)  # the class has its name already: the database is renamed (nothing left), the bundle kept
    assert again.returncode == 0 and json.loads(again.stdout.strip().splitlines()[-1])["nodes_renamed"] == 0
    for bad, message in [
        (["learn", "rename", "new_object_1"], "learn rename takes two names"),
        (["learn", "rename", "chair", "unknown", "--bundle", str(bundle), "--database", str(db)], "in use"),
        (["learn", "rename", "a", "b", "--learning", str(tmp_path / "none")], "no learned bundle"),
    ]:
        proc = apes(*bad)
        assert proc.returncode == 2 and message in proc.stderr.strip().splitlines()[-1], proc.stderr[-400:]


def test_place_commands_write_nothing_to_a_file_that_is_no_place_database(tmp_path):
    import sqlite3

    empty, foreign = tmp_path / "empty.db", tmp_path / "other.sqlite"
    empty.touch()
    conn = sqlite3.connect(foreign)
    conn.execute("CREATE TABLE songs (title TEXT)")
    conn.execute("PRAGMA user_version = 3")
    conn.commit()
    conn.close()
    kept = foreign.read_bytes()
    for path, message in ((empty, "an empty file"), (foreign, "not an APES place database")):
        for action in ("list", "show"):
            proc = (
                apes("place", action, "lab", "--database", str(path))
                if action == "show"
                else apes("place", action, "--database", str(path))
            )
            assert proc.returncode == 2 and proc.stdout == "" and message in proc.stderr
            assert len(proc.stderr.strip().splitlines()) == 1
    assert empty.stat().st_size == 0 and foreign.read_bytes() == kept
    assert sorted(p.name for p in tmp_path.iterdir()) == ["empty.db", "other.sqlite"]
