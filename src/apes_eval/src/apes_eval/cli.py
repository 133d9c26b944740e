"""The ./apes command-line contract, written once for every command:

- exit 0, success: progress on stderr, and the last stdout line is one JSON object (emit);
- exit 2, a usage or input error (a bad argument, a missing or bad input file): one line `error: ...` on stderr and
  nothing on stdout;
- exit 1, a failure (the computation failed, a mission did not finish): `error: ...` as the last stderr line.

Libraries report progress through `logging`; configure_logging() sends it to stderr as plain lines.
"""

from __future__ import annotations

import json
import logging
import sys
import traceback
from collections.abc import Callable
from typing import Any

from apes_common.errors import one_line

EXIT_OK = 0
EXIT_FAILURE = 1
EXIT_USAGE = 2

# The loggers whose progress (INFO) a command shows; other libraries' reach stderr from WARNING on.
PROGRESS_LOGGERS = (
    "apes",
    "apes_common",
    "apes_arduino",
    "apes_head",
    "apes_sim",
    "attentive_robot",
    "object_recognition",
    "spm",
    "apes_eval",
)


class UsageError(Exception):
    """A bad argument or input found by the command itself: exit 2."""


class CommandFailed(Exception):
    """The command ran and did not succeed (a mission that did not finish, a benchmark that failed): exit 1."""


# The libraries raise ValueError (or a subclass: SceneError, BagError, BundleError, GraphFileError, ...) for a bad
# value or input file, and these OS errors name a path that is not what the argument says it is.
INPUT_ERRORS: tuple[type[BaseException], ...] = (
    UsageError,
    ValueError,
    FileNotFoundError,
    FileExistsError,
    NotADirectoryError,
    IsADirectoryError,
    PermissionError,
)
FAILURES: tuple[type[BaseException], ...] = (CommandFailed, RuntimeError, OSError)


def exit_code(exc: BaseException) -> int:
    """The exit status the contract gives an error."""
    return EXIT_USAGE if isinstance(exc, INPUT_ERRORS) else EXIT_FAILURE


def run_command(command: Callable[[], int], name: str = "apes") -> int:
    """Run command() and return its exit status; an error is `<name>: error: <one line>` on stderr and its exit
    status (exit_code). An error of no known kind is a failure whose traceback goes first, for whoever debugs it."""
    try:
        return command()
    except Exception as exc:  # the contract: one error line and the exit status of its kind
        if not isinstance(exc, INPUT_ERRORS + FAILURES):
            traceback.print_exc(file=sys.stderr)
        print(f"{name}: error: {one_line(exc)}", file=sys.stderr, flush=True)
        return exit_code(exc)


def emit(result: dict[str, Any]) -> int:
    """Print the result as the last stdout line (one JSON object) and return EXIT_OK."""
    print(json.dumps(result), flush=True)
    return EXIT_OK


class _StderrHandler(logging.Handler):
    """Each record as one line on sys.stderr as it is when the record comes (a test's capture included)."""

    def emit(self, record: logging.LogRecord) -> None:
        try:
            sys.stderr.write(self.format(record) + "\n")
            sys.stderr.flush()
        except Exception:  # logging must not raise into the computation
            self.handleError(record)


def configure_logging(level: int = logging.INFO) -> None:
    """Progress lines of the workspace's packages (PROGRESS_LOGGERS) at `level` on stderr, the message alone;
    calling it again changes nothing."""
    root = logging.getLogger()
    if not any(isinstance(h, _StderrHandler) for h in root.handlers):
        handler = _StderrHandler()
        handler.setFormatter(logging.Formatter("%(message)s"))
        root.addHandler(handler)
    for name in PROGRESS_LOGGERS:
        logging.getLogger(name).setLevel(level)
