"""Every reference to a file in the repository's code, tests and docs names a file of the repository: a reader can
follow it. Two kinds of reference are checked, in every text file git knows of (tracked, or new and not ignored):
- a token ending in ``.md``: it exists beside the root, beside the referring file, or as the name of some Markdown
  file of the repository (``README.md`` of a package folder);
- a path that starts with a top-level folder of the repository and ends in a file extension: it exists. Paths with
  a placeholder or a glob (``<pkg>``, ``*``, ``{name}``, ``...``) are patterns, not references, and are skipped.
URLs are no references."""

from __future__ import annotations

import os
import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

TEXT_SUFFIXES = {
    ".py",
    ".md",
    ".yaml",
    ".launch",
    ".test",
    ".msg",
    ".srv",
    ".action",
    ".txt",
    ".sh",
    ".cfg",
    ".toml",
    ".urdf",
    ".xml",
    ".rviz",
    ".ino",
    ".h",
    ".c",
    ".cpp",
}
TEXT_FOLDERS = {"nodes", "tools"}  # executables without a suffix live there
TEXT_NAMES = {"Makefile", "apes"}

URL = re.compile(r"[A-Za-z][A-Za-z0-9+.-]*://\S*")
# A path-like token: what may stand in a file reference, placeholders and globs included so they can be skipped.
TOKEN = re.compile(r"[\w./<>*{}~$-]+")
MARKDOWN = re.compile(r"[^/.]\.md$")
FILE_EXTENSION = re.compile(r"\.[A-Za-z][A-Za-z0-9]*$")
PATTERN_CHARS = re.compile(r"[<>*{}$~]|\.\.\.")


def repository_files(root: Path) -> list[str]:
    """Files git knows of under root (tracked, or untracked and not ignored) that are still on disk."""
    out = subprocess.run(
        ["git", "ls-files", "--cached", "--others", "--exclude-standard", "-z"],
        cwd=root,
        capture_output=True,
        check=True,
    ).stdout.decode()
    return sorted({name for name in out.split("\0") if name and (root / name).is_file()})


def is_text_file(name: str) -> bool:
    path = Path(name)
    return path.suffix in TEXT_SUFFIXES or path.name in TEXT_NAMES or bool(TEXT_FOLDERS & set(path.parts[:-1]))


def references(line: str, top_folders: set[str]):
    """The file references of one line: (kind, token), kind "md" or "path"."""
    if ".md" not in line and not any(folder + "/" in line for folder in top_folders):
        return  # most lines: nothing to look at
    line = URL.sub(" ", line)
    for match in TOKEN.finditer(line):
        token = match.group().rstrip(".-")  # a sentence's full stop or dash is no part of the name
        if not token or PATTERN_CHARS.search(token):
            continue
        if match.start() > 0 and line[match.start() - 1] in "/\\":
            continue  # the tail of a longer path (an absolute or URL-like one)
        if MARKDOWN.search(token):
            yield "md", token
        elif token.split("/", 1)[0] in top_folders and "/" in token and FILE_EXTENSION.search(token):
            yield "path", token


def missing_references(root: Path, files: list[str]) -> list[str]:
    """'file:line: reference' for each reference in the text files among files (paths relative to root) that names
    no file among files."""
    known = set(files)
    md_names = {Path(name).name for name in files if name.endswith(".md")}
    top_folders = {name.split("/", 1)[0] for name in files if "/" in name}
    missing = []
    for name in sorted(files):
        if not is_text_file(name):
            continue
        try:
            text = (root / name).read_text(encoding="utf-8")
        except (UnicodeDecodeError, OSError):
            continue
        folder = os.path.dirname(name)
        for number, line in enumerate(text.splitlines(), 1):
            for kind, token in references(line, top_folders):
                here = os.path.normpath(os.path.join(folder, token))
                if token in known or here in known:
                    continue
                if kind == "md" and "/" not in token and token in md_names:
                    continue  # a bare name: the Markdown file of that name (a package's README.md)
                missing.append(f"{name}:{number}: {token}")
    return missing


def test_every_reference_names_a_file_of_the_repository():
    missing = missing_references(ROOT, repository_files(ROOT))
    assert not missing, "references to files that are not in the repository:\n" + "\n".join(missing)


def write(root: Path, name: str, text: str) -> str:
    (root / name).parent.mkdir(parents=True, exist_ok=True)
    (root / name).write_text(text)
    return name


def test_probe_a_missing_markdown_file_and_a_missing_path_are_reported(tmp_path):
    # The probe's names are built with placeholders, so this file's own text holds no reference to them.
    src, docs, design = "src", "docs", "DESIGN"
    files = [
        write(tmp_path, f"{src}/foo/present.py", "x = 1\n"),
        write(tmp_path, f"{docs}/guide.md", "# guide\n"),
        write(tmp_path, "tools/run", f"# see {design}.md item 3\n"),
        write(tmp_path, f"{docs}/notes.md", f"See `{src}/foo/bar.py` and `{src}/foo/present.py`.\n"),
    ]
    assert missing_references(tmp_path, files) == [f"{docs}/notes.md:1: {src}/foo/bar.py", f"tools/run:1: {design}.md"]


def test_probe_existing_references_urls_and_patterns_are_accepted(tmp_path):
    src, docs, design = "src", "docs", "design.md"
    files = [
        write(tmp_path, "README.md", "# top\n"),
        write(tmp_path, f"{src}/pkg/README.md", "# pkg\n"),
        write(tmp_path, f"{src}/pkg/code.py", "x = 1\n"),
        write(tmp_path, f"{docs}/{design}", "# design\n"),
        write(
            tmp_path,
            f"{docs}/index.md",
            f"[design]({design}), {docs}/{design}, ../README.md, README.md's first lines, `{src}/pkg/code.py`,\n"
            f"https://example.org/x/NOTES.md, https://github.com/ros/ros_comm/blob/{src}/x.py, ros/actionlib#206,\n"
            f"{src}/<pkg>/test/test_*.py, {docs}/*.md, /usr/share/doc/{src}/missing.py, {src}/pkg/ (a folder), v1.2.\n",
        ),
    ]
    assert missing_references(tmp_path, files) == []
