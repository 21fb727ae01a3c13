"""Robot backends for teleoperation: ``sim`` (a kinematic robot, no dependencies) and ``flexiv``
(Flexiv Rizon through the vendor's flexivrdk, imported only when that backend is used)."""

from __future__ import annotations

from typing import Protocol

import numpy as np


class BackendError(RuntimeError):
    """The robot refused, faulted or disconnected; the message says what to do."""


class Backend(Protocol):
    """What teleop needs from a robot. Joint vectors are the robot model's order (arms, then joints)."""

    name: str

    def connect(self) -> None: ...

    def read_q(self) -> np.ndarray: ...

    def send(self, q: np.ndarray, gripper_width: dict[str, float] | None = None) -> None: ...

    def fault(self) -> str | None:
        """A one-line reason while the robot cannot follow commands, else None."""
        ...

    def stop(self) -> None: ...

    def close(self) -> None: ...
