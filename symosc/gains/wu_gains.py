"""Gains of the Wu, Ott, Dietrich laws (``osf``, ``hpdplus``, ``hpdplus_eff``, ``pdmt``) under
verification, and their ``[gains]`` keys in a ``symosc verify --config`` TOML.

Per level i = 1..r of the square hierarchy (:mod:`symosc.hierarchy`): the diagonal stiffness
K_i, the damping ratio ζ_i of the double-diagonalisation damping and a constant diagonal
damping ``D<i>`` added to it (the generated inputs of :mod:`symosc.controllers.wu`), and for
``osf`` the diagonal desired inertia Λ_i,des (Wu eq. 9). Defaults: Wu Table I, Experiments #1
(:func:`symosc.controllers.wu.table_i_defaults`); Λ_i,des the diagonal of the natural Λ_i at
``q_rest`` (Wu Sec. IV; the value :func:`symosc.controllers.wu.natural_inertia_diagonal`
gives, here from numpy on Pinocchio).

Config keys (all optional)::

    [gains]
    experiment = 2            # Wu Table I column: 1 (free-motion tracking, default) or 2 (interaction)
    K1 = [900, 900, 900, 150, 150, 150]   # level 1 stiffness (N/m, N·m/rad): list of m_1, or a number for all rows
    zeta1 = 0.7               # level 1 damping ratio (double diagonalisation)
    D4 = 20.0                 # level 4 constant diagonal damping (N·s/m, N·m·s/rad): list or number
    Lambda1_des = 2.0         # osf only: level 1 desired inertia diagonal (kg, kg·m²): list or number

Keys are applied on top of the chosen ``experiment`` column. Values must be finite numbers;
their sign is not checked here (K_i ⊁ 0 is a condition that fails, exit code 1).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np

from symosc.errors import InputError
from symosc.robot import RobotModel, Task

#: Wu Table I, Experiments #2 (physical interaction), stiffness (position rows N/m, angle rows
#: N·m/rad) of levels 1-3: diag((200, 200, 200), (50, 50, 50)), diag((400, 400, 400),
#: (100, 100, 100)), diag((1200, 1200), 100); ζ = 0.7. Cartesian levels below L3 take L3's.
TABLE_I_EXP2_STIFFNESS = ((200.0, 50.0), (400.0, 100.0), (1200.0, 100.0))
#: Wu Table I, Experiments #2, joint level: K_4 = diag(100, 100) N·m/rad, D_4 = diag(20, 20).
TABLE_I_EXP2_JOINT = (100.0, 20.0)
EXPERIMENTS = (1, 2)
_KEY = re.compile(r"^(K|zeta|D)(\d+)$|^Lambda(\d+)_des$")


@dataclass(frozen=True, eq=False)
class WuGains:
    """Per-level gains of a Wu law (levels in priority order).

    Attributes:
        K: diagonal stiffness K_i per level (N/m, N·m/rad; rad rows of joint levels).
        zeta: damping ratio ζ_i per level (dimensionless).
        D: constant diagonal damping ``D<i>`` per level (N·s/m, N·m·s/rad).
        Lambda_des: ``osf``: diagonal Λ_i,des per level (kg, kg·m²); None for the other laws.
        source: where the values come from.
    """

    K: tuple[np.ndarray, ...]
    zeta: tuple[float, ...]
    D: tuple[np.ndarray, ...]
    Lambda_des: tuple[np.ndarray, ...] | None
    source: str

    def as_dict(self) -> dict:
        """The generated inputs' names → values (JSON ``gains``), plus ``source``."""
        out = {}
        for i in range(1, len(self.K) + 1):
            out |= {f"K{i}": self.K[i - 1].tolist(), f"zeta{i}": self.zeta[i - 1], f"D{i}": self.D[i - 1].tolist()}
            if self.Lambda_des is not None:
                out[f"Lambda{i}_des"] = self.Lambda_des[i - 1].tolist()
        return out | {"source": self.source}


def table_i(tasks: tuple[Task, ...], experiment: int) -> dict:
    """``K<i>``, ``zeta<i>``, ``D<i>`` of Wu Table I, Experiments #1 or #2."""
    from symosc.controllers.wu import table_i_defaults  # local: imports casadi

    defaults = table_i_defaults(tasks)
    if experiment == 1:
        return defaults
    for i, task in enumerate(tasks, start=1):
        if task.kind == "joints":
            defaults[f"K{i}"] = np.full(task.dim, TABLE_I_EXP2_JOINT[0])
            defaults[f"D{i}"] = np.full(task.dim, TABLE_I_EXP2_JOINT[1])
        else:
            linear, angular = TABLE_I_EXP2_STIFFNESS[min(i, len(TABLE_I_EXP2_STIFFNESS)) - 1]
            defaults[f"K{i}"] = np.array([angular if task.kind == "euler" or row >= 3 else linear
                                          for row in task.rows])
    return defaults


def _vector(value, m: int, where: str, key: str) -> np.ndarray:
    values = value if isinstance(value, list) else [value]
    if any(isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) for v in values):
        raise InputError(f"{where}: field gains.{key}: expected a finite number or a list of them, got {value!r}")
    if isinstance(value, list) and len(value) != m:
        raise InputError(f"{where}: field gains.{key}: expected {m} values (one per task row), got {len(value)}")
    return np.broadcast_to(np.asarray(values, dtype=float), (m,)).copy()


def wu_gains(robot: RobotModel, law: str, overrides: dict | None = None, where: str = "gains",
             Lambda_rest: tuple[np.ndarray, ...] | None = None) -> WuGains:
    """The gains of ``law`` on ``robot``'s hierarchy: Table I and ``[gains]`` overrides.

    Args:
        robot: its ``tasks`` are the levels.
        law: one of :data:`symosc.controllers.wu.LAWS`.
        overrides: ``[gains]`` keys (module docstring).
        where: the config file, for error messages.
        Lambda_rest: per level the natural Λ_i at ``q_rest`` (``osf``'s default Λ_i,des is its
            diagonal); needed for ``osf``.

    Raises:
        InputError: an unknown key, a level out of range, a non-number, a wrong length, an
            ``experiment`` not in (1, 2), ``Lambda<i>_des`` for a law other than ``osf``.
    """
    overrides = dict(overrides or {})
    experiment = overrides.pop("experiment", 1)
    if isinstance(experiment, bool) or experiment not in EXPERIMENTS:
        raise InputError(f"{where}: field gains.experiment: expected 1 or 2 (Wu Table I column), got {experiment!r}")
    values = table_i(robot.tasks, int(experiment))
    source = f"Wu Table I, Experiments #{experiment}"
    if law == "osf":
        values |= {f"Lambda{i}_des": np.diag(L).copy() for i, L in enumerate(Lambda_rest, start=1)}
        source += "; Lambda<i>_des: diagonal of the natural Λ_i at q_rest (Wu Sec. IV)"
    r = len(robot.tasks)
    for key, value in overrides.items():
        match = _KEY.match(key)
        if match is None:
            raise InputError(f"{where}: unknown gain 'gains.{key}' for {law} (allowed: experiment, K<i>, zeta<i>, "
                             f"D<i>{', Lambda<i>_des' if law == 'osf' else ''}; i = 1..{r})")
        level = int(match.group(2) or match.group(3))
        if not 1 <= level <= r:
            raise InputError(f"{where}: field gains.{key}: level {level} out of range (the hierarchy has {r} levels)")
        if match.group(3) and law != "osf":
            raise InputError(f"{where}: field gains.{key}: Lambda<i>_des is a gain of osf only, not {law}")
        m = robot.tasks[level - 1].dim
        if match.group(1) == "zeta" and isinstance(value, list):
            raise InputError(f"{where}: field gains.{key}: expected one number (the level's damping ratio)")
        values[key] = _vector(value, 1 if match.group(1) == "zeta" else m, where, key)
    if overrides:
        source += f"; overridden by {where}: {', '.join(sorted(overrides))}"
    return WuGains(K=tuple(np.asarray(values[f"K{i}"], float) for i in range(1, r + 1)),
                   zeta=tuple(float(np.ravel(values[f"zeta{i}"])[0]) for i in range(1, r + 1)),
                   D=tuple(np.asarray(values[f"D{i}"], float) for i in range(1, r + 1)),
                   Lambda_des=(tuple(np.asarray(values[f"Lambda{i}_des"], float) for i in range(1, r + 1))
                               if law == "osf" else None),
                   source=source)


def scaled(g: WuGains, s: float) -> WuGains:
    """Bandwidth scaling: K_i → s² K_i, ``D<i>`` → s ``D<i>`` (ζ kept, so D_ζ → s D_ζ)."""
    return WuGains(tuple(s * s * K for K in g.K), g.zeta, tuple(s * D for D in g.D), g.Lambda_des,
                   f"{g.source}; bandwidth × {s:g}")
