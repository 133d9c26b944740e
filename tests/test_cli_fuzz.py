"""The ./apes arguments fuzzed (hypothesis): every subcommand with any of its options, each given a value drawn from
what users mistype (text, numbers out of range, NaN, huge, lists, existing files and folders as outputs). Whatever
is refused is refused with a one-line error (exit 2, no traceback) and writes nothing; whatever is accepted has got
as far as starting its work, which the test stops there: a simulator, a process, a backbone or a recogniser."""

import argparse
import hashlib
import importlib
import importlib.util
import pkgutil
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

ROOT = Path(__file__).resolve().parents[1]
# Options left out: --force asks to replace an output; --gui and --hold keep a window or a mission open.
LEFT_OUT = {"--force", "--gui", "--hold", "-h", "--default"}


class Started(BaseException):
    """A command got past its checks to its work (not an Exception: no handler of the CLI may take it)."""


def _start(*args, **kwargs):
    raise Started()


@pytest.fixture(scope="module")
def cli():
    # the messages live in the devel space: the conftest's src paths hide that half of each package, as ./apes does not
    for package in ("apes_arduino", "apes_sim", "attentive_robot", "object_recognition", "spm"):
        module = importlib.import_module(package)
        module.__path__ = pkgutil.extend_path(module.__path__, package)
    spec = importlib.util.spec_from_file_location("apes_cli_fuzzed", ROOT / "tools" / "apes_cli.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def stopped_at_work():
    """Where each command's work starts, replaced by Started: a process, the simulator, a network, a recogniser."""
    import subprocess

    import apes_sim.world
    import object_recognition.backbone
    import object_recognition.recognizer

    patches = [
        (subprocess.Popen, "__init__"),
        (apes_sim.world.SimWorld, "__init__"),
        (object_recognition.backbone, "load_backbone"),
        (object_recognition.recognizer.Recognizer, "__init__"),
    ]
    kept = [(owner, name, getattr(owner, name)) for owner, name in patches]
    for owner, name in patches:
        setattr(owner, name, _start)
    yield
    for owner, name, value in kept:
        setattr(owner, name, value)


def _subcommands(cli) -> dict[str, tuple[list[list[str]], list[tuple[str, bool]]]]:
    """name -> (choices of each positional, [(option, takes a value)])."""
    out = {}
    for action in cli.parser()._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                positionals, options = [], []
                for a in sub._actions:
                    if not a.option_strings:
                        positionals.append(list(a.choices) if a.choices else ["lab", "x", ""])
                    elif not LEFT_OUT & set(a.option_strings):
                        options.append((a.option_strings[0], a.nargs != 0))
                out[name] = (positionals, options)
    return out


def _values(tmp: Path):
    text = st.text(st.characters(blacklist_categories=("Cs",), blacklist_characters="\x00"), max_size=12)
    numbers = st.sampled_from(["0", "-1", "1", "2", "nan", "inf", "-inf", "1e999", "99", "0.5", "4294967296", "1e-9"])
    shapes = st.sampled_from(["[0,99]", "0,99", "a,b", "[]", "x=1", "spm.max_edges=x", "lab", "lounge", "--", "-"])
    paths = st.sampled_from(
        ["a_file", "a_folder", str(tmp / "a_file"), str(tmp / "a_folder"), "new", "/nonexistent/x", "/"]
    )
    return st.one_of(text, numbers, shapes, paths)


def _snapshot(tmp: Path) -> dict[str, str]:
    """The user's file and folder (what an accepted command writes elsewhere in the sandbox is its output)."""
    return {
        str(p.relative_to(tmp)): hashlib.sha1(p.read_bytes()).hexdigest() if p.is_file() else "dir"
        for p in [tmp / "a_file", tmp / "a_folder", *sorted((tmp / "a_folder").rglob("*"))]
    }


@pytest.fixture(scope="module")
def sandbox(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("cli_fuzz")
    (tmp / "a_file").write_text("a user's file\n")
    (tmp / "a_folder").mkdir()
    (tmp / "a_folder" / "kept.txt").write_text("a user's folder\n")
    return tmp


@pytest.mark.parametrize(
    "command",
    [
        "demo",
        "soak",
        "faults",
        "rehearse",
        "bench",
        "eval",
        "sweep",
        "train",
        "place",
        "report",
        "scene",
        "learn",
        "dataset",
    ],  # fmt: skip
)
def test_any_arguments_are_refused_in_one_line_or_get_to_work(
    cli, stopped_at_work, sandbox, capsys, monkeypatch, command
):
    monkeypatch.chdir(sandbox)  # a relative output lands in the sandbox, not in the checkout
    positionals, options = _subcommands(cli)[command]
    values = _values(sandbox)
    before = _snapshot(sandbox)

    @settings(max_examples=40, deadline=None, suppress_health_check=list(HealthCheck), derandomize=True)
    @given(
        st.tuples(*[st.sampled_from(c) for c in positionals]),
        st.lists(st.tuples(st.sampled_from(options), values), max_size=4),
    )
    def one(positional, chosen):
        argv = [command, *positional]
        listing = sorted(str(q) for q in sandbox.rglob("*"))
        for (option, takes_value), value in chosen:
            argv += [option, value] if takes_value else [option]
        try:
            rc = cli.main(argv)
        except SystemExit as exc:  # argparse: usage and one error line
            rc = exc.code
        except Started:
            capsys.readouterr()
            assert _snapshot(sandbox) == before, (argv, "a user's file or folder changed")
            return
        err = capsys.readouterr().err
        assert "Traceback" not in err, (argv, err)
        assert _snapshot(sandbox) == before, (argv, "a user's file or folder changed")
        if rc != 0:
            lines = err.strip().splitlines()
            assert rc == 2 and lines and "error: " in lines[-1], (argv, rc, err)
            assert sorted(str(q) for q in sandbox.rglob("*")) == listing, (argv, "written before it was refused")

    one()
