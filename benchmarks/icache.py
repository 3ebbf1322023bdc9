"""Code size against speed: the dynamics and torque of a robot, plain and as 2-lane code.

Run:  python benchmarks/icache.py [ROBOT]   (default g1_upper; ``talos`` is
      symosc.benchmarking.states.talos_robot)

Generates, for the robot's symbolic model, functions of M alone, h alone, and M and h
together (for a robot with mirrored arms or legs also as 2-lane code,
``symosc.codegen.lanes``), plus the full ``osc`` torque as generated; times each from a C
loop (all with the flags of the robot's generated library; lowest
median of 3 runs of one compiled harness) and reports SX instructions, machine-code
bytes of the compiled function (``size`` of the object file) and ns per SX instruction.
The loop calls the same function over and over, so code that fits the L1 instruction
cache runs from it; larger straight-line code is fetched from L2 on every call.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from pathlib import Path

import casadi as ca

from symosc.benchmarking.states import bench_states, resolve_robot
from symosc.codegen.build import compile_object, default_flags, object_flags
from symosc.codegen.render import render, write_folder
from symosc.benchmarking.timing import time_c_loop
from symosc.controllers import build_controller
from symosc.controllers.osc import state_inputs
from symosc.controllers.spec import ControllerSpec, lane_function, make_function
from symosc.symbolic import symbolic_model


def text_bytes(c_file: Path, spec_sha256: str, flags: tuple[str, ...]) -> int:
    """Machine-code bytes (.text) of a generated C file compiled with ``flags`` (the
    cached object file the C loop was linked with)."""
    obj = compile_object(c_file, spec_sha256, object_flags(flags))
    return int(subprocess.run(["size", str(obj)], capture_output=True, text=True,
                              check=True).stdout.splitlines()[1].split()[0])


def _outputs(sym, label: str) -> list:
    exprs = {"M": [sym.M], "h": [sym.h], "M and h": [sym.M, sym.h]}[label]
    return [("y", ca.vertcat(*[ca.vec(e) for e in exprs]), "outputs")]


def main(name: str) -> None:
    robot = resolve_robot(name)
    sym = symbolic_model(robot)
    lock_step = symbolic_model(robot, lanes=True)
    specs = {}
    for label in ("M", "h", "M and h"):
        prefix = f"{name}_{label.replace(' ', '_')}"
        function = make_function(prefix, "tau", state_inputs(sym), _outputs(sym, label), {})
        specs[label] = ControllerSpec(robot=robot, controller="icache", prefix=prefix, functions=(function,))
        if lock_step.lanes:  # the same function as 2-lane code (symosc.codegen.lanes)
            lanes = lane_function(lock_step, prefix + "_2lane", state_inputs(lock_step), _outputs(lock_step, label))
            function = make_function(prefix + "_2lane", "tau", state_inputs(sym), _outputs(sym, label), {}, lanes)
            specs[label + ", 2-lane"] = ControllerSpec(robot=robot, controller="icache", prefix=prefix + "_2lane",
                                                       functions=(function,))
    full = build_controller(robot, "osc")
    specs["osc tau"] = ControllerSpec(robot=robot, controller="icache", prefix=full.prefix, functions=full.functions[:1])
    # Every row with the flags of the robot's generated library (-Os above 1.2 MB of C).
    flags = default_flags(len(render(full)[f"{full.prefix}.c"].encode()))
    print(f"| {name} function | SX instr | code kB | ns/call | ns per SX instr |")
    print("|---|---:|---:|---:|---:|")
    with tempfile.TemporaryDirectory(prefix="symosc-icache-") as tmp:
        for label, spec in specs.items():
            files = render(spec)
            folder = write_folder(files, Path(tmp) / spec.prefix, build=False)
            meta = json.loads(files["meta.json"])
            entry = meta["functions"][0]
            c_file = folder / f"{spec.prefix}.c"
            inputs = bench_states(robot, entry)
            result = time_c_loop(folder, meta, entry, inputs, repeats=9, flags=flags, keep=folder)
            ns = min([result["median_ns"]] + [result["rerun"]()[0] for _ in range(2)])
            count = spec.functions[0].function.n_instructions()
            code = text_bytes(c_file, meta["spec_sha256"], flags)
            print(f"| {label} | {count} | {code / 1000:.0f} | {ns:.0f} | {ns / count:.3f} |", flush=True)


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "g1_upper")
