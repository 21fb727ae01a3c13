"""Byte transports for the host link (python-can style: one base class, one module per kind).

Transports know nothing of the protocol: they move bytes. ``framing`` tells the stream how to read them:
"cobs" for the host link's COBS frames, "can" for CAN samples reassembled into 40-byte records.
"""

from __future__ import annotations

from .base import Transport, TransportError

__all__ = ["Transport", "TransportError"]
