"""Runs the fuzz targets one after another (make fuzz, make fuzz-short) and reports per target.

    run_fuzz.py --runs N [--json bench/fuzz.json]   long runs: exactly N executions per target
    run_fuzz.py --seconds S                         short runs: S seconds per target

Each target first replays its seeds and tests/fuzz/regressions/<target>/, then mutates, keeping
its corpus in build/fuzz/corpus/<target>/. Crash inputs land in build/fuzz/artifacts/<target>/.
Exit status 1 if any target crashed (or, with --runs, fell short of N executions).
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
FUZZ = ROOT / "tests" / "fuzz"
# Inputs much longer than a few frames add run time, not paths: the targets cap their stream at 4 KiB.
TARGETS: dict[str, dict[str, object]] = {
    "modbus": {"cmd": ["{build}/fuzz/fuzz_modbus"], "max_len": 80},
    "host_cmd": {"cmd": ["{build}/fuzz/fuzz_host_cmd"], "max_len": 512},
    "frame_decoder": {"cmd": [sys.executable, str(FUZZ / "fuzz_frame_decoder.py")], "max_len": 1024},
}
ARTIFACT = re.compile(r"^(crash|leak|timeout|oom|slow-unit)-")


def stat(out: str, name: str) -> float | None:
    m = re.findall(rf"stat::{name}:\s+(\d+)", out)
    return float(m[-1]) if m else None


def run_target(name: str, build: Path, limit: list[str]) -> dict[str, float | int]:
    spec = TARGETS[name]
    corpus = build / "fuzz" / "corpus" / name
    artifacts = build / "fuzz" / "artifacts" / name
    seeds = build / "fuzz" / "seeds" / name
    regressions = FUZZ / "regressions" / name
    shutil.rmtree(artifacts, ignore_errors=True)
    for d in (corpus, artifacts):
        d.mkdir(parents=True, exist_ok=True)
    cmd = [str(c).format(build=build) for c in spec["cmd"]]  # type: ignore[attr-defined]
    cmd += [
        *limit,
        f"-max_len={spec['max_len']}",
        "-timeout=10",
        "-print_final_stats=1",
        f"-artifact_prefix={artifacts}/",
        str(corpus),
        str(seeds),
        str(regressions),
    ]
    t0 = time.monotonic()
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, errors="replace")
    seconds = time.monotonic() - t0
    out = proc.stdout + proc.stderr
    execs = int(stat(out, "number_of_executed_units") or 0)
    crashes = sum(1 for p in artifacts.iterdir() if ARTIFACT.match(p.name))
    if proc.returncode != 0 and crashes == 0:
        crashes = 1  # died without leaving an input (e.g. the harness itself failed)
    if crashes:
        sys.stdout.write(out[-6000:])
    return {
        "executions": execs,
        "seconds": round(seconds, 1),
        "exec_per_s": round(execs / seconds) if seconds > 0 else 0,
        "crashes": crashes,
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    g = ap.add_mutually_exclusive_group(required=True)
    g.add_argument("--runs", type=int, help="executions per target (long run)")
    g.add_argument("--seconds", type=int, help="seconds per target (short run)")
    ap.add_argument(
        "--max-seconds", type=int, default=1800, help="with --runs: stop a target after this (SHORT)"
    )
    ap.add_argument("--json", type=Path, help="write {target: {executions, seconds, exec_per_s, crashes}}")
    ap.add_argument("--build", type=Path, default=ROOT / "build")
    ap.add_argument("targets", nargs="*", help=f"some of {', '.join(TARGETS)} (default: all)")
    args = ap.parse_args()
    unknown = set(args.targets) - set(TARGETS)
    if unknown:
        ap.error(f"unknown target(s): {', '.join(sorted(unknown))}")
    # A long run is bounded in time as well: a target slowed down (a regression) ends SHORT, not never.
    if args.runs:
        limit = [f"-runs={args.runs}", f"-max_total_time={args.max_seconds}"]
    else:
        limit = [f"-max_total_time={args.seconds}"]
    results: dict[str, dict[str, float | int]] = {}
    failed = False
    for name in args.targets or TARGETS:
        r = run_target(name, args.build.resolve(), limit)
        results[name] = r
        short = args.runs is not None and r["executions"] < args.runs
        failed = failed or bool(r["crashes"]) or short
        verdict = "CRASH" if r["crashes"] else ("SHORT" if short else "ok")
        print(
            f"fuzz {name:14s} {r['executions']:>9d} executions  {r['seconds']:7.1f} s  "
            f"{r['exec_per_s']:>7d} exec/s  crashes {r['crashes']}  {verdict}",
            flush=True,
        )
    if args.json:
        args.json.write_text(json.dumps(results, indent=2) + "\n")
    crashed = [n for n, r in results.items() if r["crashes"]]
    short = [n for n, r in results.items() if args.runs is not None and r["executions"] < args.runs]
    if crashed:
        where = "inputs in build/fuzz/artifacts/<target>/"
        print(f"fuzz: FAILED: {', '.join(crashed)} crashed ({where})", file=sys.stderr)
    if short:
        print(
            f"fuzz: FAILED: {', '.join(short)} did not reach {args.runs} executions in {args.max_seconds} s "
            "(slower than it was? raise FUZZ_MAX_S to finish)",
            file=sys.stderr,
        )
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
