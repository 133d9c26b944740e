"""Any stage's parameters from the command line (`./apes eval ... --set STAGE.KEY=VALUE`, `./apes sweep --set`).

A stage is one of STAGES, each with its parameters dataclass:
- discovery: attentive_robot.discovery.pipeline.DiscoveryParams (a bare KEY is a discovery key, as before stages);
- exploration: attentive_robot.exploration.explorer.ExplorerParams (evaluations take it as overrides of the shipped
  explorer with the scene's head limits and field of view: apes_eval.exploration.explorer_params_for);
- spm: spm.params.SpmParams;
- recognition: object_recognition.params.RecognitionParams' runtime, threads and min_fill, and unknown_threshold (the
  Recognizer's; default the bundle's). backbone and input_size are the training's: the bundle decides them.

Each value is read as YAML (as in the config files), checked against the type of the field's default (an integer
field takes an integer, a number field a number or "inf", a flag true or false, a tuple a list), then the
dataclass's own validation runs on the whole set (dataclasses.replace). Every bad input is a ValueError of one line
naming the --set item: the command line's exit 2 (apes_eval.cli).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

STAGES = ("discovery", "exploration", "spm", "recognition")
RECOGNITION_TRAINING_KEYS = ("backbone", "input_size")  # RecognitionParams' that the bundle decides in an evaluation
UNKNOWN_THRESHOLD = "unknown_threshold"


def _classes() -> dict[str, type]:
    from attentive_robot.discovery.pipeline import DiscoveryParams
    from attentive_robot.exploration.explorer import ExplorerParams
    from object_recognition.params import RecognitionParams
    from spm.params import SpmParams

    return {
        "discovery": DiscoveryParams,
        "exploration": ExplorerParams,
        "spm": SpmParams,
        "recognition": RecognitionParams,
    }


def stage_keys(stage: str) -> dict[str, str]:
    """The keys --set takes for a stage, each with its type as annotated ("float", "int | None", "tuple[...]")."""
    cls = _classes()[stage]
    keys = {f.name: str(getattr(f.type, "__name__", f.type)) for f in dataclasses.fields(cls) if f.init}
    if stage == "recognition":
        for key in RECOGNITION_TRAINING_KEYS:
            keys.pop(key)
        keys[UNKNOWN_THRESHOLD] = "float"  # the Recognizer's; default the bundle's
    return keys


def _typed(item: str, key: str, value: Any, annotation: str) -> Any:
    """value as the field's annotated type (module docstring); ValueError naming the item otherwise."""

    def bad(expected: str):
        return ValueError(f"--set {item}: {key} takes {expected}, got {value!r}")

    parts = [p.strip() for p in annotation.split("|")]
    if "None" in parts:
        if value is None:
            return None
        parts.remove("None")
    kind = parts[0] if len(parts) == 1 else ""
    if kind == "bool":
        if not isinstance(value, bool):
            raise bad("true or false")
    elif kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise bad("an integer")
    elif kind == "float":
        if isinstance(value, str):
            try:
                value = float(value)  # "inf", "nan" as the YAML reader does not
            except ValueError:
                raise bad("a number") from None
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise bad("a number")
        value = float(value)
    elif kind == "str":
        if not isinstance(value, str | bool):  # a bool: YAML 1.1's on / off, which the dataclass reads or refuses
            raise bad("a string")
    elif kind.startswith("tuple["):
        if not isinstance(value, list | tuple):
            raise bad("a list, e.g. [1, 2]")
        inner = [p.strip() for p in kind[len("tuple[") : -1].split(",")]
        if inner and all(p == "float" for p in inner):  # a fixed number of numbers
            if len(value) != len(inner) or any(isinstance(v, bool) or not isinstance(v, int | float) for v in value):
                raise bad(f"a list of {len(inner)} numbers")
            return tuple(float(v) for v in value)
        value = tuple(tuple(v) if isinstance(v, list) else v for v in value)  # the dataclass checks the items
    return value


def parse_sets(items: list[str] | None, option: str = "--set") -> dict[str, dict[str, Any]]:
    """STAGE.KEY=VALUE (or KEY=VALUE: a discovery key) items as {stage: {key: typed value}}, later items winning;
    ValueError (one line) for a malformed item, an unknown stage or key, or a value of the wrong type."""
    import yaml

    sets: dict[str, dict[str, Any]] = {}
    for item in items or []:
        name, sep, text = item.partition("=")
        stage, dot, key = name.rpartition(".")
        stage = stage if dot else "discovery"
        if not sep or not key:
            raise ValueError(f"{option} {item}: expected STAGE.KEY=VALUE (STAGE one of {', '.join(STAGES)})")
        if stage not in STAGES:
            raise ValueError(f"{option} {item}: unknown stage '{stage}' (one of {', '.join(STAGES)})")
        keys = stage_keys(stage)
        if key not in keys:
            hint = " (the bundle decides it)" if stage == "recognition" and key in RECOGNITION_TRAINING_KEYS else ""
            raise ValueError(f"{option} {item}: '{key}' is not a {stage} parameter{hint}")
        try:
            value = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            raise ValueError(f"{option} {item}: {exc}".splitlines()[0]) from None
        sets.setdefault(stage, {})[key] = _typed(item, key, value, keys[key])
    return sets


@dataclass(frozen=True)
class StageParams:
    """What the evaluations take (None: the shipped configuration): discovery_params (DiscoveryParams),
    explorer_overrides (ExplorerParams field -> value, over the scene's explorer), spm_params (SpmParams),
    recognition_params (RecognitionParams) and unknown_threshold (the Recognizer's)."""

    discovery_params: Any = None
    explorer_overrides: dict | None = None
    spm_params: Any = None
    recognition_params: Any = None
    unknown_threshold: float | None = None


def _replace(stage: str, base, values: dict, option: str):
    """dataclasses.replace with the dataclass's own validation, its error as one line naming the option."""
    from apes_common.errors import one_line

    try:
        return dataclasses.replace(base, **values)
    except (TypeError, ValueError) as exc:
        given = ", ".join(f"{stage}.{k}={v!r}" for k, v in values.items())
        raise ValueError(f"{option} {given}: {one_line(exc)}") from None


def stage_params(sets: dict[str, dict[str, Any]], thesis: bool = False, option: str = "--set") -> StageParams:
    """The evaluations' parameters from parse_sets' dict, on the shipped values or (thesis) on the thesis's:
    DiscoveryParams.thesis(), ExplorerParams.thesis(), SpmParams.thesis(); recognition has no thesis values (the
    thesis's network was GoogleNet fine-tuned in Caffe; the bundle decides). A stage neither set nor thesis is None
    (the evaluation's own default)."""
    cls = _classes()
    out: dict[str, Any] = {}
    for stage in ("discovery", "spm"):
        values = sets.get(stage, {})
        if values or thesis:
            base = cls[stage].thesis() if thesis else cls[stage]()
            out[f"{stage}_params"] = _replace(stage, base, values, option)
    values = sets.get("exploration", {})
    if values or thesis:
        explorer = cls["exploration"]
        base = explorer.thesis() if thesis else explorer()
        params = _replace("exploration", base, values, option)
        shipped = explorer()
        # As overrides of the scene's explorer: what differs from the shipped values, and what was set.
        overrides = {
            f.name: getattr(params, f.name)
            for f in dataclasses.fields(params)
            if f.name in values or getattr(params, f.name) != getattr(shipped, f.name)
        }
        if overrides.get("max_movements", 1) < 1:
            raise ValueError(f"{option} exploration.max_movements: the evaluation needs at least 1")
        out["explorer_overrides"] = overrides
    values = dict(sets.get("recognition", {}))
    if values:
        threshold = values.pop(UNKNOWN_THRESHOLD, None)
        if threshold is not None and not (math.isfinite(threshold) and 0.0 <= threshold <= 1.0):
            raise ValueError(f"{option} recognition.{UNKNOWN_THRESHOLD}={threshold}: must be in [0, 1]")
        out["unknown_threshold"] = threshold
        if values:
            out["recognition_params"] = _replace("recognition", cls["recognition"](), values, option)
    return StageParams(**out)


def describe(params: StageParams) -> dict[str, Any]:
    """A JSON-able account of the parameters that differ from the shipped ones, per stage (for a report)."""
    cls = _classes()
    out: dict[str, Any] = {}
    for stage, value in (
        ("discovery", params.discovery_params),
        ("spm", params.spm_params),
        ("recognition", params.recognition_params),
    ):
        if value is not None:
            shipped = cls[stage]()
            diff = {
                f.name: getattr(value, f.name)
                for f in dataclasses.fields(value)
                if getattr(value, f.name) != getattr(shipped, f.name)
            }
            if diff:
                out[stage] = diff
    if params.explorer_overrides:
        out["exploration"] = dict(params.explorer_overrides)
    if params.unknown_threshold is not None:
        out.setdefault("recognition", {})[UNKNOWN_THRESHOLD] = params.unknown_threshold
    return {s: {k: list(v) if isinstance(v, tuple) else v for k, v in d.items()} for s, d in out.items()}
