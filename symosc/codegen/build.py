"""Stage 5b: generated C → shared library, with the system C compiler.

Libraries are cached by the SHA-256 of (C source, compiler, flags) under
``$SYMOSC_CACHE`` (default ``~/.cache/symosc``), so regenerating unchanged code does not
recompile.
"""

from __future__ import annotations

import hashlib
import os
import shlex
import shutil
import subprocess
import sys
import tempfile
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


def tuning_flags() -> list[str]:
    """The ``$SYMOSC_OPT`` flags other than the -O level (e.g. ``-march=native``), which
    the Pinocchio C++ baseline of ``symosc bench`` is built with too, for a fair ratio."""
    return [flag for flag in _opt_flags() if not flag.startswith("-O")]


def _opt_flags() -> list[str]:
    """``$SYMOSC_OPT`` split like a shell line."""
    return shlex.split(os.environ.get("SYMOSC_OPT", ""))


def machine_key(flags: tuple[str, ...]) -> bytes:
    """The CPU's identity when ``flags`` tune for it (``-march=native``, ``-mcpu=native``),
    so a cache shared between machines never hands one machine's library to another."""
    if not any("native" in flag for flag in flags):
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


def find_compiler() -> str:
    """The C compiler: ``$CC``, else ``cc``, ``gcc`` or ``clang`` on PATH.

    Raises:
        InputError: none found.
    """
    candidates = [os.environ["CC"]] if os.environ.get("CC") else ["cc", "gcc", "clang"]
    for candidate in candidates:
        path = shutil.which(candidate)
        if path:
            return path
    raise InputError(f"no C compiler found (tried {', '.join(candidates)}): install gcc or set CC")


def cache_dir() -> Path:
    """Folder of cached libraries."""
    return Path(os.environ.get("SYMOSC_CACHE", Path.home() / ".cache" / "symosc"))


def compile_library(c_file: Path, library: Path, spec_sha256: str, flags: tuple[str, ...] | None = None) -> Path:
    """Compile ``c_file`` into ``library`` (copied from the cache when already built).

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
    compiler = find_compiler()
    source = Path(c_file).read_bytes()
    flags = tuple(flags) if flags is not None else default_flags(len(source))
    for included in _local_includes(c_file, source):
        source += included
    key = hashlib.sha256(source + compiler.encode() + " ".join(flags).encode() + machine_key(flags)).hexdigest()
    cached = cache_dir() / f"{spec_sha256[:16]}-{key[:16]}{library.suffix}"
    if not cached.is_file():
        cached.parent.mkdir(parents=True, exist_ok=True)
        handle, temporary = tempfile.mkstemp(dir=cached.parent, suffix=library.suffix)
        os.close(handle)
        command = [compiler, *flags, "-o", temporary, str(c_file), "-lm"]
        result = subprocess.run(command, capture_output=True, text=True)
        if result.returncode != 0:
            os.unlink(temporary)
            first = next((line for line in result.stderr.splitlines() if "error" in line), result.stderr.strip())
            raise InputError(f"{c_file}: C compiler {compiler} failed: {first[:300]}")
        os.replace(temporary, cached)
    shutil.copyfile(cached, library)
    return library


def _local_includes(c_file: Path, source: bytes) -> list[bytes]:
    """Bytes of the files ``c_file`` includes with ``#include "name"`` from its folder."""
    import re

    names = re.findall(rb'^#include "([^"/]+)"', source, flags=re.M)
    return [(Path(c_file).parent / n.decode()).read_bytes() for n in names
            if (Path(c_file).parent / n.decode()).is_file()]
