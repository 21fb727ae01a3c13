"""The transport base class."""

from __future__ import annotations

from abc import ABC, abstractmethod
from types import TracebackType


class TransportError(Exception):
    """A transport that cannot be opened or has failed; the message is one line naming the port and a fix."""


class Transport(ABC):
    framing: str = "cobs"  # "cobs" (host link bytes) or "can" (40-byte reassembled CAN samples)
    writable: bool = True  # False: receive only (replay, CAN), so no commands or pings
    frame_aligned: bool = False  # True: the stream starts at a frame boundary (a replay from its start)

    def __init__(self, name: str) -> None:
        self.name = name
        self.eof = False  # set once read() will never return data again (end of a replay)

    @abstractmethod
    def open(self) -> None: ...

    @abstractmethod
    def close(self) -> None: ...

    @abstractmethod
    def read(self, timeout: float) -> bytes:
        """Whatever has arrived, waiting up to ``timeout`` s for the first byte; b"" if none."""

    def write(self, data: bytes) -> None:
        raise TransportError(f"{self.name} is receive-only: commands need the serial link")

    def wire_time_s(self, nbytes: int) -> float:
        """Time ``nbytes`` spent on the wire (subtracted from latency); 0 where there is no baud clock."""
        return 0.0

    def __enter__(self) -> Transport:
        self.open()
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()
