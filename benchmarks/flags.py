"""The generated torque under other compilers and optimisation flags.

Run:  python benchmarks/flags.py [ROBOT] [--rounds N]   (default g1_upper, 6 rounds)

Generates the robot's ``osc`` controller once and times its ``tau`` from the C loop of
``symosc.benchmarking.timing`` on the same 64 states, compiled with each (compiler, flags)
variant below; the variants run in interleaved rounds and each row reports the lowest
and the median round median (this machine is shared: single timings vary by up to 50 %).
A variant whose compiler is not installed is skipped. Default flags are the library's
(``symosc.codegen.build.default_flags``). With ``objdump`` on the path, each row also counts
the machine instructions of the compiled ``tau`` and how many of them address the stack
(register spills and reloads), to tell code size from arithmetic: where the AVX encoding
(three-operand, no register copies, the same bits) removes many instructions without
changing the time, the function is bound by its floating-point operations, not by their
encoding (docs/benchmarks.md, "Where the time goes").
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from symosc.benchmarking.states import bench_states, resolve_robot
from symosc.codegen.build import BUILD_FLAGS, compile_object, default_flags, object_flags
from symosc.codegen.render import render, write_folder
from symosc.benchmarking.timing import time_c_loop
from symosc.controllers import build_controller

VARIANTS = [
    ("gcc", "library default", None),
    ("gcc", "-O2", ("-O2",)),
    ("gcc", "-O3", ("-O3",)),
    ("gcc", "-O3 -mavx2 (AVX encoding, no FMA)", ("-O3", "-mavx2", "-ffp-contract=off")),
    ("gcc", "-O3 -march=native -ffp-contract=fast (FMA)", ("-O3", "-march=native", "-ffp-contract=fast")),
    ("gcc", "-Os -march=x86-64-v3 (AVX2 encoding, no FMA)", ("-Os", "-march=x86-64-v3", "-ffp-contract=off")),
    ("gcc", "-Os -march=x86-64-v3 -ffp-contract=fast (FMA)", ("-Os", "-march=x86-64-v3", "-ffp-contract=fast")),
    ("clang", "library default", None),
    ("clang", "-O2", ("-O2",)),
]


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("robot", nargs="?", default="g1_upper")
    parser.add_argument("--rounds", type=int, default=6)
    options = parser.parse_args()
    robot = resolve_robot(options.robot)
    spec = build_controller(robot, "osc")
    with tempfile.TemporaryDirectory(prefix="symosc-flags-") as tmp:
        files = render(spec)
        folder = write_folder(files, Path(tmp) / spec.prefix, build=False)
        meta = json.loads(files["meta.json"])
        entry = meta["functions"][0]
        states = bench_states(robot, entry)
        size = (folder / f"{spec.prefix}.c").stat().st_size
        runs, reference = {}, None
        for compiler, label, level in VARIANTS:
            if shutil.which(compiler) is None:
                continue
            os.environ["CC"] = compiler
            flags = default_flags(size, environment=False) if level is None else (*level, *BUILD_FLAGS[1:])
            keep = Path(tmp) / f"keep{len(runs)}"
            keep.mkdir()
            result = time_c_loop(folder, meta, entry, states, repeats=9, flags=flags, keep=keep)
            code = machine_code(compile_object(folder / f"{spec.prefix}.c", meta["spec_sha256"], object_flags(flags)),
                                entry["name"])
            tau = result["outputs"]["tau"]
            reference = tau if reference is None else reference
            difference = float(np.max(np.abs(tau - reference)) / np.max(np.abs(reference)))
            runs[(compiler, label)] = (result["rerun"], [result["median_ns"]], difference, flags, code)
        for _ in range(options.rounds - 1):
            for rerun, times, *_ in runs.values():
                times.append(rerun()[0])
    print(f"| compiler | flags | {options.robot} tau ns (lowest) | median | max rel. difference to gcc default "
          "| x86 instructions | stack operands |")
    print("|---|---|---:|---:|---:|---:|---:|")
    for (compiler, label), (_, times, difference, flags, (count, stack)) in runs.items():
        shown = label if label != "library default" else "library default " + " ".join(flags[:1])
        print(f"| {compiler} | {shown} | {min(times):.0f} | {np.median(times):.0f} | {difference:.1e} "
              f"| {count} | {stack} |")


def machine_code(object_file: Path, function: str) -> tuple[str, str]:
    """(instructions, of them with a stack operand) of ``function`` in ``object_file`` and of
    the file's functions it calls, jumps to or passes (the generated body and its parts, where
    they are not inlined; the non-finite guard), by objdump; ("–", "–") without objdump."""
    if shutil.which("objdump") is None:
        return "–", "–"
    text = subprocess.run(["objdump", "-d", "--no-show-raw-insn", str(object_file)], capture_output=True,
                          text=True, check=True).stdout
    bodies, name = {}, None
    for line in text.splitlines():
        if line.endswith(">:"):
            name = line[line.index("<") + 1:-2]
            bodies[name] = []
        elif name is not None and "\t" in line:
            bodies[name].append(line)
    lines, pending, seen = [], [function], set()
    while pending:
        name = pending.pop()
        if name in seen or name not in bodies:
            continue
        seen.add(name)
        lines += bodies[name]
        pending += [line[line.rindex("<") + 1:-1] for line in bodies[name] if line.endswith(">")]  # calls, jumps, pointers
    return str(len(lines)), str(sum("(%rsp)" in line or "(%rbp)" in line for line in lines))

if __name__ == "__main__":
    main()
