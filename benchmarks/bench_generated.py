"""Expression size, generation time, compile time and ns per call of generated functions.

Run:  python benchmarks/bench_generated.py [ROBOT ...]   (default: panda g1_upper)

Each function is called from a C loop (harness compiled with the library's flags, the
generated C in the same translation unit), on 64 fixed pseudo-random states; the table
shows the median of 15 repeats and the best repeat.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import jinja2

import symosc
from symosc.codegen.build import BUILD_FLAGS, find_compiler
from symosc.codegen.render import render, write_folder
from symosc.controllers import build_controller

HERE = Path(__file__).resolve().parent


def time_function(folder: Path, meta: dict, function: dict, iterations: int) -> tuple[float, float]:
    prefix = Path(meta["library"]).stem.removeprefix("lib")
    sizes_in = [max(1, p["shape"][0] * p["shape"][1]) for p in function["inputs"]]
    sizes_out = [max(1, p["shape"][0] * p["shape"][1]) for p in function["outputs"]]
    template = jinja2.Template((HERE / "c_loop.c.j2").read_text())
    source = template.render(function=function["name"], header=f"{prefix}.h", states=64,
                             n_in=len(sizes_in), max_in=max(sizes_in), n_out=len(sizes_out),
                             max_out=max(sizes_out), repeats=15, iterations=iterations)
    with tempfile.TemporaryDirectory() as work:
        harness = Path(work, "harness.c")
        harness.write_text(source)
        binary = Path(work, "harness")
        flags = [f for f in BUILD_FLAGS if f not in ("-shared", "-fPIC")]
        subprocess.run([find_compiler(), *flags, "-I", str(folder), "-o", str(binary), str(harness),
                        str(folder / f"{prefix}.c"), "-lm"], check=True)
        median, best, _ = subprocess.run([str(binary)], capture_output=True, text=True, check=True).stdout.split()
    return float(median), float(best)


def main(robots: list[str]) -> None:
    print(f"{'robot':<10} {'function':<22} {'instr':>7} {'gen s':>6} {'cc s':>6} {'C kB':>6} {'ns/call':>9} {'best':>8}")
    for name in robots:
        start = time.perf_counter()
        files = render(build_controller(symosc.load_robot(name), "osc"))
        generation = time.perf_counter() - start
        with tempfile.TemporaryDirectory() as out:
            import os
            os.environ["SYMOSC_CACHE"] = str(Path(out, "cache"))  # force a real compile
            start = time.perf_counter()
            folder = write_folder(files, Path(out) / name / "osc", build=True)
            compile_time = time.perf_counter() - start
            meta = json.loads((folder / "meta.json").read_text())
            size = sum(len(t) for n, t in files.items() if n.endswith(".c")) / 1024
            for function in meta["functions"]:
                iterations = 200000 if function["instructions"] < 20000 else 50000
                median, best = time_function(folder, meta, function, iterations)
                print(f"{name:<10} {function['name']:<22} {function['instructions']:>7} {generation:>6.2f} "
                      f"{compile_time:>6.2f} {size:>6.0f} {median:>9.1f} {best:>8.1f}")


if __name__ == "__main__":
    main(sys.argv[1:] or ["panda", "g1_upper"])
