"""Batched evaluation of generated functions: N states in one call, both cores, SIMD.

    import symosc
    from symosc.batch import BatchEvaluator
    controller = symosc.load("generated/panda/osc")
    tau = BatchEvaluator(controller, "tau")          # a role or a function name
    out = tau(q=Q, dq=DQ, x1_d=X, R1_d=R)            # Q: (N, 7), R: (N, 3, 3), ...
    out["tau"]                                       # (N, 7)

Inputs are numpy arrays of shape (N, rows) for vector ports, (N, rows, cols) for
matrices, or one unbatched value (rows,) / (rows, cols) shared by every state; omitted
inputs take their meta.json default. Any strides are accepted (float64 arrays are used
in place, never copied). Outputs are (N, rows) / (N, rows, cols) arrays, newly allocated
or the caller's (``outputs=``, e.g. from :meth:`BatchEvaluator.allocate`).

The work runs in ``lib<prefix>_batch.so``, compiled on first use from the folder's
``<prefix>.c`` (meta.json ``batch.source``; its ``SYMOSC_BATCH`` section,
:mod:`symosc.codegen.batch`) for this CPU with :data:`~symosc.codegen.batch.BATCH_FLAGS`,
cached like the single-call library and refused, like it, when the sources or its spec
hash differ from meta.json. Results equal single calls bit for bit.

Threads: one evaluator may be called from several threads at once (each call builds its
own pointer tables; the C code keeps no state), and the library is built and loaded
once per controller whatever the number of threads asking for it.
"""

from __future__ import annotations

import ctypes
import os
from pathlib import Path

import numpy as np

from symosc.codegen.load import check_sources, open_checked_library, real_array, regenerate_command
from symosc.errors import InputError

_long_p = ctypes.POINTER(ctypes.c_long)
_double_p = ctypes.POINTER(ctypes.c_double)


def default_threads() -> int:
    """Cores available to this process."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - macOS
        return max(1, os.cpu_count() or 1)


def load_batch_library(controller) -> ctypes.CDLL:
    """Build (cached) and load the batch library of a loaded controller, source- and
    hash-checked like the single-call library. Thread-safe: the first caller builds and
    loads it under the controller's lock, the others get the same library.

    Raises:
        InputError: no batch source, sources changed since generation, or the library's
            spec hash differs from meta.json (with the command that regenerates the folder).
    """
    from symosc.codegen.build import compile_library

    meta, folder = controller.meta, Path(controller.folder)
    with controller._lock:
        cached = getattr(controller, "_batch_library", None)
        if cached is not None:
            return cached
        entry = meta.get("batch")
        if entry is None or not (folder / entry["source"]).is_file():
            raise InputError(f"{folder}: no batch source in this generated folder; "
                             f"regenerate with `{regenerate_command(folder, meta)}`")
        check_sources(folder, meta)
        library_path = folder / entry["library"]
        if not library_path.is_file():
            compile_library(folder / entry["source"], library_path, meta["spec_sha256"], flags=tuple(entry["flags"]))
        try:
            library = open_checked_library(library_path, folder, meta)
        except (OSError, AttributeError) as error:
            raise InputError(f"{library_path}: not a symosc batch library ({error})") from None
        controller._batch_library = library
    return library


class BatchEvaluator:
    """One generated function evaluated over many states (see the module docstring).

    Attributes:
        name: the function name.
        inputs, outputs: the meta.json ports.
        threads: threads used per call.
        lanes: states per SIMD block (8 with AVX-512, 4 with AVX, 2 otherwise).
    """

    def __init__(self, controller, function: str, threads: int | None = None):
        entries = controller.meta["functions"]
        matches = [i for i, f in enumerate(entries) if function in (f["name"], f["role"])]
        if not matches:
            raise InputError(f"no function or role '{function}' (have {[f['name'] for f in entries]})")
        self.index = matches[0]
        entry = entries[self.index]
        self.name, self.inputs, self.outputs = entry["name"], entry["inputs"], entry["outputs"]
        library = load_batch_library(controller)
        prefix = controller.prefix
        self._eval = getattr(library, f"{prefix}_batch_eval")
        self._eval.restype = ctypes.c_int
        self._eval.argtypes = [ctypes.c_int, ctypes.c_long, ctypes.POINTER(_double_p), _long_p,
                               ctypes.POINTER(_double_p), _long_p, ctypes.c_int]
        lanes = getattr(library, f"{prefix}_batch_lanes")
        lanes.restype = ctypes.c_int
        self.lanes = int(lanes())
        self.threads = threads or default_threads()
        self._defaults = {p["name"]: np.reshape(p["default"], self._natural(p), order="F")
                          for p in self.inputs if "default" in p}
        self._names = frozenset(p["name"] for p in self.inputs)

    @staticmethod
    def _natural(port: dict) -> tuple[int, ...]:
        rows, cols = port["shape"]
        return (rows,) if cols == 1 else (rows, cols)

    def allocate(self, count: int) -> dict[str, np.ndarray]:
        """Output arrays for ``count`` states: {name: (count, rows[, cols])}."""
        return {p["name"]: np.empty((count, *self._natural(p))) for p in self.outputs}

    @staticmethod
    def _strides(array: np.ndarray, batched: bool) -> tuple[int, int, int]:
        strides = [s // 8 for s in array.strides]
        if not batched:
            strides = [0] + strides
        if len(strides) == 2:  # vector port: no column stride
            strides.append(0)
        return strides[0], strides[1], strides[2]

    def _prepare(self, port: dict, value, what: str):
        natural = self._natural(port)
        where = f"{self.name}: {what} '{port['name']}'"
        expected = f"expected (N, {', '.join(map(str, natural))}) or {natural}"
        array = real_array(value, where, expected).astype(np.float64, copy=False)
        rows, cols = port["shape"]
        if cols == 1 and array.ndim == 3 and array.shape[2] == 1:
            array = array[:, :, 0]
        if cols == 1 and rows > 1 and array.shape == (rows, 1):
            array = array[:, 0]
        if array.ndim == len(natural) and array.shape != natural and array.size == rows * cols:
            array = np.reshape(array, natural, order="F")
        batched = array.ndim == len(natural) + 1
        if array.shape[batched:] != natural:
            raise InputError(f"{where} has shape {array.shape}, {expected}")
        if any(s % 8 for s in array.strides):
            array = np.ascontiguousarray(array)
        return array, batched

    def __call__(self, outputs: dict[str, np.ndarray] | None = None, **values) -> dict[str, np.ndarray]:
        unknown = set(values) - self._names
        if unknown:
            raise InputError(f"{self.name}: unknown input(s) {sorted(unknown)}")
        arrays, strides, count = [], [], None
        for port in self.inputs:
            value = values.get(port["name"], self._defaults.get(port["name"]))
            if value is None:
                raise InputError(f"{self.name}: missing input '{port['name']}' ({port['doc']})")
            array, batched = self._prepare(port, value, "input")
            if batched:
                if count is not None and len(array) != count:
                    raise InputError(f"{self.name}: input '{port['name']}' has {len(array)} states, others {count}")
                count = len(array)
            arrays.append(array)
            strides += self._strides(array, batched)
        if count is None:
            raise InputError(f"{self.name}: no batched input (give at least one (N, ...) array)")
        result = outputs if outputs is not None else self.allocate(count)
        out_arrays, out_strides = [], []
        for port in self.outputs:
            array = result[port["name"]]
            if array.dtype != np.float64 or array.shape != (count, *self._natural(port)) or any(s % 8 for s in array.strides):
                raise InputError(f"{self.name}: output '{port['name']}' must be float64 of shape "
                                 f"{(count, *self._natural(port))}")
            out_arrays.append(array)
            out_strides += self._strides(array, True)
        arg = (_double_p * len(arrays))(*[a.ctypes.data_as(_double_p) for a in arrays])
        res = (_double_p * len(out_arrays))(*[a.ctypes.data_as(_double_p) for a in out_arrays])
        code = self._eval(self.index, count, arg, (ctypes.c_long * len(strides))(*strides), res,
                          (ctypes.c_long * len(out_strides))(*out_strides), self.threads)
        if code != 0:
            raise RuntimeError(f"{self.name}: batch evaluation returned {code}")
        return result


def evaluate(controller, function: str, threads: int | None = None, **values) -> dict[str, np.ndarray]:
    """One-shot :class:`BatchEvaluator` call: ``evaluate(ctrl, "tau", q=Q, dq=DQ, ...)``."""
    return BatchEvaluator(controller, function, threads)(**values)
