"""`airexo-host export --format lerobot EPISODES... --out DIR`: episodes as a LeRobotDataset v3.0."""

from __future__ import annotations

import argparse
import json
import sys

from .cli import CliError


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("episodes", nargs="+", metavar="EPISODES", help="episode directories (or dirs of them)")
    p.add_argument("--format", choices=("lerobot",), default="lerobot", help="output format (lerobot v3.0)")
    p.add_argument("--out", required=True, help="dataset directory to create")
    p.add_argument("--task", default="all", help="joints to export: all (default) | gather_balls | shelf")
    p.add_argument("--fps", type=float, default=10.0, help="frame rate of the dataset (default 10)")
    p.add_argument("--robot-type", help="robot_type in info.json (default: the episodes' arm model)")
    p.add_argument("--overwrite", action="store_true", help="write into a non-empty --out")


def run(args: argparse.Namespace) -> int:
    from .episode import EpisodeError
    from .export import ExportError, export_lerobot

    if args.fps <= 0:
        raise CliError(f"--fps {args.fps:g} must be > 0")
    try:
        import av  # noqa: F401
        import pyarrow  # noqa: F401
    except ImportError as exc:
        raise CliError(f"export needs {exc.name}: pip install 'airexo-host[learn]'") from None
    try:
        res = export_lerobot(
            args.episodes, args.out, args.task, args.fps, args.robot_type, overwrite=args.overwrite
        )
    except (ExportError, EpisodeError) as exc:
        raise CliError(str(exc)) from None
    print(f"export: {res['episodes']} episodes, {res['frames']} frames -> {res['out']}", file=sys.stderr)
    print(json.dumps(res))
    return 0
