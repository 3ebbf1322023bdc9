"""Stage 5b: generated C → shared library, with the system C compiler.

Libraries (and the object files timing harnesses link against) are cached by the
SHA-256 of (C source, compiler, flags) under ``$SYMOSC_CACHE`` (default
``~/.cache/symosc``), so regenerating unchanged code does not recompile.
"""

from __future__ import annotations

import hashlib
import os
import shlex
import shutil
import subprocess
import sys
import tempfile
import uuid
from pathlib import Path

from symosc.errors import InputError

#: Compiler flags, recorded in meta.json. No -ffast-math: results stay IEEE-exact.
BUILD_FLAGS = ("-O3", "-fPIC", "-shared", "-std=c99")
#: C files larger than this compile with -Os instead of -O3: their functions are
#: instruction-fetch bound (100+ kB of straight-line code), and smaller code runs faster
#: (17-DOF G1 and 32-DOF Talos torque: -6 to -8 %; the Panda's 0.6 MB file: +7 % with
#: -Os, so it keeps -O3). -Os also compiles faster.
LARGE_SOURCE_BYTES = 1_200_000


def default_flags(source_bytes: int, environment: bool = True) -> tuple[str, ...]:
    """Flags for a C file of ``source_bytes``: :data:`BUILD_FLAGS`, with the optimisation
    flags from ``$SYMOSC_OPT`` (split like a shell line, e.g. ``-O2`` or
    ``-Os -march=native``), else -Os above :data:`LARGE_SOURCE_BYTES`.
    The compiler is ``$CC`` (gcc, clang, ...)."""
    override = _opt_flags() if environment else []
    level = override or ["-Os" if source_bytes > LARGE_SOURCE_BYTES else BUILD_FLAGS[0]]
    return (*level, *BUILD_FLAGS[1:])


def object_flags(flags: tuple[str, ...]) -> tuple[str, ...]:
    """``flags`` without ``-shared -fPIC``: for an object file or program (timing harnesses)."""
    return tuple(f for f in flags if f not in ("-shared", "-fPIC"))


def tuning_flags() -> list[str]:
    """The ``$SYMOSC_OPT`` flags other than the -O level (e.g. ``-march=native``), which
    the Pinocchio C++ baseline of ``symosc bench`` is built with too, for a fair ratio."""
    return [flag for flag in _opt_flags() if not flag.startswith("-O")]


def _opt_flags() -> list[str]:
    """``$SYMOSC_OPT`` split like a shell line."""
    return shlex.split(os.environ.get("SYMOSC_OPT", ""))


def machine_key(flags: tuple[str, ...]) -> bytes:
    """The CPU's identity when ``flags`` choose the instruction set: ``-march=...``,
    ``-mcpu=...``, ``-mavx2``, ``-mfma`` and any other ``-m`` option (``-mtune`` included,
    to keep the rule simple), so a cache shared between machines (a network home folder)
    never hands a library with instructions one CPU has to another that lacks them."""
    if not any(flag.startswith("-m") for flag in flags):
        return b""
    import platform

    try:
        lines = Path("/proc/cpuinfo").read_bytes().splitlines()
    except OSError:
        lines = []
    cpu = next((line for line in lines if line.startswith((b"flags", b"Features"))), b"")
    return platform.machine().encode() + cpu


def library_name(prefix: str) -> str:
    """File name of the shared library of ``prefix`` on this platform."""
    return f"lib{prefix}" + (".dylib" if sys.platform == "darwin" else ".so")


def find_program(variable: str, defaults: tuple[str, ...], error: type[Exception], message: str) -> str:
    """A program (compiler): ``$variable`` if set, else the first of ``defaults`` on PATH.

    Args:
        variable: environment variable naming the program (``CC``, ``CXX``).
        defaults: program names tried in order when it is unset.
        error: exception type raised when none is found.
        message: its text; ``{tried}`` is replaced by the names tried.

    Raises:
        error: none found.
    """
    candidates = [os.environ[variable]] if os.environ.get(variable) else list(defaults)
    for candidate in candidates:
        path = shutil.which(candidate)
        if path:
            return path
    raise error(message.format(tried=", ".join(candidates)))


def find_compiler() -> str:
    """The C compiler: ``$CC``, else ``cc``, ``gcc`` or ``clang`` on PATH.

    Raises:
        InputError: none found.
    """
    return find_program("CC", ("cc", "gcc", "clang"), InputError,
                        "no C compiler found (tried {tried}): install gcc or set CC")


def first_error(stderr: str) -> str:
    """The first line of a compiler's ``stderr`` mentioning an error, else all of it."""
    return next((line for line in stderr.splitlines() if "error" in line), stderr.strip())


def cache_dir() -> Path:
    """Folder of cached libraries."""
    return Path(os.environ.get("SYMOSC_CACHE", Path.home() / ".cache" / "symosc"))


def compile_library(c_file: Path, library: Path, spec_sha256: str, flags: tuple[str, ...] | None = None) -> Path:
    """Compile ``c_file`` into ``library`` (copied from the cache when already built).

    The library appears whole: it is copied to a temporary file in its folder, which
    then replaces ``library`` in one rename, so a concurrent loader never opens a
    half-written file (and a library already loaded keeps its own, unchanged file).

    Args:
        c_file: generated C file.
        library: destination path of the shared library.
        spec_sha256: the spec hash (part of the cache key).
        flags: compiler flags (default :func:`default_flags` of the file's size).

    Returns:
        ``library``.

    Raises:
        InputError: no compiler, or the compiler failed (its first error line is shown).
    """
    cached = _cached_build(c_file, spec_sha256, flags, library.suffix, ("-lm",))
    temporary = library.with_name(f".{library.name}-{uuid.uuid4().hex[:16]}")
    try:
        shutil.copyfile(cached, temporary)  # a new file: the default mode, as a plain copy
        os.replace(temporary, library)
    except BaseException:
        temporary.unlink(missing_ok=True)
        raise
    return library


def compile_object(c_file: Path, spec_sha256: str, flags: tuple[str, ...]) -> Path:
    """Compile ``c_file`` with ``flags`` and ``-c`` into an object file in the cache
    (reused when already built), e.g. to link timing harnesses against.

    Returns:
        the cached object file (shared: do not modify it).

    Raises:
        InputError: no compiler, or the compiler failed (its first error line is shown).
    """
    return _cached_build(c_file, spec_sha256, (*flags, "-c"), ".o", ())


def _cached_build(c_file: Path, spec_sha256: str, flags: tuple[str, ...] | None, suffix: str,
                  libraries: tuple[str, ...]) -> Path:
    """The cached output (``suffix``) of compiling ``c_file`` with ``flags``, built if missing.

    The cache key is the SHA-256 of the C source and the local headers it includes, the
    compiler, the flags and (for ``-march=native`` and the like) the CPU.
    """
    compiler = find_compiler()
    source = Path(c_file).read_bytes()
    flags = tuple(flags) if flags is not None else default_flags(len(source))
    for included in _local_includes(c_file, source):
        source += included
    key = hashlib.sha256(source + compiler.encode() + " ".join(flags).encode() + machine_key(flags)).hexdigest()
    cached = cache_dir() / f"{spec_sha256[:16]}-{key[:16]}{suffix}"
    if not cached.is_file():
        cached.parent.mkdir(parents=True, exist_ok=True)
        handle, temporary = tempfile.mkstemp(dir=cached.parent, suffix=suffix)
        os.close(handle)
        command = [compiler, *flags, "-o", temporary, str(c_file), *libraries]
        result = subprocess.run(command, capture_output=True, text=True)
        if result.returncode != 0:
            os.unlink(temporary)
            raise InputError(f"{c_file}: C compiler {compiler} failed: {first_error(result.stderr)[:300]}")
        os.replace(temporary, cached)
    return cached


def _local_includes(c_file: Path, source: bytes) -> list[bytes]:
    """Bytes of the files ``c_file`` includes with ``#include "name"`` from its folder."""
    import re

    names = re.findall(rb'^#include "([^"/]+)"', source, flags=re.M)
    return [(Path(c_file).parent / n.decode()).read_bytes() for n in names
            if (Path(c_file).parent / n.decode()).is_file()]
