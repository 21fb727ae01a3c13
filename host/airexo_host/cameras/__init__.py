"""Camera plug-ins for recording and deployment: ``synthetic`` (tests, demo), ``opencv`` (any V4L2/UVC
device through OpenCV), ``realsense`` (Intel RealSense through pyrealsense2, when installed).

A spec names one camera: ``KIND[:ARG][,key=value...]``, e.g. ``synthetic``, ``opencv:0,width=640``,
``realsense:123456789012,fps=15``. Every camera stamps each frame with ``time.monotonic()`` at
capture, the same clock the encoder samples are mapped onto.
"""

from __future__ import annotations

from .base import Camera, CameraError, CameraThread, Frame

__all__ = ["Camera", "CameraError", "CameraThread", "Frame", "open_camera", "parse_spec"]


def parse_spec(spec: str) -> tuple[str, str, dict[str, str]]:
    """``KIND[:ARG][,k=v...]`` -> (kind, arg, options)."""
    head, *opts = [p.strip() for p in spec.split(",")]
    kind, _, arg = head.partition(":")
    options: dict[str, str] = {}
    for o in opts:
        k, sep, v = o.partition("=")
        if not sep or not k:
            raise CameraError(f"camera spec {spec!r}: option {o!r} is not key=value")
        options[k] = v
    return kind, arg, options


def open_camera(spec: str, name: str | None = None) -> Camera:
    """A camera from a spec (not opened yet). Unknown kinds and bad options raise CameraError."""
    kind, arg, opt = parse_spec(spec)

    def num(key: str, default: float, typ: type = int) -> float:
        if key not in opt:
            return default
        try:
            return typ(opt.pop(key))
        except ValueError:
            raise CameraError(f"camera spec {spec!r}: {key} must be a number") from None

    width = int(num("width", 0))
    height = int(num("height", 0))
    fps = float(num("fps", 0, float))
    cam_name = opt.pop("name", None) or name
    cam: Camera
    if kind == "synthetic":
        from .synthetic import SyntheticCamera

        cam = SyntheticCamera(
            name=cam_name or "synthetic", width=width or 64, height=height or 64, fps=fps or 10.0
        )
    elif kind == "opencv":
        from .opencv import OpenCVCamera

        cam = OpenCVCamera(arg or "0", name=cam_name, width=width, height=height, fps=fps)
    elif kind == "realsense":
        from .realsense import RealSenseCamera

        cam = RealSenseCamera(
            arg or None, name=cam_name, width=width or 640, height=height or 480, fps=fps or 30.0
        )
    else:
        raise CameraError(
            f"unknown camera kind {kind!r} in {spec!r}: use synthetic, opencv:INDEX or realsense"
        )
    if opt:
        raise CameraError(f"camera spec {spec!r}: unknown option(s) {', '.join(opt)}")
    return cam
