"""Runs the benchmarks: every bench/bench_*.py's run() -> dict, merged into bench/results.json.

    python bench/run.py            # all modules
    python bench/run.py host       # only bench_host.py (other modules' results are kept)

Each module's figures go under its name (e.g. "bench_host"); a module that fails is reported
and its previous results stay.
"""

from __future__ import annotations

import importlib.util
import json
import sys
import time
import traceback
from pathlib import Path

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results.json"


def modules(only: list[str]) -> list[Path]:
    found = sorted(HERE.glob("bench_*.py"))
    if not only:
        return found
    want = {n if n.startswith("bench_") else f"bench_{n}" for n in only}
    missing = want - {p.stem for p in found}
    if missing:
        raise SystemExit(f"bench/run.py: no such benchmark: {', '.join(sorted(missing))}")
    return [p for p in found if p.stem in want]


def load(path: Path):
    spec = importlib.util.spec_from_file_location(path.stem, path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def main(argv: list[str]) -> int:
    results: dict = json.loads(RESULTS.read_text()) if RESULTS.exists() else {}
    failed = []
    for path in modules(argv):
        print(f"running {path.stem} ...", file=sys.stderr, flush=True)
        t0 = time.monotonic()
        try:
            figures = load(path).run()
        except Exception as exc:  # one broken benchmark must not lose the others' figures
            traceback.print_exc()
            failed.append(f"{path.stem}: {exc}")
            continue
        figures = dict(figures)
        figures["_seconds"] = round(time.monotonic() - t0, 1)
        figures["_when"] = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
        results[path.stem] = figures
    RESULTS.write_text(json.dumps(results, indent=1, sort_keys=True) + "\n")
    width = max((len(k) for figs in results.values() for k in figs), default=10)
    for name, figs in sorted(results.items()):
        print(f"\n{name}")
        for k, v in figs.items():
            if not k.startswith("_"):
                print(f"  {k:<{width}}  {v}")
    for f in failed:
        print(f"FAILED {f}", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
