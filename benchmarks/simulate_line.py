"""Wall time of a Panda ``line`` closed-loop run (issue 3: < 3 s in total, including MuJoCo).

Run:  python benchmarks/simulate_line.py [ROBOT] [--repeats N]   (default: panda, 5)

Prints, for the 2.0 s motion alone (2000 control steps at 1 kHz) and for the built-in
``line`` scenario (2.0 s motion + 0.5 s settle = 2500 steps):
- ``simulate()`` end to end: robot loading, controller generation into the cache folder
  (C rendering; compilation is cached by spec hash), library loading, plant building,
  the loop, metrics;
- the loop alone (controller calls through ctypes, ``mj_step``, error recording);
and once, the generation of the controller into a fresh folder with a cold library
cache (``SYMOSC_CACHE`` pointed at an empty temporary folder). Medians and best of the
repeats. Timing is measured here, never asserted in tests.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import statistics
import subprocess
import sys
import tempfile
import time

from symosc.sim.run import simulate
from symosc.sim.scenario import load_scenario


def _time(call, repeats: int) -> tuple[list[float], list]:
    """Wall times of ``repeats`` calls of ``call`` and their results."""
    times, results = [], []
    for _ in range(repeats):
        start = time.perf_counter()
        results.append(call())
        times.append(time.perf_counter() - start)
    return times, results


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("robot", nargs="?", default="panda")
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()

    line = load_scenario("line")
    motion_only = dataclasses.replace(line, name="line_2s", duration=2.0)
    simulate(args.robot, "osc", line)  # warm the generated folder and library cache
    print(f"{args.robot} osc, physics step 1 ms, control 1 kHz, {args.repeats} repeats (median / best)")
    for scenario in (motion_only, line):
        totals, results = _time(lambda: simulate(args.robot, "osc", scenario), args.repeats)
        loops = [result.record.wall_time for result in results]
        steps = results[-1].metrics["steps"]
        print(f"  {scenario.name:<8} {steps} steps: simulate() {statistics.median(totals):.3f} / {min(totals):.3f} s, "
              f"loop {statistics.median(loops):.3f} / {min(loops):.3f} s "
              f"({1e6 * statistics.median(loops) / steps:.0f} µs per control step)")
    with tempfile.TemporaryDirectory() as cache:  # cold compile in a fresh process
        code = (f"import time; t = time.perf_counter(); import symosc; "
                f"symosc.generate({args.robot!r}, 'osc', out={cache!r}); print(time.perf_counter() - t)")
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                             env={**os.environ, "SYMOSC_CACHE": cache})
        print(f"  cold generation + compilation (not part of a cached run): {float(out.stdout):.2f} s")


if __name__ == "__main__":
    main()
