"""Export episodes as a LeRobotDataset v3.0 (parquet + mp4 + meta), so other policies can train on them.

    <out>/meta/info.json                          schema, fps, path templates (codebase_version v3.0)
    <out>/meta/stats.json                         mean/std/min/max/count per numeric feature
    <out>/meta/tasks.parquet                      task_index, task
    <out>/meta/episodes/chunk-000/file-000.parquet  per episode: length, tasks, row range, video spans
    <out>/data/chunk-000/file-000.parquet         one row per frame, all episodes
    <out>/videos/observation.images.<cam>/chunk-000/file-000.mp4   all episodes back to back

Frames are resampled onto a fixed rate (``fps``) exactly as for training (learn/data.py): the
state is the task's joints (the exoskeleton's through the episode's calibration in the wild, the
robot's measured joints in teleop), the action is the target for the next frame. One data file
and one video per camera hold everything (the v3 limits of 100/200 MB per file are not split).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from .episode import Episode, EpisodeError, list_episodes

CODEBASE_VERSION = "v3.0"
DATA_PATH = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
VIDEO_PATH = "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4"


class ExportError(ValueError):
    """The export cannot be written; one line saying why."""


def _stats(x: np.ndarray) -> dict[str, list[float]]:
    x = np.asarray(x, np.float64).reshape(len(x), -1)
    return {
        "mean": x.mean(0).tolist(),
        "std": x.std(0).tolist(),
        "min": x.min(0).tolist(),
        "max": x.max(0).tolist(),
        "count": [len(x)],
    }


class _Video:
    def __init__(self, path: Path, fps: float, width: int, height: int, codec: str) -> None:
        import av

        path.parent.mkdir(parents=True, exist_ok=True)
        self.w, self.h = width + width % 2, height + height % 2  # yuv420p needs even sizes
        self.out = av.open(str(path), "w")
        from fractions import Fraction

        self.stream = self.out.add_stream(codec, rate=Fraction(fps).limit_denominator(1000))
        self.stream.width, self.stream.height = self.w, self.h
        self.stream.pix_fmt = "yuv420p"
        if codec == "libx264":
            # every frame a keyframe-friendly GOP and near-lossless quality: frames are seeked by time
            self.stream.options = {"crf": "18", "g": "2"}
        self.n = 0

    def add(self, rgb: np.ndarray) -> None:
        import av

        if rgb.shape[:2] != (self.h, self.w):
            pad = np.zeros((self.h, self.w, 3), np.uint8)
            pad[: rgb.shape[0], : rgb.shape[1]] = rgb
            rgb = pad
        fr = av.VideoFrame.from_ndarray(np.ascontiguousarray(rgb), format="rgb24")
        fr.pts = self.n
        for pkt in self.stream.encode(fr):
            self.out.mux(pkt)
        self.n += 1

    def close(self) -> None:
        for pkt in self.stream.encode():
            self.out.mux(pkt)
        self.out.close()


def export_lerobot(
    paths: list[str | Path],
    out: str | Path,
    task: str = "all",
    fps: float = 10.0,
    robot_type: str | None = None,
    codec: str = "libx264",
    overwrite: bool = False,
) -> dict[str, Any]:
    import pyarrow as pa
    import pyarrow.parquet as pq

    from .learn.data import episode_arrays
    from .learn.tasks import get_task

    out = Path(out)
    if out.exists() and any(out.iterdir()) and not overwrite:
        raise ExportError(f"{out} exists and is not empty: pick a new --out or pass --overwrite")
    try:
        tk = get_task(task)
    except KeyError as exc:
        raise ExportError(str(exc.args[0])) from None
    eps = list_episodes(paths)
    if not eps:
        raise ExportError(f"no episodes under {', '.join(map(str, paths))}")
    rows: dict[str, list[Any]] = {
        k: []
        for k in (
            "observation.state",
            "action",
            "timestamp",
            "frame_index",
            "episode_index",
            "index",
            "task_index",
        )
    }
    ep_rows: list[dict[str, Any]] = []
    tasks: list[str] = []
    videos: dict[str, _Video] = {}
    cam_info: dict[str, dict[str, Any]] = {}
    cam_names: list[str] | None = None
    t_video = 0.0
    total = 0
    for ei, p in enumerate(eps):
        ep = Episode.load(p)
        names = list(ep.cameras)
        if cam_names is None:
            cam_names = names
        elif names != cam_names:
            raise ExportError(
                f"{p} has cameras {names}, earlier episodes {cam_names}: export them separately"
            )
        try:
            arr = episode_arrays(ep, tk, 1, fps, 0, names, load_images=False)
        except EpisodeError as exc:
            raise ExportError(str(exc)) from None
        n = len(arr)
        if n == 0:
            continue
        text = str(ep.meta.get("task") or tk.name)
        if text not in tasks:
            tasks.append(text)
        ti = tasks.index(text)
        rows["observation.state"] += list(arr.state)
        rows["action"] += list(arr.action[:, 0])
        rows["timestamp"] += list(np.arange(n, dtype=np.float32) / np.float32(fps))
        rows["frame_index"] += list(range(n))
        rows["episode_index"] += [ei] * n
        rows["index"] += list(range(total, total + n))
        rows["task_index"] += [ti] * n
        er: dict[str, Any] = {
            "episode_index": ei,
            "tasks": [text],
            "length": n,
            "data/chunk_index": 0,
            "data/file_index": 0,
            "dataset_from_index": total,
            "dataset_to_index": total + n,
            "meta/episodes/chunk_index": 0,
            "meta/episodes/file_index": 0,
            "source": str(p),
            "mode": ep.mode,
        }
        for c in names:
            cs = ep.cameras[c]
            key = f"observation.images.{c}"
            k = np.clip(np.searchsorted(cs.t_host, arr.t + 1e-6, side="right") - 1, 0, len(cs) - 1)
            if key not in videos:
                f0 = cs.frame(int(k[0]))
                videos[key] = _Video(
                    out / VIDEO_PATH.format(video_key=key, chunk_index=0, file_index=0),
                    fps,
                    f0.shape[1],
                    f0.shape[0],
                    codec,
                )
                cam_info[key] = {"height": f0.shape[0], "width": f0.shape[1]}
            for fr in cs.frames(k):
                videos[key].add(fr)
            er[f"videos/{key}/chunk_index"] = 0
            er[f"videos/{key}/file_index"] = 0
            er[f"videos/{key}/from_timestamp"] = t_video
            er[f"videos/{key}/to_timestamp"] = t_video + n / fps
        t_video += n / fps
        ep_rows.append(er)
        total += n
    for v in videos.values():
        v.close()
    if total == 0:
        raise ExportError("no usable frames in the episodes (no camera frames with valid joints)")
    d = len(tk.state)
    f32 = pa.list_(pa.float32(), d)
    table = pa.table(
        {
            "observation.state": pa.array(
                [np.asarray(x, np.float32) for x in rows["observation.state"]], f32
            ),
            "action": pa.array(
                [np.asarray(x, np.float32) for x in rows["action"]], pa.list_(pa.float32(), len(tk.action))
            ),
            "timestamp": pa.array(rows["timestamp"], pa.float32()),
            "frame_index": pa.array(rows["frame_index"], pa.int64()),
            "episode_index": pa.array(rows["episode_index"], pa.int64()),
            "index": pa.array(rows["index"], pa.int64()),
            "task_index": pa.array(rows["task_index"], pa.int64()),
        }
    )
    dp = out / DATA_PATH.format(chunk_index=0, file_index=0)
    dp.parent.mkdir(parents=True, exist_ok=True)
    pq.write_table(table, dp)
    mp = out / "meta" / "episodes" / "chunk-000" / "file-000.parquet"
    mp.parent.mkdir(parents=True, exist_ok=True)
    pq.write_table(pa.Table.from_pylist(ep_rows), mp)
    pq.write_table(
        pa.table(
            {"task_index": pa.array(range(len(tasks)), pa.int64()), "task": pa.array(tasks, pa.string())}
        ),
        out / "meta" / "tasks.parquet",
    )
    features: dict[str, Any] = {
        "observation.state": {"dtype": "float32", "shape": [d], "names": list(tk.state)},
        "action": {"dtype": "float32", "shape": [len(tk.action)], "names": list(tk.action)},
    }
    for key in cam_info:
        v = videos[key]
        features[key] = {
            "dtype": "video",
            "shape": [v.h, v.w, 3],
            "names": ["height", "width", "channels"],
            "info": {
                "video.height": v.h,
                "video.width": v.w,
                "video.codec": "h264" if codec == "libx264" else codec,
                "video.pix_fmt": "yuv420p",
                "video.is_depth_map": False,
                "video.fps": fps,
                "video.channels": 3,
                "has_audio": False,
            },
        }
    for k, dt in (
        ("timestamp", "float32"),
        ("frame_index", "int64"),
        ("episode_index", "int64"),
        ("index", "int64"),
        ("task_index", "int64"),
    ):
        features[k] = {"dtype": dt, "shape": [1], "names": None}
    info = {
        "codebase_version": CODEBASE_VERSION,
        "robot_type": robot_type or Episode.load(eps[0]).meta.get("robot", {}).get("model"),
        "total_episodes": len(ep_rows),
        "total_frames": total,
        "total_tasks": len(tasks),
        "chunks_size": 1000,
        "data_files_size_in_mb": 100,
        "video_files_size_in_mb": 200,
        "fps": fps,
        "splits": {"train": f"0:{len(ep_rows)}"},
        "data_path": DATA_PATH,
        "video_path": VIDEO_PATH if videos else None,
        "features": features,
    }
    (out / "meta" / "info.json").write_text(json.dumps(info, indent=2) + "\n")
    stats = {
        "observation.state": _stats(np.stack(rows["observation.state"])),
        "action": _stats(np.stack(rows["action"])),
        "timestamp": _stats(np.asarray(rows["timestamp"])),
    }
    (out / "meta" / "stats.json").write_text(json.dumps(stats, indent=2) + "\n")
    return {
        "out": str(out),
        "episodes": len(ep_rows),
        "frames": total,
        "videos": list(videos),
        "tasks": tasks,
    }
