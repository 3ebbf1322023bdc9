"""Scaling of the generated code over DOF: SX instructions, generation and compile time,
C size, peak memory, ns per call (C loop), and fitted growth exponents.

Run:  python benchmarks/bench_generated.py [ROBOT ...] [--json FILE]
      (default: arm1 pantilt exo4 ur5 panda pa10 g1_upper talos)

Each robot is generated into a temporary folder and compiled with an empty library cache
(a real compile, default flags of symosc.codegen.build.default_flags, compiler $CC or
cc); the generated tau and opspace are timed from a C loop on 64 fixed random states
(median of 15 repeats). ``talos`` is symosc.benchmarking.states.talos_robot (32 DOF). The exponents
are least-squares slopes of log(value) against log(nv) over the robots run.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import tempfile
import time
from pathlib import Path

import numpy as np

from symosc.benchmarking.states import bench_states, resolve_robot
from symosc.codegen.build import compile_library, default_flags, find_compiler
from symosc.codegen.render import render, write_folder
from symosc.benchmarking.timing import time_c_loop
from symosc.controllers import build_controller

DEFAULT = ["arm1", "pantilt", "exo4", "ur5", "panda", "pa10", "g1_upper", "talos"]


def measure(name: str) -> dict:
    robot = resolve_robot(name)
    start = time.perf_counter()
    spec = build_controller(robot, "osc")
    files = render(spec)
    generation = time.perf_counter() - start
    with tempfile.TemporaryDirectory(prefix="symosc-scaling-") as out:
        os.environ["SYMOSC_CACHE"] = str(Path(out, "cache"))  # force a real compile
        folder = write_folder(files, Path(out) / robot.name / "osc", build=False)
        meta = json.loads(files["meta.json"])
        c_file = folder / f"{spec.prefix}.c"
        start = time.perf_counter()
        compile_library(c_file, folder / meta["library"], meta["spec_sha256"])
        compile_seconds = time.perf_counter() - start
        row = {"robot": robot.name, "nv": robot.nv, "generation_s": generation, "compile_s": compile_seconds,
               "c_kB": c_file.stat().st_size / 1024, "flags": " ".join(default_flags(c_file.stat().st_size))}
        for entry in meta["functions"]:
            values = bench_states(robot, entry, 64)
            timing = time_c_loop(folder, meta, entry, values, 15)
            row[f"{entry['role']}_instructions"] = entry["instructions"]
            row[f"{entry['role']}_ns"] = timing["median_ns"]
    row["peak_rss_MiB"] = max(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss,
                              resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss) / 1024
    return row


def exponent(rows: list[dict], key: str) -> float:
    x = np.log([r["nv"] for r in rows])
    y = np.log([r[key] for r in rows])
    return float(np.polyfit(x, y, 1)[0])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("robots", nargs="*", default=DEFAULT)
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    print(f"compiler {find_compiler()}")
    header = (f"{'robot':<9} {'nv':>3} {'tau instr':>9} {'ops instr':>9} {'gen s':>6} {'cc s':>6} {'C kB':>6} "
              f"{'RSS MiB':>7} {'tau ns':>8} {'ops ns':>8}  flags")
    print(header)
    rows = []
    for name in args.robots:
        row = measure(name)
        rows.append(row)
        print(f"{row['robot']:<9} {row['nv']:>3} {row['tau_instructions']:>9} {row['opspace_instructions']:>9} "
              f"{row['generation_s']:>6.2f} {row['compile_s']:>6.2f} {row['c_kB']:>6.0f} {row['peak_rss_MiB']:>7.0f} "
              f"{row['tau_ns']:>8.1f} {row['opspace_ns']:>8.1f}  {row['flags']}", flush=True)
    fit = [r for r in rows if r["nv"] >= 2]
    exponents = {key: exponent(fit, key) for key in ("tau_instructions", "opspace_instructions", "tau_ns",
                                                    "opspace_ns", "generation_s", "compile_s", "c_kB")}
    print("growth exponents (log-log slope vs nv, robots with nv >= 2): "
          + ", ".join(f"{k} {v:.2f}" for k, v in exponents.items()))
    if args.json:
        args.json.write_text(json.dumps({"rows": rows, "exponents": exponents}, indent=2) + "\n")


if __name__ == "__main__":
    main()
