"""The harness's command-line contract (DESIGN.md, "The ./apes CLI contract"), written once for its modules:
progress on stderr, the figures as one JSON object on the last stdout line, and a bad argument or input as one
line on stderr with a non-zero exit and nothing printed on stdout."""

from __future__ import annotations

import json
import sys
from collections.abc import Callable
from typing import Any


def one_line(exc: BaseException) -> str:
    """The exception as one line: its type and the first line of its message."""
    text = str(exc).strip()
    return f"{type(exc).__name__}: {text.splitlines()[0]}" if text else type(exc).__name__


def emit_figures(
    compute: Callable[[], dict[str, Any]], summary: Callable[[dict[str, Any]], str] | None = None, error_rc: int = 2
) -> int:
    """Run compute(); print its figures as the last stdout line (and summary(figures) on stderr) and return 0, or
    print `error: <one line>` on stderr and return error_rc."""
    try:
        figures = compute()
    except Exception as exc:  # one-line error, non-zero exit: the contract
        print(f"error: {one_line(exc)}", file=sys.stderr, flush=True)
        return error_rc
    if summary is not None:
        print(summary(figures), file=sys.stderr, flush=True)
    print(json.dumps(figures), flush=True)
    return 0
