"""Replay of a raw host-link capture (from `stream --capture` or the sim's --capture)."""

from __future__ import annotations

import time

from .base import Transport, TransportError


class ReplayTransport(Transport):
    """Reads a capture file in chunks; ``bytes_per_s`` paces it like a live link (None: at full speed)."""

    writable = False

    def __init__(
        self, path: str, chunk: int = 65536, bytes_per_s: float | None = None, frame_aligned: bool = False
    ) -> None:
        super().__init__(path)
        self.path = path
        self.chunk = chunk
        self.bytes_per_s = bytes_per_s
        # A sim capture starts at the device's first byte; a live capture may start mid-frame.
        self.frame_aligned = frame_aligned
        self._f = None
        self._t0 = 0.0
        self._sent = 0

    def open(self) -> None:
        try:
            self._f = open(self.path, "rb")
        except FileNotFoundError:
            raise TransportError(f"replay file {self.path} does not exist") from None
        except OSError as exc:
            raise TransportError(f"replay file {self.path} cannot be read: {exc.strerror}") from None
        self._t0 = time.monotonic()
        self._sent = 0

    def close(self) -> None:
        if self._f is not None:
            self._f.close()
            self._f = None

    def read(self, timeout: float) -> bytes:
        if self._f is None:
            raise TransportError(f"replay file {self.path} is not open")
        n = self.chunk
        if self.bytes_per_s:
            due = (time.monotonic() - self._t0) * self.bytes_per_s - self._sent
            if due < 1:
                time.sleep(min(timeout, (1 - due) / self.bytes_per_s))
                due = (time.monotonic() - self._t0) * self.bytes_per_s - self._sent
            n = max(0, min(n, int(due)))
            if n == 0:
                return b""
        data = self._f.read(n)
        if not data:
            self.eof = True
        self._sent += len(data)
        return data
