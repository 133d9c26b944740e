"""Error messages as one line: what a node's fatal log and a command's error line both show."""

from __future__ import annotations


def one_line(err: BaseException) -> str:
    """The first line of an error's message (its type's name when it has none)."""
    text = str(err).strip()
    return text.splitlines()[0] if text else type(err).__name__
