"""Stage 1: robot description → :class:`RobotModel`.

``load_robot`` reads a built-in robot (``robots/<name>/robot.toml``), a robot folder, a
URDF or an MJCF file, validates it (one-line errors naming the file and element), locks
the joints the metadata asks for, and returns the Pinocchio model, the numeric reference
of every later stage, with the task list and default gains.
"""

from __future__ import annotations

import hashlib
import reprlib
import tomllib
import xml.etree.ElementTree as ElementTree
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from symosc._paths import example_robot_data_dir, robots_dir
from symosc.errors import InputError, one_line
from symosc.inertia import check_model_inertias, check_model_numbers, check_model_size, check_urdf_inertials
from symosc.metadata import WRENCH_AXES, AdmittanceSpec, check_config, check_robot_toml, parse_admittance  # noqa: F401
from symosc.metadata import vector_field as _vector
from symosc.mjcf import model_from_mjcf
from symosc.urdf import distinct_frame_names, parse_urdf

#: Frame task kinds → the rows they keep of the 6-row frame Jacobian; ``euler``: of (α, β, γ).
TASK_KINDS = {"pose": (0, 1, 2, 3, 4, 5), "position": (0, 1, 2), "orientation": (3, 4, 5), "euler": (0, 1, 2)}
DEFAULT_ROBOT = "panda"


@dataclass(frozen=True)
class Task:
    """One operational-space task, in priority order within ``RobotModel.tasks``.

    Attributes:
        name: task name (used in input names and reports).
        kind: ``pose``, ``position``, ``orientation``, ``euler`` or ``joints``.
        frame: Pinocchio frame name (frame tasks), else ``""``.
        rows: for frame tasks, the rows kept of the 6-row frame Jacobian (0-2 linear, 3-5
            angular, world axes, origin of the frame); for ``euler`` tasks, the kept
            angles of O = (α, β, γ) (0-2, :mod:`symosc.symbolic.euler`); for joint tasks,
            velocity indices.
        kp: diagonal stiffness per row (1/s²), acceleration-level gain.
        kd: diagonal damping per row (1/s).
        convention: Euler convention of an ``euler`` task (``xyz``: R = Rz(γ)Ry(β)Rx(α),
            or ``zyz``); unused by other kinds.
    """

    name: str
    kind: str
    frame: str
    rows: tuple[int, ...]
    kp: tuple[float, ...]
    kd: tuple[float, ...]
    convention: str = "xyz"

    @property
    def dim(self) -> int:
        """Task dimension m_i."""
        return len(self.rows)

    @property
    def has_orientation(self) -> bool:
        """True when some kept row is angular (needs a rotation reference; an ``euler``
        task takes angles instead)."""
        return self.kind not in ("joints", "euler") and any(r >= 3 for r in self.rows)

    @property
    def has_position(self) -> bool:
        """True when some kept row is linear (needs a position reference)."""
        return self.kind not in ("joints", "euler") and any(r < 3 for r in self.rows)


@dataclass(frozen=True, eq=False)
class RobotModel:
    """A validated robot: Pinocchio model (locked joints removed) plus metadata.

    Attributes:
        name: robot name.
        source: the description file that was parsed.
        source_sha256: SHA-256 of the description and metadata bytes.
        model: Pinocchio model, the numeric reference (SI units; gravity -9.81 z for a
            URDF, MuJoCo's ``opt.gravity`` for an MJCF; ``armature`` on diag(M)).
        tasks: tasks in priority order; ``tasks[0].frame`` is "the task frame".
        q_rest: preferred configuration (nq), posture reference of Vuong eq. (32).
        q_start: initial configuration of simulations (nq).
        posture_kp, posture_kd: joint-space posture gains K_np (N·m/rad), K_nd (N·m·s/rad).
        control_dt: control period (s).
        effort_limits: |tau| limits per velocity index (N·m or N; inf when unknown).
        locked_joints: joints of the description fixed by ``buildReducedModel``.
        provenance: where the numbers come from.
        admittance: the ``[admittance]`` table, or None.
    """

    name: str
    source: Path
    source_sha256: str
    model: pin.Model
    tasks: tuple[Task, ...]
    q_rest: np.ndarray
    q_start: np.ndarray
    posture_kp: np.ndarray
    posture_kd: np.ndarray
    control_dt: float
    effort_limits: np.ndarray
    locked_joints: tuple[str, ...]
    provenance: str = ""
    admittance: AdmittanceSpec | None = None

    @property
    def nq(self) -> int:
        return self.model.nq

    @property
    def nv(self) -> int:
        return self.model.nv

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Names of the model's joints in input order (universe excluded)."""
        return tuple(self.model.names[1:])

    @property
    def floating_base(self) -> bool:
        return self.model.nq != self.model.nv


def builtin_robots() -> list[str]:
    """Names of the built-in robots (folders of ``robots/`` with a ``robot.toml``)."""
    return sorted(p.parent.name for p in robots_dir().glob("*/robot.toml"))


def load_robot(name_or_path: str | Path = DEFAULT_ROBOT, frame: str | None = None,
               floating_base: bool = False, config: str | Path | None = None) -> RobotModel:
    """Load a built-in robot, a robot folder, a URDF or an MJCF file.

    Args:
        name_or_path: built-in name (see :func:`builtin_robots`), folder holding a
            ``robot.toml``, or a ``.urdf`` / MJCF ``.xml`` file.
        frame: task frame for a bare URDF/MJCF (default: the last frame a joint moves); for a
            robot folder, replaces the first task's frame.
        floating_base: give a bare URDF a free-flyer root joint (nq = nv + 1); robot
            folders say ``floating_base = true`` in ``[robot]`` instead. MJCF files
            have a floating base when their robot's root body has a free joint. An MJCF
            is MuJoCo's compiled model (:mod:`symosc.mjcf`); its trees that carry no
            task frame are not part of the robot.
        config: a TOML file overriding the metadata: ``[robot]`` fields ``q_rest``,
            ``q_start``, ``control_dt``, ``effort_limits``, ``armature``; ``[[tasks]]``
            (replaces the task list); ``[posture]``; ``[admittance]`` (updates the
            robot's fields, or is the whole table). Same schema as ``robots/README.md``.

    Returns:
        The validated :class:`RobotModel`.

    Raises:
        InputError: missing/malformed file, unknown robot or frame, invalid inertia, bad
            metadata field.
    """
    try:
        return _load(name_or_path, frame, floating_base, config)
    except InputError as error:  # names from the files may hold line breaks: one line
        raise InputError(one_line(str(error))) from None


def _load(name_or_path: str | Path, frame: str | None, floating_base: bool,
          config: str | Path | None) -> RobotModel:
    text = str(name_or_path)
    path = Path(text)
    overrides = _read_config(Path(config)) if config is not None else None
    if text in builtin_robots():
        return _load_folder(robots_dir() / text, frame, overrides)
    if path.is_dir():
        if not (path / "robot.toml").is_file():
            raise InputError(f"{path}: no robot.toml in this folder")
        return _load_folder(path, frame, overrides)
    if path.suffix.lower() in (".urdf", ".xml", ".mjcf"):
        if not path.is_file():
            raise InputError(f"{path}: no such file")
        config_tasks = overrides[0].get("tasks", []) if overrides is not None else []
        model, description_raw = _parse_description(path, floating_base, _task_names(config_tasks, frame))
        meta = {"robot": {"name": path.stem}}
        return _finish(meta, path, model, frame, description_raw, overrides, locked=[])
    if path.suffix or "/" in text:
        raise InputError(f"{path}: no such robot file or folder (expected .urdf, .xml or a folder)")
    raise InputError(f"unknown robot '{text}' (built-in: {', '.join(builtin_robots())})")


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _read_toml(path: Path) -> tuple[dict, bytes]:
    if not path.is_file():
        raise InputError(f"{path}: no such file")
    raw = path.read_bytes()
    try:
        return tomllib.loads(raw.decode()), raw
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as error:
        raise InputError(f"{path}: malformed TOML: {error}") from None


def _read_config(path: Path) -> tuple[dict, bytes, Path]:
    """A --config file: validated overrides of the robot metadata."""
    config, raw = _read_toml(path)
    check_config(config, path)
    return config, raw, path


def _finish(meta: dict, source: Path, model: pin.Model, frame: str | None, raw: bytes,
            overrides: tuple | None, locked: list) -> RobotModel:
    """Apply --config overrides, then assemble the RobotModel."""
    robot = dict(meta.get("robot", {}))
    tasks, posture = meta.get("tasks", []), meta.get("posture", {})
    admittance = (meta["admittance"], robot.get("_toml", source)) if "admittance" in meta else None
    if overrides is not None:
        config, config_raw, config_path = overrides
        robot.update(config.get("robot", {}), _toml=config_path)
        tasks = config.get("tasks", tasks)
        posture = {**posture, **config.get("posture", {})}
        if "admittance" in config:
            admittance = ({**(admittance[0] if admittance else {}), **config["admittance"]}, config_path)
        raw = raw + b"\0config\0" + config_raw
    return _assemble(robot, source, model, tasks, frame, _sha256(raw), posture=posture, locked=locked,
                     admittance=admittance)


def _load_folder(folder: Path, frame: str | None, overrides: tuple | None = None) -> RobotModel:
    toml_path = folder / "robot.toml"
    meta, raw = _read_toml(toml_path)
    check_robot_toml(meta, toml_path)
    robot = meta["robot"]
    name = robot.get("name", folder.resolve().name)
    source = robot["source"]
    prefix = "example-robot-data:"
    if source.startswith(prefix):
        description = example_robot_data_dir() / source[len(prefix):]
    else:
        description = folder / source
    if not description.is_file():
        raise InputError(f"{toml_path}: field robot.source: no such file {description}")
    tasks = overrides[0].get("tasks", meta.get("tasks", [])) if overrides is not None else meta.get("tasks", [])
    locked, values = robot.get("locked_joints", []), robot.get("locked_values", {})
    model, description_raw = _parse_description(description, robot.get("floating_base", False),
                                                _task_names(tasks, frame), (locked, values, toml_path))
    meta = dict(meta, robot=dict(robot, name=name, _toml=toml_path))
    return _finish(meta, description, model, frame, description_raw + raw, overrides, locked)


def _task_names(tasks: list, frame: str | None) -> tuple[str, ...]:
    """Frame and joint names the tasks use (they choose the robot's trees in an MJCF)."""
    names = [frame] if frame is not None else []
    for task in tasks:
        if isinstance(task, dict):
            names += [task.get("frame")] + list(task.get("joints") or [])
    return tuple(n for n in names if isinstance(n, str))


def _parse_description(path: Path, floating_base: bool = False, keep: tuple[str, ...] = (),
                       lock: tuple | None = None) -> tuple[pin.Model, bytes]:
    """Parse a URDF with Pinocchio, or an MJCF with MuJoCo (:mod:`symosc.mjcf`), and
    validate its inertias.

    Args:
        path: the description file.
        floating_base: give a URDF a free-flyer root joint.
        keep: for an MJCF, the task frame/joint names whose trees are the robot.
        lock: ``(locked_joints, locked_values, robot.toml path)``: joints to fix (at
            their value, default 0); a URDF model is reduced by Pinocchio, an MJCF is
            built with them welded (:func:`symosc.mjcf.model_from_mjcf`).

    Returns:
        The model and the bytes of its source hash (the file's bytes, for an MJCF also
        the compiled model's arrays).
    """
    raw = path.read_bytes()
    try:
        raw.decode("utf-8")
    except UnicodeDecodeError as error:  # whatever the XML declaration says
        raise InputError(f"{path}: not UTF-8 text (byte {error.start}); the URDF and MJCF parsers read UTF-8") from None
    try:
        root = ElementTree.fromstring(raw)
    except ElementTree.ParseError as error:
        raise InputError(f"{path}: malformed XML: {error}") from None
    if root.tag == "mujoco":
        if floating_base:
            raise InputError(f"{path}: floating_base applies to URDF files (an MJCF robot floats on a <freejoint>)")
        names, values, _ = lock or ((), {}, None)
        try:
            model, raw = model_from_mjcf(path, keep, {name: values.get(name, 0.0) for name in names})
            check_model_size(path, model)
        except UnicodeDecodeError:  # a name in an <include>d file
            raise InputError(f"{path}: a name in the model is not UTF-8 text (an included file?)") from None
    elif root.tag == "robot":
        check_urdf_inertials(path, root, floating_base)
        model = check_model_size(path, parse_urdf(path, floating_base, unnamed=not root.get("name")))
        if lock is not None:
            model = _lock_joints(model, *lock)
        distinct_frame_names(model)
    else:
        raise InputError(f"{path}: root element <{root.tag}> is neither <robot> (URDF) nor <mujoco> (MJCF)")
    check_model_numbers(path, model)
    check_model_inertias(path, model)  # on the model symosc uses: locked joints are gone
    return model, raw


def _lock_joints(model: pin.Model, locked: list[str], values: dict, toml_path: Path) -> pin.Model:
    if not locked:
        return model
    q_ref = pin.neutral(model)
    ids = []
    for name in locked:
        if not model.existJointName(name):
            raise InputError(f"{toml_path}: field robot.locked_joints: no joint '{name}' in the model")
        joint_id = model.getJointId(name)
        ids.append(joint_id)
        if name in values:
            iq, nq = model.idx_qs[joint_id], model.nqs[joint_id]
            if nq > 2:
                raise InputError(f"{toml_path}: field robot.locked_values: joint '{name}' has {nq} coordinates; "
                                 "it is locked at its neutral configuration (give no value)")
            angle = float(values[name])  # rad or m; a continuous joint's q is (cos, sin)
            q_ref[iq:iq + nq] = (np.cos(angle), np.sin(angle)) if nq == 2 else angle
    return pin.buildReducedModel(model, ids, q_ref)


def _default_q(model: pin.Model) -> np.ndarray:
    """Neutral configuration, moved to mid-range where zero is outside the limits."""
    q = pin.neutral(model)
    lower, upper = model.lowerPositionLimit, model.upperPositionLimit
    finite = np.isfinite(lower) & np.isfinite(upper) & (upper > lower) & (np.abs(upper) < 1e10)
    outside = finite & ((q < lower) | (q > upper))
    q[outside] = 0.5 * (lower[outside] + upper[outside])
    return q


def _default_task(model: pin.Model, frame: str | None) -> dict:
    """The task of a bare URDF/MJCF: the pose (nv >= 6) or position of ``frame``, by
    default the model's last frame that a joint moves, keeping the rows its joints move
    independently (at most nv; orientation rows if no position row moves), so that the
    task inertia is not singular at every configuration."""
    if frame is None:
        moving = [f for f in model.frames if f.parentJoint > 0] or list(model.frames)
        frame = moving[-1].name
    groups = [TASK_KINDS["pose"]] if model.nv >= 6 else [TASK_KINDS["position"], TASK_KINDS["orientation"]]
    for candidates in groups:
        rows = _independent_rows(model, frame, candidates)
        if rows:
            break
    kind = "pose" if any(r < 3 for r in rows) and any(r >= 3 for r in rows) else \
        "orientation" if rows and rows[0] >= 3 else "position"
    components = [TASK_KINDS[kind].index(r) for r in rows]
    return {"name": "ee", "frame": frame, "kind": kind,
            "components": None if len(components) == len(TASK_KINDS[kind]) else components}


def _independent_rows(model: pin.Model, frame: str, candidates: tuple[int, ...]) -> list[int]:
    """The ``candidates`` rows of ``frame``'s Jacobian (LOCAL_WORLD_ALIGNED, linear rows
    first) that are linearly independent, in order, at most nv: greedy rank test
    (tolerance 1e-9 of the largest entry) at a random configuration of the joint-limit
    box that :func:`symosc.opspace.task_scales` samples too (seed 0; generic with
    probability one unless the box is a point)."""
    from symosc.opspace import _box_configuration  # opspace imports this module

    if not model.existFrame(frame):
        return list(candidates)  # _assemble names the unknown frame
    q = _box_configuration(model, np.random.default_rng(0))
    J = np.reshape(pin.computeFrameJacobian(model, model.createData(), q, model.getFrameId(frame),
                                            pin.LOCAL_WORLD_ALIGNED), (6, model.nv))
    tolerance = 1e-9 * float(np.abs(J).max())
    kept: list[int] = []
    for row in candidates:
        if len(kept) < model.nv and np.linalg.matrix_rank(J[kept + [row]], tol=tolerance) == len(kept) + 1:
            kept.append(row)
    return kept


def _parse_task(entry: dict, model: pin.Model, where: str, index: int) -> Task:
    from symosc.symbolic.euler import CONVENTIONS  # symosc.symbolic imports this module

    field = f"tasks[{index}]"
    kind = entry.get("kind", "pose")
    name = entry.get("name", f"task{index + 1}")
    convention = entry.get("convention", "xyz")
    if "convention" in entry and kind != "euler":
        raise InputError(f"{where}: field {field}.convention: only kind = \"euler\" tasks have one (kind is '{kind}')")
    if convention not in CONVENTIONS:
        raise InputError(f"{where}: field {field}.convention: unknown Euler convention '{convention}' "
                         f"({', '.join(CONVENTIONS)})")
    if kind == "joints":
        joints = entry.get("joints") or []
        if not joints or len(set(joints)) != len(joints):
            raise InputError(f"{where}: field {field}.joints: expected distinct joint names, "
                             f"got {reprlib.repr(joints)}")
        rows = []
        for joint in joints:
            if not model.existJointName(joint):
                raise InputError(f"{where}: field {field}.joints: no joint '{joint}' in the model")
            joint_id = model.getJointId(joint)
            rows.extend(range(model.idx_vs[joint_id], model.idx_vs[joint_id] + model.nvs[joint_id]))
        frame = ""
    elif kind in TASK_KINDS:
        frame = entry.get("frame", "")
        if not model.existFrame(frame):
            raise InputError(f"{where}: field {field}.frame: unknown frame '{frame}'")
        base = TASK_KINDS[kind]
        components = entry.get("components")
        if components is None:
            rows = list(base)
        else:
            valid = range(len(base))
            names = {"pose": "x y z linear, then x y z angular", "euler": "α β γ"}.get(kind, "x y z")
            if not components or any(c not in valid for c in components) or len(set(components)) != len(components):
                raise InputError(f"{where}: field {field}.components: {components} must be distinct "
                                 f"indices in 0..{len(base) - 1} ({names})")
            rows = [base[c] for c in sorted(components)]
    else:
        raise InputError(f"{where}: field {field}.kind: unknown task kind '{kind}' ({', '.join(TASK_KINDS)}, joints)")
    if not rows:
        raise InputError(f"{where}: field {field}: the task has no rows")
    kp = _vector(entry.get("kp"), len(rows), f"{field}.kp", where, default=100.0, lower=0.0)
    kd = _vector(entry.get("kd"), len(rows), f"{field}.kd", where, default=2.0 * np.sqrt(kp), lower=0.0)
    return Task(name=name, kind=kind, frame=frame, rows=tuple(int(r) for r in rows),
                kp=tuple(kp.tolist()), kd=tuple(kd.tolist()), convention=convention)


def _assemble(meta: dict, source: Path, model: pin.Model, tasks: list, frame: str | None,
              digest: str, posture: dict | None = None, locked: list | None = None,
              admittance: tuple[dict, Path] | None = None) -> RobotModel:
    where = meta.get("_toml", source)
    if frame is not None and not model.existFrame(frame):
        names = [f.name for f in model.frames if f.type in (pin.BODY, pin.OP_FRAME)]
        raise InputError(f"{source}: unknown frame '{frame}' (body frames: {', '.join(names[-6:])}, ...)")
    if not tasks:
        tasks = [_default_task(model, frame)]
    elif frame is not None:
        tasks = [dict(tasks[0], frame=frame)] + list(tasks[1:])
    parsed = tuple(_parse_task(t, model, str(where), i) for i, t in enumerate(tasks))
    q_default = _default_q(model)
    q_rest = _vector(meta.get("q_rest"), model.nq, "robot.q_rest", where, default=q_default)
    q_start = _vector(meta.get("q_start"), model.nq, "robot.q_start", where, default=q_rest)
    effort = np.asarray(model.effortLimit, dtype=float).copy()
    effort[(effort <= 0.0) | (effort > 1e10)] = np.inf
    if meta.get("effort_limits") is not None:
        effort = _vector(meta["effort_limits"], model.nv, "robot.effort_limits", where, lower=0.0, strict=True)
    if meta.get("armature") is not None:  # rotor inertia added to diag(M) (kg·m² or kg)
        model.armature = _vector(meta["armature"], model.nv, "robot.armature", where, lower=0.0)
    posture = posture or {}
    control_dt = float(meta.get("control_dt", 1e-3))
    if not (0.0 < control_dt < 1.0):
        raise InputError(f"{where}: field robot.control_dt: must be in (0, 1) s, got {control_dt}")
    return RobotModel(
        name=str(meta.get("name", source.stem)),
        source=source,
        source_sha256=digest,
        model=model,
        tasks=parsed,
        q_rest=q_rest,
        q_start=q_start,
        posture_kp=_vector(posture.get("kp"), model.nv, "posture.kp", where, default=10.0, lower=0.0),
        posture_kd=_vector(posture.get("kd"), model.nv, "posture.kd", where, default=2.0, lower=0.0),
        control_dt=control_dt,
        effort_limits=effort,
        locked_joints=tuple(locked or ()),
        provenance=str(meta.get("provenance", "")),
        admittance=parse_admittance(admittance[0], model, parsed, admittance[1]) if admittance else None,
    )
