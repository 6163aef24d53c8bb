"""Run labrig's benchmarks and print one table.

    python benchmarks/run.py            # full figures (several minutes)
    python benchmarks/run.py --quick    # smaller sizes, same code paths
    python benchmarks/run.py --only trial,track
    python benchmarks/run.py --only capture     # Ximea capture, 4 x 2048x700 at 250 Hz (xiapi double)

Each benchmarks/bench_<name>.py exposes ``run(quick: bool) -> list[dict]`` with
keys benchmark, value, unit, baseline, note. Speed targets are compared with a
baseline measured in the same run (absolute times drift on shared machines).
"""
from __future__ import annotations

import argparse
import importlib.util
import json
import sys
import time
import traceback
from pathlib import Path

HERE = Path(__file__).resolve().parent
if str(HERE.parent) not in sys.path:          # benchmarks share the tests' simulated-store helpers
    sys.path.insert(0, str(HERE.parent))


def load(path: Path):
    spec = importlib.util.spec_from_file_location(path.stem, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--only", default="", help="comma-separated bench names (e.g. trial,track)")
    ap.add_argument("--json", type=Path, default=None, help="also write the rows as JSON here")
    args = ap.parse_args(argv)
    only = {s.strip() for s in args.only.split(",") if s.strip()}
    rows, failed = [], []
    for path in sorted(HERE.glob("bench_*.py")):
        name = path.stem[len("bench_"):]
        if only and name not in only:
            continue
        t0 = time.perf_counter()
        print(f"[{name}] running...", file=sys.stderr, flush=True)
        try:
            out = load(path).run(args.quick)
        except Exception:
            traceback.print_exc()
            failed.append(name)
            continue
        for r in out:
            rows.append({"group": name, **r})
        print(f"[{name}] done in {time.perf_counter() - t0:.1f} s", file=sys.stderr, flush=True)
    print_table(rows)
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))
    if failed:
        print(f"benchmarks that failed: {', '.join(failed)}", file=sys.stderr)
    return 1 if failed else 0


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:.4g}" if abs(v) < 1e5 else f"{v:,.0f}"
    return str(v)


def print_table(rows) -> None:
    cols = ["group", "benchmark", "value", "unit", "baseline", "note"]
    cells = [[_fmt(r.get(c, "")) for c in cols] for r in rows]
    widths = [max([len(c)] + [len(row[i]) for row in cells]) for i, c in enumerate(cols)]
    widths[-1] = min(widths[-1], 70)
    line = " | ".join(c.ljust(w) for c, w in zip(cols, widths))
    print(line)
    print("-+-".join("-" * w for w in widths))
    for row in cells:
        print(" | ".join(v[:w].ljust(w) for v, w in zip(row, widths)))


if __name__ == "__main__":
    sys.exit(main())
