"""`airexo-host cad`: generate the exoskeleton's printable parts, URDF and bill of materials for a robot."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from airexo_host.cli import CliError

# The CAD package lives in the repository's cad/ directory (next to host/), so an editable install finds it.
CAD_DIR = Path(__file__).resolve().parents[2] / "cad"
ROBOTS = ("rizon4", "panda", "ur5", "iiwa")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--robot", required=True, choices=ROBOTS, help="target robot whose kinematics to copy"
    )
    parser.add_argument("--scale", type=float, default=0.8, help="size relative to the robot (paper: 0.8)")
    parser.add_argument("--out", type=Path, default=None, help="output directory (default: build/cad/ROBOT)")
    parser.add_argument("--no-step", action="store_true", help="skip the STEP files (STL + URDF + BOM only)")
    parser.add_argument(
        "--guide",
        action="store_true",
        help="also re-render the assembly guide's pictures (cad/guide/*.png, rizon4 only)",
    )


def _import_cad():
    if not (CAD_DIR / "airexo_cad").is_dir():
        raise CliError(f"CAD sources not found at {CAD_DIR}; run from a checkout of the AirExo repository")
    if str(CAD_DIR) not in sys.path:
        sys.path.insert(0, str(CAD_DIR))
    try:
        import airexo_cad.generate as generate
    except ImportError as exc:
        raise CliError(
            f"missing CAD dependency ({exc.name}); install it with: pip install -e 'host[cad]'"
        ) from exc
    return generate


def run(args: argparse.Namespace) -> int:
    if not 0.3 <= args.scale <= 1.5:
        raise CliError(f"--scale {args.scale} is outside 0.3..1.5; the paper uses 0.8 (80 % of the robot)")
    generate = _import_cad()
    out = args.out or Path("build") / "cad" / args.robot
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise CliError(f"cannot create output directory {out}: {exc.strerror}") from exc
    manifest = generate.generate(args.robot, args.scale, out, step=not args.no_step)
    parts = manifest["parts"]
    too_big = [p["name"] for p in parts if not p["fits_bed"]]
    print(
        f"{args.robot} at scale {args.scale}: {len(parts)} printed part files, "
        f"{sum(p['copies'] for p in parts)} prints, {manifest['encoders']} encoders -> {out}"
    )
    print(
        f"filament {manifest['filament_kg']:.2f} kg PLA; BOM total ${manifest['bom_total_usd']:.2f} "
        f"(target <= $600) in {out / 'bom.csv'}"
    )
    for row in generate.shortfalls(out):
        print(f"limiter shortfall: {row}")
    if too_big:
        print(f"parts larger than the bed: {', '.join(too_big)}", file=sys.stderr)
        return 1
    if args.guide:
        import airexo_cad.guide as guide

        for path in guide.render_all(CAD_DIR / "guide"):
            print(f"rendered {path}")
    return 0
