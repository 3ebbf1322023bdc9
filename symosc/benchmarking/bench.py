"""``symosc bench``: the generated controller against what users would otherwise write.

One run, the same states for every contender, medians of repeats, ns per call and the
ratio to the Pinocchio C++ baseline:

- ``symosc <fn> (C loop)``: every generated function called from a C loop
  (:mod:`symosc.benchmarking.timing`), compiled with the library's flags;
- ``symosc batch``: :mod:`symosc.batch` over all states at once (both cores, SIMD), per
  state;
- ``Pinocchio C++``: the same torque hand-written with Pinocchio + Eigen
  (:mod:`symosc.benchmarking.pinocchio_cpp` for ``osc``,
  :mod:`symosc.benchmarking.pinocchio_cpp_wu` for the Wu laws ``osf``, ``hpdplus``,
  ``hpdplus_eff``, ``pdmt``), checked against symosc's torque; for ``osc``, also every
  output of the ``opspace`` function hand-written (``Pinocchio C++ opspace``), checked
  output by output, the like-for-like baseline of that function;
- ``Pinocchio Python + numpy`` and ``MuJoCo + numpy`` (robosuite style), checked too
  (:mod:`symosc.benchmarking.python_contenders`);
- ``symosc Python call``: a loaded function called from Python with preallocated
  arrays (``call_into``), and its overhead over the C loop.
"""

from __future__ import annotations

import json
import tempfile
import time
from pathlib import Path

from symosc.api import generate, load
from symosc.benchmarking import python_contenders, timing
from symosc.benchmarking.pinocchio_cpp import OPSPACE_OUTPUTS, BaselineUnavailable, run_baseline, run_opspace_baseline
from symosc.benchmarking.pinocchio_cpp_wu import baseline_name, run_wu_baseline, wu_law, wu_states
from symosc.benchmarking.states import bench_states, relative_error, resolve_robot
from symosc.robot import DEFAULT_ROBOT, RobotModel


#: Row name of the C++ computing every output of the ``opspace`` function.
OPSPACE_BASELINE = "Pinocchio C++ opspace (same outputs)"


def bench(robot: str | RobotModel = DEFAULT_ROBOT, controller: str = "osc", states: int = 64, repeats: int = 15,
          pinocchio_cpp: bool = True, python: bool = True, batch: bool = True, progress=None,
          rounds: int = 3, config: str | Path | None = None) -> dict:
    """Run every contender on the same states; returns the result (see :func:`format_table`).

    Args:
        robot: robot name (built-in, path, or ``talos``) or a loaded robot.
        controller: controller name.
        states: number of random states.
        repeats: timing repeats (the median is reported).
        pinocchio_cpp: include the Pinocchio C++ baseline (skipped, with the reason, when
            headers or a C++ compiler are missing).
        python: include the Python contenders (Pinocchio, MuJoCo, symosc calls).
        batch: include the batched evaluation.
        progress: callable(str) for progress lines, or None.
        rounds: the C loops, the C++ baseline and the batches are timed in this many interleaved
            rounds (each a median of ``repeats``); the lowest round median is reported,
            so a burst of load from other processes does not hit one contender only.
        config: TOML overriding the robot's tasks and gains (``--config``; e.g. the task
            hierarchy ``robots/g1_upper/hierarchy.toml`` of the Wu laws).
    """

    say = progress or (lambda message: None)
    model = resolve_robot(robot, config)
    rows: list[dict] = []
    checks: dict = {}
    notes: list[str] = []
    reruns: list = []  # (row, callable) of the C contenders, for the interleaved rounds
    with tempfile.TemporaryDirectory(prefix="symosc-bench-") as out:
        say(f"generating {controller} for {model.name} ({model.nv} DOF)")
        start = time.perf_counter()
        folder = generate(model, controller, out=out, build=False)
        generation = time.perf_counter() - start
        if python and wu_law(controller):
            notes.append(f"Python contenders skipped: they implement the osc law, not '{controller}'")
            python = False
        start = time.perf_counter()
        loaded = load(folder) if batch or python else None  # the C loops compile their own object
        compile_seconds = time.perf_counter() - start if loaded is not None else None
        meta = loaded.meta if loaded is not None else json.loads(Path(folder, "meta.json").read_text())
        tau_entry = next((f for f in meta["functions"] if f["role"] == "tau"), meta["functions"][0])
        hierarchy_law = wu_law(controller) and tau_entry["role"] == "tau"
        values = wu_states(model, tau_entry, states) if hierarchy_law else {}
        for entry in meta["functions"]:  # every function's inputs, the same states
            if any(p["name"] not in values for p in entry["inputs"]):
                values.update({k: v for k, v in bench_states(model, entry, states).items() if k not in values})
        if not hierarchy_law and (controller != "osc" or tau_entry["role"] != "tau"):
            if pinocchio_cpp or python:
                notes.append(f"baselines skipped: they implement the osc law, not '{controller}'")
            pinocchio_cpp = python = False
        generated = {}  # role -> outputs of the C loop
        for entry in meta["functions"]:
            say(f"timing {entry['name']} in a C loop")
            inputs = {p["name"]: values[p["name"]] for p in entry["inputs"]}
            result = timing.time_c_loop(folder, meta, entry, inputs, repeats, keep=Path(out))
            rows.append({"name": f"symosc {entry['role']} (C loop)", "function": entry["name"],
                         "ns": result["median_ns"], "best_ns": result["best_ns"],
                         "instructions": entry["instructions"]})
            reruns.append((rows[-1], result["rerun"]))
            generated[entry["role"]] = result["outputs"]
        reference = generated["tau"]["tau"] if "tau" in generated else None
        if batch:
            say("timing the batched evaluation")
            for row in timing.time_batch(loaded, values, repeats=7):
                reruns.append((row, row.pop("rerun")))
                rows.append(row)
        if pinocchio_cpp:
            available = True
            try:
                say("timing the Pinocchio C++ baseline")
                iterations = max(2000, int(2e8 / (50 * model.nv ** 2 + 1000)))
                baseline = Path(out, "pinocchio")
                baseline.mkdir()
                if hierarchy_law:
                    median, best, tau, rerun = run_wu_baseline(model, controller, values, repeats, iterations,
                                                               progress=say, keep=baseline)
                    name = baseline_name(controller)
                else:
                    median, best, tau, rerun = run_baseline(model, values, repeats, iterations, progress=say,
                                                            keep=baseline)
                    name = "Pinocchio C++ (crba WORLD+nle, sparse UDU^T)"
                rows.append({"name": name, "ns": median, "best_ns": best})
                reruns.append((rows[-1], rerun))
                checks["pinocchio_cpp_tau_max_rel_err"] = relative_error(tau, reference)
            except BaselineUnavailable as error:
                notes.append(f"Pinocchio C++ baseline skipped: {error}")
                available = False
            opspace_entry = next((f for f in meta["functions"] if f["role"] == "opspace"), None)
            if available and not hierarchy_law and opspace_entry is not None:
                try:
                    say("timing the Pinocchio C++ opspace baseline")
                    baseline = Path(out, "pinocchio_opspace")
                    baseline.mkdir()
                    median, best, outputs, rerun = run_opspace_baseline(model, opspace_entry, values, repeats,
                                                                        iterations, progress=say, keep=baseline)
                    rows.append({"name": OPSPACE_BASELINE, "ns": median, "best_ns": best,
                                 "same_work_as": "symosc opspace (C loop)"})
                    reruns.append((rows[-1], rerun))
                    checks["pinocchio_cpp_opspace_max_rel_err"] = max(
                        relative_error(outputs[name], generated["opspace"][name]) for name in OPSPACE_OUTPUTS)
                except BaselineUnavailable as error:
                    notes.append(f"Pinocchio C++ opspace baseline skipped: {error}")
        for _ in range(rounds - 1):
            say("another round of the C timings")
            for row, rerun in reruns:
                median, best = rerun()
                row["ns"], row["best_ns"] = min(row["ns"], median), min(row["best_ns"], best)
        if python:
            say("timing the Python contenders")
            rows += python_contenders.time_python(model, loaded, values, reference, checks, notes)
            c_loop = next(r["ns"] for r in rows if r.get("function") == tau_entry["name"])
            bound = next(r["ns"] for r in rows if r["name"].endswith("(bound call only)"))
            rows.append({"name": "symosc Python call overhead (bound − C loop)", "ns": bound - c_loop})
    base = next((r["ns"] for r in rows if r["name"].startswith("Pinocchio C++")), None)
    for row in rows:
        row["ratio_to_pinocchio_cpp"] = row["ns"] / base if base else None
        if "states" in row:  # batched: throughput
            row["states_per_s"] = 1e9 / row["ns"]
    same_work = {}  # symosc row -> its time over that of the C++ doing the same work
    for row in rows:
        if "same_work_as" in row:
            mine = next(r for r in rows if r["name"] == row["same_work_as"])
            same_work[mine["name"]] = mine["ns"] / row["ns"]
    return {"robot": model.name, "controller": controller, "nv": model.nv, "states": states, "repeats": repeats,
            "rounds": rounds,
            "generation_s": generation, "compile_s": compile_seconds,
            "rows": rows, "checks": checks, "notes": notes,
            "ratios": {r["name"]: r["ratio_to_pinocchio_cpp"] for r in rows}, "same_work_ratios": same_work}


def format_table(result: dict) -> str:
    """The result as a text table: contender, ns/call, ratio to Pinocchio C++."""
    lines = [f"symosc bench {result['robot']} --controller {result['controller']}: {result['nv']} DOF, "
             f"{result['states']} states, median of {result['repeats']} repeats (C, C++ and batch: lowest of "
             f"{result.get('rounds', 1)} interleaved rounds)",
             f"{'contender':<44} {'ns/call':>10} {'× Pinocchio C++':>16}"]
    for row in result["rows"]:
        ratio = "" if row["ratio_to_pinocchio_cpp"] is None else f"{row['ratio_to_pinocchio_cpp']:.3f}"
        extra = f"  ({row['states_per_s'] / 1e6:.1f} M states/s)" if "states_per_s" in row else ""
        lines.append(f"{row['name']:<44} {row['ns']:>10.1f} {ratio:>16}{extra}")
    for row in result["rows"]:
        if "same_work_as" in row:
            mine = row["same_work_as"]
            lines.append(f"{mine} vs {row['name']}: {result['same_work_ratios'][mine]:.3f} ×")
    for key, value in result["checks"].items():
        lines.append(f"check {key}: {value:.2e}")
    lines += result["notes"]
    return "\n".join(lines)


def write_json(result: dict, path: str | Path) -> None:
    Path(path).write_text(json.dumps(result, indent=2) + "\n")
