"""The layering, enforced on every Python file and every launch and rostest file of every package (libraries, nodes
and tests): a package uses only the workspace packages below it, and declares each of them in its package.xml; its
library modules (src/<pkg>/src/<pkg>/) do not import ROS, except the `*_msgs.py` message adapters.

The order is written here, once:
    apes_common <- apes_arduino <- apes_head <- attentive_robot <- object_recognition <- spm
apes_sim (the simulated robot) stands beside perception on the head; apes_eval (the evaluation harness) stands on
top and may use every package. Imports inside functions count (no lazy way around the order), and so do
importlib.import_module("...") calls with a literal name. A launch file uses a package by `$(find PKG)` (an include,
a config file) or by `pkg="PKG"` (a node, a test). One use stands outside the order on purpose: the simulated robot
(apes_sim) standing in for the hardware under a launch file's `if="$(arg sim)"` (the rehearsal of the robot's own
launch file); only there, so nothing of the simulator runs, or need be installed, without sim:=true.
"""

import ast
import functools
import re
import shutil
import xml.etree.ElementTree as ET
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CHAIN = ["apes_common", "apes_arduino", "apes_head", "attentive_robot", "object_recognition", "spm"]
BESIDE = {"apes_sim": "apes_head"}  # package -> the highest package of the chain it stands on
TOP = "apes_eval"
DECLARATIONS = ("depend", "build_depend", "exec_depend", "build_export_depend")
# The ROS client libraries: a module that imports one needs a running node.
ROS_CLIENTS = ("rospy", "actionlib", "diagnostic_updater", "message_filters", "tf", "tf2_ros")
# Library modules that are a node's ROS edge on purpose, besides the `*_msgs.py` adapters (path under src/ -> why).
ROS_EDGE = {
    "apes_common/src/apes_common/ros_node.py": "every node's start-up, parameter errors and shutdown, written once",
}


def allowed(package: str) -> set[str]:
    """The workspace packages that package may use (itself included)."""
    if package == TOP:
        return set(CHAIN) | set(BESIDE) | {TOP}
    if package in BESIDE:
        return set(CHAIN[: CHAIN.index(BESIDE[package]) + 1]) | {package}
    return set(CHAIN[: CHAIN.index(package) + 1])


def workspace_packages(src: Path) -> list[str]:
    return sorted(p.parent.name for p in src.glob("*/package.xml"))


def declared(package_dir: Path, tags=DECLARATIONS) -> set[str]:
    xml = (package_dir / "package.xml").read_text()
    return {name for tag in tags for name in re.findall(rf"<{tag}>\s*([\w-]+)\s*</{tag}>", xml)}


def package_files(package_dir: Path) -> list[Path]:
    return [p for p in sorted(package_dir.rglob("*")) if p.is_file() and "__pycache__" not in p.parts]


def python_files(package_dir: Path) -> list[Path]:
    """Every .py file, and every file with a python shebang (nodes, rostest scripts)."""
    out = []
    for path in package_files(package_dir):
        if path.suffix == ".py":
            out.append(path)
        elif path.suffix == "":
            with path.open("rb") as f:
                if b"python" in f.readline():
                    out.append(path)
    return out


def launch_files(package_dir: Path) -> list[Path]:
    """Every roslaunch file: *.launch, the rostest files (*.test), and any other *.xml whose root is <launch>."""
    out = []
    for path in package_files(package_dir):
        if path.suffix in (".launch", ".test"):
            out.append(path)
        elif path.suffix == ".xml" and path.name != "package.xml" and re.search(r"<launch[\s>]", path.read_text()):
            out.append(path)
    return out


def is_library_module(path: Path, package_dir: Path) -> bool:
    return path.suffix == ".py" and path.is_relative_to(package_dir / "src" / package_dir.name)


def imported_modules(path: Path) -> frozenset[str]:
    """The dotted names of every absolute import in the file, wherever it stands (`from a.b import c` gives a.b and
    a.b.c: c may be a module)."""
    try:
        return _imported_modules(path.read_text())
    except SyntaxError as err:
        raise SyntaxError(f"{path}: {err}") from None


@functools.cache  # the probes check copies of the same files again
def _imported_modules(text: str) -> frozenset[str]:
    names = set()
    for node in ast.walk(ast.parse(text)):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module)
            names.update(f"{node.module}.{a.name}" for a in node.names if a.name != "*")
        elif (
            isinstance(node, ast.Call)
            and getattr(node.func, "attr", getattr(node.func, "id", "")) in ("import_module", "__import__")
            and node.args
            and isinstance(node.args[0], ast.Constant)
            and isinstance(node.args[0].value, str)
        ):
            names.add(node.args[0].value)
    return frozenset(names)


def is_ros_import(module: str) -> bool:
    """A ROS client library (ROS_CLIENTS), or a message package: a *_msgs package, or the msg/srv module of any
    package."""
    parts = module.split(".")
    return parts[0] in ROS_CLIENTS or parts[0].endswith("_msgs") or "msg" in parts[1:] or "srv" in parts[1:]


SIM_STANDIN = ("apes_sim", "$(arg sim)")  # the simulated robot, used under if="$(arg sim)" only (module docstring)


def launched_packages(path: Path) -> set[str]:
    """The packages a launch file uses: `$(find PKG)` in any attribute or text, and `pkg="PKG"` (node, test); the
    simulated robot is not counted in an element (and what it holds) guarded by if="$(arg sim)"."""
    names = set()

    def visit(element, guarded):
        guarded = guarded or element.attrib.get("if", "").strip() == SIM_STANDIN[1]
        used = {v for k, v in element.attrib.items() if k == "pkg"}
        for text in (*element.attrib.values(), element.text or ""):
            used.update(re.findall(r"\$\(find\s+([\w-]+)\s*\)", text))
        names.update(used - ({SIM_STANDIN[0]} if guarded else set()))
        for child in element:  # comments are not elements: a package named there is not used
            visit(child, guarded)

    visit(ET.parse(path).getroot(), False)
    return names


def violations(src: Path) -> list[str]:
    """One line per import, launch-file use or declaration against the order, per use that package.xml does not
    declare, and per ROS import in a library module that is not a message adapter."""
    packages = workspace_packages(src)
    out = []
    for pkg in packages:
        if pkg not in allowed(TOP):
            out.append(f"{pkg}: not placed in the layering order (tests/test_layering.py)")
            continue
        pkg_dir = src / pkg
        ok = allowed(pkg)
        for dep in sorted((declared(pkg_dir, DECLARATIONS + ("test_depend",)) & set(packages)) - ok):
            out.append(f"{pkg}/package.xml: declares {dep}, which does not stand below {pkg}")
        runtime, test = declared(pkg_dir), declared(pkg_dir, ("test_depend",))
        uses = []  # (file, the workspace packages it uses, how)
        for path in python_files(pkg_dir):
            modules = imported_modules(path)
            uses.append((path, {m.split(".")[0] for m in modules}, "imports"))
            where = path.relative_to(src)
            if is_library_module(path, pkg_dir) and not path.name.endswith("_msgs.py") and str(where) not in ROS_EDGE:
                ros = {m for m in modules if is_ros_import(m)}
                for mod in sorted(m for m in ros if not any(m.startswith(r + ".") for r in ros)):
                    out.append(f"{where}: imports {mod} in a library module (ROS belongs in nodes and *_msgs.py)")
        for path in launch_files(pkg_dir):
            try:
                uses.append((path, launched_packages(path), "uses"))
            except ET.ParseError as err:
                out.append(f"{path.relative_to(src)}: not a well-formed launch file ({err})")
        for path, used, verb in uses:
            where = path.relative_to(src)
            is_test = "test" in path.relative_to(pkg_dir).parts or path.suffix == ".test"
            for mod in sorted(used & set(packages) - {pkg}):
                if mod not in ok:
                    out.append(f"{where}: {verb} {mod}, which does not stand below {pkg}")
                elif mod not in runtime and not (is_test and mod in test):
                    out.append(f"{where}: {verb} {mod}, which {pkg}/package.xml does not declare")
    return out


def workspace_copy(tmp_path: Path) -> Path:
    """A copy of src/ under tmp_path, for probes: the source tree is never written to."""
    copy = tmp_path / "src"
    shutil.copytree(ROOT / "src", copy, ignore=shutil.ignore_patterns("__pycache__"), symlinks=True)
    return copy


def new_violations(src: Path, probes: dict[str, str]) -> list[str]:
    """What writing probes (path under src -> text) adds to the violations of the workspace copy src."""
    before = set(violations(src))
    for rel, text in probes.items():
        (src / rel).parent.mkdir(parents=True, exist_ok=True)
        (src / rel).write_text(text)
    return sorted(set(violations(src)) - before)


def test_every_package_uses_only_what_stands_below_it_and_declares_it():
    assert violations(ROOT / "src") == []


def test_the_order_is_the_design():
    assert set(workspace_packages(ROOT / "src")) == set(CHAIN) | set(BESIDE) | {TOP}
    assert allowed("apes_common") == {"apes_common"}
    assert "attentive_robot" not in allowed("apes_head") and "apes_sim" not in allowed("spm")
    assert allowed("apes_sim") == {"apes_common", "apes_arduino", "apes_head", "apes_sim"}


def test_every_launch_and_rostest_file_is_read():
    found = {
        str(p.relative_to(ROOT / "src"))
        for pkg in workspace_packages(ROOT / "src")
        for p in launch_files(ROOT / "src" / pkg)
    }
    assert "spm/launch/explore_place.launch" in found and "apes_head/test/head_faults.test" in found
    assert found == {
        str(p.relative_to(ROOT / "src")) for p in (ROOT / "src").glob("*/*/*.*") if p.suffix in (".launch", ".test")
    }


def test_the_ros_edge_modules_exist():
    assert [path for path in ROS_EDGE if not (ROOT / "src" / path).is_file()] == []


def test_a_forbidden_import_is_found(tmp_path):
    # A head module that imports attention, and a perception node that lazily imports the simulator.
    probes = {
        "apes_head/src/apes_head/_probe.py": "from attentive_robot.exploration import apf\n",
        "attentive_robot/nodes/_probe": "#!/usr/bin/env python3\ndef f():\n    import apes_sim.world\n",
    }
    found = new_violations(workspace_copy(tmp_path), probes)
    assert found == [
        "apes_head/src/apes_head/_probe.py: imports attentive_robot, which does not stand below apes_head",
        "attentive_robot/nodes/_probe: imports apes_sim, which does not stand below attentive_robot",
    ]
    assert not any((ROOT / "src" / path).exists() for path in probes)  # written into the copy only


def test_a_launch_file_that_uses_a_package_from_above_is_found(tmp_path):
    # The simulator's old alias of the harness's mission, a head launch file that starts discovery, and a rostest of
    # the head that loads a config file of the place model.
    alias = '<launch>\n  <include file="$(find apes_eval)/launch/demo.launch"/>\n</launch>\n'
    node = '<launch>\n  <node pkg="attentive_robot" type="discovery" name="discovery"/>\n</launch>\n'
    config = (
        "<launch>\n  <!-- $(find spm) in a comment is no use -->\n"
        '  <rosparam command="load" file="$(find spm)/config/spm.yaml"/>\n'
        '  <test test-name="t" pkg="apes_head" type="t.py"/>\n</launch>\n'
    )
    found = new_violations(
        workspace_copy(tmp_path),
        {
            "apes_sim/launch/demo.launch": alias,
            "apes_head/launch/_probe.launch": node,
            "apes_head/test/_probe.test": config,
        },
    )
    assert found == [
        "apes_head/launch/_probe.launch: uses attentive_robot, which does not stand below apes_head",
        "apes_head/test/_probe.test: uses spm, which does not stand below apes_head",
        "apes_sim/launch/demo.launch: uses apes_eval, which does not stand below apes_sim",
    ]


def test_the_simulated_robot_stands_in_only_under_the_sim_guard(tmp_path):
    guarded = (
        '<launch>\n  <arg name="sim" default="false"/>\n'
        '  <group if="$(arg sim)"><include file="$(find apes_sim)/launch/robot_standin.launch"/></group>\n</launch>\n'
    )
    unguarded = '<launch>\n  <node pkg="apes_sim" type="sim_camera" name="sim_camera"/>\n</launch>\n'
    other = (
        '<launch>\n  <arg name="sim" default="false"/>\n'
        '  <node if="$(arg sim)" pkg="apes_eval" type="x" name="x"/>\n</launch>\n'
    )
    found = new_violations(
        workspace_copy(tmp_path),
        {
            "spm/launch/_guarded.launch": guarded,
            "spm/launch/_unguarded.launch": unguarded,
            "spm/launch/_other.launch": other,
        },
    )
    assert found == [
        "spm/launch/_other.launch: uses apes_eval, which does not stand below spm",
        "spm/launch/_unguarded.launch: uses apes_sim, which does not stand below spm",
    ]


def test_a_launch_file_that_uses_an_undeclared_package_is_found(tmp_path):
    # The head's launch files may start the firmware link (below it) only because package.xml declares it for run
    # time; a rostest may use what test_depend declares.
    src = workspace_copy(tmp_path)
    xml = (src / "apes_head/package.xml").read_text()
    assert "<exec_depend>apes_arduino</exec_depend>" in xml
    probe = '<launch>\n  <include file="$(find apes_arduino)/launch/arduino.launch"/>\n</launch>\n'
    probes = {
        "apes_head/package.xml": xml.replace(
            "<exec_depend>apes_arduino</exec_depend>", "<test_depend>apes_arduino</test_depend>"
        ),
        "apes_head/test/_probe.test": probe,
        "apes_head/launch/_probe.launch": probe,
    }
    found = new_violations(src, probes)
    assert [line for line in found if "/launch/" in line or "/test/" in line] == [
        f"apes_head/launch/{name}: uses apes_arduino, which apes_head/package.xml does not declare"
        for name in ("_probe.launch", "head.launch")
    ]


def test_ros_in_a_library_module_is_found(tmp_path):
    # rospy, actionlib and message imports in a library module, lazily too; the message adapter and a node may.
    library = (
        "import rospy\nfrom actionlib import SimpleActionClient\nfrom apes_head import msg\n"
        "def f():\n    from std_msgs.msg import String\n    import apes_common.srv\n"
    )
    found = new_violations(
        workspace_copy(tmp_path),
        {
            "spm/src/spm/_probe.py": library,
            "spm/src/spm/probe_msgs.py": library,
            "spm/nodes/_probe": "#!/usr/bin/env python3\n" + library,
            "spm/src/spm/_probe_ok.py": "from spm import ros_msgs\nimport email.message\n",
        },
    )
    assert found == [
        f"spm/src/spm/_probe.py: imports {mod} in a library module (ROS belongs in nodes and *_msgs.py)"
        for mod in (
            "actionlib",
            "apes_common.srv",
            "apes_head.msg",
            "rospy",
            "std_msgs.msg",
        )
    ]


def test_an_undeclared_import_is_found(tmp_path):
    # A copy of a two-package workspace: b imports a but its package.xml does not say so.
    for name, deps in (("apes_common", ""), ("apes_arduino", "")):
        d = tmp_path / name / "src" / name
        d.mkdir(parents=True)
        (tmp_path / name / "package.xml").write_text(f"<package><name>{name}</name>{deps}</package>")
    (tmp_path / "apes_arduino/src/apes_arduino/link.py").write_text("import apes_common.params\n")
    assert violations(tmp_path) == [
        "apes_arduino/src/apes_arduino/link.py: imports apes_common, which apes_arduino/package.xml does not declare"
    ]
