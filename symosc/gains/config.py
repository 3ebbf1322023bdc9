"""Gains under verification and the ``--config`` TOML of ``symosc verify``.

Defaults come from the robot metadata and the controllers: the task PD gains of
``tasks[0]`` (``kp = w²``, ``kd = 2w``, Vuong eq. (24)); for ``mrosc`` the inner-loop
``K = k I`` and ``K_I = αK`` and the two rates of :mod:`symosc.controllers.mrosc`.

Config file (all optional; other tables are the robot overrides of ``robots/README.md``)::

    [gains]            # or [mrosc]: scalars
    kp = 400.0         # task stiffness K_P = kp I (1/s²)
    kv = 40.0          # task damping K_V = kv I (1/s)
    k = 100.0          # mrosc inner velocity gain K = k I (1/s)
    alpha = 0.5        # mrosc K_I = α K (1/s²), Vuong eq. (39)
    inner_dt = 0.001   # mrosc inner-loop period (s); default: the control period
    outer_dt = 0.004   # mrosc outer-loop period (s); default: 4 × the control period
    [verify]
    samples = 10000    # sampled states of the joint-limit box
    seed = 0
    mass_error = 0.2   # controller model Â with random per-link factors in [0.8, 1.2]

Admittance laws (``adm_*``, the admittance paper): default gains are its Tables 1-4
(:func:`symosc.controllers.admittance_gains.paper_gains`); ``[gains]`` may override the
scalar diagonal entries ``Kp``/``kp``, ``Kv``/``kv``, ``Lambda``, ``Ks``, ``Km``,
``K_theta``, ``Ki``, ``k1``, ``k2`` and Theorem 3's constant ``p`` (0 < p < 1, default 0.5).
``[verify]`` adds the set of the semi-global results (:mod:`symosc.gains.admittance`)::

    wrench_max = 5.0   # F̄: |F_i| ≤ F̄ per filtered F/T axis (N or N·m), number or list
    e_max = 0.05       # tracking ball ‖q − q_r‖ ≤ e_max (rad)
    v_max = 5.2        # ‖q̇‖ ≤ v_max (rad/s); default ‖velocity limits‖ of the robot
    d_max = 0.0        # ‖d‖ ≤ d̄ of eq. (19) (N·m): 0 = exact gravity regressor

Wu laws (``osf``, ``hpdplus``, ``hpdplus_eff``, ``pdmt``): per-level ``[gains]`` keys ``experiment``
(Wu Table I column 1 or 2), ``K<i>``, ``zeta<i>``, ``D<i>``, ``Lambda<i>_des`` of
:mod:`symosc.gains.wu_gains`; ``[verify] samples`` is the number of joint-box states.

``tpfl`` (Basso & Pettersen, :mod:`symosc.gains.basso`): ``[gains]`` keys ``Kp<i>``, ``Kd<i>`` (a number
or a list of m_i numbers, default the tasks' kp, kd); ``[verify] samples`` (default 1000) states
beyond the start state q_rest, ``seed``; ``[[tasks]]`` tables give the task list under test.
"""

from __future__ import annotations

import math
import tempfile
import tomllib
from dataclasses import dataclass, replace
from pathlib import Path

from symosc.controllers import CONTROLLERS as BUILDERS
from symosc.controllers.admittance_gains import LAWS as ADM_CONTROLLERS
from symosc.errors import InputError
from symosc.robot import RobotModel

#: The controllers verify knows: every controller symosc builds (its ``adm_*`` laws,
#: :data:`ADM_CONTROLLERS`, with the admittance paper's conditions; the others with Vuong's).
CONTROLLERS = tuple(BUILDERS)
#: [gains] key → Gains field of the admittance laws (names of the generated inputs).
ADM_FIELDS = {"Kp": "kp", "Kv": "kv", "Lambda": "lam", "Ks": "ks", "Km": "km", "K_theta": "k_theta", "Ki": "ki",
              "k1": "k1", "k2": "k2", "p": "p"}
GAIN_FIELDS = ("kp", "kv", "k", "alpha", "inner_dt", "outer_dt", *(k for k in ADM_FIELDS if k not in ("Kp", "Kv")))
VERIFY_FIELDS = ("samples", "seed", "mass_error", "wrench_max", "e_max", "v_max", "d_max")
ROBOT_TABLES = ("robot", "tasks", "posture", "admittance")


@dataclass(frozen=True)
class Gains:
    """Scalar gains of the conditions.

    Attributes:
        kp, kv: PD gains of the task (osc, ct_task, mrosc outer loop) or of every joint
            (ct_joint), 1/s² and 1/s.
        k, alpha: mrosc inner loop, ``K = kI``, ``K_I = αK`` (None otherwise).
        inner_dt, outer_dt: mrosc periods (s), None otherwise.
        lam, ks, km, k_theta, ki, k1, k2: diagonal entries of Λ (1/s), K_s (N·m·s/rad),
            K_m (N·m), K_Θ, K_i, k1, k2 of the admittance laws (None where a law has none);
            for the laws written with Ω (24), kp, kv are the equivalent PD gains K_sΛ, K_s.
        p: Theorem 3's constant of eq. (54), 0 < p < 1.
        source: where the values come from.
    """

    kp: float
    kv: float
    k: float | None = None
    alpha: float | None = None
    inner_dt: float | None = None
    outer_dt: float | None = None
    lam: float | None = None
    ks: float | None = None
    km: float | None = None
    k_theta: float | None = None
    ki: float | None = None
    k1: float | None = None
    k2: float | None = None
    p: float | None = None
    source: str = ""

    @property
    def w(self) -> float:
        """``w = sqrt(k_p)`` of Vuong eq. (24) (``k_v = 2w`` when critically damped)."""
        return math.sqrt(self.kp) if self.kp > 0 else float("nan")

    def as_dict(self) -> dict:
        out = {"kp": self.kp, "kv": self.kv, "w": self.w, "source": self.source}
        if self.k is not None:
            out.update(k=self.k, alpha=self.alpha, ki=self.alpha * self.k, inner_dt=self.inner_dt,
                       outer_dt=self.outer_dt)
        for key in ADM_FIELDS:
            value = getattr(self, ADM_FIELDS[key])
            if value is not None and key not in ("Kp", "Kv"):
                out[key] = value
        return out


def default_gains(robot: RobotModel, controller: str, dt: float) -> Gains:
    """Gains of ``controller`` on ``robot`` when nothing overrides them.

    Task rows with different gains are reduced to their maximum (said in ``source``): the
    discrete limits grow with the gains, so that is the conservative choice.
    """
    if controller not in CONTROLLERS:
        raise InputError(f"unknown controller '{controller}' for verify (available: {', '.join(CONTROLLERS)})")
    if controller in ADM_CONTROLLERS:
        return admittance_gains(robot, controller)
    task = robot.tasks[0]
    kp, kv = max(task.kp), max(task.kd)
    source = f"robot metadata tasks[0] ('{task.name}') kp, kd"
    if len(set(task.kp)) > 1 or len(set(task.kd)) > 1:
        source += " (rows differ: maximum used)"
    if controller != "mrosc":
        return Gains(kp, kv, source=source)
    from symosc.controllers.mrosc import DEFAULT_ALPHA, DEFAULT_K, DEFAULT_OUTER_MULTIPLE  # local: imports casadi

    k, alpha, multiple = float(DEFAULT_K), float(DEFAULT_ALPHA), int(DEFAULT_OUTER_MULTIPLE)
    return Gains(kp, kv, k, alpha, inner_dt=dt, outer_dt=multiple * dt,
                 source=source + f"; k, alpha, outer_dt = {multiple} dt: symosc.controllers.mrosc defaults")


def admittance_gains(robot: RobotModel, controller: str) -> Gains:
    """The admittance paper's Tables 1-4 gains of ``controller`` (scalar diagonals)."""
    from symosc.controllers.admittance_gains import paper_gains

    cells = paper_gains(robot.name, controller)
    values = {ADM_FIELDS[name]: cell.value for name, cell in cells.items()}
    source = "; ".join(f"{name} = {cell.value:g}: {cell.source}" for name, cell in cells.items())
    if "ks" in values:  # Ω-form laws: τ = −K_sΩ = −K_sΛ(q − q_r) − K_s(q̇ − q̇_r)
        values.update(kp=values["ks"] * values.get("lam", 0.0), kv=values["ks"])
        source += "; kp = Ks·Lambda, kv = Ks (the equivalent PD of −K_sΩ)"
    if controller == "adm_twisting":
        values["p"] = 0.5
        source += "; p = 0.5 (eq. (54), chosen)"
    return Gains(values.pop("kp"), values.pop("kv"), **values, source=source)


def with_overrides(gains: Gains, values: dict, where: str) -> Gains:
    """Apply ``values`` (subset of :data:`GAIN_FIELDS`) to ``gains``, validated."""
    changes = {}
    values = {("kp" if k == "Kp" else "kv" if k == "Kv" else k): v for k, v in values.items()}
    for key, value in values.items():
        if key not in GAIN_FIELDS:
            raise InputError(f"{where}: unknown gain '{key}' (allowed: {', '.join(GAIN_FIELDS)})")
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise InputError(f"{where}: field {key}: expected a finite number, got {value!r}")
        if key.endswith("_dt") and not 0.0 < value < 1.0:
            raise InputError(f"{where}: field {key}: must be in (0, 1) s, got {value}")
        if key == "p" and not 0.0 < value < 1.0:
            raise InputError(f"{where}: field p: must be in (0, 1), got {value}")
        changes[ADM_FIELDS.get(key, key)] = float(value)
    if not changes:
        return gains
    if gains.k is None and ({"k", "alpha", "inner_dt", "outer_dt"} & set(changes)):
        raise InputError(f"{where}: fields k, alpha, inner_dt, outer_dt apply to --controller mrosc only")
    unused = sorted(k for k, f in ADM_FIELDS.items() if f in changes and f not in ("kp", "kv") and getattr(gains, f) is None)
    if unused:
        raise InputError(f"{where}: field {unused[0]}: not a gain of this controller")
    out = replace(gains, **changes, source=f"{gains.source}; overridden by {where}: {', '.join(sorted(changes))}")
    if out.ks is not None and ({"ks", "lam"} & set(changes)):
        out = replace(out, kp=out.ks * (out.lam or 0.0), kv=out.ks)
    return out


@dataclass(frozen=True)
class VerifyConfig:
    """A parsed ``--config`` file.

    Attributes:
        path: the file.
        gains: gain overrides (``[gains]`` then ``[mrosc]``).
        options: ``[verify]`` fields.
        robot_tables: robot/tasks/posture/admittance tables for :func:`symosc.load_robot`, or None.
    """

    path: Path
    gains: dict
    options: dict
    robot_tables: dict | None


def read_config(path: str | Path) -> VerifyConfig:
    """Parse and validate a verify ``--config`` TOML (one-line errors naming file and field)."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: no such file")
    try:
        data = tomllib.loads(path.read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as error:
        raise InputError(f"{path}: malformed TOML: {error}") from None
    unknown = set(data) - {"gains", "mrosc", "verify", *ROBOT_TABLES}
    if unknown:
        raise InputError(f"{path}: unknown table(s) {sorted(unknown)} "
                         f"(allowed: gains, mrosc, verify, {', '.join(ROBOT_TABLES)})")
    gains = {}
    for table in ("gains", "mrosc"):
        section = data.get(table, {})
        if not isinstance(section, dict):
            raise InputError(f"{path}: [{table}] must be a table")
        gains.update({k: v for k, v in section.items()})
    options = data.get("verify", {})
    bad = set(options) - set(VERIFY_FIELDS)
    if bad:
        raise InputError(f"{path}: field verify.{sorted(bad)[0]} unknown (allowed: {', '.join(VERIFY_FIELDS)})")
    for key, value in options.items():
        values = value if key == "wrench_max" and isinstance(value, list) and value else [value]
        if any(isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) for v in values):
            raise InputError(f"{path}: field verify.{key}: expected a finite number, got {value!r}")
        if key in ("wrench_max", "e_max", "v_max") and min(values) <= 0:
            raise InputError(f"{path}: field verify.{key}: must be > 0, got {value!r}")
        if key == "d_max" and value < 0:
            raise InputError(f"{path}: field verify.d_max: must be ≥ 0, got {value!r}")
    if "samples" in options and not (100 <= options["samples"] <= 10**7):
        raise InputError(f"{path}: field verify.samples: must be in [100, 1e7], got {options['samples']}")
    robot_tables = {k: data[k] for k in ROBOT_TABLES if k in data} or None
    return VerifyConfig(path, gains, dict(options), robot_tables)


def _toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f'"{k}" = {_toml_value(v)}' for k, v in value.items()) + "}"
    raise InputError(f"config value {value!r} cannot be passed on to the robot loader")


def load_configured_robot(name_or_path: str | Path, config: VerifyConfig | None, frame: str | None = None):
    """:func:`symosc.load_robot` with the robot tables of a verify config applied.

    ``load_robot``'s ``--config`` accepts only robot/tasks/posture/admittance; those tables are
    written to a temporary TOML (errors name the original file).
    """
    from symosc.robot import load_robot

    if config is None or config.robot_tables is None:
        return load_robot(name_or_path, frame=frame)
    lines = []
    for table, content in config.robot_tables.items():
        entries = content if table == "tasks" else [content]
        for entry in entries:
            lines.append(f"[[{table}]]" if table == "tasks" else f"[{table}]")
            lines.extend(f'"{k}" = {_toml_value(v)}' for k, v in entry.items())
    with tempfile.TemporaryDirectory() as folder:
        temporary = Path(folder) / config.path.name
        temporary.write_text("\n".join(lines) + "\n")
        try:
            return load_robot(name_or_path, frame=frame, config=temporary)
        except InputError as error:
            raise InputError(str(error).replace(str(temporary), str(config.path))) from None
