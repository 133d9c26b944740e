"""Node parameters: defaults merged with the ~private parameters, unknown keys and wrong types rejected.

Every APES node resolves its parameters through here, so a typo in a YAML file is a one-line error naming the key
instead of a silently ignored setting. A default is written once, in a library dataclass; a node resolves its
~private parameters against the dataclasses it runs (resolve_dataclasses) and config/*.yaml equals their defaults.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any


class ParameterError(ValueError):
    """A parameter that is unknown or has a value of the wrong kind."""


def dataclass_defaults(cls) -> dict[str, Any]:
    """The field defaults of a parameter dataclass, tuples as lists at every depth (as YAML gives them)."""

    def as_yaml(v):
        return [as_yaml(x) for x in v] if isinstance(v, (tuple, list)) else v

    out = {}
    for f in dataclasses.fields(cls):
        v = f.default if f.default is not dataclasses.MISSING else f.default_factory()  # type: ignore[misc]
        out[f.name] = as_yaml(v)
    return out


def from_values(cls, values: dict[str, Any]):
    """An instance of the dataclass cls from resolved values: lists become tuples where the default is a tuple."""
    kinds = {f.name: f.default for f in dataclasses.fields(cls)}
    return cls(
        **{k: tuple(v) if isinstance(kinds.get(k), tuple) and isinstance(v, list) else v for k, v in values.items()}
    )


def resolve_dataclasses(given: dict[str, Any], classes: tuple[type, ...], where: str, any_length: tuple[str, ...] = ()):
    """One instance of each dataclass in classes from given (a node's ~private parameters): every key must be a
    field of exactly one of them and of its default's kind (resolve_params); what is not given keeps its default.
    Raises ParameterError, or the dataclass's own ValueError for a value out of its range."""
    defaults: dict[str, Any] = {}
    owner: dict[str, type] = {}
    for cls in classes:
        for key, value in dataclass_defaults(cls).items():
            if key in owner:
                raise ParameterError(
                    f"{where}: parameter '{key}' is declared by {owner[key].__name__} and {cls.__name__}"
                )
            defaults[key], owner[key] = value, cls
    values = resolve_params(given, defaults, where, any_length)
    return tuple(from_values(cls, {k: v for k, v in values.items() if owner[k] is cls}) for cls in classes)


def resolve_params(
    given: dict[str, Any], defaults: dict[str, Any], where: str, any_length: tuple[str, ...] = ()
) -> dict[str, Any]:
    """defaults updated by given. Raises ParameterError for a key not in defaults or a value of another kind.

    A list keeps its default's length (limits, sizes), except for the keys in any_length (e.g. the base points of a
    mission): those take a list of any length, each item of the kind of the default's first."""
    out = dict(defaults)
    for key, value in given.items():
        if key not in defaults:
            raise ParameterError(f"{where}: unknown parameter '{key}' (known: {', '.join(sorted(defaults))})")
        default = defaults[key]
        if key in any_length and isinstance(default, list) and default and isinstance(value, (list, tuple)):
            default = [default[0]] * len(value)
        out[key] = _checked(key, value, default, where)
    return out


def _checked(key: str, value: Any, default: Any, where: str) -> Any:
    def bad(expected: str):
        return ParameterError(f"{where}: parameter '{key}' must be {expected}, got {value!r}")

    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise bad("true or false")
        return value
    if isinstance(default, (int, float)):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise bad("a finite number")
        if isinstance(default, int) and not isinstance(default, bool) and not float(value).is_integer():
            raise bad("an integer")
        return type(default)(value)
    if isinstance(default, str):
        if not isinstance(value, str):
            raise bad("a string")
        return value
    if isinstance(default, list):
        if default and all(isinstance(d, (list, tuple)) for d in default):
            # A list of records (e.g. segmentation levels): any number of them, each checked by its consumer.
            if not isinstance(value, (list, tuple)) or not all(isinstance(v, (list, tuple)) for v in value):
                raise bad("a list of lists")
            return [list(v) for v in value]
        if not isinstance(value, (list, tuple)) or (default and len(value) != len(default)):
            raise bad(f"a list of {len(default)} values" if default else "a list")
        if default and all(isinstance(d, (int, float)) and not isinstance(d, bool) for d in default):
            # Items of a float default take any number; of an int default (indices), integers only.
            kinds = [d if isinstance(d, int) else float(d) for d in default]
            return [_checked(f"{key}[{i}]", v, d, where) for i, (v, d) in enumerate(zip(value, kinds, strict=True))]
        return list(value)
    return value


def require_at_least(params, names: tuple[str, ...], minimum: float = 0.0, strict: bool = False, finite: bool = True):
    """For a parameter dataclass's __post_init__: raise ValueError naming the first field of names whose value is
    below minimum (or equal to it, with strict), NaN, or infinite (unless finite=False)."""
    for name in names:
        value = getattr(params, name)
        ok = value > minimum if strict else value >= minimum
        if not ok or math.isnan(value) or (finite and math.isinf(value)):
            raise ValueError(
                f"{name} must be {'finite and ' if finite else ''}{'>' if strict else '>='} {minimum:g}, got {value}"
            )
