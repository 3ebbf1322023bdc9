"""`symosc bench` for several robots in one run, as a Markdown table for the README.

Run:  python benchmarks/bench_all.py [ROBOT ...] [--out DIR]
      (default: panda ur5 g1_upper talos; writes DIR/bench.json and DIR/bench.md,
      default DIR benchmarks/results)

Each robot is one call of :func:`symosc.benchmarking.bench.bench` (all contenders on the same 64
states, medians of 15 repeats; see ``symosc bench --help``).
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
from pathlib import Path

from symosc.benchmarking.bench import bench, format_table

HERE = Path(__file__).resolve().parent


def markdown(results: list[dict]) -> str:
    names = []
    for result in results:
        for row in result["rows"]:
            if row["name"] not in names:
                names.append(row["name"])
    head = "| contender | " + " | ".join(f"{r['robot']} ({r['nv']} DOF) ns · ×C++" for r in results) + " |"
    lines = [head, "|---|" + "---:|" * len(results)]
    for name in names:
        cells = []
        for result in results:
            row = next((r for r in result["rows"] if r["name"] == name), None)
            if row is None:
                cells.append("–")
            elif row["ratio_to_pinocchio_cpp"] is None:
                cells.append(f"{row['ns']:.0f}")
            else:
                cells.append(f"{row['ns']:.0f} · {row['ratio_to_pinocchio_cpp']:.3f}")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    checks = sorted({k for r in results for k in r["checks"]})
    for key in checks:
        lines.append(f"| check: {key} | " + " | ".join(
            f"{r['checks'][key]:.1e}" if key in r["checks"] else "–" for r in results) + " |")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("robots", nargs="*", default=["panda", "ur5", "g1_upper", "talos"])
    parser.add_argument("--out", type=Path, default=HERE / "results")
    args = parser.parse_args()
    results = []
    for name in args.robots:
        result = bench(name, progress=lambda m: print(f"  {m}", file=sys.stderr, flush=True))
        print(format_table(result), flush=True)
        results.append(result)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "bench.json").write_text(json.dumps({"machine": platform.processor() or platform.machine(),
                                                     "results": results}, indent=2) + "\n")
    (args.out / "bench.md").write_text(markdown(results))
    print(markdown(results))


if __name__ == "__main__":
    main()
