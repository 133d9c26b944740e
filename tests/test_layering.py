"""The layering of DESIGN.md, enforced on every Python file of every package (libraries, nodes and tests):
a package imports only the workspace packages below it, and declares each of them in its package.xml.

The order is written here, once:
    apes_common <- apes_arduino <- apes_head <- attentive_robot <- object_recognition <- spm
apes_sim (the simulated robot) stands beside perception on the head; apes_eval (the evaluation harness) stands on
top and may import every package. Imports inside functions count (no lazy way around the order), and so do
importlib.import_module("...") calls with a literal name.
"""

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CHAIN = ["apes_common", "apes_arduino", "apes_head", "attentive_robot", "object_recognition", "spm"]
BESIDE = {"apes_sim": "apes_head"}  # package -> the highest package of the chain it stands on
TOP = "apes_eval"
DECLARATIONS = ("depend", "build_depend", "exec_depend", "build_export_depend")


def allowed(package: str) -> set[str]:
    """The workspace packages that package may import (itself included)."""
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


def python_files(package_dir: Path) -> list[Path]:
    """Every .py file, and every file with a python shebang (nodes, rostest scripts)."""
    out = []
    for path in sorted(package_dir.rglob("*")):
        if not path.is_file() or "__pycache__" in path.parts:
            continue
        if path.suffix == ".py":
            out.append(path)
        elif path.suffix == "":
            with path.open("rb") as f:
                if b"python" in f.readline():
                    out.append(path)
    return out


def imported_modules(path: Path) -> set[str]:
    """The top-level names of every absolute import in the file, wherever it stands."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names.update(a.name.split(".")[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split(".")[0])
        elif (
            isinstance(node, ast.Call)
            and getattr(node.func, "attr", getattr(node.func, "id", "")) in ("import_module", "__import__")
            and node.args
            and isinstance(node.args[0], ast.Constant)
            and isinstance(node.args[0].value, str)
        ):
            names.add(node.args[0].value.split(".")[0])
    return names


def violations(src: Path) -> list[str]:
    """One line per import or declaration against the order, or per import that package.xml does not declare."""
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
        for path in python_files(pkg_dir):
            is_test = "test" in path.relative_to(pkg_dir).parts
            for mod in sorted(imported_modules(path) & set(packages) - {pkg}):
                where = path.relative_to(src)
                if mod not in ok:
                    out.append(f"{where}: imports {mod}, which does not stand below {pkg}")
                elif mod not in runtime and not (is_test and mod in test):
                    out.append(f"{where}: imports {mod}, which {pkg}/package.xml does not declare")
    return out


def test_every_package_imports_only_what_stands_below_it_and_declares_it():
    assert violations(ROOT / "src") == []


def test_the_order_is_the_design():
    assert set(workspace_packages(ROOT / "src")) == set(CHAIN) | set(BESIDE) | {TOP}
    assert allowed("apes_common") == {"apes_common"}
    assert "attentive_robot" not in allowed("apes_head") and "apes_sim" not in allowed("spm")
    assert allowed("apes_sim") == {"apes_common", "apes_arduino", "apes_head", "apes_sim"}


def test_a_forbidden_import_is_found():
    # A head module that imports attention, and a perception node that lazily imports the simulator.
    probes = {
        ROOT / "src/apes_head/src/apes_head/_layering_probe.py": "from attentive_robot.exploration import apf\n",
        ROOT / "src/attentive_robot/nodes/_layering_probe": (
            "#!/usr/bin/env python3\ndef f():\n    import apes_sim.world\n"
        ),
    }
    try:
        for path, text in probes.items():
            path.write_text(text)
        found = violations(ROOT / "src")
    finally:
        for path in probes:
            path.unlink(missing_ok=True)
    assert (
        "apes_head/src/apes_head/_layering_probe.py: imports attentive_robot, which does not stand below apes_head"
        in found
    )
    assert (
        "attentive_robot/nodes/_layering_probe: imports apes_sim, which does not stand below attentive_robot" in found
    )
    assert not any(p.exists() for p in probes)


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
