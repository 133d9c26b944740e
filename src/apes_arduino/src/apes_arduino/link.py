"""A serial link that survives the faults of a real cable: the port vanishing (Arduino reset, unplugged cable,
a restarted simulator), a renamed device behind a stable path, and read/write errors.

The link never raises to its user: reads return b"" while it is down, writes report False, and it reopens the
port by its path on its own, at most every `retry_s` seconds.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

import serial

from apes_arduino.node_params import BridgeParams


class SerialLink:
    def __init__(
        self,
        port: str,
        baud: int = BridgeParams.baud,
        retry_s: float = BridgeParams.retry_s,
        read_timeout_s: float = 0.02,
        opener: Callable[..., serial.Serial] | None = None,
        clock: Callable[[], float] = time.monotonic,
    ):
        self.port = port
        self.baud = baud
        self.retry_s = retry_s
        self.read_timeout_s = read_timeout_s
        self._opener = opener or serial.Serial
        self._clock = clock
        self._serial: serial.Serial | None = None
        self._next_try = 0.0
        self.connects = 0  # successful opens (reconnects = connects - 1)
        self.last_error = ""
        self.down_since: float | None = clock()
        # One reader thread and one writer thread may share the link; opening and closing are serialised.
        self._lock = threading.RLock()

    @property
    def is_open(self) -> bool:
        return self._serial is not None

    def ensure_open(self) -> bool:
        """Open the port if it is closed and the retry interval has passed; True when open."""
        with self._lock:
            return self._ensure_open_locked()

    def _ensure_open_locked(self) -> bool:
        if self._serial is not None:
            return True
        now = self._clock()
        if now < self._next_try:
            return False
        self._next_try = now + self.retry_s
        try:
            # exclusive: a second bridge on the same Arduino would interleave commands.
            self._serial = self._opener(
                self.port, self.baud, timeout=self.read_timeout_s, write_timeout=0.1, exclusive=True
            )
        except (OSError, serial.SerialException, ValueError) as err:
            self._note(err)
            return False
        self.connects += 1
        self.down_since = None
        self.last_error = ""
        return True

    def read(self, max_bytes: int = 4096) -> bytes:
        """Bytes available now (waits at most read_timeout_s); b"" when none or when the link is down."""
        if not self.ensure_open():
            time.sleep(min(self.read_timeout_s, self.retry_s))
            return b""
        port = self._serial
        try:
            data = port.read(max(1, min(max_bytes, port.in_waiting or 1)))
        except (OSError, serial.SerialException, TypeError, AttributeError) as err:
            # pyserial reports a vanished pty/USB device as 'device reports readiness to read but returned no
            # data' or an OSError (EIO): either way the port is gone until it can be reopened.
            self.close(err)
            return b""
        return data

    def write(self, data: bytes) -> bool:
        if not self.ensure_open():
            return False
        port = self._serial
        try:
            port.write(data)
            return True
        except (OSError, serial.SerialException, AttributeError) as err:
            self.close(err)
            return False

    def close(self, reason: Exception | str | None = None) -> None:
        with self._lock:
            self._close_locked(reason)

    def _close_locked(self, reason: Exception | str | None) -> None:
        if self._serial is not None:
            try:
                self._serial.close()
            except (OSError, serial.SerialException):
                pass
            self._serial = None
            self.down_since = self._clock()
        if reason is not None:
            self._note(reason)

    def _note(self, err: Exception | str) -> None:
        self.last_error = str(err).splitlines()[0] if str(err) else type(err).__name__
