"""Stage 5c: generated folder → Python controller calling the compiled library.

The library is refused unless its embedded spec hash equals the folder's meta.json.
Each function is called through CasADi's C API with preallocated buffers: inputs and
outputs are numpy arrays, named as in meta.json, matrices in their natural 2-D shape.
"""

from __future__ import annotations

import ctypes
import functools
import json
from pathlib import Path

import numpy as np

from symosc.errors import InputError

_double_p = ctypes.POINTER(ctypes.c_double)
_int = ctypes.c_longlong


class GeneratedFunction:
    """A compiled function: ``f(q=..., dq=..., ...)`` → dict of output arrays.

    Inputs with a ``default`` in meta.json may be omitted. Calls are not thread-safe on
    one object (buffers are reused); make one :class:`Controller` per thread.
    """

    def __init__(self, library: ctypes.CDLL, entry: dict):
        self.name = entry["name"]
        self.role = entry["role"]
        self.inputs = entry["inputs"]
        self.outputs = entry["outputs"]
        self._names = frozenset(p["name"] for p in self.inputs)
        self._eval = _untyped(getattr(library, self.name))
        sizes = [_int() for _ in range(4)]
        work = getattr(library, self.name + "_work")
        work.argtypes = [ctypes.POINTER(_int)] * 4
        work(*[ctypes.byref(s) for s in sizes])
        n_arg, n_res, n_iw, n_w = (s.value for s in sizes)
        self._in = [np.zeros(p["shape"], order="F") for p in self.inputs]
        self._out = [np.zeros(p["shape"], order="F") for p in self.outputs]
        self._defaults = {p["name"]: np.reshape(p["default"], p["shape"], order="F")
                          for p in self.inputs if "default" in p}
        self._arg = (_double_p * max(n_arg, 1))(*[a.ctypes.data_as(_double_p) for a in self._in])
        self._res = (_double_p * max(n_res, 1))(*[a.ctypes.data_as(_double_p) for a in self._out])
        self._iw = np.zeros(max(n_iw, 1), dtype=np.int64)
        self._w = np.zeros(max(n_w, 1))
        self._iw_p = self._iw.ctypes.data_as(ctypes.POINTER(_int))
        self._w_p = self._w.ctypes.data_as(_double_p)

    def __call__(self, **values) -> dict[str, np.ndarray]:
        unknown = set(values) - self._names
        if unknown:
            raise TypeError(f"{self.name}: unknown input(s) {sorted(unknown)}")
        for port, buffer in zip(self.inputs, self._in):
            name = port["name"]
            value = values.get(name, self._defaults.get(name))
            if value is None:
                raise TypeError(f"{self.name}: missing input '{name}' ({port['doc']})")
            buffer[...] = np.reshape(value, buffer.shape, order="F") if np.ndim(value) != buffer.ndim else value
        code = self._eval(self._arg, self._res, self._iw_p, self._w_p, 0)
        if code != 0:
            raise RuntimeError(f"{self.name} returned {code}")
        return {port["name"]: self._squeeze(port, out.copy()) for port, out in zip(self.outputs, self._out)}

    def bind(self, **arrays) -> "BoundCall":
        """A zero-argument fast call on caller-owned, preallocated arrays.

        Each given input or output array is used in place (float64, Fortran-contiguous,
        the port's shape or its flat size); the others get private buffers, inputs
        filled with their defaults (missing inputs without a default are zeros). Write
        new values into the input arrays, call the result, read its ``outputs``: no
        allocation or copying per call. A bound call has its own work vectors, so two
        bound calls may run in two threads (ctypes releases the GIL).
        """
        return BoundCall(self, arrays)

    @staticmethod
    def _squeeze(port: dict, array: np.ndarray) -> np.ndarray:
        rows, cols = port["shape"]
        return array.reshape(rows) if cols == 1 else array


def _untyped(function):
    """The library's ``int f(arg, res, iw, w, mem)`` as a prototype without argtypes,
    built once per function and shared by its calls and :class:`BoundCall`: ctypes'
    per-call conversion of POINTER(POINTER(c_double)) arguments costs ~0.7 µs, and the
    callers pass ctypes objects (and the int 0) already."""
    return ctypes.CFUNCTYPE(ctypes.c_int)(ctypes.cast(function, ctypes.c_void_p).value)


def _buffer(port: dict, given) -> np.ndarray:
    shape = tuple(port["shape"])
    if given is None:
        return np.zeros(shape, order="F")
    if (not isinstance(given, np.ndarray) or given.dtype != np.float64 or not given.flags.f_contiguous
            or given.size != shape[0] * shape[1]):
        raise TypeError(f"'{port['name']}': bind needs a Fortran-contiguous float64 array of "
                        f"{shape[0] * shape[1]} values (shape {list(shape)})")
    return given


class BoundCall:
    """See :meth:`GeneratedFunction.bind`. ``inputs``/``outputs``: {name: array}."""

    def __init__(self, function: GeneratedFunction, arrays: dict):
        names = {p["name"] for p in function.inputs + function.outputs}
        unknown = set(arrays) - names
        if unknown:
            raise TypeError(f"{function.name}: unknown port(s) {sorted(unknown)}")
        self.inputs = {p["name"]: _buffer(p, arrays.get(p["name"])) for p in function.inputs}
        for name, default in function._defaults.items():
            if name not in arrays:
                self.inputs[name][...] = default
        self.outputs = {p["name"]: _buffer(p, arrays.get(p["name"])) for p in function.outputs}
        ins, outs = list(self.inputs.values()), list(self.outputs.values())
        self._arg = (_double_p * max(len(ins), 1))(*[a.ctypes.data_as(_double_p) for a in ins])
        self._res = (_double_p * max(len(outs), 1))(*[a.ctypes.data_as(_double_p) for a in outs])
        self._iw = np.zeros_like(function._iw)
        self._w = np.zeros_like(function._w)
        self._eval = function._eval  # the prototype without argtypes (see _untyped)
        self._args = (self._arg, self._res, self._iw.ctypes.data_as(ctypes.POINTER(_int)),
                      self._w.ctypes.data_as(_double_p), 0)
        #: The fastest form: ``bound.call()`` (no Python frame of its own).
        self.call = functools.partial(self._eval, *self._args)
        self.name = function.name

    def __call__(self) -> int:
        """Evaluate; returns the C function's code (0 on success)."""
        return self.call()


class Controller:
    """A loaded generated controller: one :class:`GeneratedFunction` per role.

    Attributes:
        folder: the generated folder.
        meta: its meta.json.
        prefix: the C prefix of its files and symbols (``<prefix>.c``, ``<prefix>_spec_sha256``).
        functions: {function name: GeneratedFunction}.
    """

    def __init__(self, folder: Path, meta: dict, library: ctypes.CDLL):
        self.folder = folder
        self.meta = meta
        self.prefix = meta_prefix(meta)
        self._library = library
        self.functions = {entry["name"]: GeneratedFunction(library, entry) for entry in meta["functions"]}
        self._by_role = {f.role: f for f in self.functions.values()}

    def __getattr__(self, role: str) -> GeneratedFunction:
        by_role = self.__dict__.get("_by_role", {})
        if role in by_role:
            return by_role[role]
        raise AttributeError(f"controller has no function of role '{role}' (roles: {sorted(by_role)})")

    @property
    def roles(self) -> list[str]:
        return sorted(self._by_role)


def meta_prefix(meta: dict) -> str:
    """The C prefix of a generated folder, from its meta.json (``lib<prefix>.so``)."""
    return Path(meta["library"]).stem.removeprefix("lib")


def open_checked_library(path: Path, prefix: str, expected: str, mismatch: str) -> ctypes.CDLL:
    """Load the library ``path`` and check that ``<prefix>_spec_sha256()`` is ``expected``.

    Args:
        mismatch: the error text when it is not; ``{path}`` is replaced by ``path``,
            ``{embedded}`` and ``{expected}`` by the first 12 digits of the two hashes.

    Raises:
        OSError, AttributeError: not loadable, or no ``<prefix>_spec_sha256``.
        InputError: the hashes differ.
    """
    library = ctypes.CDLL(str(Path(path).resolve()))
    stamp = getattr(library, f"{prefix}_spec_sha256")
    stamp.restype = ctypes.c_char_p
    embedded = stamp().decode()
    if embedded != expected:
        raise InputError(mismatch.format(path=path, embedded=embedded[:12], expected=expected[:12]))
    return library


def load_folder(folder: str | Path) -> Controller:
    """Load a generated folder, building its library first if it is missing.

    Raises:
        InputError: no meta.json, or the library's spec hash differs from meta.json.
    """
    from symosc.codegen.build import compile_library

    folder = Path(folder)
    meta_path = folder / "meta.json"
    if not meta_path.is_file():
        raise InputError(f"{folder}: not a generated folder (no meta.json)")
    try:
        meta = json.loads(meta_path.read_text())
        library_path = folder / meta["library"]
        prefix = meta_prefix(meta)
        expected = meta["spec_sha256"]
    except (json.JSONDecodeError, KeyError) as error:
        raise InputError(f"{meta_path}: malformed meta.json ({error})") from None
    if not library_path.is_file():
        compile_library(folder / f"{prefix}.c", library_path, expected)
    try:
        library = open_checked_library(library_path, prefix, expected, "{path}: spec hash {embedded}… does not "
                                       "match meta.json ({expected}…); regenerate with `symosc generate`")
    except (OSError, AttributeError) as error:
        raise InputError(f"{library_path}: not a symosc library ({error})") from None
    return Controller(folder, meta, library)
