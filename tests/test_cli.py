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
