"""The Pinocchio C++ baseline of ``symosc bench``: the same ``osc`` torque, hand-written.

``templates/pinocchio_osc.cpp.j2`` is a C++ program computing the single-task ``osc``
torque as a Pinocchio expert would, with two passes over the tree per call: ``crba``
with ``Convention::WORLD`` (M, and the world joint Jacobians, placements and centroidal
map it leaves in ``data``: the frame Jacobian by ``getFrameJacobian`` and the gravity
torque g = −A_g,linᵀ g₀ come from them, no further pass), one ``nonLinearEffects`` (h,
and the velocities and accelerations for J̇q̇), the tree-sparse M = U D Uᵀ of
``cholesky::decompose`` and a fixed-size Eigen LLT of Λ⁻¹. It is built once, header-only,
from the ``pin`` wheel's headers (``<site-packages>/cmeel.prefix/include``) and Eigen (the
``cmeel-eigen`` wheel or ``/usr/include/eigen3``), and cached like the generated
libraries. The robot is handed to it as a text file written from symosc's (reduced)
Pinocchio model, so both sides use exactly the same kinematics and inertias.

The same program also computes every output of the single-task ``opspace`` function
(:data:`OPSPACE_OUTPUTS`, :func:`run_opspace_baseline`), so that function has a C++
counterpart doing the same work, checked output by output.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import jinja2
import numpy as np

from symosc import __version__
from symosc._paths import templates_dir
from symosc.benchmarking.states import baseline_applies, flat_column_major, split_column_major
from symosc.benchmarking.timing import run_timed
from symosc.codegen.build import cache_dir, find_program, first_error, machine_key, tuning_flags
from symosc.errors import InputError
from symosc.robot import RobotModel

#: Flags of the baseline build: the generated code's optimisation level, no -ffast-math
#: (plus the non-level flags of ``$SYMOSC_OPT``, as the generated code gets them).
CXX_FLAGS = ("-O3", "-DNDEBUG", "-std=c++17")
#: Pinocchio's exported compile definitions (its CMake config), needed header-only.
PINOCCHIO_DEFINES = ("-DBOOST_MPL_LIMIT_LIST_SIZE=30", "-DBOOST_MPL_LIMIT_VECTOR_SIZE=30",
                     "-DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS", "-DBOOST_FUSION_INVOKE_MAX_ARITY=12")
SUPPORTED_JOINTS = {"RX", "RY", "RZ", "PX", "PY", "PZ", "RevoluteUnaligned", "PrismaticUnaligned"}


class BaselineUnavailable(RuntimeError):
    """The C++ baseline cannot be built here (no headers, no C++ compiler, ...)."""


def include_dirs() -> list[Path]:
    """Pinocchio, Boost and Eigen header folders, or raise :class:`BaselineUnavailable`."""
    prefix = Path(sys.prefix)
    candidates = []
    try:
        import pinocchio

        path = Path(pinocchio.__file__).resolve()
        candidates += [p for p in path.parents if p.name == "cmeel.prefix"]
    except ImportError:  # pragma: no cover - pin is a dependency
        pass
    import site

    candidates += [Path(s) / "cmeel.prefix" for s in site.getsitepackages()]
    candidates.append(prefix / "cmeel.prefix")
    include = next((c / "include" for c in candidates if (c / "include" / "pinocchio" / "multibody.hpp").is_file()), None)
    if include is None:
        raise BaselineUnavailable("Pinocchio C++ headers not found (pip install pin)")
    eigen = next((e for e in (include / "eigen3", Path("/usr/include/eigen3"), Path("/usr/local/include/eigen3"))
                  if (e / "Eigen" / "Cholesky").is_file()), None)
    if eigen is None:
        raise BaselineUnavailable("Eigen headers not found (pip install cmeel-eigen, or apt-get install libeigen3-dev)")
    return [include, eigen]


def find_cxx() -> str:
    """The C++ compiler: ``$CXX``, else ``c++``, ``g++`` or ``clang++`` on PATH.

    Raises:
        BaselineUnavailable: none found.
    """
    return find_program("CXX", ("c++", "g++", "clang++"), BaselineUnavailable,
                        "no C++ compiler found (install g++ or set CXX)")


def render_baseline(program: str, stages: bool = False) -> str:
    """C++ source of the baseline ``templates/<program>.cpp.j2`` (``stages``: with the stage
    exits of :func:`build_baseline`)."""
    environment = jinja2.Environment(loader=jinja2.FileSystemLoader(str(templates_dir())), keep_trailing_newline=True)
    return environment.get_template(f"{program}.cpp.j2").render(symosc_version=__version__, stages=stages)


def build_baseline(progress=None, program: str = "pinocchio_osc", stages: bool = False) -> Path:
    """Compile (or reuse from the cache) a baseline program; returns its path.

    Args:
        progress: callable(str) for progress lines, or None.
        program: the template ``templates/<program>.cpp.j2`` (it may include
            ``pinocchio_model.hpp.j2``, the model reader and timing loop they share).
        stages: render the template's stage exits (``pinocchio_wu``: the law returns after
            stage ``$SYMOSC_STOP_AFTER``; ``benchmarks/wu_cpp_stages.py``), a separate build.

    Raises:
        BaselineUnavailable: headers or compiler missing, or the build failed.
    """
    source = render_baseline(program, stages)
    cxx = find_cxx()
    includes = include_dirs()
    command_tail = [*CXX_FLAGS, *tuning_flags(), *PINOCCHIO_DEFINES, *[f"-I{p}" for p in includes]]
    key = hashlib.sha256((source + cxx + " ".join(command_tail)).encode() + machine_key(tuple(command_tail))).hexdigest()[:16]
    binary = cache_dir() / f"{program}-{key}"
    if binary.is_file():
        return binary
    binary.parent.mkdir(parents=True, exist_ok=True)
    if progress:
        progress("building the Pinocchio C++ baseline (header-only, minutes, once)")
    with tempfile.TemporaryDirectory(prefix="symosc-pin-") as work:
        cpp = Path(work, f"{program}.cpp")
        cpp.write_text(source)
        temporary = Path(work, program)
        result = subprocess.run([cxx, *command_tail, "-o", str(temporary), str(cpp)], capture_output=True, text=True)
        if result.returncode != 0:
            raise BaselineUnavailable(f"C++ baseline build failed: {first_error(result.stderr)[:300]}")
        os.replace(temporary, binary)
    return binary


def _numbers(values) -> str:
    return " ".join(repr(float(v)) for v in np.asarray(values, dtype=float).ravel())


def joints_text(robot: RobotModel) -> list[str]:
    """The joints of the baseline's model file (``read_joints`` of ``pinocchio_model.hpp.j2``):
    their count, then per joint kind, parent, axis, placement, mass, lever and inertia.

    Raises:
        BaselineUnavailable: a joint kind the baseline does not implement.
    """
    model = robot.model
    lines = [str(model.njoints - 1)]
    for j in range(1, model.njoints):
        kind = model.joints[j].shortname().removeprefix("JointModel")
        if kind not in SUPPORTED_JOINTS:
            raise BaselineUnavailable(f"joint '{model.names[j]}': {kind} joints are not in the C++ baseline")
        axis = np.asarray(getattr(model.joints[j], "axis", np.zeros(3)), dtype=float)
        placement = model.jointPlacements[j]
        inertia = model.inertias[j]
        lines.append(" ".join([kind, str(model.parents[j]), _numbers(axis), _numbers(placement.rotation),
                               _numbers(placement.translation), repr(float(inertia.mass)),
                               _numbers(inertia.lever), _numbers(inertia.inertia)]))
    return lines


def frame_text(robot: RobotModel, frame: str) -> str:
    """A frame of the model file: parent joint, placement rotation (row-major) and translation."""
    model = robot.model
    data = model.frames[model.getFrameId(frame)]
    return " ".join([str(data.parentJoint), _numbers(data.placement.rotation), _numbers(data.placement.translation)])


def model_text(robot: RobotModel) -> str:
    """The baseline's model file: joints, placements, inertias, task frame and rows.

    Raises:
        BaselineUnavailable: a joint kind or task the baseline does not implement.
    """
    task = robot.tasks[0] if robot.tasks else None
    if not baseline_applies(robot):
        raise BaselineUnavailable("the C++ baseline implements one frame task (pose, position or orientation)")
    lines = joints_text(robot)
    lines.append(frame_text(robot, task.frame))
    lines.append(_numbers(robot.model.gravity.linear))
    lines.append(" ".join([str(len(task.rows)), *[str(r) for r in task.rows]]))
    return "\n".join(lines) + "\n"


#: Order of the tau inputs in the baseline's state file.
STATE_ORDER = ("q", "dq", "x1_d", "R1_d", "v1_d", "a1_d", "kp1", "kd1", "q_rest", "kp_null", "kd_null")


def run_program(binary: Path, arguments: list[str], text: str, states: np.ndarray, size: int, repeats: int,
                iterations: int, keep: Path | None = None):
    """Run a baseline program: ``binary *arguments MODEL STATES OUT REPEATS ITERATIONS``.

    Args:
        text: the model file's text.
        states: (N, per state) doubles, the states file.
        size: doubles per state of the result (nv for a torque).
        keep: a folder to keep the files in; a fourth result is then a callable timing
            the program again → (median, best) ns.

    Returns:
        (median ns/call, best ns/call, the result (N, size) of the first pass[, rerun]).

    Raises:
        InputError: the program failed (one line, its message).
    """
    context = tempfile.TemporaryDirectory(prefix="symosc-pin-run-") if keep is None else contextlib.nullcontext(keep)
    with context as work:
        work = Path(work)
        model_file, states_file, out_file = (work / n for n in ("model.txt", "states.bin", "tau.bin"))
        model_file.write_text(text)
        np.ascontiguousarray(states, dtype=float).tofile(states_file)
        command = [str(binary), *arguments, str(model_file), str(states_file), str(out_file), str(repeats),
                   str(iterations)]
        try:
            median, best = run_timed(command)
        except subprocess.CalledProcessError as error:
            raise InputError(f"Pinocchio C++ baseline failed: {error.stderr.strip()[:300]}") from None
        tau = np.fromfile(out_file).reshape(len(states), size)
    if keep is not None:
        return median, best, tau, lambda: run_timed(command)
    return median, best, tau


def run_baseline(robot: RobotModel, inputs: dict[str, np.ndarray], repeats: int, iterations: int,
                 progress=None, keep: Path | None = None):
    """Time the ``osc`` baseline on the states ``inputs`` ({name: (N, rows, cols)}).

    Args:
        keep: a folder to keep the model and states in; a fourth result is then a
            callable timing the baseline again → (median, best) ns.

    Returns:
        (median ns/call, best ns/call, tau (N, nv) of the first pass[, rerun]).
    """
    binary = build_baseline(progress)
    text = model_text(robot)
    states = states_file(inputs, [name for name in STATE_ORDER if name in inputs])
    return run_program(binary, [], text, states, robot.nv, repeats, iterations, keep)


def states_file(inputs: dict[str, np.ndarray], names: list[str]) -> np.ndarray:
    """The baseline's states file: per state the inputs ``names``, each column-major."""
    values = {name: np.asarray(inputs[name], dtype=float) for name in names}
    ports = [{"name": name, "shape": [len(values[name][0]), -1]} for name in names]  # (N, rows) or (N, rows, cols)
    return flat_column_major(values, ports)


#: The outputs of the single-task ``opspace`` function, in its order (``status`` aside),
#: that ``pinocchio_osc opspace`` computes.
OPSPACE_OUTPUTS = ("M", "h", "g", "J1", "dJdq1", "Lambda1", "mu1", "p1", "Jbar1", "N1", "N2", "Jstack", "Jstack_inv")


def run_opspace_baseline(robot: RobotModel, entry: dict, inputs: dict[str, np.ndarray], repeats: int,
                         iterations: int, progress=None, keep: Path | None = None):
    """Time the C++ computing every output of the ``opspace`` function ``entry`` (its
    meta.json entry) on the states ``inputs`` ({name: (N, rows, cols)}).

    Args:
        keep: a folder to keep the model and states in; a fourth result is then a
            callable timing the baseline again → (median, best) ns.

    Returns:
        (median ns/call, best ns/call, {output name: (N, rows, cols)} of the first
        pass[, rerun]).

    Raises:
        BaselineUnavailable: the function's outputs are not :data:`OPSPACE_OUTPUTS` (more
            than one task), or the robot is not one the baseline implements.
    """
    ports = [port for port in entry["outputs"] if port["name"] != "status"]
    if tuple(port["name"] for port in ports) != OPSPACE_OUTPUTS:
        raise BaselineUnavailable("the C++ opspace baseline implements the outputs of one frame task")
    text = model_text(robot)
    binary = build_baseline(progress)
    states = states_file(inputs, ["q", "dq"])
    size = sum(rows * cols for rows, cols in (port["shape"] for port in ports))
    median, best, flat, *rerun = run_program(binary, ["opspace"], text, states, size, repeats, iterations, keep)
    return (median, best, split_column_major(flat, ports), *rerun)
