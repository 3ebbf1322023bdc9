"""What each code-structure step gained: the committed generated `tau` of successive
commits, timed side by side (alternating runs) and counted with callgrind.

Run:  python benchmarks/steps.py [ROBOT ...]   (default: panda g1_upper)

For every step the generated C and header are read from that commit's golden files
(``git show <commit>:generated/<robot>/osc/...``), compiled with the same flags
(the default flags each commit's meta.json records, -O3 or -Os, with -std=c99) into the
same C-loop harness, and run on the same 64 states: ns/call
(best and median of 6 alternating rounds of 5 repeats) and x86 instructions per call
(callgrind, difference of two loop lengths). Run from a git checkout.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from pathlib import Path

import symosc
from symosc.benchmarking.states import bench_states, flat_column_major
from symosc.codegen.build import find_compiler
from symosc.benchmarking.timing import harness_source, run_timed

ROOT = Path(__file__).resolve().parents[1]
STEPS = [
    ("CasADi's C (spine)", "5170fcc"),
    ("bodies re-emitted from the SX instructions (inputs in place, fmax inlined)", "8530528"),
    ("composite inertia from its 6 distinct entries", "786e1fa"),
    ("functions > 6000 instructions split into 300-instruction parts", "bae6f02"),
    ("one sin/cos kernel (fdlibm polynomials) shared with the batch kernels", "f504e34"),
    ("150-instruction parts; -Os for C files above 1.2 MB", "474c809"),
    ("exact axis rotations, one reciprocal per pivot, centre-of-mass Newton-Euler", "dc2c0e6"),
    ("mirrored subtrees in lock-step as 2-lane vector code, in 300-unit parts", "6eab919"),
]


def _git(commit: str, path: str) -> str:
    return subprocess.run(["git", "-C", str(ROOT), "show", f"{commit}:{path}"], capture_output=True, text=True,
                          check=True).stdout


def _instructions(binary: Path, states: Path, work: Path) -> float:
    counts = []
    for iterations in (1000, 2000):
        out = work / f"cg.{iterations}"
        subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", str(binary), str(states),
                        str(work / "o.bin"), "1", str(iterations)], capture_output=True, check=True)
        summary = next(line for line in out.read_text().splitlines() if line.startswith("summary:"))
        counts.append(int(summary.split()[1]))
    return (counts[1] - counts[0]) / 1000


def main(robots: list[str]) -> None:
    print("| robot | step | SX instr | x86 instr/call | ns/call best | median |")
    print("|---|---|---:|---:|---:|---:|")
    for name in robots:
        robot = symosc.load_robot(name)
        prefix = f"{name}_osc"
        with tempfile.TemporaryDirectory(prefix="symosc-steps-") as tmp:
            work = Path(tmp)
            binaries, rows = [], []
            for label, commit in STEPS:
                meta = json.loads(_git(commit, f"generated/{name}/osc/meta.json"))
                entry = next(f for f in meta["functions"] if f["role"] == "tau")
                folder = work / commit
                folder.mkdir()
                for suffix in (".c", ".h"):
                    (folder / f"{prefix}{suffix}").write_text(_git(commit, f"generated/{name}/osc/{prefix}{suffix}"))
                (folder / "h.c").write_text(harness_source(entry, prefix))
                states = folder / "states.bin"
                flat_column_major(bench_states(robot, entry, 64), entry["inputs"]).tofile(states)
                binary = folder / "h"
                level = meta.get("build", {}).get("flags", ["-O3"])[0]
                subprocess.run([find_compiler(), level, "-std=c99", "-I", str(folder), "-o", str(binary), str(folder / "h.c"),
                                str(folder / f"{prefix}.c"), "-lm"], check=True)
                binaries.append((binary, states))
                rows.append([label, entry["instructions"], _instructions(binary, states, folder)])
            times = [[] for _ in binaries]
            for _ in range(6):
                for k, (binary, states) in enumerate(binaries):
                    times[k].append(run_timed([str(binary), str(states), str(binary.parent / "o.bin"), "5", "20000"])[0])
            for (label, sx, x86), measured in zip(rows, times):
                measured.sort()
                print(f"| {name} | {label} | {sx} | {x86:.0f} | {measured[0]:.0f} | {measured[3]:.0f} |", flush=True)


if __name__ == "__main__":
    main(sys.argv[1:] or ["panda", "g1_upper"])
