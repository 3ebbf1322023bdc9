"""Timing of generated functions: a C loop over given states, and batched evaluation.

The C loop (``templates/bench_loop.c.j2``, :func:`harness_source`) is compiled with the
library's own flags (:func:`symosc.codegen.build.default_flags`, minus ``-shared -fPIC``)
and linked with the generated C file's object (compiled once with the same flags and
cached), reads the states from a binary file, writes every output of the first pass (so
results can be checked) and prints the median and best ns per call.
"""

from __future__ import annotations

import contextlib
import json
import subprocess
import tempfile
import time
from pathlib import Path

import jinja2
import numpy as np

from symosc import __version__
from symosc._paths import templates_dir
from symosc.benchmarking.states import flat_column_major, split_column_major
from symosc.codegen.build import compile_object, default_flags, find_compiler, first_error, object_flags
from symosc.codegen.load import meta_prefix
from symosc.codegen.render import render, write_folder
from symosc.errors import InputError


def _size(port: dict) -> int:
    rows, cols = port["shape"]
    return rows * cols


def _offsets(ports: list[dict]) -> list[int]:
    offsets = [0]
    for port in ports:
        offsets.append(offsets[-1] + _size(port))
    return offsets


def iterations_for(instructions: int, budget_ns: float = 2e7) -> int:
    """Loop length so one repeat takes about ``budget_ns`` (≈ 0.2 ns per instruction)."""
    return max(1000, int(budget_ns / (0.2 * instructions + 20)))


def run_timed(command: list[str]) -> tuple[float, float]:
    """Run a timing binary (prints "median_ns best_ns checksum"): (median, best) ns."""
    median, best, _ = subprocess.run(command, capture_output=True, text=True, check=True).stdout.split()
    return float(median), float(best)


def harness_source(entry: dict, prefix: str) -> str:
    """C source of the timing harness (``templates/bench_loop.c.j2``) of the function
    ``entry`` (its meta.json entry) of the generated ``<prefix>.c``/``<prefix>.h``."""
    ins, outs = entry["inputs"], entry["outputs"]
    in_offsets, out_offsets = _offsets(ins), _offsets(outs)
    return jinja2.Template((templates_dir() / "bench_loop.c.j2").read_text(), keep_trailing_newline=True).render(
        symosc_version=__version__, function=entry["name"], header=f"{prefix}.h", n_in=len(ins), n_out=len(outs),
        per_state=in_offsets[-1], per_output=out_offsets[-1],
        in_offsets=", ".join(map(str, in_offsets)), out_offsets=", ".join(map(str, out_offsets)))


def time_c_loop(folder: Path, meta: dict, entry: dict, inputs: dict[str, np.ndarray], repeats: int = 15,
                iterations: int | None = None, flags: tuple[str, ...] | None = None,
                keep: Path | None = None) -> dict:
    """Call ``entry`` from a C loop on the states ``inputs`` ({name: (N, rows, cols)}).

    The generated C file is compiled once into a cached object file
    (:func:`symosc.codegen.build.compile_object`); each call compiles only the harness.

    Args:
        keep: a folder to keep the harness in; the result then has ``rerun``, a callable
            timing it again → (median, best) ns (for interleaved rounds).

    Returns:
        {"median_ns", "best_ns", "outputs": {name: (N, rows, cols) arrays}[, "rerun"]}.
    """
    prefix = meta_prefix(meta)
    outs = entry["outputs"]
    out_offsets = _offsets(outs)
    states = flat_column_major(inputs, entry["inputs"])
    count = len(states)
    c_file = Path(folder) / f"{prefix}.c"
    flags = object_flags(flags or default_flags(c_file.stat().st_size))
    iterations = iterations or iterations_for(entry.get("instructions", 5000))
    try:
        compiled = compile_object(c_file, meta["spec_sha256"], flags)
    except InputError as error:
        raise InputError(f"timing harness of {entry['name']} failed to compile: {error}") from None
    context = (tempfile.TemporaryDirectory(prefix="symosc-loop-") if keep is None
               else contextlib.nullcontext(Path(keep) / entry["name"]))
    with context as work:
        work = Path(work)
        work.mkdir(exist_ok=True)
        harness, binary = Path(work, "harness.c"), Path(work, "harness")
        harness.write_text(harness_source(entry, prefix))
        states.tofile(Path(work, "states.bin"))
        command = [find_compiler(), *flags, "-I", str(folder), "-o", str(binary), str(harness), str(compiled), "-lm"]
        result = subprocess.run(command, capture_output=True, text=True)
        if result.returncode != 0:
            raise InputError(f"timing harness of {entry['name']} failed to compile: {first_error(result.stderr)[:300]}")
        command = [str(binary), str(Path(work, "states.bin")), str(Path(work, "out.bin")), str(repeats),
                   str(iterations)]
        median, best = run_timed(command)
        flat = np.fromfile(Path(work, "out.bin")).reshape(count, out_offsets[-1])
    result = {"median_ns": median, "best_ns": best, "outputs": split_column_major(flat, outs)}
    if keep is not None:
        result["rerun"] = lambda: run_timed(command)
    return result


def time_batch(controller, values: dict[str, np.ndarray], repeats: int = 5, count: int = 200_000) -> list[dict]:
    """Batched evaluation of every function over ``count`` states (tiled from ``values``).

    Returns:
        rows {"name", "ns" (per state, wall clock; median of ``repeats``), "best_ns", "threads",
        "rerun" (a callable timing it again → (median, best))}.
    """
    from symosc.batch import BatchEvaluator

    rows = []
    for function in controller.functions.values():
        names = [p["name"] for p in function.inputs]
        tiled = {n: np.resize(values[n], (count, *values[n].shape[1:])) for n in names}
        evaluator = BatchEvaluator(controller, function.name)
        outputs = evaluator.allocate(count)
        evaluator(outputs=outputs, **tiled)  # warm up (threads, pages)

        def run(evaluator=evaluator, outputs=outputs, tiled=tiled) -> tuple[float, float]:
            times = []
            for _ in range(repeats):
                start = time.perf_counter()
                evaluator(outputs=outputs, **tiled)
                times.append(time.perf_counter() - start)
            return 1e9 * float(np.median(times)) / count, 1e9 * min(times) / count

        per_state, best = run()
        rows.append({"name": f"symosc {function.role} batch ({evaluator.threads} threads, {evaluator.lanes} lanes)",
                     "function": function.name, "ns": per_state, "best_ns": best, "states": count,
                     "threads": evaluator.threads, "rerun": run})
    return rows


def time_variants(specs: dict, role: str, states, rounds: int = 4) -> dict[str, tuple[float, float, int]]:
    """Time the ``role`` function of several controller specs in interleaved rounds.

    Each spec is rendered into a temporary folder and compiled with its generated
    library's flags; then every function's C loop (:func:`time_c_loop`, 9 repeats) runs
    once per round, all of them in turn, so a slow minute of the host affects all alike.

    Args:
        specs: label → :class:`~symosc.controllers.spec.ControllerSpec`.
        role: the function's role (``tau``, ``opspace``, ...).
        states: callable(meta.json function entry) → the inputs to time on.
        rounds: interleaved rounds.

    Returns:
        label → (lowest round median ns, median round median ns, CasADi instructions).
    """
    with tempfile.TemporaryDirectory(prefix="symosc-variants-") as tmp:
        timers = {}
        for label, spec in specs.items():
            files = render(spec)
            folder = write_folder(files, Path(tmp) / str(len(timers)) / spec.prefix, build=False)
            meta = json.loads(files["meta.json"])
            entry = next(e for e in meta["functions"] if e["role"] == role)
            flags = default_flags(len(files[f"{spec.prefix}.c"].encode()))
            result = time_c_loop(folder, meta, entry, states(entry), repeats=9, flags=flags, keep=folder)
            timers[label] = (result["rerun"], [result["median_ns"]], entry["instructions"])
        for _ in range(rounds - 1):
            for rerun, times, _ in timers.values():
                times.append(rerun()[0])
    return {label: (min(times), sorted(times)[len(times) // 2], count) for label, (_, times, count) in timers.items()}


def variant_table(title: str, timings: dict[str, tuple[float, float, int]], per_instruction: bool = False) -> str:
    """The Markdown table of :func:`time_variants`' results: one row per label with its
    CasADi instructions, lowest and median ns (and, with ``per_instruction``, lowest ns
    per instruction); ``title`` heads the label column."""
    head = f"| {title} | CasADi instructions | ns (lowest) | median |" + (" ns per instruction |" if per_instruction else "")
    rows = [head, "|---|---:|---:|---:|" + ("---:|" if per_instruction else "")]
    for label, (best, median, count) in timings.items():
        rows.append(f"| {label} | {count} | {best:.0f} | {median:.0f} |" + (f" {best / count:.3f} |" if per_instruction else ""))
    return "\n".join(rows)
