"""The Wu laws against their hand-written Pinocchio C++ baseline, one ``symosc bench`` each.

Run:  python benchmarks/bench_wu.py [LAW ...]   (default: osf hpdplus hpdplus_eff pdmt)

Equivalent to ``symosc bench g1_upper --controller LAW --config robots/g1_upper/hierarchy.toml
--no-python --no-batch`` per law (64 seeded states, Table I gains, seeded τ_ext; the C loops
and the C++ baseline timed in 3 interleaved rounds, each a median of 15 repeats, the lowest
round median kept). Writes ``benchmarks/results/bench_wu.json`` (every bench result) and
``bench_wu.md`` (one row per law: symosc tau ns, C++ ns, ratio, torque agreement).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from symosc.benchmarking.bench import bench, format_table
from symosc.robot import robots_dir

ROOT = Path(__file__).resolve().parents[1]
LAWS = ("osf", "hpdplus", "hpdplus_eff", "pdmt")
CONFIG = robots_dir() / "g1_upper" / "hierarchy.toml"


def summary_row(result: dict) -> str:
    """| law | symosc tau ns | C++ ns | ratio | instructions | torque agreement |"""
    tau = next(r for r in result["rows"] if r["name"] == "symosc tau (C loop)")
    cpp = next(r for r in result["rows"] if r["name"].startswith("Pinocchio C++"))
    error = result["checks"]["pinocchio_cpp_tau_max_rel_err"]
    return (f"| {result['controller']} | {tau['ns']:.0f} | {cpp['ns']:.0f} | {tau['ns'] / cpp['ns']:.3f} | "
            f"{tau['instructions']} | {error:.1e} |")


def main(laws: list[str]) -> None:
    results = []
    for law in laws:
        result = bench("g1_upper", law, config=CONFIG, python=False, batch=False, progress=print)
        print(format_table(result), flush=True)
        results.append(result)
        write(results)  # after every law: a long run keeps what it measured


def write(results: list[dict]) -> None:
    out = ROOT / "benchmarks" / "results"
    (out / "bench_wu.json").write_text(json.dumps(results, indent=2) + "\n")
    lines = ["# symosc bench g1_upper, the Wu laws (robots/g1_upper/hierarchy.toml)", "",
             "python benchmarks/bench_wu.py (per law: symosc bench g1_upper --controller LAW "
             "--config robots/g1_upper/hierarchy.toml --no-python --no-batch)", "",
             "| law | symosc tau (ns) | Pinocchio C++ (ns) | ratio | CasADi instructions | torque rel. err |",
             "|---|---|---|---|---|---|", *[summary_row(r) for r in results], "",
             *["```\n" + format_table(r) + "\n```" for r in results]]
    (out / "bench_wu.md").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main(sys.argv[1:] or list(LAWS))
