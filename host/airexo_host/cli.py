"""`airexo-host` command line: one sub-command per module, imported only when used.

Each command module provides ``add_arguments(parser)`` and ``run(args) -> int``; optional
dependencies are imported inside those, so `airexo-host stream` works without the CAD or
learning extras.
"""

from __future__ import annotations

import argparse
import importlib
import sys

# name -> (module, one-line help). Add a line here for a new command.
COMMANDS: dict[str, tuple[str, str]] = {
    "stream": ("airexo_host.stream_cmd", "stream encoder samples from the exoskeleton (default: the sim)"),
    "cad": ("airexo_host.cad_cmd", "generate the exoskeleton CAD (STEP, STL, URDF, BOM) for a robot"),
    "robot": ("airexo_host.robot_cmd", "robot models: joint limits, flange poses, collision checks"),
    "record": ("airexo_host.record_cmd", "record demonstrations (in the wild or teleoperated) into episodes"),
    "export": ("airexo_host.export_cmd", "export episodes as a LeRobotDataset v3.0 (parquet + mp4)"),
    "train": ("airexo_host.train_cmd", "train a policy (ACT pretrain/finetune, VINN) on episodes"),
    "run-policy": ("airexo_host.run_policy_cmd", "run a trained policy on the robot (sim or Flexiv)"),
    "calibrate": ("airexo_host.calibrate_cmd", "calibrate the exoskeleton against a robot pose (Eq. 1)"),
    "teleop": ("airexo_host.teleop_cmd", "teleoperate a robot (sim or Flexiv) with safety checks"),
}


class CliError(Exception):
    """A user-facing error: printed as one line, exit code 2."""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="airexo-host", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, (module, help_text) in COMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        p.set_defaults(_module=module)
        importlib.import_module(module).add_arguments(p)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(importlib.import_module(args._module).run(args) or 0)
    except CliError as exc:
        print(f"airexo-host {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    # `python -m airexo_host.cli` runs this file as a second module; the commands raise the
    # CliError of airexo_host.cli, so call that module's main.
    from airexo_host.cli import main as _main

    sys.exit(_main())
