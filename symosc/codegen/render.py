"""Stage 5a: :class:`ControllerSpec` → generated folder (C, header, meta.json).

The folder ``<out>/<robot>/<controller>/`` is written in a temporary sibling folder and
renamed into place, so a failure never leaves a partial folder. Output bytes depend only
on the spec: no paths, timestamps or host names.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import json
import os
import re
import shutil
import tempfile
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import casadi as ca
import jinja2

from symosc import __version__
from symosc._paths import templates_dir
from symosc.codegen.emit import Dag, build_dag, compute_count, replace_bodies
from symosc.codegen.guard import guard_wrappers, header_macros, status_meta
from symosc.codegen.lanes import lane_code
from symosc.controllers.spec import ControllerSpec, FunctionSpec, Port

CODEGEN_OPTIONS = {"with_header": True, "verbose": False, "casadi_int": "long long int", "casadi_real": "double"}


def tool_versions() -> dict:
    """Versions of the tools whose output or parsing the generated code depends on."""
    versions = {"casadi": ca.__version__}
    for package in ("pin", "example-robot-data"):
        try:
            versions[package] = version(package)
        except PackageNotFoundError:
            versions[package] = "not installed"
    return versions


def _environment() -> jinja2.Environment:
    return jinja2.Environment(loader=jinja2.FileSystemLoader(str(templates_dir())),
                              undefined=jinja2.StrictUndefined, keep_trailing_newline=True)


def _casadi_sources(spec: ControllerSpec, dags: list[Dag], lane_bodies: dict) -> tuple[str, str]:
    """The CasADi-generated C body and header of all functions of ``spec`` (bodies
    re-emitted from ``dags``, the :func:`~symosc.codegen.emit.build_dag` of each, or
    from ``lane_bodies``, {C name: 2-lane body})."""
    generator = ca.CodeGenerator(spec.prefix, CODEGEN_OPTIONS)
    for function in spec.functions:
        generator.add(function.function)
    with tempfile.TemporaryDirectory(prefix="symosc-cg-") as folder:
        generator.generate(folder + os.sep)
        body = Path(folder, spec.prefix + ".c").read_text()
        body = replace_bodies(body, [(f.name, f.function, dag) for f, dag in zip(spec.functions, dags)],
                              lane_bodies)
        header = Path(folder, spec.prefix + ".h").read_text()
    # CasADi's empty ``<name>_release(int mem) {}`` would fail -Wextra -Werror builds.
    body = re.sub(r"(_release\(int mem\) \{\n)\}", r"\1  (void)mem;\n}", body)
    return guard_wrappers(body, spec), header


def _port(port: Port) -> dict:
    entry = {"name": port.name, "shape": list(port.shape), "doc": port.doc}
    if port.default is not None:
        entry["default"] = list(port.default)
    return entry


def _function_meta(function: FunctionSpec) -> dict:
    """The function's meta.json entry: name, role, size, ports, then its own ``meta``."""
    entry = {
        "name": function.name,
        "role": function.role,
        "instructions": int(function.function.n_instructions()),
        "inputs": [_port(p) for p in function.inputs],
        "outputs": [_port(p) for p in function.outputs],
    }
    clash = sorted(set(entry) & set(function.meta))
    if clash:
        raise ValueError(f"function {function.name}: meta keys {clash} would replace its meta.json entries")
    return {**entry, **function.meta}


def spec_digest(spec: ControllerSpec, body: str) -> str:
    """SHA-256 of everything the generated code depends on, including its C body."""
    robot = spec.robot
    payload = {
        "symosc_version": __version__,
        "tools": tool_versions(),
        "robot": robot.name,
        "source_sha256": robot.source_sha256,
        "controller": spec.controller,
        "config": spec.config,
        "codegen": CODEGEN_OPTIONS,
        "body_sha256": hashlib.sha256(body.encode()).hexdigest(),
    }
    return hashlib.sha256(json.dumps(payload, sort_keys=True).encode()).hexdigest()


def render(spec: ControllerSpec) -> dict[str, str]:
    """Render the generated files of ``spec`` in memory: {file name: text}.

    Returns:
        ``<prefix>.c``, ``<prefix>.h`` and ``meta.json``.
    """
    from symosc.codegen.build import default_flags, library_name

    # One DAG per function, shared by the single-call and batch code; functions with a
    # lock-step build (mirrored arms or legs) get 2-lane single-call code, and batch
    # kernels from the same DAG, so the two agree bit for bit.
    plain = [build_dag(f.function) for f in spec.functions]
    lanes = {}
    for f, dag in zip(spec.functions, plain):
        code = lane_code(f.lanes, compute_count(dag)) if f.lanes is not None else None
        if code is not None:
            lanes[f.name] = code
    dags = [lanes[f.name].dag if f.name in lanes else dag for f, dag in zip(spec.functions, plain)]
    body, header = _casadi_sources(spec, dags, {name: code.body for name, code in lanes.items()})
    digest = spec_digest(spec, body)
    robot = spec.robot
    context = {
        "symosc_version": __version__, "robot": robot.name, "controller": spec.controller,
        "spec_sha256": digest, "source_sha256": robot.source_sha256, "prefix": spec.prefix,
    }
    environment = _environment()
    stamp = environment.get_template("header.c.j2")
    from symosc.codegen.batch import BATCH_FLAGS, render_batch

    batch_text, needs_single = render_batch(
        spec, digest, "/* symosc: batch-major kernels, compiled only with -DSYMOSC_BATCH (see meta.json batch). */",
        dags)
    single = body + environment.get_template("api.c.j2").render(context)
    if not needs_single:
        single = "#ifndef SYMOSC_BATCH\n" + single + "#endif /* SYMOSC_BATCH */\n"
    c_text = (stamp.render(context, file=spec.prefix + ".c") + single
              + "\n#ifdef SYMOSC_BATCH\n" + batch_text + "#endif /* SYMOSC_BATCH */\n")
    h_text = (stamp.render(context, file=spec.prefix + ".h") + header
              + environment.get_template("api.h.j2").render(context) + header_macros())
    meta = {
        "symosc_version": __version__,
        "spec_sha256": digest,
        "tools": tool_versions(),
        "robot": {
            "name": robot.name,
            "source_sha256": robot.source_sha256,
            "nq": robot.nq,
            "nv": robot.nv,
            "joint_names": list(robot.joint_names),
            "task_frames": [task.frame for task in robot.tasks if task.frame],
            "effort_limits": [x if x != float("inf") else None for x in robot.effort_limits.tolist()],
            "control_dt": robot.control_dt,
        },
        "controller": spec.controller,
        "config": spec.config,
        "library": library_name(spec.prefix),
        "build": {"flags": list(default_flags(len(c_text.encode()), environment=False))},
        "batch": {"source": spec.prefix + ".c", "library": library_name(spec.prefix + "_batch"),
                  "flags": list(BATCH_FLAGS)},
        "conventions": {
            "jacobians": "frame origin, world axes (LOCAL_WORLD_ALIGNED), rows linear then angular",
            "orientation_error": "log3(R_d R^T), world axes",
            "matrices": "column-major",
            "quaternions": "x, y, z, w (Pinocchio order) where a joint uses them",
        },
        "files": {spec.prefix + ".c": hashlib.sha256(c_text.encode()).hexdigest(),
                  spec.prefix + ".h": hashlib.sha256(h_text.encode()).hexdigest()},
        "status_bits": status_meta(),
        "functions": [_function_meta(f) for f in spec.functions],
    }
    meta_text = json.dumps(meta, indent=2, ensure_ascii=False) + "\n"
    return {spec.prefix + ".c": c_text, spec.prefix + ".h": h_text, "meta.json": meta_text}


def write_folder(files: dict[str, str], folder: Path, build: bool = True) -> Path:
    """Write ``files`` to ``folder`` atomically, optionally compiling the library first.

    The files (and library) are written to a temporary sibling folder, which then
    replaces ``folder``; on any error the temporary folder is removed and ``folder`` is
    left as it was. Writers of the same ``folder`` (threads or processes, e.g. two
    ``symosc generate`` at once) build in folders of their own and replace ``folder``
    one at a time (:func:`_replace_folder`): the last one's complete folder remains,
    and no temporary folder.
    """
    from symosc.codegen.build import compile_library

    folder = Path(folder)
    created = [p for p in (folder.parent, *folder.parent.parents) if not p.exists()]
    folder.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{folder.name}-", dir=folder.parent))
    staging.chmod(0o755)
    try:
        for name, text in files.items():
            (staging / name).write_text(text)
        if build:
            meta = json.loads(files["meta.json"])
            c_file = next(staging / n for n in files if n.endswith(".c"))
            compile_library(c_file, staging / meta["library"], meta["spec_sha256"])
        _replace_folder(staging, folder)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        for parent in created:  # innermost first: remove only the folders this call made
            if parent.is_dir() and not any(parent.iterdir()):
                parent.rmdir()
        raise
    return folder


def _replace_folder(staging: Path, folder: Path) -> None:
    """Rename ``staging`` to ``folder``, moving an existing ``folder`` aside first (a
    rename cannot replace a non-empty folder), under :func:`_folder_lock`; on failure
    the previous ``folder`` is put back."""
    with _folder_lock(folder):
        backup = None
        try:
            if folder.exists():
                backup = Path(tempfile.mkdtemp(prefix=f".{folder.name}-old-", dir=folder.parent))
                os.replace(folder, backup / folder.name)
            os.replace(staging, folder)
        except BaseException:
            if backup is not None and (backup / folder.name).exists() and not folder.exists():
                os.replace(backup / folder.name, folder)
            raise
        finally:
            if backup is not None:
                shutil.rmtree(backup, ignore_errors=True)


@contextlib.contextmanager
def _folder_lock(folder: Path):
    """Hold the exclusive lock of replacing ``folder``, between threads and processes.

    An ``flock`` on the file ``.<name>.lock`` beside ``folder``, which the holder
    deletes before it releases the lock, so none is left behind. A writer that waited
    on a lock file deleted meanwhile finds the path no longer names the file it locked
    and starts again; so at most one writer holds the lock of the file the path names.
    """
    path = folder.parent / f".{folder.name}.lock"
    while True:
        descriptor = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(descriptor, fcntl.LOCK_EX)
            if os.path.samestat(os.fstat(descriptor), os.stat(path)):
                break
        except FileNotFoundError:  # deleted by the previous holder: start again
            pass
        except BaseException:
            os.close(descriptor)
            raise
        os.close(descriptor)
    try:
        yield
    finally:
        path.unlink(missing_ok=True)
        os.close(descriptor)  # releases the lock
