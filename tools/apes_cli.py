#!/usr/bin/env python3
"""The `./apes` subcommands, the project's one command line. Each one is a thin call into a package library; the
contract (exit 0 with one JSON object as the last stdout line, 2 for a usage or input error, 1 for a failure;
progress on stderr) is apes_eval.cli's."""

from __future__ import annotations

import argparse
import json
import logging
import os
import shutil
import subprocess
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from apes_eval.cli import CommandFailed, UsageError, configure_logging, emit, run_command
from object_recognition.node_params import LearnerNodeParams

ROOT = Path(__file__).resolve().parents[1]


def log(msg: str) -> None:
    logging.getLogger("apes").info(msg)


# The options of one benchmark each (dest names); given to another one, they are a usage error.
BENCH_OPTIONS = {
    "head": ("rtf", "noise_mv"),
    "sim": ("scene", "width", "height", "shadows"),
    "discovery": ("against", "runs"),
    "matching": ("nodes", "repeats"),
    "backbones": ("rounds",),
}


def cmd_bench(args: argparse.Namespace) -> int:
    given = {}  # the benchmark's own options that were given
    for owner, keys in BENCH_OPTIONS.items():
        for key in keys:
            value = getattr(args, key)
            if value is None or value is False:
                continue
            if owner != args.what:
                raise UsageError(f"--{key.replace('_', '-')} is for `bench {owner}` only")
            given[key] = value
    if not args.seconds > 0:
        raise UsageError(f"--seconds must be > 0, got {args.seconds}")
    if args.what == "head":
        from apes_arduino.bench import run_head_bench

        return emit(run_head_bench(**given))
    if args.what == "sim":
        from apes_sim.bench import run_render_bench

        return emit(run_render_bench(seconds=args.seconds, progress=True, **given))
    if args.what == "discovery":
        from apes_eval.discovery_bench import run_against, run_discovery_bench

        if args.against is not None:
            return emit(run_against(given.pop("against"), seconds=args.seconds, **given))
        if given:
            raise UsageError("--runs is for `bench discovery --against REV`")
        return emit(run_discovery_bench(seconds=args.seconds))
    if args.what == "matching":
        from spm.matching import bench

        if any(value < 1 for value in given.values()):
            raise UsageError(f"--nodes and --repeats must be >= 1, got {given}")
        return emit(bench(**{"n" if key == "nodes" else key: value for key, value in given.items()}))
    if args.what == "spm":
        from spm.bench import run_spm_bench

        return emit(run_spm_bench())
    if args.what == "recognition":
        from apes_eval.recognition_bench import run_recognition_bench

        return emit(run_recognition_bench(seconds=min(args.seconds, 5.0)))
    if args.what == "backbones":
        from object_recognition.backbone_bench import run_backbone_bench

        return emit(run_backbone_bench(progress=True, **given))
    raise UsageError(f"unknown benchmark '{args.what}'")


def _key_values(items: list[str], option: str, what: str) -> dict:
    """KEY=VALUE arguments as a dict, the values read as YAML (as in the config files)."""
    import yaml

    values = {}
    for item in items:
        key, sep, text = item.partition("=")
        if not sep:
            raise UsageError(f"{option} {item}: expected KEY=VALUE with {what} as KEY")
        try:
            values[key] = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            raise UsageError(f"{option} {item}: {exc}".splitlines()[0]) from None
    return values


def _int_list(text: str | None, option: str) -> list[int] | None:
    """Comma-separated integers (None: the option was not given)."""
    if not text:
        return None
    try:
        return [int(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise UsageError(f"{option} {text}: expected comma-separated integers") from None


def _exploration_params(args: argparse.Namespace) -> tuple[dict | None, object | None]:
    """--explorer KEY=VALUE as (ExplorerParams overrides, RunParams with the GazeLoopParams ones), the keys of
    config/exploration.yaml; (None, None): the shipped settings."""
    import dataclasses

    from apes_eval.exploration import RunParams
    from attentive_robot.exploration.explorer import ExplorerParams
    from attentive_robot.exploration.gaze_loop import GazeLoopParams

    if not args.explorer:
        return None, None
    parts: dict[type, dict] = {ExplorerParams: {}, GazeLoopParams: {}}
    for key, value in _key_values(args.explorer, "--explorer", "an exploration parameter").items():
        cls = next((c for c in parts if key in {f.name for f in dataclasses.fields(c)}), None)
        if cls is None:
            raise UsageError(f"--explorer {key}: not an exploration parameter (ExplorerParams, GazeLoopParams)")
        default = getattr(cls(), key)
        if isinstance(default, float) and isinstance(value, str | int) and not isinstance(value, bool):
            try:
                value = float(value)  # "inf", as the YAML reader does not
            except ValueError:
                pass
        parts[cls][key] = tuple(value) if isinstance(default, tuple) and isinstance(value, list) else value
    try:
        dataclasses.replace(ExplorerParams(), **parts[ExplorerParams])
        loop = dataclasses.replace(GazeLoopParams(), **parts[GazeLoopParams])
    except (TypeError, ValueError) as exc:
        raise UsageError(f"--explorer: {exc}") from None
    if parts[ExplorerParams].get("max_movements", 1) < 1:
        raise UsageError("--explorer max_movements: the evaluation needs at least 1")
    run = RunParams(loop=loop, render_width=320 if args.quick else 0) if parts[GazeLoopParams] else None
    return parts[ExplorerParams] or None, run


def _set_reach(args: argparse.Namespace) -> set[str]:
    """The stages whose parameters reach the evaluation that args name (apes_eval.stage_params.STAGES)."""
    from apes_eval.stage_params import STAGES

    if args.random_places is not None:
        return {"recognition": {"recognition"}, "spm": set(STAGES)}.get(args.what, set())
    if args.bag:
        return {"discovery": {"discovery"}, "spm": {"spm"}}.get(args.what, set())
    reach = {"discovery": {"discovery"}, "exploration": {"discovery", "exploration"}, "recognition": {"recognition"}}
    return reach.get(args.what, set(STAGES) if args.what == "spm" else set())


def _stage_sets(args: argparse.Namespace, explorer: dict | None = None) -> dict:
    """--set STAGE.KEY=VALUE as {stage: {key: value}} (apes_eval.stage_params.parse_sets), --explorer's
    ExplorerParams overrides under "exploration" first; exit 2 for a stage that does not reach this evaluation."""
    from apes_eval.stage_params import parse_sets

    try:
        sets = parse_sets(args.set)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    reach = _set_reach(args)
    for stage, values in sets.items():
        if stage not in reach:
            where = f"eval {args.what}" + (" --bag" if args.bag else "")
            where += " --random-places" if args.random_places is not None else ""
            takes = ", ".join(sorted(reach)) or "none"
            raise UsageError(
                f"--set {stage}.{next(iter(values))}: {stage} parameters do not reach {where} (its stages: {takes})"
            )
    if explorer:
        sets["exploration"] = {**explorer, **sets.get("exploration", {})}
    return sets


def _stages(sets: dict, thesis: bool = False):
    """The evaluations' parameters (apes_eval.stage_params.StageParams) on the shipped or the thesis's values."""
    from apes_eval.stage_params import stage_params

    try:
        return stage_params(sets, thesis=thesis)
    except ValueError as exc:
        raise UsageError(str(exc)) from None


def _place_model_kwargs(stages) -> dict:
    """eval_place_model's keyword arguments of every stage."""
    return dict(
        params=stages.spm_params,
        discovery_params=stages.discovery_params,
        explorer_overrides=stages.explorer_overrides,
        recognition_params=stages.recognition_params,
        unknown_threshold=stages.unknown_threshold,
    )


# The figures `eval spm --thesis` sets side by side (those of the run's result that has them).
THESIS_COMPARED = ("label_accuracy", "duplicate_rate", "match_precision", "coverage", "nodes", "correct_nodes")
THESIS_COMPARED += ("wrong_nodes", "matches")


def _beside_thesis(shipped: dict, thesis: dict, stages) -> dict:
    """The shipped run's figures with the thesis run's beside them: "thesis" (its figures, the same keys),
    "thesis_params" (what the thesis's parameters change) and "thesis_compared" ({key: {shipped, thesis}})."""
    from apes_eval.stage_params import describe

    keys = [k for k in shipped if k in thesis and (k in THESIS_COMPARED or k.removesuffix("_mean") in THESIS_COMPARED)]
    compared = {k: {"shipped": shipped[k], "thesis": thesis[k]} for k in keys}
    return {**shipped, "thesis": thesis, "thesis_params": describe(stages), "thesis_compared": compared}


def _eval_learning(args: argparse.Namespace) -> int:
    """./apes eval learning --scene S --novel A,B (apes_eval.learning_eval)."""
    from apes_eval.learning_eval import eval_learning
    from apes_sim.scene import load_scene

    if not args.novel:
        raise UsageError("eval learning needs --novel LABEL[,LABEL...]: the labels the first model never sees")
    _learner_rules(args)
    scene = args.scene or "lab"
    novel = [n.strip() for n in args.novel.split(",") if n.strip()]
    labels = {o.label for o in load_scene(scene).objects}
    absent = [n for n in novel if n not in labels]
    if absent:
        raise UsageError(f"--novel: {scene} has no {', '.join(absent)} (its labels: {', '.join(sorted(labels))})")
    data = args.data or str(ROOT / "out" / "dataset")
    if not args.first_bundle and not Path(data, "manifest.json").is_file():
        raise UsageError(f"no dataset at {data} (./apes train --default captures it; or give --data DIR)")
    return emit(
        eval_learning(
            scene,
            novel,
            data,
            cluster_min_size=args.cluster_min_size,
            max_size_m=args.max_size_m,
            min_unknown_probability=args.min_unknown_probability,
            min_height_m=args.min_height_m,
            max_below_floor_m=args.max_below_floor_m,
            quick=args.quick,
            progress=True,
            first_bundle=args.first_bundle,
            missions=args.missions,
        )
    )


def cmd_eval(args: argparse.Namespace) -> int:
    args.scenes, args.scene = args.scene or [], (args.scene or [None])[0]
    if len(args.scenes) > 1 and args.what != "recognition":
        raise UsageError(f"--scene: one scene for eval {args.what}; several for eval recognition only")
    if args.thesis and (
        args.what not in ("discovery", "exploration", "spm")
        or args.random_places is not None
        or (args.bag and args.what != "discovery")
    ):
        raise UsageError("--thesis is for eval discovery, and for eval exploration and spm in the simulator")
    if args.random_places is not None:
        return _eval_random_places(args)
    if args.what == "learning":
        return _eval_learning(args)
    if (args.explorer or args.seed is not None) and (args.what != "exploration" or args.bag):
        raise UsageError("--explorer and --seed are for eval exploration in the simulator")
    sets = _stage_sets(args)  # a bad --set, or one for a stage that does not reach the evaluation: exit 2 here
    if args.bag and args.what == "recognition":
        from apes_eval.bag_eval import eval_recognition_bag

        return emit(eval_recognition_bag(args.bag, args.bundle))
    if args.bag and args.what == "exploration":
        from apes_eval.bag_eval import eval_exploration_bag

        return emit(eval_exploration_bag(args.bag))
    if args.what == "discovery":
        params = _stages(sets, thesis=args.thesis).discovery_params
        if args.bag:  # a BagError is a ValueError: an input error (apes_eval.cli)
            from apes_eval.discovery_bag import eval_bag

            return emit(eval_bag(args.bag, params=params, max_frames=args.frames, progress=True))
        if args.video:
            if not Path(args.video).is_file():
                raise UsageError(f"no such video file: {args.video}")
            from apes_eval.discovery_video import eval_video

            return emit(
                eval_video(
                    args.video,
                    pan_deg=args.pan_deg,
                    tilt_deg=args.tilt_deg,
                    params=params,
                    progress=True,
                    pan_speed_deg=args.pan_speed_deg,
                    pan_window_speed_deg=args.pan_window_speed_deg,
                    estimate_motion=args.estimate_motion,
                    max_frames=args.frames,
                )
            )
        from apes_eval.discovery_scene import eval_scene

        return emit(
            eval_scene(
                args.scene or "lab",
                params=params,
                base_point=args.base_point,
                progress=True,
                depth_shadows=args.depth_shadows,
                **({} if args.frames is None else {"frames": args.frames}),
            )
        )
    if args.what == "exploration":
        from apes_eval.exploration import eval_exploration, eval_exploration_all

        overrides, run = _exploration_params(args)
        stages = _stages(_stage_sets(args, overrides), thesis=args.thesis)
        params = stages.discovery_params
        given = dict(explorer_overrides=stages.explorer_overrides, run=run)
        given.update({} if args.seed is None else {"seed": args.seed})
        if args.all_base_points:
            return emit(
                eval_exploration_all(
                    args.scene or "lab", quick=args.quick, discovery_params=params, progress=True, **given
                )
            )
        return emit(
            eval_exploration(
                args.scene or "lab",
                base_point=args.base_point,
                quick=args.quick,
                out_dir=args.out,
                progress=True,
                discovery_params=params,
                **given,
            )
        )
    if args.what == "recognition":
        from apes_eval.recognition import eval_recognition

        bps = _int_list(args.base_points, "--base-points")
        stages = _stages(sets)
        recognition = dict(recognition_params=stages.recognition_params, unknown_threshold=stages.unknown_threshold)
        bundle = args.bundle or _default_bundle()
        return emit(eval_recognition(args.scenes or None, bundle, bps, args.quick, progress=True, **recognition))
    if args.what == "spm" and args.bag:
        from apes_eval.bag_eval import eval_place_model_bag

        return emit(eval_place_model_bag(args.bag, args.bundle, params=_stages(sets).spm_params))
    if args.what == "places":
        raise UsageError("eval places needs --random-places K --seed S")
    if args.what == "spm":
        from apes_eval.place_model import eval_place_model, eval_place_model_spread

        bps = _int_list(args.base_points, "--base-points")
        common = dict(
            bundle=args.bundle or _default_bundle(),
            base_points=bps,
            quick=args.quick,
            progress=True,
            second_looks=not args.no_second_looks,
            use_depth=not args.no_depth,
        )
        shipped = _stages(sets)
        thesis = _stages(sets, thesis=True) if args.thesis else None  # both checked before the first mission
        if args.start_pans:
            if args.out:
                raise UsageError("--out: one mission's files; not with --start-pans")
            try:
                pans = [float(x) for x in args.start_pans.split(",")]
            except ValueError:
                raise UsageError(f"--start-pans {args.start_pans}: expected comma-separated degrees") from None

            def evaluate(stages, out):
                return eval_place_model_spread(args.scene or "lab", pans, **common, **_place_model_kwargs(stages))
        else:

            def evaluate(stages, out):
                kw = _place_model_kwargs(stages)
                return eval_place_model(args.scene or "lab", out_dir=out, **common, **kw)

        figures = evaluate(shipped, args.out)
        if thesis is None:
            return emit(figures)
        log("apes eval spm: the same mission with the thesis's parameters of every stage")
        beside = evaluate(thesis, Path(args.out) / "thesis" if args.out else None)
        return emit(_beside_thesis(figures, beside, thesis))
    raise UsageError(f"unknown evaluation '{args.what}'")


def cmd_sweep(args: argparse.Namespace) -> int:
    """./apes sweep --scene S [--out DIR]: the thesis's Fig. 3.5, the place model over N_r x tau_d (apes_eval.sweep)."""
    import math

    from apes_eval.sweep import THESIS_EDGE_RADII_DEG, THESIS_MAX_EDGES, run_sweep

    max_edges = _int_list(args.max_edges, "--max-edges") or list(THESIS_MAX_EDGES)
    try:
        radii = [float(x) for x in args.edge_radii.split(",") if x.strip()] if args.edge_radii else []
    except ValueError:
        raise UsageError(f"--edge-radii {args.edge_radii}: expected comma-separated degrees") from None
    if any(n < 1 for n in max_edges) or not all(d > 0 and math.isfinite(d) for d in radii):
        raise UsageError(f"--max-edges {max_edges}, --edge-radii {radii}: N_r must be >= 1 and tau_d > 0 deg")
    args.what, args.bag, args.random_places = "spm", None, None  # --set: what reaches eval spm in the simulator
    stages = _stages(_stage_sets(args))
    kw = _place_model_kwargs(stages)
    spm_params = kw.pop("params")
    out = Path(args.out or ROOT / "out" / f"sweep_{Path(args.scene).stem}")
    summary = run_sweep(
        args.scene,
        out,
        max_edges,
        radii or list(THESIS_EDGE_RADII_DEG),
        spm_params=spm_params,
        progress=True,
        bundle=args.bundle or _default_bundle(),
        quick=args.quick,
        **kw,
    )
    log(f"apes sweep: wrote {', '.join(summary['files'].values())}")
    return emit(summary)


def _eval_random_places(args: argparse.Namespace) -> int:
    """eval recognition|spm --random-places K --seed S: the evaluation on K random places never trained on."""
    from apes_eval.random_places import RECOGNITION_KEYS, SPM_KEYS, eval_random_places, evaluation_seeds

    if args.what not in ("recognition", "spm", "places"):
        raise UsageError("--random-places is for eval recognition, spm and places")
    for name, given in (("--scene", args.scene), ("--bag", args.bag), ("--base-points", args.base_points)):
        if given:
            raise UsageError(f"{name}: not with --random-places (each place is evaluated on all its base points)")
    if args.seed is None:
        raise UsageError("--random-places needs --seed S (the first evaluation place's)")
    evaluation_seeds(args.random_places, args.seed)  # a bad count or a training seed: exit 2 before any work
    stages = _stages(_stage_sets(args))
    bundle = args.bundle or _default_bundle()
    if args.what == "places":
        return emit({"evaluation": "places", "places": args.random_places, "bundle": bundle, **_places(args, bundle)})
    if args.what == "recognition":
        from apes_eval.recognition import eval_recognition

        def evaluate(scene):
            kw = dict(recognition_params=stages.recognition_params, unknown_threshold=stages.unknown_threshold)
            return eval_recognition([scene], bundle, None, args.quick, **kw)

        keys = RECOGNITION_KEYS
    else:
        from apes_eval.place_model import eval_place_model

        def evaluate(scene):
            return eval_place_model(
                scene,
                bundle=bundle,
                quick=args.quick,
                second_looks=not args.no_second_looks,
                use_depth=not args.no_depth,
                **_place_model_kwargs(stages),
            )

        keys = SPM_KEYS
    result = eval_random_places(args.random_places, args.seed, evaluate, keys, progress=True)
    return emit({"evaluation": args.what, "places": args.random_places, "bundle": bundle, **result})


def _places(args: argparse.Namespace, bundle: str) -> dict:
    """eval places --random-places K --seed S (apes_eval.random_places.eval_place_recognition)."""
    from apes_eval.random_places import eval_place_recognition, place_model_mission, rank_places

    mission = place_model_mission(bundle, args.quick)
    return eval_place_recognition(args.random_places, args.seed, mission, rank_places, progress=True)


def _default_bundle() -> str:
    from object_recognition.recognizer import DEFAULT_BUNDLE

    return str(DEFAULT_BUNDLE)


def _check_output_folder(out: str, inputs: Sequence[str], force: bool, replaceable: Callable[[Path], bool]) -> None:
    """An output folder that would replace or delete what the user did not ask for is a usage error: an existing
    file, one of the inputs or a folder holding or inside one, a folder of something else (not replaceable(path)),
    and, without --force, even a folder it may replace."""
    path = Path(out).expanduser().resolve()
    if path.exists() and not path.is_dir():
        raise UsageError(f"--out {out} is an existing file: give a folder")
    for given in inputs:
        source = Path(given).expanduser().resolve()
        if path == source or source in path.parents or path in source.parents:
            raise UsageError(f"--out {out} would replace the input {given}: give another folder")
    if path.is_dir() and any(path.iterdir()):
        if not replaceable(path):
            raise UsageError(f"--out {out} is a folder of something else: give a new or empty folder")
        if not force:
            raise UsageError(f"--out {out} exists: --force replaces it")


def cmd_train(args: argparse.Namespace) -> int:
    """./apes train: a model bundle from an ImageFolder tree (object_recognition.training)."""
    from object_recognition.backbone import load_backbone
    from object_recognition.training import TrainParams, train

    if args.default:
        # The shipped model, from scratch: the training scenes captured, then trained.
        import tempfile

        from apes_eval.dataset import capture
        from apes_eval.recognition import CAPTURE, RANDOM_PLACES, training_scenes

        args.data = args.data or str(ROOT / "out" / "dataset")
        args.out = args.out or _default_bundle()
        with tempfile.TemporaryDirectory(prefix="apes_train_") as tmp:
            for scene, base_points in training_scenes(tmp):
                if base_points is not None:  # a bundled room with its added viewpoints, densely
                    log(f"apes train: capturing {scene.name} at base points {base_points} into {args.data}")
                    capture(scene, args.data, base_points, progress=True, **CAPTURE)
                else:
                    log(f"apes train: capturing {scene.name} (of {RANDOM_PLACES} random places) into {args.data}")
                    capture(scene, args.data, progress=True)
    if not args.data or not args.out:
        raise UsageError("train needs --data DIR and --out BUNDLE (or --default)")
    if not Path(args.data).is_dir():
        raise UsageError(f"no dataset folder {args.data}")
    # --default rebuilds the shipped bundle in place: asked for by the command itself
    _check_output_folder(args.out, [args.data], args.force or args.default, lambda p: (p / "meta.json").is_file())
    from object_recognition.params import RecognitionParams

    given = {"epochs": args.epochs, "seed": args.seed, "unknown_threshold": args.unknown_threshold}
    given["hidden"] = args.hidden
    params = TrainParams(**{k: v for k, v in given.items() if v is not None})
    rec = RecognitionParams()
    backbone = load_backbone(
        args.backbone or rec.backbone, input_size=args.input_size or rec.input_size, weights=args.weights
    )
    command = " ".join(["./apes", "train", *sys.argv[2:]]) if sys.argv[1:2] == ["train"] else "./apes train"
    report = train(args.data, args.out, backbone, params, command=command, progress=True)
    return emit({k: v for k, v in report.items() if k != "validation"} | _validation_summary(report))


def _validation_summary(report: dict) -> dict:
    val = report.get("validation") or {}
    return {
        "val_accuracy": val.get("accuracy"),
        "val_mean_precision": val.get("mean_precision"),
        "val_per_class": val.get("per_class"),
    }


def cmd_place(args: argparse.Namespace) -> int:
    """./apes place list|show|export|recognize: the place database at a terminal, without a ROS master."""
    import math

    from spm.database import PlaceDatabase
    from spm.graph_file import read_graph
    from spm.params import SpmParams
    from spm.place_recognition import recognize_place

    path = Path(args.database or SpmParams().database).expanduser()
    if not path.is_file():
        raise UsageError(f"no place database at {path}")
    if args.action == "recognize" and not args.ssm:
        raise UsageError("place recognize needs --ssm FILE")
    ssm = read_graph(args.ssm)[0] if args.action == "recognize" else None  # a bad file fails before the database
    db = PlaceDatabase(path, read_only=True)  # these commands only read: nothing is written to or beside the file
    if args.action == "list":
        return emit({"database": str(path), "places": db.places()})
    if args.action == "recognize":
        result = recognize_place(ssm, {p["name"]: db.load(p["name"]) for p in db.places()}).as_dict()
        named = result["place"] or "no stored place"
        log(f"apes place: {named} (confidence {result['confidence']:.3f}, margin {result['margin']:.3f})")
        return emit({"ssm": str(args.ssm), "database": str(path), **result})
    if not args.place:
        raise UsageError(f"place {args.action} needs a place name")
    try:
        if args.action == "show":
            g = db.load(args.place)
            nodes = [
                {
                    "id": k,
                    "label": str(g.labels[k]),
                    "pan_deg": round(math.degrees(g.pan[k]), 3),
                    "tilt_deg": round(math.degrees(g.tilt[k]), 3),
                    "observations": int(g.counts[k]),
                    "probability": round(float(g.probabilities[k]), 4),
                    "range_m": round(float(g.ranges[k]), 3) if math.isfinite(g.ranges[k]) else None,
                }
                for k in range(len(g))
            ]
            return emit({"place": args.place, "nodes": nodes, "edges": sorted([list(e) for e in g.edges])})
        if not args.out:
            from spm.database import check_place_name

            try:  # the default file is named after the place: a name that would leave this folder needs --out
                check_place_name(args.place)
            except ValueError as err:
                raise UsageError(f"{err}: give --out FILE") from None
        out = Path(args.out or f"{args.place}.{args.format}")
        (db.export_graphml if args.format == "graphml" else db.export_json)(args.place, out)
        log(f"apes place: wrote {out}")
        return emit({"place": args.place, "format": args.format, "path": str(out.resolve())})
    except KeyError as err:
        raise UsageError(str(err).strip("'\"")) from None


def cmd_report(args: argparse.Namespace) -> int:
    """./apes report: the HTML page of a mission's output folder, or of a stored place."""
    from apes_eval.report import write_html_report

    if sum(bool(x) for x in (args.mission, args.place, args.bag)) != 1:
        raise UsageError("report needs one of --mission DIR, --place NAME, --bag FILE")
    if args.bag:
        from apes_eval.bag_report import report_from_bag

        if not args.out:
            raise UsageError("report --bag needs --out DIR")
        summary = report_from_bag(args.bag, args.out)
        page = Path(args.out) / "report.html"
        log(f"apes report: wrote {page}")
        return emit({"report": str(page.resolve()), "base_points": [b["base_point"] for b in summary["base_points"]]})
    if args.mission:
        folder = Path(args.mission)
        if not folder.is_dir():
            raise UsageError(f"no mission folder {folder}")
        page = write_html_report(folder)
        log(f"apes report: wrote {page}")
        return emit({"report": str(page.resolve())})
    from apes_eval.report import write_place_report
    from spm.database import PlaceDatabase
    from spm.params import SpmParams

    path = Path(args.database or SpmParams().database).expanduser()
    if not path.is_file():
        raise UsageError(f"no place database at {path}")
    if not args.out:
        raise UsageError("report --place needs --out DIR")
    with PlaceDatabase(path, read_only=True) as db:
        try:
            graph = db.load(args.place)
        except KeyError as err:
            raise UsageError(str(err).strip("'\"")) from None
    page = write_place_report(args.out, args.place, graph)
    log(f"apes report: wrote {page}")
    return emit({"report": str(page.resolve()), "place": args.place, "nodes": len(graph)})


def cmd_scene(args: argparse.Namespace) -> int:
    """./apes scene random --seed N [--out FILE]: a random place as a scene file (apes_sim.random_scene)."""
    from apes_sim.random_scene import write_random_scene

    if args.seed is None or args.seed < 0:
        raise UsageError(f"scene random needs --seed N >= 0, got {args.seed}")
    out = Path(args.out) if args.out else ROOT / "out" / "scenes" / f"random_{args.seed}.yaml"
    if args.out and out.is_dir():
        raise UsageError(f"--out {args.out} is a folder: give the scene file to write")
    if args.out and out.exists() and not args.force:  # the default file is this command's own: written again
        raise UsageError(f"--out {args.out} exists: --force replaces it")
    summary = write_random_scene(args.seed, out)
    log(f"apes scene: {summary['objects']} objects of {len(summary['classes'])} classes in {summary['scene']}")
    return emit(summary)


DEFAULT_UNKNOWN_STORE = "~/.ros/apes/unknown"


def cmd_learn(args: argparse.Namespace) -> int:
    """./apes learn clusters [--store DIR] [--out DIR]: the clusters of unknown candidates a store holds
    (object_recognition.unknown_store), with a montage PNG of each cluster's crops (thesis Fig. 4.4).
    ./apes learn rename NEW_OBJECT_N NAME: a learned class named, in its bundle and in the stored place models."""
    if args.bag:
        from apes_eval.learning_bag import learn_from_bag

        if args.action or not args.out:
            raise UsageError("learn --bag FILE takes --out DIR and no action")
        _learner_rules(args)
        out = learn_from_bag(
            args.bag,
            args.out,
            args.bundle,
            cluster_min_size=args.cluster_min_size,
            min_unknown_probability=args.min_unknown_probability,
            min_height_m=args.min_height_m,
            head_height_m=args.head_height_m,
            max_below_floor_m=args.max_below_floor_m,
        )
        log(f"apes learn: {len(out['clusters'])} clusters ({out['complete']} complete) of {out['stored']} candidates")
        return emit(out)
    if not args.action:
        raise UsageError("learn needs an action (clusters, export, rename) or --bag FILE --out DIR")
    if args.action == "rename":
        return _learn_rename(args)
    if args.action == "export":
        return _learn_export(args)
    from apes_common.files import write_atomic
    from object_recognition.unknown_store import StoreError, UnknownStore, montage

    folder = Path(os.path.expanduser(args.store))
    try:
        store = UnknownStore.existing(folder)
    except StoreError as err:
        raise UsageError(str(err)) from None
    clusters = store.listing()
    if args.out:
        import cv2

        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        for c in clusters:
            ok, png = cv2.imencode(".png", cv2.cvtColor(montage(store.members(c["cluster"])), cv2.COLOR_RGB2BGR))
            if ok:
                c["montage"] = str(write_atomic(out / f"cluster_{c['cluster']:03d}.png", png.tobytes()))
    done = sum(c["status"] == "complete" for c in clusters)
    log(f"apes learn: {len(clusters)} clusters in {folder}, {done} complete")
    return emit(
        {
            "store": str(folder),
            "threshold": store.clusters.threshold,
            "min_size": store.clusters.min_size,
            "clusters": clusters,
            "purity": None,  # the store holds no ground truth; the evaluation measures it
        }
    )


def _learn_export(args: argparse.Namespace) -> int:
    """./apes learn export K NAME --store DIR --data DATASET: cluster K's crops into DATASET/NAME/, a class of an
    ImageFolder dataset for ./apes train (a cluster the user named; crops there already are kept)."""
    from object_recognition.unknown_store import StoreError, UnknownStore

    if len(args.names) != 2 or not args.data:
        raise UsageError("learn export takes a cluster and a class name, and --data DATASET")
    cluster, name = args.names
    if not cluster.isdigit():
        raise UsageError(f"learn export: the cluster is a number (./apes learn clusters lists them), not {cluster!r}")
    if not name or name in {".", ".."} or "/" in name or name.startswith("new_object_"):
        raise UsageError(f"learn export: {name!r} is not a class name to train (a folder name, no new_object_<n>)")
    folder = Path(os.path.expanduser(args.store))
    try:
        store = UnknownStore.existing(folder)
    except StoreError as err:
        raise UsageError(str(err)) from None
    k = int(cluster)
    if k >= len(store.clusters.clusters):
        raise UsageError(f"learn export: {folder} has clusters 0..{len(store.clusters.clusters) - 1}, not {k}")
    crops = [p for p in store.members(k) if p.is_file()]
    target = Path(os.path.expanduser(args.data)) / name
    target.mkdir(parents=True, exist_ok=True)
    added = 0
    for crop_file in crops:
        dest = target / crop_file.name
        if not dest.exists():
            shutil.copyfile(crop_file, dest)
            added += 1
    log(f"apes learn: cluster {k}: {added} crops added to {target} ({len(crops) - added} there already)")
    return emit({"cluster": k, "class": name, "folder": str(target), "crops": len(crops), "added": added})


def _learn_rename(args: argparse.Namespace) -> int:
    from object_recognition.bundle import BundleError, load_bundle, save_bundle
    from object_recognition.learning import rename_class, serving_bundle
    from spm.database import DatabaseError, PlaceDatabase
    from spm.params import SpmParams

    if len(args.names) != 2:
        raise UsageError("learn rename takes two names: the learned class (new_object_<n>) and its new name")
    old, new = args.names
    path = args.bundle or serving_bundle(os.path.expanduser(args.learning))
    if not path:
        raise UsageError(f"no learned bundle in {args.learning}: give --bundle DIR")
    database = os.path.expanduser(args.database or SpmParams().database)
    try:
        bundle = load_bundle(path)
        with PlaceDatabase(database) as db:  # opened (and checked) before the bundle changes
            if not (new in bundle.labels and old not in bundle.labels):  # else done by an earlier, interrupted run
                save_bundle(rename_class(bundle, old, new), path)
            nodes = db.rename_label(old, new)
    except (BundleError, DatabaseError, ValueError) as err:
        raise UsageError(str(err)) from None
    log(f"apes learn: {old} is now {new} in {path} and in {nodes} nodes of {database}")
    log("apes learn: a running recogniser serves it after rosservice call /recognizer/load_bundle")
    return emit({"bundle": str(path), "old": old, "new": new, "nodes_renamed": nodes, "database": database})


def cmd_dataset(args: argparse.Namespace) -> int:
    """./apes dataset capture: crops of a scene's base points into an ImageFolder dataset; ./apes dataset sizes:
    the view sizes of a dataset captured before they existed (apes_eval.dataset)."""
    from apes_eval.dataset import add_view_sizes, capture

    if args.action == "sizes":
        import tempfile

        from apes_eval.recognition import training_scenes
        from apes_sim.scene import load_scene

        if not args.data:
            raise UsageError("dataset sizes needs --data DIR")
        with tempfile.TemporaryDirectory(prefix="apes_sizes_") as tmp:
            scenes = [load_scene(s) for s in args.scene] if args.scene else [s for s, _ in training_scenes(tmp)]
            return emit(add_view_sizes(args.data, scenes, progress=True))
    if not args.scene or not args.out:
        raise UsageError("dataset capture needs --scene S and --out DIR")
    if len(args.scene) > 1:
        raise UsageError("dataset capture takes one --scene")
    args.scene = args.scene[0]

    classes = [c.strip() for c in args.classes.split(",") if c.strip()] if args.classes else None
    given = {k: getattr(args, k) for k in ("frames", "step_deg", "every", "per_class", "seed")}
    return emit(
        capture(
            args.scene,
            args.out,
            _int_list(args.base_points, "--base-points"),
            classes=classes,
            progress=True,
            **{k: v for k, v in given.items() if v is not None},
        )
    )


def cmd_demo(args: argparse.Namespace) -> int:
    """The mission on the simulated robot, through roslaunch (a private master), outputs under --out."""
    out = Path(args.out).resolve()
    if not args.hold >= 0:
        raise UsageError(f"--hold must be >= 0 s, got {args.hold}")
    if not args.timeout > 0:
        raise UsageError(f"--timeout must be > 0 s, got {args.timeout}")
    if args.base_points == "all":
        from apes_sim.scene import load_scene

        args.base_points = json.dumps(list(range(len(load_scene(args.scene).base_points))))
    # checked against the scene before anything starts: [0, 1] or 0,1
    bps = _base_points_of(args.scene, args.base_points.strip().removeprefix("[").removesuffix("]"))
    args.base_points = json.dumps(bps)
    out.mkdir(parents=True, exist_ok=True)
    # an earlier run's must not pass for this one's
    for old in ("summary.json", "mission.bag", "mission.bag.active", "missions.jsonl"):
        (out / old).unlink(missing_ok=True)
    from apes_eval.replay import free_port, private_ros_env  # spm.database with it: only for the commands that launch

    port = free_port()
    env = private_ros_env(port)
    cmd = [
        "roslaunch",
        "-p",
        str(port),
        "apes_eval",
        "demo.launch",
        f"scene:={args.scene}",
        f"out_dir:={out}",
        f"head:={args.head}",
        f"base_points:={args.base_points}",
        f"max_movements:={args.max_movements}",
        f"camera_width:={args.camera_width}",
        f"record:={'false' if args.no_record else 'true'}",
        f"gui:={'true' if args.gui else 'false'}",
        f"hold_s:={args.hold}",
    ]
    log(f"apes demo: {' '.join(cmd)}")
    status = _run_launch(cmd, env, args.timeout)  # stopped as by Ctrl-C past the timeout: its nodes end too
    if status is None:
        raise CommandFailed(f"the mission did not finish within {args.timeout:.0f} s")
    summary = out / "summary.json"
    if not summary.exists():
        raise CommandFailed(f"the mission ended (roslaunch exit {status}) without writing {summary}")
    figures = json.loads(summary.read_text())
    if figures.get("errors"):
        raise CommandFailed(f"{'; '.join(figures['errors'])} (outputs of the base points before it in {out})")
    log(f"apes demo: outputs in {out}")
    return emit(figures)


def cmd_soak(args: argparse.Namespace) -> int:
    """Missions back to back (demo.launch missions:=0) for --minutes, every node's RSS and open descriptors sampled
    (apes_eval.soak); soak.csv, soak.png and the growths after the first mission."""
    import time

    from apes_common.files import write_atomic
    from apes_eval import soak
    from apes_eval.replay import DemoLaunch
    from apes_eval.stitching import save_rgb
    from apes_sim.scene import load_scene

    if not args.minutes > 0 or not args.sample_s > 0:
        raise UsageError(f"--minutes and --sample-s must be > 0, got {args.minutes} and {args.sample_s}")
    load_scene(args.scene)  # a bad scene: exit 2 before anything starts
    out = Path(args.out).resolve()
    _check_output_folder(args.out, [], True, lambda p: (p / "soak.json").is_file() or (p / "missions.jsonl").is_file())
    out.mkdir(parents=True, exist_ok=True)
    for old in ("missions.jsonl", "soak.json", "soak.csv", "soak.png", "summary.json"):
        (out / old).unlink(missing_ok=True)
    for old in ("unknown", "learning"):  # an earlier soak's learner: this one starts from the shipped model
        shutil.rmtree(out / old, ignore_errors=True)
    more = ["learning:=true"] if args.learning else []
    launch = DemoLaunch(out, args.scene, missions=0, record=False, head=args.head, log_name="soak.log", args=more)
    log(f"apes soak: {' '.join(launch.cmd)} (output in {out / 'soak.log'})")
    samples: list = []
    try:
        end = time.monotonic() + 60.0 * args.minutes
        while time.monotonic() < end and launch.alive():
            samples += soak.sample_tree(launch.proc.pid, time.time())
            time.sleep(args.sample_s)
    finally:
        launch.stop()  # every node stops as by Ctrl-C
    proc = launch.proc
    missions = launch.missions()
    if proc.returncode not in (0, None) and not missions:
        raise CommandFailed(f"the launch ended (exit {proc.returncode}) before a mission did: see {out / 'soak.log'}")
    if not missions:
        raise CommandFailed(f"no mission ended within {args.minutes:g} min: see {out / 'soak.log'}")
    marks = [m["time"] for m in missions]
    figures = soak.growth(samples, since=marks[0])
    write_atomic(out / "soak.csv", soak.samples_csv(samples))
    save_rgb(out / "soak.png", soak.draw(samples, marks))
    result = {
        "minutes": args.minutes,
        "scene": args.scene,
        "learning": bool(args.learning),
        "missions": len(missions),
        "mission_errors": sum(len(m.get("errors") or []) for m in missions),
        "samples": len(samples),
        **figures,
        "outputs": [str(out / n) for n in ("soak.csv", "soak.png", "soak.json")],
    }
    write_atomic(out / "soak.json", json.dumps(result, indent=1) + "\n")
    return emit(result)


def cmd_faults(args: argparse.Namespace) -> int:
    """Faults injected into simulated missions, against a fault-free run (apes_eval.faults)."""
    from apes_eval.faults import run_faults
    from apes_sim.scene import load_scene

    if args.missions < 1:
        raise UsageError(f"--missions must be at least 1, got {args.missions}")
    load_scene(args.scene)  # a bad scene: exit 2 before anything starts
    out = Path(args.out).resolve()
    _check_output_folder(args.out, [], True, lambda p: (p / "faults.json").is_file() or (p / "reference").is_dir())
    for old in ("reference", "faulted", "work", "faults.json"):  # an earlier run's must not pass for this one's
        target = out / old
        shutil.rmtree(target) if target.is_dir() else target.unlink(missing_ok=True)
    try:
        result = run_faults(out, ROOT, seed=args.seed, scene=args.scene, missions=args.missions, progress=log)
    except RuntimeError as err:
        raise CommandFailed(str(err)) from None
    return emit({k: v for k, v in result.items() if k != "records"})


# The files of an earlier rehearsal that must not pass for this one's: its summary, its bag and its place database
# (with SQLite's write-ahead log: a stale one would be read back into a new database of the same name).
REHEARSAL_STALE = ("rehearsal.json", "mission.bag", "mission.bag.active", "places.db", "places.db-wal")
REHEARSAL_STALE += ("places.db-shm", "places.db-journal")
REHEARSAL_PLACE = "rehearsal"  # rehearse.launch's place name


def _base_points_of(scene_name: str, text: str | None, option: str = "--base-points") -> list[int]:
    """--base-points as the ids of base points of the scene, in order: one-line usage errors otherwise."""
    from apes_sim.scene import load_scene

    bps = _int_list(text, option)
    if not bps:
        raise UsageError(f"{option} {text!r}: expected comma-separated integers, e.g. 0,1")
    twice = sorted({b for b in bps if bps.count(b) > 1})
    if twice:
        raise UsageError(f"{option} {text}: base point {twice[0]} given twice")
    scene = load_scene(scene_name)  # an unknown scene: a SceneError, exit 2
    n = len(scene.base_points)
    for b in bps:
        if not 0 <= b < n:
            raise UsageError(f"{option} {text}: {scene.name} has base points 0..{n - 1}, not {b}")
    return bps


def _run_launch(cmd: list[str], env: dict, timeout: float) -> int | None:
    """roslaunch cmd as a subprocess, its output on stderr; its exit status, or None when it ran past timeout (it
    is then stopped as Ctrl-C stops it, SIGINT, so that its nodes end too). A Ctrl-C or SIGTERM of this command
    stops it the same way before the KeyboardInterrupt goes on."""
    import signal
    import time

    from apes_common.processes import interrupt

    def stop(proc: subprocess.Popen) -> None:
        interrupt(proc, timeout_s=40.0)  # roslaunch's own escalation: SIGINT, 15 s, SIGTERM, 2 s, SIGKILL

    def terminated(signum, frame):
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, terminated)
    proc = subprocess.Popen(cmd, stdout=sys.stderr, stderr=sys.stderr, env=env)
    try:
        deadline = time.monotonic() + timeout
        while proc.poll() is None:
            if time.monotonic() >= deadline:
                stop(proc)
                return None
            time.sleep(0.2)
        return proc.returncode
    except KeyboardInterrupt:
        stop(proc)
        raise
    finally:
        signal.signal(signal.SIGTERM, previous)


def _bag_replayable(out: Path, merges: int) -> tuple[bool, dict]:
    """Whether OUT/mission.bag replayed (apes_eval.replay.replay_bag into OUT/replay) gives the rehearsal's stored
    place model (OUT/places.db, place "rehearsal") again; with the node counts of both."""
    from apes_eval.replay import replay_bag, same_place_model
    from spm.database import PlaceDatabase

    bag = out / "mission.bag"
    if not bag.is_file():
        log(f"apes rehearse: no bag at {bag}: not replayable")
        return False, {}
    with PlaceDatabase(out / "places.db") as db:
        try:
            stored = db.load(REHEARSAL_PLACE)
        except KeyError:
            log(f"apes rehearse: no place {REHEARSAL_PLACE!r} stored in {out / 'places.db'}: nothing to compare with")
            return False, {}
    shutil.rmtree(out / "replay", ignore_errors=True)  # an earlier replay's database would pass for this one's
    log(f"apes rehearse: replaying {bag} ({merges} base points)")
    replayed, replay_log = replay_bag(bag, out / "replay", merges=merges)
    nodes = {"place_nodes": len(stored), "replay_nodes": None if replayed is None else len(replayed)}
    if replayed is None:
        log(f"apes rehearse: the replay did not merge {merges} base points (its log: {replay_log})")
        return False, nodes
    same = same_place_model(stored, replayed)
    if not same:
        log(f"apes rehearse: the replay's place model differs from the stored one (its log: {replay_log})")
    return same, nodes


def cmd_rehearse(args: argparse.Namespace) -> int:
    """The robot's own launch file (spm explore_place.launch) rehearsed on the simulated robot with a scripted
    operator (apes_eval rehearse.launch, a private master); --record: the mission's bag replayed and its place model
    compared with the stored one."""
    import time

    t0 = time.monotonic()
    out = Path(args.out).resolve()
    for name in ("max_movements", "camera_width"):
        if getattr(args, name) < 0:
            raise UsageError(f"--{name.replace('_', '-')} must be >= 0, got {getattr(args, name)}")
    if not args.timeout > 0:
        raise UsageError(f"--timeout must be > 0 s, got {args.timeout}")
    bps = _base_points_of(args.scene, args.base_points)
    out.mkdir(parents=True, exist_ok=True)
    for old in REHEARSAL_STALE:  # the mission must start anew: a stored one would be over, or resumed
        (out / old).unlink(missing_ok=True)
    from apes_eval.replay import free_port, private_ros_env  # spm.database with it: only for the commands that launch

    port = free_port()
    env = private_ros_env(port)
    cmd = ["roslaunch", "-p", str(port), "apes_eval", "rehearse.launch", f"scene:={args.scene}"]
    cmd += [f"base_points:={json.dumps(bps)}", f"out_dir:={out}", f"head:={args.head}"]
    cmd += [f"max_movements:={args.max_movements}", f"camera_width:={args.camera_width}"]
    cmd += [f"record:={'true' if args.record else 'false'}"]
    log(f"apes rehearse: {' '.join(cmd)}")
    try:
        rc = _run_launch(cmd, env, args.timeout)
    except KeyboardInterrupt:
        raise CommandFailed(f"interrupted; the rehearsal's files in {out}") from None
    path = out / "rehearsal.json"
    summary = json.loads(path.read_text()) if path.is_file() else None
    if rc is None:
        merged = "" if summary is None else f" ({summary['base_points_merged']} of {len(bps)} base points merged)"
        raise CommandFailed(f"the rehearsal did not finish within {args.timeout:.0f} s{merged}")
    if summary is None:
        raise CommandFailed(f"the rehearsal ended (roslaunch exit {rc}) without writing {path}")
    from spm.database import PlaceDatabase

    mission = None
    if (out / "places.db").is_file():
        with PlaceDatabase(out / "places.db") as db:
            mission = db.mission(REHEARSAL_PLACE)
    result = {"scene": args.scene, "head": args.head, "out": str(out), **summary}
    result["rehearsal_wall_s"] = summary.get("wall_s")
    result["mission_status"] = None if mission is None else mission["status"]
    result["bag_replayable"] = None
    if args.record:
        merges = int(summary["base_points_merged"])
        result["bag_replayable"], nodes = _bag_replayable(out, merges) if merges > 0 else (False, {})
        result.update(nodes)
    result["wall_s"] = round(time.monotonic() - t0, 1)
    if result["explored_without_go"] or result["place_mission_starts"] != 1:
        log(
            f"apes rehearse: {result['explored_without_go']} base points explored without the operator's go, "
            f"place_mission started {result['place_mission_starts']} times"
        )
    log(f"apes rehearse: {summary['base_points_merged']} of {len(bps)} base points merged; files in {out}")
    return emit(result)


def _learner_rules(args: argparse.Namespace):
    """The learner's storage rules the arguments give (object_recognition.learning.StorageRules), checked before
    anything is read or written."""
    from object_recognition.learning import StorageRules

    try:
        return StorageRules(
            getattr(args, "max_size_m", LearnerNodeParams.max_size_m),
            args.min_unknown_probability,
            args.min_height_m,
            args.max_below_floor_m,
        )
    except ValueError as err:
        raise UsageError(str(err)) from None


def add_learner_rules(p: argparse.ArgumentParser, scope: str) -> None:
    """--cluster-min-size, --min-unknown-probability, --min-height-m and --max-below-floor-m with the learner node's
    defaults (LearnerNodeParams)."""
    p.add_argument(
        "--cluster-min-size",
        type=int,
        default=LearnerNodeParams.cluster_min_size,
        help=f"{scope}: tau_c, members that make a cluster complete, a class",
    )
    p.add_argument(
        "--min-unknown-probability",
        type=float,
        default=LearnerNodeParams.min_unknown_probability,
        help=f"{scope}: unknown candidates whose unknown class is less sure are not clustered (0: all)",
    )
    p.add_argument(
        "--min-height-m",
        type=float,
        default=LearnerNodeParams.min_height_m,
        help=f"{scope}: unknown candidates whose point lies lower above the floor are not clustered (0: off)",
    )
    p.add_argument(
        "--max-below-floor-m",
        type=float,
        default=LearnerNodeParams.max_below_floor_m,
        help=f"{scope}: nor those whose lower edge, upright at their range, lies more below the floor (0: off)",
    )


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="apes", description="APES: semantic place models from visual exploration.")
    commands = "{demo,rehearse,soak,faults,bench,eval,sweep,train,dataset,place,report,scene,learn}"
    sub = p.add_subparsers(dest="command", required=True, metavar=commands)

    demo = sub.add_parser("demo", help="run the mission on the simulated robot, outputs under out/demo/")
    demo.add_argument("--scene", default="lab", help="bundled scene name or scene file")
    demo.add_argument("--out", default=str(ROOT / "out" / "demo"), help="output folder")
    demo.add_argument("--head", default="simavr", choices=["simavr", "ideal"], help="the firmware in simavr or ideal")
    demo.add_argument(
        "--base-points", default="all", help="base points to explore, in order, e.g. [0,1] (default: all of the scene)"
    )
    demo.add_argument(
        "--max-movements", type=int, default=0, help="movements per base point; 0 = the exploration's configured value"
    )
    demo.add_argument("--camera-width", type=int, default=0, help="camera image width; 0 = the scene's")
    demo.add_argument("--timeout", type=float, default=1800.0, help="give up after this many seconds")
    demo.add_argument("--no-record", action="store_true", help="do not record the mission to OUT/mission.bag")
    demo.add_argument("--gui", action="store_true", help="open rviz with the shipped configuration")
    demo.add_argument(
        "--hold",
        type=float,
        default=0.0,
        help="seconds to keep the robot and rviz up after the mission (Ctrl-C: sooner)",
    )
    demo.set_defaults(func=cmd_demo)

    sk = sub.add_parser("soak", help="missions back to back for --minutes; RSS and descriptors of every node")
    sk.add_argument("--minutes", type=float, required=True, help="how long the missions run")
    sk.add_argument("--scene", default="lab", help="bundled scene name or scene file")
    sk.add_argument("--out", default=str(ROOT / "out" / "soak"), help="output folder (soak.json, soak.csv, soak.png)")
    sk.add_argument("--head", default="simavr", choices=["simavr", "ideal"], help="the firmware in simavr or ideal")
    sk.add_argument("--sample-s", type=float, default=5.0, help="seconds between samples")
    sk.add_argument(
        "--learning", action="store_true", help="the learner runs too (demo.launch learning:=true): classes learned"
    )
    sk.set_defaults(func=cmd_soak)

    fl = sub.add_parser("faults", help="faults injected into a simulated mission against a fault-free one")
    fl.add_argument("--seed", type=int, default=0, help="the schedule's seed (the same seed, the same schedule)")
    fl.add_argument("--scene", default="lab", help="bundled scene name or scene file")
    fl.add_argument("--missions", type=int, default=2, help="missions in each run (the faults spread over them)")
    fl.add_argument("--out", default=str(ROOT / "out" / "faults"), help="output folder (faults.json, the runs)")
    fl.set_defaults(func=cmd_faults)

    rh = sub.add_parser(
        "rehearse",
        help="rehearse the robot's launch file (spm explore_place.launch) on the simulated robot with a scripted "
        "operator, outputs under out/rehearsal/",
    )
    rh.add_argument("--scene", default="lab", help="bundled scene name or scene file")
    rh.add_argument("--base-points", default="0,1", help="comma-separated base points, in order (default 0,1)")
    rh.add_argument(
        "--record",
        action="store_true",
        help="record the mission to OUT/mission.bag, then replay it and compare its place model with the stored one",
    )
    rh.add_argument(
        "--head", default="simavr", choices=["simavr", "ideal"], help="the firmware in simavr (as the robot) or ideal"
    )
    rh.add_argument(
        "--max-movements", type=int, default=0, help="movements per base point; 0 = the exploration's configured value"
    )
    rh.add_argument("--camera-width", type=int, default=0, help="camera image width; 0 = the scene's")
    rh.add_argument("--out", default=str(ROOT / "out" / "rehearsal"), help="output folder")
    rh.add_argument("--timeout", type=float, default=1800.0, help="give up on the rehearsal after this many seconds")
    rh.set_defaults(func=cmd_rehearse)

    bench = sub.add_parser("bench", help="benchmarks (ratios against a baseline in the same run)")
    bench.add_argument("what", choices=["head", "sim", "discovery", "recognition", "spm", "matching", "backbones"])
    bench.add_argument("--seconds", type=float, default=10.0, help="sim, discovery, recognition: measuring time")
    bench.add_argument(
        "--against", metavar="REV", help="discovery: also time the code of this git revision, run alternately"
    )
    bench.add_argument("--runs", type=int, help="discovery --against: pairs of runs (default 3)")
    bench.add_argument("--rtf", type=float, help="head: the simulator's real-time factor (0 = as fast as it runs)")
    bench.add_argument("--noise-mv", type=float, help="head: ADC input noise sigma, mV (default none)")
    bench.add_argument("--scene", help="sim: bundled scene name or scene file (default lab)")
    bench.add_argument("--width", type=int, help="sim: image width, px (default 640)")
    bench.add_argument("--height", type=int, help="sim: image height, px (default 480)")
    bench.add_argument("--shadows", action="store_true", help="sim: render with shadows (about 3x slower)")
    bench.add_argument("--nodes", type=int, help="matching: nodes of each of the two graphs (default 40)")
    bench.add_argument("--repeats", type=int, help="matching: timed repeats, the median reported (default 50)")
    bench.add_argument("--rounds", type=int, help="backbones: each configuration is measured this often, best kept (2)")
    bench.set_defaults(func=cmd_bench)

    ev = sub.add_parser("eval", help="evaluations against simulator ground truth")
    ev.add_argument("what", choices=["discovery", "exploration", "recognition", "spm", "places", "learning"])
    ev.add_argument("--novel", help="learning: comma-separated labels the first model never sees")
    ev.add_argument("--data", help="learning: the dataset the first model is trained on (default out/dataset)")
    ev.add_argument(
        "--first-bundle", help="learning: a first model trained without the novel labels (trained there when missing)"
    )
    ev.add_argument(
        "--max-size-m",
        type=float,
        default=LearnerNodeParams.max_size_m,
        help="learning: unknown candidates larger are not clustered (0: all)",
    )
    ev.add_argument(
        "--missions", type=int, default=1, help="learning: missions that make the stream (the robot exploring again)"
    )
    add_learner_rules(ev, "learning")
    ev.add_argument(
        "--scene",
        action="append",
        help="bundled scene name or scene file (default lab); recognition: repeatable (default: the bundled scenes)",
    )
    ev.add_argument("--frames", type=int, help="frames to evaluate (discovery; default 300, one sweep)")
    ev.add_argument("--base-point", type=int, default=0, help="base point of the scene")
    ev.add_argument(
        "--thesis",
        action="store_true",
        help="the literal thesis parameters of every stage (DiscoveryParams, ExplorerParams, SpmParams.thesis()): "
        "discovery, exploration: instead of the shipped ones; spm: a second mission with them, its figures beside "
        'the shipped run\'s ("thesis", "thesis_compared")',
    )
    ev.add_argument(
        "--set",
        action="append",
        metavar="STAGE.KEY=VALUE",
        help="a parameter of a stage whose parameters reach the evaluation: discovery (DiscoveryParams, a bare KEY: "
        "discovery, exploration, spm), exploration (ExplorerParams: exploration, spm), spm (SpmParams: spm), "
        "recognition (runtime, threads, min_fill, unknown_threshold: recognition, spm); e.g. --set "
        "sprawl_max_fill=0.3, --set spm.max_edges=2, --set exploration.inhibition_radius_deg=20; repeatable",
    )
    ev.add_argument(
        "--explorer",
        action="append",
        metavar="KEY=VALUE",
        help="exploration: an explorer or gaze-loop parameter (config/exploration.yaml's keys), e.g. --explorer "
        "max_movements=20, --explorer candidate_memory_s=inf; repeatable",
    )
    ev.add_argument(
        "--seed",
        type=int,
        help="exploration: seed of the random-saccade baseline (default 0); --random-places: the first place's",
    )
    ev.add_argument(
        "--random-places",
        type=int,
        help="recognition, spm, places: evaluate on K random places from --seed on (>= 1000); places: recognise each"
        " one's last base point among the others stored from the rest",
    )
    ev.add_argument("--quick", action="store_true", help="exploration, recognition, spm: render at 320 px (faster)")
    ev.add_argument(
        "--out",
        help="exploration: also write the panorama with the scanpath and fixations here; spm: places.db and each "
        "base point's ssm_<b>.json",
    )
    ev.add_argument(
        "--all-base-points",
        action="store_true",
        help="exploration: every base point of the scene, with the mean, min and max of the figures",
    )
    ev.add_argument("--bundle", help="recognition, spm: model bundle folder (default: the shipped one)")
    ev.add_argument(
        "--base-points",
        help="recognition: comma-separated base points (default: those kept out of training); spm: the mission's "
        "base points in order (default: all)",
    )
    ev.add_argument("--no-second-looks", action="store_true", help="spm: the explorer's fixations only")
    ev.add_argument(
        "--start-pans",
        metavar="DEG,DEG,...",
        help="spm: run the mission once per start pan of the head (comma-separated degrees; write "
        "--start-pans=-30,0,30 when the first is negative) and report the mean, min and max of the figures (one "
        "mission's figures move by a node with any change)",
    )
    ev.add_argument(
        "--no-depth", action="store_true", help="spm: no ranges from the depth image (directions only, as the thesis)"
    )
    ev.add_argument(
        "--bag",
        help="spm, recognition, exploration, discovery: evaluate a recorded mission (./apes demo's mission.bag)",
    )
    ev.add_argument(
        "--depth-shadows",
        action="store_true",
        help="discovery --scene: range images with the depth camera's projector shadows, as on the robot",
    )
    ev.add_argument("--video", help="real video file instead of a scene (discovery)")
    ev.add_argument("--pan-deg", type=float, default=0.0, help="fixed head pan for --video")
    ev.add_argument("--tilt-deg", type=float, default=0.0, help="fixed head tilt for --video")
    ev.add_argument(
        "--pan-speed-deg",
        type=float,
        default=0.0,
        help="discovery --video: read the video as if the head panned at this speed (deg/s, between -90 and 90 deg)",
    )
    ev.add_argument(
        "--pan-window-speed-deg",
        type=float,
        default=None,
        help="discovery --video: see the video through a window (5/6 of the frame) panning across it at this speed "
        "(deg/s; 0: the window held still, the figures to compare with), the head angle to match: static things "
        "keep their direction, as on the robot",
    )
    ev.add_argument(
        "--estimate-motion",
        action="store_true",
        help="discovery --video: give discovery the head angles estimated from the image motion (footage of a moving "
        "camera that reports none); with --pan-window-speed-deg it also reports the estimate's error",
    )
    ev.set_defaults(func=cmd_eval)

    sw = sub.add_parser(
        "sweep", help="the thesis's Fig. 3.5: the place model over a grid of N_r and tau_d (one mission, replayed)"
    )
    sw.add_argument("--scene", default="lab", help="bundled scene name or scene file (default lab)")
    sw.add_argument("--out", help="folder for sweep.png, sweep.csv and sweep.json (default out/sweep_<scene>)")
    sw.add_argument("--max-edges", help="N_r values, comma-separated (default the thesis's 1,4,5,10)")
    sw.add_argument("--edge-radii", help="tau_d values, deg, comma-separated (default the thesis's 5,15,30,40)")
    sw.add_argument(
        "--set",
        action="append",
        metavar="STAGE.KEY=VALUE",
        help="a parameter of the mission (as eval spm's --set); spm's are the grid's base",
    )
    sw.add_argument("--bundle", help="model bundle folder (default: the shipped one)")
    sw.add_argument("--quick", action="store_true", help="render at 320 px (faster)")
    sw.set_defaults(func=cmd_sweep)

    tr = sub.add_parser("train", help="train a recognition model bundle on an ImageFolder tree (with unknown/)")
    tr.add_argument("--data", help="dataset folder: <data>/<class>/*.png, unknown/ among the classes")
    tr.add_argument("--out", help="bundle folder to write (an existing bundle: with --force, replaced whole)")
    tr.add_argument(
        "--default",
        action="store_true",
        help="the shipped model from scratch: capture the bundled scenes' training base points into out/dataset "
        "and train object_recognition/models/default",
    )
    tr.add_argument("--epochs", type=int, help="L-BFGS iterations (default: TrainParams)")
    tr.add_argument("--seed", type=int, help="split and initialisation seed (default: TrainParams)")
    tr.add_argument("--hidden", type=int, help="units of the hidden-layer head, 0: the linear head alone (default 512)")
    tr.add_argument(
        "--unknown-threshold",
        type=float,
        help="a best probability below this is unknown",
    )
    tr.add_argument("--backbone", help="mobilenet_v2, efficientnet_lite0, googlenet (default: RecognitionParams)")
    tr.add_argument("--input-size", type=int, help="network input, px (default: RecognitionParams)")
    tr.add_argument("--weights", help="backbone weights file (googlenet: required)")
    tr.add_argument("--force", action="store_true", help="replace an existing bundle at --out")
    tr.set_defaults(func=cmd_train)

    pl = sub.add_parser(
        "place",
        help="the place database: place list | show NAME | export NAME --format F --out FILE | recognize --ssm FILE",
    )
    pl.add_argument("action", choices=["list", "show", "export", "recognize"])
    pl.add_argument("place", nargs="?", help="place name (show, export)")
    pl.add_argument("--database", help="place database file (default: SpmParams' ~/.ros/apes/places.db)")
    pl.add_argument("--format", choices=["json", "graphml"], default="json", help="export format")
    pl.add_argument("--out", help="export file (default: PLACE.FORMAT here)")
    pl.add_argument(
        "--ssm", help="recognize: a scene graph JSON file (./apes eval spm --out, place export --format json)"
    )
    pl.set_defaults(func=cmd_place)

    rp = sub.add_parser(
        "report", help="the HTML report: report --mission DIR | --bag FILE --out DIR | --place NAME --out DIR"
    )
    rp.add_argument("--mission", help="a mission's output folder (./apes demo --out): writes its report.html")
    rp.add_argument("--place", help="a stored place: its model drawn and tabled")
    rp.add_argument("--bag", help="a recorded mission (./apes demo's mission.bag): its report rebuilt offline")
    rp.add_argument("--database", help="place database file (default: SpmParams' ~/.ros/apes/places.db)")
    rp.add_argument("--out", help="--place, --bag: the folder to write the report to")
    rp.set_defaults(func=cmd_report)

    sc = sub.add_parser("scene", help="a random place as a scene file: scene random --seed N [--out FILE]")
    sc.add_argument("action", choices=["random"])
    sc.add_argument("--seed", type=int, help="the place's seed (the same seed gives the same place)")
    sc.add_argument("--out", help="the scene file to write (default out/scenes/random_<seed>.yaml)")
    sc.add_argument("--force", action="store_true", help="replace an existing --out file")
    sc.set_defaults(func=cmd_scene)

    ln = sub.add_parser(
        "learn",
        help="unsupervised learning: learn clusters [--store DIR] [--out DIR] | learn export K NAME --data DATASET | "
        "learn rename NEW_OBJECT_N NAME | learn --bag FILE --out DIR",
    )
    ln.add_argument("action", nargs="?", choices=["clusters", "export", "rename"])
    ln.add_argument(
        "--bag", help="a recorded mission: its unknown candidates clustered into --out (learn --bag F --out D)"
    )
    add_learner_rules(ln, "--bag")
    ln.add_argument(
        "--head-height-m",
        type=float,
        default=LearnerNodeParams.head_height_m,
        help="--bag: the head's centre above the floor on the robot that recorded it (apes.urdf: 0.6)",
    )
    ln.add_argument(
        "names", nargs="*", help="rename: the learned class and its new name; export: the cluster and a class name"
    )
    ln.add_argument("--data", help="export: the dataset (ImageFolder) the cluster's crops go into, as DATA/NAME/")
    ln.add_argument("--bundle", help="rename: the bundle (default: the learning folder's last accepted)")
    ln.add_argument("--learning", default="~/.ros/apes/learning", help="rename: the learning folder")
    ln.add_argument("--database", help="rename: place database file (default: SpmParams' ~/.ros/apes/places.db)")
    ln.add_argument("--store", default=DEFAULT_UNKNOWN_STORE, help="the store of unknown candidates")
    ln.add_argument("--out", help="folder for a montage PNG of each cluster's crops")
    ln.set_defaults(func=cmd_learn)

    ds = sub.add_parser(
        "dataset",
        help="dataset capture on the simulated robot: dataset capture --scene S --out DIR | dataset sizes --data DIR",
    )
    ds.add_argument("action", choices=["capture", "sizes"])
    ds.add_argument(
        "--scene",
        action="append",
        help="bundled scene name or scene file (sizes: repeatable; default the shipped model's training scenes)",
    )
    ds.add_argument("--out", help="capture: dataset folder (created; a capture adds to it)")
    ds.add_argument("--data", help="sizes: the dataset folder whose records get their view sizes")
    ds.add_argument("--base-points", help="comma-separated base points, e.g. 0,1 (default: all)")
    ds.add_argument("--frames", type=int, help="frames per base point (default: one sweep)")
    ds.add_argument("--step-deg", type=float, help="head motion per frame, deg")
    ds.add_argument("--every", type=int, help="take crops from every k-th frame")
    ds.add_argument("--per-class", type=int, help="crops per class and base point at most")
    ds.add_argument("--seed", type=int, help="seed of the crops' choice")
    ds.add_argument(
        "--classes", help="comma-separated classes kept (default: the scene's object labels); others -> unknown"
    )
    ds.set_defaults(func=cmd_dataset)
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)  # a bad or unknown argument: usage and an error line on stderr, exit 2
    configure_logging()
    return run_command(lambda: args.func(args), f"apes {args.command}")


if __name__ == "__main__":
    sys.exit(main())
