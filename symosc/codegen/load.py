"""Stage 5c: generated folder → Python controller calling the compiled library.

The folder is refused unless its C sources still have the SHA-256 that meta.json
records and its library's embedded spec hash equals meta.json's. Each function is called
through CasADi's C API with preallocated buffers (one set per thread): inputs and
outputs are numpy arrays, named as in meta.json, matrices in their natural 2-D shape.
"""

from __future__ import annotations

import ctypes
import functools
import hashlib
import json
import shlex
import shutil
import tempfile
import threading
from pathlib import Path

import numpy as np

from symosc.errors import InputError

_double_p = ctypes.POINTER(ctypes.c_double)
_int = ctypes.c_longlong


class _Port:
    """One input port of a generated function, with the checks of the dict call."""

    __slots__ = ("name", "shape", "size", "default", "where")

    def __init__(self, function: str, entry: dict):
        rows, cols = entry["shape"]
        self.name = entry["name"]
        self.shape = (rows, cols)
        self.size = rows * cols
        self.default = np.reshape(entry["default"], self.shape, order="F") if "default" in entry else None
        natural = (rows,) if cols == 1 else (rows, cols)
        self.where = f"{function}: input '{self.name}'", f"expected {natural} ({entry['doc']})"

    def store(self, value, buffer: np.ndarray, flat: np.ndarray) -> None:
        """Copy ``value`` into ``buffer``, this port's (rows, cols) array (``flat``: the
        same memory as a column-major vector).

        Accepted: the (rows, cols) shape itself, and any other shape but 2-D holding
        rows·cols numbers, read column-major (so a vector as (n,) or (n, 1), a matrix
        flattened column-major); real numbers only (bool, integer or float dtypes).

        Raises:
            InputError: any other shape (no broadcasting), or a value that is not an array
                of real numbers (strings, objects, complex numbers).
        """
        value = real_array(value, *self.where)
        if value.shape == self.shape:
            buffer[...] = value
        elif value.ndim != 2 and value.size == self.size:
            flat[...] = value if value.ndim == 1 else value.reshape(-1, order="F")
        else:
            raise InputError(f"{self.where[0]} has shape {value.shape}, {self.where[1]}")


def real_array(value, where: str, expected: str) -> np.ndarray:
    """``value`` as a numpy array of real numbers: bool, integer or float dtype.

    Args:
        where: what is converted, for the error (``"<function>: input 'q'"``).
        expected: what was expected, for the error.

    Raises:
        InputError: strings, objects (None among numbers, ragged lists), complex numbers.
    """
    if type(value) is not np.ndarray:
        try:
            value = np.asarray(value)
        except (TypeError, ValueError):  # ragged nested sequences
            raise InputError(f"{where} is not an array of numbers ({type(value).__name__}), {expected}") from None
    if value.dtype.kind not in "biuf":
        raise InputError(f"{where} is not an array of real numbers (dtype {value.dtype}), {expected}")
    return value


class GeneratedFunction:
    """A compiled function: ``f(q=..., dq=..., ...)`` → dict of output arrays.

    Inputs with a ``default`` in meta.json may be omitted or given as None. Inputs are
    checked against their ports (:meth:`_Port.store`): a wrong shape or a value that is
    not real numbers raises :class:`~symosc.errors.InputError` naming the function, the
    port, the shape given and the one expected; an unknown or missing input raises
    TypeError, as for any bad keyword argument. Non-finite values are not checked here:
    the generated C flags them in ``status`` and zeroes the outputs.

    Calls are safe from any number of threads: each thread evaluates in buffers of its
    own (a :class:`BoundCall`, made on that thread's first call and reused after).
    """

    def __init__(self, library: ctypes.CDLL, entry: dict):
        self.name = entry["name"]
        self.role = entry["role"]
        self.inputs = entry["inputs"]
        self.outputs = entry["outputs"]
        self._names = frozenset(p["name"] for p in self.inputs)
        self._ports = tuple(_Port(self.name, p) for p in self.inputs)
        self._defaults = {p.name: p.default for p in self._ports if p.default is not None}
        self._eval = _untyped(getattr(library, self.name))
        sizes = [_int() for _ in range(4)]
        work = getattr(library, self.name + "_work")
        work.argtypes = [ctypes.POINTER(_int)] * 4
        work(*[ctypes.byref(s) for s in sizes])
        self._work_sizes = (max(sizes[2].value, 1), max(sizes[3].value, 1))  # n_iw, n_w
        self._local = threading.local()

    def __call__(self, **values) -> dict[str, np.ndarray]:
        if not self._names.issuperset(values):
            raise TypeError(f"{self.name}: unknown input(s) {sorted(set(values) - self._names)}")
        try:
            call, inputs, outputs = self._local.buffers
        except AttributeError:  # this thread's first call
            call, inputs, outputs = self._local.buffers = self._thread_buffers()
        for port, buffer, flat in inputs:
            value = values.get(port.name)
            if value is None:
                value = port.default
                if value is None:
                    if port.name in values:
                        raise InputError(f"{port.where[0]} is None and has no default, {port.where[1]}")
                    raise TypeError(f"{port.where[0]} missing, {port.where[1]}")
            port.store(value, buffer, flat)
        code = call()
        if code != 0:
            raise RuntimeError(f"{self.name} returned {code}")
        return {name: out.copy() for name, out in outputs}

    def _thread_buffers(self) -> tuple:
        """The calling thread's buffers: a :class:`BoundCall` of private arrays; its
        call, (port, array, flat view) per input, (name, array as returned: vectors
        flat) per output."""
        bound = BoundCall(self, {})
        inputs = tuple((port, array, array.reshape(-1, order="F"))
                       for port, array in zip(self._ports, bound.inputs.values()))
        outputs = tuple((name, array[:, 0] if array.shape[1] == 1 else array) for name, array in bound.outputs.items())
        return bound.call, inputs, outputs

    def bind(self, **arrays) -> "BoundCall":
        """A zero-argument fast call on caller-owned, preallocated arrays.

        Each given input or output array is used in place (float64, Fortran-contiguous,
        the port's shape or its flat size); the others get private buffers, inputs
        filled with their defaults (missing inputs without a default are zeros). Write
        new values into the input arrays, call the result, read its ``outputs``: no
        allocation or copying per call, and no checks.

        Threads: a bound call has its own work vectors, so separate bound calls may run
        in separate threads at once (ctypes releases the GIL during the C call). One
        bound call must not be called from two threads at once, nor its arrays written
        while it runs: its arrays are shared by design. Make one per thread.
        """
        return BoundCall(self, arrays)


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
    """See :meth:`GeneratedFunction.bind`. ``inputs``/``outputs``: {name: array}, in
    meta.json order. Not safe to call from two threads at once (one per thread)."""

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
        n_iw, n_w = function._work_sizes
        self._iw = np.zeros(n_iw, dtype=np.int64)
        self._w = np.zeros(n_w)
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

    Its functions may be called from any number of threads (see :class:`GeneratedFunction`).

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
        self._lock = threading.Lock()  # guards libraries loaded later (symosc.batch)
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


def regenerate_command(folder: Path, meta: dict) -> str:
    """The command that regenerates the generated ``folder``: the ``regenerate:`` line of
    its C header (else one made from meta.json the same way), with ``--out`` when the
    folder is not under the default ``generated`` of the working directory."""
    from symosc.api import DEFAULT_OUT

    robot = meta.get("robot", {}).get("name", Path(folder).parent.name)
    command = f"symosc generate {robot} --controller {meta.get('controller', Path(folder).name)}"
    try:
        with open(folder / f"{meta_prefix(meta)}.h", errors="replace") as header:
            lines = [header.readline() for _ in range(12)]
        command = next(line.split("regenerate:", 1)[1].strip() for line in lines if "regenerate:" in line)
    except (OSError, StopIteration):
        pass
    out = Path(folder).parent.parent
    if out.resolve() != DEFAULT_OUT.resolve():
        command += f" --out {shlex.quote(str(out))}"
    return command


def check_sources(folder: Path, meta: dict) -> None:
    """Refuse a folder whose generated sources differ from meta.json ``files`` (their
    SHA-256 at generation), or that predates ``files``.

    Raises:
        InputError: naming the file and the command that regenerates the folder.
    """
    files = meta.get("files")
    if not isinstance(files, dict) or not files:
        raise InputError(f"{folder / 'meta.json'}: no source hashes (`files`), generated by an older symosc; "
                         f"regenerate with `{regenerate_command(folder, meta)}`")
    for name, digest in files.items():
        path = folder / name
        try:
            actual = hashlib.sha256(path.read_bytes()).hexdigest()
        except OSError:
            actual = None
        if actual != digest:
            state = ("missing" if actual is None else
                     f"changed since generation (sha256 {actual[:12]}…, meta.json {str(digest)[:12]}…)")
            raise InputError(f"{path}: {state}; regenerate with `{regenerate_command(folder, meta)}`")


def open_checked_library(path: Path, folder: Path, meta: dict) -> ctypes.CDLL:
    """Load the library ``path`` of the generated ``folder`` and check that its
    ``<prefix>_spec_sha256()`` is meta.json's ``spec_sha256``.

    The dynamic loader hands back a library already loaded from the same path even when
    the file has been replaced since (a folder regenerated in this process); a library
    whose hash differs is therefore loaded once more through a private copy of the file
    before it is refused.

    Raises:
        OSError, AttributeError: not loadable, or no ``<prefix>_spec_sha256``.
        InputError: the hashes differ (the message gives the command that regenerates
            the folder).
    """
    prefix, expected = meta_prefix(meta), meta["spec_sha256"]
    resolved = Path(path).resolve()
    library = ctypes.CDLL(str(resolved))
    embedded = _spec_hash(library, prefix)
    if embedded != expected:
        with tempfile.TemporaryDirectory(prefix="symosc-reload-") as private:
            copy = Path(private) / resolved.name
            shutil.copyfile(resolved, copy)
            library = ctypes.CDLL(str(copy))  # stays mapped after the copy is removed
        embedded = _spec_hash(library, prefix)
    if embedded != expected:
        raise InputError(f"{path}: spec hash {embedded[:12]}… does not match meta.json ({expected[:12]}…); "
                         f"regenerate with `{regenerate_command(folder, meta)}`")
    return library


def _spec_hash(library: ctypes.CDLL, prefix: str) -> str:
    stamp = getattr(library, f"{prefix}_spec_sha256")
    stamp.restype = ctypes.c_char_p
    return stamp().decode()


def load_folder(folder: str | Path) -> Controller:
    """Load a generated folder, building its library first if it is missing.

    Safe from several threads or processes at once: a missing library appears in the
    folder whole (:func:`~symosc.codegen.build.compile_library`).

    Raises:
        InputError: no meta.json; generated sources changed since generation (or an
            older generation without their hashes); the library's spec hash differs
            from meta.json. The message gives the command that regenerates the folder.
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
    except (json.JSONDecodeError, KeyError, TypeError) as error:
        raise InputError(f"{meta_path}: malformed meta.json ({error})") from None
    check_sources(folder, meta)
    if not library_path.is_file():
        compile_library(folder / f"{prefix}.c", library_path, expected)
    try:
        library = open_checked_library(library_path, folder, meta)
    except (OSError, AttributeError) as error:
        raise InputError(f"{library_path}: not a symosc library ({error})") from None
    return Controller(folder, meta, library)
