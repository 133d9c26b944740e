"""Start/stop the simavr harness that runs the real pan-tilt firmware.

    with start_harness(rtf=1.0) as h:
        port = serial.Serial(h.pty, 115200)

``start_harness`` builds the firmware and the harness first when needed (the
build script is idempotent and returns in well under a second when up to
date). The harness busy-spins a core while it runs: always stop it (context
manager, ``stop()``; it also exits by itself when this process dies, because
its stdin is a pipe from us and it runs with ``--exit-on-stdin-eof``).
"""

from __future__ import annotations

import atexit
import os
import select
import subprocess
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

# .../src/apes_arduino/src/apes_arduino/sim_harness.py -> repo root is parents[4]
_REPO = Path(__file__).resolve().parents[4]
FIRMWARE_DIR = Path(os.environ.get("APES_PANTILT_FW_DIR", _REPO / "firmware" / "arduino_pantilt"))

_live: set = set()


class HarnessError(RuntimeError):
    pass


def build(force: bool = False) -> dict:
    """Run build.sh; returns its machine-readable summary line as a dict
    (flash_bytes, flash_pct, ram_bytes, ram_pct, elf, sim)."""
    cmd = [str(FIRMWARE_DIR / "build.sh")] + (["--force"] if force else [])
    res = subprocess.run(cmd, capture_output=True, text=True)
    if res.returncode != 0:
        raise HarnessError(f"build failed:\n{res.stdout}\n{res.stderr}")
    last = res.stdout.strip().splitlines()[-1]
    info: dict = {}
    for tok in last.split():
        k, _, v = tok.partition("=")
        try:
            info[k] = float(v) if "." in v and k.endswith("pct") else int(v)
        except ValueError:
            info[k] = v
    return info


class Harness:
    """A running pantilt_sim process. ``pty`` is the firmware's UART."""

    def __init__(self, proc: subprocess.Popen, pty: str, log_path: str, build_info: dict, keep_log: bool = False):
        self.proc = proc
        self.pty = pty
        self.log_path = log_path  # harness stderr; removed on stop() unless keep_log
        self.build_info = build_info
        self.keep_log = keep_log

    @property
    def running(self) -> bool:
        return self.proc.poll() is None

    def log(self) -> str:
        try:
            return Path(self.log_path).read_text(errors="replace")
        except OSError:
            return ""

    def stop(self, timeout: float = 3.0) -> None:
        if self.proc.poll() is None:
            self.proc.terminate()  # harness _exit()s on SIGTERM
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout)
        if self.proc.stdin:
            try:
                self.proc.stdin.close()
            except OSError:
                pass
        if not self.keep_log:
            Path(self.log_path).unlink(missing_ok=True)
        _live.discard(self)

    def __enter__(self) -> Harness:
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    def __del__(self) -> None:
        try:
            self.stop()
        except Exception:
            pass


def start_harness(
    rtf: float = 1.0,
    elf: str | None = None,
    extra_args: Sequence[str] = (),
    build_first: bool = True,
    startup_timeout: float = 20.0,
    keep_log: bool = False,
) -> Harness:
    """Start the simavr harness; rtf = real-time factor (0 = as fast as possible).
    extra_args go to pantilt_sim (e.g. ["--jam-pan", "1.0"], ["--noise-mv", "2"])."""
    info = build() if build_first else {}
    sim = info.get("sim", str(FIRMWARE_DIR / "build" / "pantilt_sim"))
    elf = elf or info.get("elf", str(FIRMWARE_DIR / "build" / "ab" / "arduino_pantilt.ino.elf"))
    if not Path(sim).exists() or not Path(elf).exists():
        raise HarnessError(f"missing {sim} or {elf}; run {FIRMWARE_DIR / 'build.sh'}")
    fd, log_path = tempfile.mkstemp(prefix="pantilt_sim_", suffix=".log")
    cmd = [sim, "--elf", str(elf), "--rtf", repr(float(rtf)), "--exit-on-stdin-eof", *extra_args]
    with os.fdopen(fd, "w") as log:
        proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=log)
    # first stdout line: "PTY /dev/pts/N"
    deadline = time.monotonic() + startup_timeout
    line = b""
    assert proc.stdout is not None
    while not line.endswith(b"\n"):
        left = deadline - time.monotonic()
        if left <= 0 or proc.poll() is not None:
            break
        r, _, _ = select.select([proc.stdout], [], [], left)
        if r:
            ch = os.read(proc.stdout.fileno(), 1)
            if not ch:
                break
            line += ch
    text = line.decode(errors="replace").strip()
    if not text.startswith("PTY "):
        proc.kill()
        proc.wait()
        log_text = Path(log_path).read_text(errors="replace")
        Path(log_path).unlink(missing_ok=True)
        raise HarnessError(f"harness did not report a pty (got {text!r}); log:\n{log_text}")
    h = Harness(proc, text[4:], log_path, info, keep_log)
    _live.add(h)
    return h


@atexit.register
def _stop_all() -> None:
    for h in list(_live):
        h.stop()
