"""A virtual serial device: a pty pair behind a stable symlink, unplugged and plugged back like a USB serial device
(/dev/serial/by-id/... in front of /dev/ttyACM0). For the link's tests and the reconnection benchmark."""

from __future__ import annotations

import os
import time
from pathlib import Path


class PtyDevice:
    """The device end of a pty whose other end is reachable at link_path while plugged."""

    def __init__(self, link_path: str | Path):
        self.link_path = str(link_path)
        self.master: int | None = None
        self.plug()

    def plug(self) -> None:
        """A new pty appears behind link_path (atomically: a reader never sees the link missing or half-made)."""
        self.master, slave = os.openpty()
        name = os.ttyname(slave)
        os.close(slave)
        os.set_blocking(self.master, False)
        tmp = self.link_path + ".tmp"
        os.symlink(name, tmp)
        os.replace(tmp, self.link_path)

    def unplug(self) -> None:
        """The device vanishes: its pty closes and link_path is gone (a no-op when already unplugged)."""
        if self.master is not None:
            os.close(self.master)
            os.unlink(self.link_path)
            self.master = None

    def send(self, data: bytes) -> None:
        """Write to the host's side; dropped when the pty buffer is full (as a UART drops bytes)."""
        try:
            os.write(self.master, data)
        except BlockingIOError:
            pass

    def recv(self, n: int = 4096, timeout: float = 1.0) -> bytes:
        """What the host wrote, waiting up to timeout s for the first bytes."""
        deadline = time.monotonic() + timeout
        out = b""
        while time.monotonic() < deadline:
            try:
                out += os.read(self.master, n)
            except BlockingIOError:
                if out:
                    break
                time.sleep(0.01)
        return out
