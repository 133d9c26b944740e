"""Node parameter resolution: unknown keys and wrong kinds are one-line errors naming the key."""

from dataclasses import dataclass

import pytest

from apes_common.params import ParameterError, dataclass_defaults, resolve_params


@dataclass
class Example:
    rate_hz: float = 50.0
    window: int = 10
    name: str = "x"
    limits_deg: tuple[float, float] = (-90.0, 90.0)
    enabled: bool = True
    levels: tuple[tuple[int, int], ...] = ((1, 2), (3, 4))


DEFAULTS = dataclass_defaults(Example)


def test_defaults_come_from_the_dataclass_with_lists():
    assert DEFAULTS == {
        "rate_hz": 50.0,
        "window": 10,
        "name": "x",
        "limits_deg": [-90.0, 90.0],
        "enabled": True,
        "levels": [[1, 2], [3, 4]],
    }


def test_lists_of_records_take_any_length():
    assert resolve_params({"levels": []}, DEFAULTS, "n")["levels"] == []
    assert resolve_params({"levels": [[5, 6], [7, 8], [9, 9]]}, DEFAULTS, "n")["levels"] == [[5, 6], [7, 8], [9, 9]]
    with pytest.raises(ParameterError, match="'levels' must be a list of lists"):
        resolve_params({"levels": [1, 2]}, DEFAULTS, "n")


def test_given_values_override_and_are_typed():
    out = resolve_params({"rate_hz": 30, "window": 4.0, "limits_deg": [-45, 45]}, DEFAULTS, "node")
    assert out["rate_hz"] == 30.0 and isinstance(out["rate_hz"], float)
    assert out["window"] == 4 and isinstance(out["window"], int)
    assert out["limits_deg"] == [-45.0, 45.0]
    assert out["name"] == "x"


@pytest.mark.parametrize(
    "given,fragment",
    [
        ({"rate": 3}, "unknown parameter 'rate'"),
        ({"rate_hz": "fast"}, "'rate_hz' must be a finite number"),
        ({"rate_hz": float("nan")}, "'rate_hz' must be a finite number"),
        ({"window": 2.5}, "'window' must be an integer"),
        ({"enabled": 1}, "'enabled' must be true or false"),
        ({"limits_deg": [1, 2, 3]}, "'limits_deg' must be a list of 2 values"),
        ({"limits_deg": [1, "a"]}, "'limits_deg[1]' must be a finite number"),
        ({"name": 5}, "'name' must be a string"),
    ],
)
def test_bad_parameters_raise_one_line_naming_the_key(given, fragment):
    with pytest.raises(ParameterError) as err:
        resolve_params(given, DEFAULTS, "demo_node")
    assert fragment in str(err.value) and str(err.value).startswith("demo_node: ")
    assert "\n" not in str(err.value)


def test_declared_keys_take_lists_of_any_length_with_the_items_checked():
    defaults = {"base_points": [0], "limits_deg": [-90.0, 90.0]}
    out = resolve_params({"base_points": [0, 1, 2]}, defaults, "mission", any_length=("base_points",))
    assert out["base_points"] == [0, 1, 2] and all(type(b) is int for b in out["base_points"])
    assert resolve_params({"base_points": []}, defaults, "mission", any_length=("base_points",))["base_points"] == []
    with pytest.raises(ParameterError, match=r"'base_points\[1\]' must be an integer"):
        resolve_params({"base_points": [0, 1.5]}, defaults, "mission", any_length=("base_points",))
    # Without the declaration a list keeps its default's length, and other keys keep theirs with it.
    with pytest.raises(ParameterError, match="'base_points' must be a list of 1 values"):
        resolve_params({"base_points": [0, 1]}, defaults, "mission")
    with pytest.raises(ParameterError, match="'limits_deg' must be a list of 2 values"):
        resolve_params({"limits_deg": [1.0]}, defaults, "mission", any_length=("base_points",))
