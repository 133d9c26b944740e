"""A launch-file argument default that reaches a node parameter equals that parameter's dataclass default, and one
passed on to an included launch file equals the included file's default: a default is written once (the library's
params dataclass, which config/*.yaml equals: tests/test_config_defaults.py), and a launch file whose default differs
on purpose says why in INTENDED.

An argument reaches a parameter X of a node by `<param name="X" value="$(arg A)"/>` or `<rosparam param="X"
subst_value="true">$(arg A)</rosparam>`, inside the node or outside it with X = NODE/X; the value is the whole
`$(arg A)`, anything else mirrors nothing. Values compare as roslaunch gives them to the node (a `<param>` value
converted as roslaunch does, a `<rosparam>` text and an include's argument read as YAML).
"""

import ast
import importlib
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import yaml
from roslaunch.loader import convert_value

from apes_common.params import dataclass_defaults

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src"

# (launch file under src/, argument) -> why its default differs from what it mirrors
INTENDED = {
    ("apes_arduino/launch/arduino.launch", "sim_link"): (
        "with sim:=true the bridge opens simavr_head's pty link, named here once for both nodes (simavr_head's "
        "empty link is the same path under ROS_HOME)"
    ),
    ("apes_eval/launch/demo.launch", "out_dir"): (
        "absolute, in the caller's directory: roslaunch runs the node in ROS_HOME, where the relative default "
        "would put the outputs"
    ),
    ("apes_eval/launch/demo.launch", "database"): "the demo's place database goes with its other outputs, in out_dir",
    ("apes_eval/launch/demo.launch", "tilt_limits_deg"): "the bundled scenes' head field, narrower than the head's",
    ("apes_eval/launch/demo.launch", "max_movements"): (
        "0 leaves the exploration's configured value: the parameter is set only when the argument is not 0"
    ),
    ("apes_eval/launch/demo.launch", "cluster_min_size"): (
        "0 leaves learning.yaml's value: the parameter is set only when the argument is not 0"
    ),
    ("apes_eval/launch/replay.launch", "database"): "a replay merges into a database of its own, in out_dir",
    ("apes_eval/launch/replay.launch", "place"): "a replay builds a place of its own, beside the recorded one",
    ("spm/launch/explore_place.launch", "head"): "the robot's head on its Arduino; head.launch's default is simulation",
    ("spm/launch/explore_place.launch", "bag"): "the robot's bag is named after the place, in the home folder",
    ("spm/launch/explore_place.launch", "max_movements"): (
        "0 leaves the exploration's configured value: the parameter is set only when the argument is not 0"
    ),
    ("apes_eval/launch/rehearse.launch", "head"): "the rehearsal's head is the firmware in simavr, named as such",
}


def resolved_classes(source: str) -> tuple[type, ...] | None:
    """The dataclasses a node's source resolves its ~private parameters against: the classes named in its
    `private_params(A, B, ...)` call (apes_common.ros_node), imported as the node imports them; None when it has no
    such call."""
    tree = ast.parse(source)
    imported = {
        alias.asname or alias.name: (node.module, alias.name)
        for node in ast.walk(tree)
        if isinstance(node, ast.ImportFrom) and node.module
        for alias in node.names
    }
    for node in ast.walk(tree):
        if isinstance(node, ast.Call) and getattr(node.func, "attr", getattr(node.func, "id", "")) == "private_params":
            names = [n.id for n in node.args if isinstance(n, ast.Name)]
            assert names and len(names) == len(node.args), f"name the dataclasses: {ast.unparse(node)}"
            return tuple(getattr(importlib.import_module(imported[n][0]), imported[n][1]) for n in names)
    return None


def node_sources() -> dict[tuple[str, str], str]:
    return {(p.parent.parent.name, p.name): p.read_text() for p in sorted(SRC.glob("*/nodes/*")) if p.is_file()}


# (package, node type) -> the dataclasses the node resolves its ~private parameters against
NODE_PARAMS = {key: classes for key, text in node_sources().items() if (classes := resolved_classes(text))}

ARG = re.compile(r"^\$\(arg\s+([^\s)]+)\)$")


@dataclass(frozen=True)
class Mirror:
    """Where an argument's value goes: a node's parameter (node = (package, type)) or an included file's argument."""

    node: tuple[str, str] | None
    name: str  # the parameter, or the included argument
    convert: str  # how roslaunch reads the value: a <param> type ("auto" when none is given) or "yaml"
    included: Path | None = None


def launch_files() -> list[Path]:
    return sorted(p for p in SRC.glob("*/*/*") if p.suffix in (".launch", ".test") and p.is_file())


def resolve_find(text: str, src: Path) -> Path:
    return Path(re.sub(r"\$\(find\s+([\w-]+)\s*\)", lambda m: str(src / m.group(1)), text))


def arg_defaults(root: ET.Element) -> dict[str, str]:
    """The file's own arguments that have a default (an include's <arg> elements are what it passes on)."""
    out = {}
    for element in root.iter():
        if element.tag == "include":
            continue
        for arg in element.findall("arg"):
            if "default" in arg.attrib:
                out[arg.get("name")] = arg.get("default")
    return out


def node_names(path: Path, src: Path) -> dict[str, tuple[str, str]]:
    """The nodes a launch file starts, with its includes: name -> (package, type)."""
    root = ET.parse(path).getroot()
    out = {n.get("name"): (n.get("pkg"), n.get("type")) for n in root.iter("node")}
    for include in root.iter("include"):
        included = resolve_find(include.get("file"), src)
        if included.is_file():
            out.update(node_names(included, src))
    return out


def mirrors(path: Path, src: Path = SRC) -> dict[str, list[Mirror]]:
    """argument -> where its value goes in this launch file."""
    root = ET.parse(path).getroot()
    names = node_names(path, src)
    out: dict[str, list[Mirror]] = {}

    def add(value: str | None, mirror: Mirror) -> None:
        match = ARG.match((value or "").strip())
        if match:
            out.setdefault(match.group(1), []).append(mirror)

    def visit(element: ET.Element, node: tuple[str, str] | None) -> None:
        for child in element:
            if child.tag == "node":
                visit(child, (child.get("pkg"), child.get("type")))
            elif child.tag == "include":
                included = resolve_find(child.get("file"), src)
                for arg in child.findall("arg"):
                    add(arg.get("value"), Mirror(None, arg.get("name"), "yaml", included))
            elif child.tag in ("param", "rosparam"):
                name = child.get("name" if child.tag == "param" else "param", "").lstrip("/")
                target = node
                if node is None and "/" in name and name.split("/")[0] in names:
                    target, name = names[name.split("/")[0]], name.split("/", 1)[1]
                if target is None:
                    continue
                if child.tag == "param":
                    add(child.get("value"), Mirror(target, name, child.get("type", "auto")))
                elif child.get("subst_value", "").lower() == "true":
                    add(child.text, Mirror(target, name, "yaml"))
            else:
                visit(child, node)

    visit(root, None)
    return out


def resolved(text: str, defaults: dict[str, str], depth: int = 0) -> str:
    """text with each $(arg X) replaced by X's default; other substitutions ($(env), $(find), ...) stay."""
    assert depth < 10, f"$(arg) defaults refer to each other in a loop: {text}"

    def one(match):
        name = match.group(1)
        return resolved(defaults[name], defaults, depth + 1) if name in defaults else match.group(0)

    return re.sub(r"\$\(arg\s+([^\s)]+)\)", one, text)


def read(text: str, convert: str):
    return yaml.safe_load(text) if convert == "yaml" else convert_value(text, convert)


def same(a, b) -> bool:
    """Equal as the node takes them: an int for a float is the same number, a bool is only a bool."""
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, bool) or isinstance(b, bool):
        return type(a) is type(b) and a == b
    return a == b


def field_defaults(node: tuple[str, str]) -> dict:
    out = {}
    for cls in NODE_PARAMS[node]:
        out.update(dataclass_defaults(cls))
    return out


def disagreements(path: Path, src: Path = SRC) -> dict[str, list[str]]:
    """argument -> one line per mirror whose default its default is not (or that names no known parameter)."""
    defaults = arg_defaults(ET.parse(path).getroot())
    out: dict[str, list[str]] = {}
    for arg, targets in mirrors(path, src).items():
        if arg not in defaults:
            continue  # a required argument, or a constant (value=): no default to compare
        text = resolved(defaults[arg], defaults)
        for mirror in targets:
            if mirror.included is not None:
                if not mirror.included.is_file():
                    line = f"includes {mirror.included}, which does not exist"
                else:
                    theirs = arg_defaults(ET.parse(mirror.included).getroot())
                    if mirror.name not in theirs:
                        continue
                    want = resolved(theirs[mirror.name], theirs)
                    if "$(" not in text + want and same(yaml.safe_load(text), yaml.safe_load(want)):
                        continue
                    line = f"{text!r}, but {mirror.included.name} gives its {mirror.name} {want!r}"
            elif mirror.node[0] not in {p.name for p in src.iterdir()}:
                continue  # a node of another project (rosbag, robot_state_publisher): no dataclass of ours
            elif mirror.node not in NODE_PARAMS:
                line = f"goes to {mirror.node[0]}/{mirror.node[1]}, which is not in NODE_PARAMS"
            else:
                fields = field_defaults(mirror.node)
                if mirror.name not in fields:
                    line = f"goes to {mirror.node[1]}'s ~{mirror.name}, which none of its dataclasses has"
                elif "$(" not in text and same(read(text, mirror.convert), fields[mirror.name]):
                    continue
                else:
                    line = f"{text!r}, but {mirror.node[1]}'s ~{mirror.name} defaults to {fields[mirror.name]!r}"
            out.setdefault(arg, []).append(line)
    return out


def test_every_launch_argument_default_is_its_parameters_default():
    found = {}
    for path in launch_files():
        for arg, lines in disagreements(path).items():
            found[(str(path.relative_to(SRC)), arg)] = lines
    unexplained = {key: lines for key, lines in found.items() if key not in INTENDED}
    assert unexplained == {}, "a launch default that differs on purpose goes into INTENDED with the reason"
    assert sorted(set(INTENDED) - set(found)) == [], "INTENDED lists a default that no longer differs"


def test_the_launch_files_mirror_what_they_are_expected_to():
    # Independent of the walk above: the arguments whose defaults the issue named are found as mirrors.
    demo = mirrors(SRC / "apes_eval/launch/demo.launch")
    assert Mirror(("apes_eval", "demo_mission"), "base_points", "yaml") in demo["base_points"]
    assert Mirror(("attentive_robot", "exploration"), "tilt_limits_deg", "yaml") in demo["tilt_limits_deg"]
    assert Mirror(None, "database", "yaml", SRC / "spm/launch/spm.launch") in demo["database"]
    head = mirrors(SRC / "apes_head/launch/head.launch")
    assert Mirror(None, "port", "yaml", SRC / "apes_arduino/launch/arduino.launch") in head["port"]
    assert (
        Mirror(("apes_arduino", "arduino_bridge"), "port", "auto")
        in mirrors(SRC / "apes_arduino/launch/arduino.launch")["port"]
    )
    assert (
        Mirror(("apes_sim", "sim_camera"), "rate_hz", "auto")
        in mirrors(SRC / "apes_sim/launch/sim.launch")["camera_rate"]
    )
    assert Mirror(("spm", "spm_node"), "database", "auto") in mirrors(SRC / "spm/launch/spm.launch")["database"]


def test_the_record_default_is_the_same_in_both_missions():
    # record is no node parameter: what a user gets from a bare roslaunch of either mission.
    for path in ("apes_eval/launch/demo.launch", "spm/launch/explore_place.launch"):
        assert arg_defaults(ET.parse(SRC / path).getroot())["record"] == "false", path


def test_every_node_that_reads_private_parameters_resolves_them_against_dataclasses():
    # A node that reads ~ parameters in another way than private_params would escape this check.
    reading = {key for key, text in node_sources().items() if re.search(r"get_param\(\s*['\"]~|private_params\(", text)}
    assert reading and reading == set(NODE_PARAMS)
    assert len(NODE_PARAMS) == len(node_sources())  # every node has settings, all of them resolved


def test_the_dataclasses_are_found_as_the_nodes_resolve_them():
    names = {key: [cls.__name__ for cls in classes] for key, classes in NODE_PARAMS.items()}
    assert names[("apes_arduino", "arduino_bridge")] == ["BridgeParams"]
    assert names[("attentive_robot", "discovery")] == ["DiscoveryParams", "DiscoveryNodeParams"]
    assert names[("spm", "spm_node")] == ["SpmParams", "SpmNodeParams"]
    probe = (
        "from apes_head.gaze import GazeParams as G\nfrom apes_head.node_params import HeadParams\n"
        "from apes_common.ros_node import private_params\nhead, gaze = private_params(HeadParams, G)\n"
    )
    assert [cls.__name__ for cls in resolved_classes(probe)] == ["HeadParams", "GazeParams"]
    assert resolved_classes("import rospy\nrospy.get_param('~rate', 1.0)\n") is None


def test_a_wrong_default_is_found(tmp_path):
    # A launch file with the serial port, the tilt field and the database written again, wrongly; an alias of the
    # demo with another record default (the simulator's old demo.launch); and a parameter no dataclass has.
    probe = tmp_path / "probe.launch"
    probe.write_text(
        """<launch>
  <arg name="port" default="/dev/ttyUSB0"/>
  <arg name="port_ok" default="/dev/ttyACM0"/>
  <arg name="limits" default="[-45.0, 45.0]"/>
  <arg name="out_dir" default="/tmp/x"/>
  <arg name="database" default="$(arg out_dir)/places.db"/>
  <arg name="record" default="true"/>
  <arg name="typo" default="1"/>
  <node pkg="apes_arduino" type="arduino_bridge" name="arduino_bridge">
    <param name="port" value="$(arg port)"/>
    <param name="prot" value="$(arg typo)"/>
  </node>
  <node pkg="apes_arduino" type="arduino_bridge" name="bridge2">
    <param name="port" value="$(arg port_ok)"/>
  </node>
  <node pkg="spm" type="spm_node" name="spm">
    <param name="database" value="$(arg database)"/>
  </node>
  <include file="$(find apes_eval)/launch/demo.launch">
    <arg name="record" value="$(arg record)"/>
  </include>
  <rosparam param="exploration/tilt_limits_deg" subst_value="true">$(arg limits)</rosparam>
</launch>
"""
    )
    found = disagreements(probe)
    assert sorted(found) == ["database", "limits", "port", "record", "typo"]
    assert found["port"] == ["'/dev/ttyUSB0', but arduino_bridge's ~port defaults to '/dev/ttyACM0'"]
    assert found["database"] == ["'/tmp/x/places.db', but spm_node's ~database defaults to '~/.ros/apes/places.db'"]
    assert found["record"] == ["'true', but demo.launch gives its record 'false'"]
    assert found["limits"] == ["'[-45.0, 45.0]', but exploration's ~tilt_limits_deg defaults to [-90.0, 90.0]"]
    assert found["typo"] == ["goes to arduino_bridge's ~prot, which none of its dataclasses has"]


def test_values_compare_as_roslaunch_gives_them():
    assert same(read("0", "auto"), 0.0) and same(read("1.0", "auto"), 1.0)
    assert not same(read("1", "auto"), True) and same(read("true", "auto"), True)
    assert read("[0, 1]", "auto") == "[0, 1]" and same(read("[0, 1]", "yaml"), [0, 1])
    assert not same(read("[]", "yaml"), [0])
