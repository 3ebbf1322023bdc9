"""Generated controllers as closed-loop policies: ``policy(q=, dq=, **inputs) → {tau, status}``.

- single-rate laws (role ``tau`` fed by task references): the function itself;
- ``ct_joint`` (inputs ``q_d, dq_d, ddq_d``): the scenario's task references mapped to
  joint references by inverse kinematics on the controller's model (damped Newton steps
  warm-started at the previous solution; q̇_d = J⁺ẋ_d, q̈_d = J⁺(ẍ_d − J̇q̇_d), with the
  null space drawn to q_rest for redundant robots; an Euler task uses its wrapped angle
  error and J = J_aω = T⁻¹ J_gω, J̇q̇ = J̇_aω q̇, with ẋ_d, ẍ_d its angle rates);
- multi-rate laws (roles ``outer_loop``, ``inner_loop``, Vuong eqs. 25-30): the outer loop
  every ``outer_every`` calls, the inner loop at every call, the integral state z kept
  here. Such a policy has state: call it once per control step.
- admittance laws (role ``admittance`` beside ``tau``, the admittance paper): the
  admittance function turns the measured wrench into references, the ``tau`` law tracks
  them; the filter state, the integrated joint reference and the law's state are kept
  here (:class:`AdmittancePolicy`).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from symosc.errors import InputError
from symosc.robot import RobotModel
from symosc.symbolic.euler import numeric_euler, wrap_angle


def _filtered(function):
    """Call ``function`` with only the inputs it has (others, e.g. q_rest, dropped)."""
    names = {port["name"] for port in function.inputs}

    def call(**values):
        return function(**{name: value for name, value in values.items() if name in names})

    return call


class SingleRatePolicy:
    """A ``tau`` function fed directly by the scenario's references (inputs it lacks are
    dropped; every call writes every input, the given value or the port's default)."""

    stateful = False

    def __init__(self, function):
        self.inputs = function.inputs
        self._call = _filtered(function)

    def __call__(self, **values) -> dict:
        out = self._call(**values)
        return {"tau": out["tau"], "status": out.get("status", np.zeros(1))}


class JointReferencePolicy:
    """``ct_joint`` (Vuong eq. 6) tracking the task references through inverse kinematics."""

    stateful = True  # warm start of the inverse kinematics
    ITERATIONS, DAMPING, NULL_GAIN = 20, 1e-10, 0.1

    def __init__(self, function, robot: RobotModel):
        if len(robot.tasks) != 1 or robot.tasks[0].kind == "joints":
            raise InputError("ct_joint in simulate needs exactly one frame task to map to joint references")
        self.inputs = [p for p in function.inputs if p["name"] not in ("q_d", "dq_d", "ddq_d")]
        self._call = _filtered(function)
        self.robot, self.model = robot, robot.model
        self.data = robot.model.createData()
        self.task = robot.tasks[0]
        self.frame = robot.model.getFrameId(self.task.frame)
        self.q_d = None

    def _task_error(self, q, values):
        """Task error at q on the kept rows: x_d − x, log3(R_d Rᵀ), or wrap(O_d − O)."""
        pin.framesForwardKinematics(self.model, self.data, q)
        placement = self.data.oMf[self.frame]
        if self.task.kind == "euler":
            O = numeric_euler(placement.rotation, self.task.convention)[0]
            return wrap_angle(np.asarray(values["O1_d"], dtype=float) - O[list(self.task.rows)])
        full = np.zeros(6)
        if self.task.has_position:
            full[:3] = np.asarray(values["x1_d"]) - placement.translation
        if self.task.has_orientation:
            full[3:] = pin.log3(np.asarray(values["R1_d"]) @ placement.rotation.T)
        return full[list(self.task.rows)]

    def _jacobian(self, q, dq=None):
        """The task Jacobian at q (kept rows; Euler tasks J_aω = T⁻¹ J_gω, eq. 39) and,
        given q̇, J̇q̇ (classical acceleration at q̈ = 0; Euler tasks J̇_aω q̇)."""
        J = pin.computeFrameJacobian(self.model, self.data, q, self.frame, pin.LOCAL_WORLD_ALIGNED)
        J = J.reshape(6, self.model.nv)
        rows = list(self.task.rows)
        dJdq = None
        if dq is not None:
            pin.forwardKinematics(self.model, self.data, q, dq, np.zeros(self.model.nv))
            dJdq = pin.getFrameClassicalAcceleration(self.model, self.data, self.frame,
                                                     pin.LOCAL_WORLD_ALIGNED).vector
        if self.task.kind != "euler":
            return J[rows], None if dJdq is None else dJdq[rows]
        rotation = pin.updateFramePlacement(self.model, self.data, self.frame).rotation  # at q
        _, T_inv, dJadq, _ = numeric_euler(rotation, self.task.convention,
                                           *(() if dq is None else (J[3:] @ dq, dJdq[3:])))
        return (T_inv @ J[3:])[rows], None if dq is None else dJadq[rows]

    def joint_references(self, values, q_measured) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q_d, q̇_d, q̈_d) realising the task references (x_d, R_d or O_d, ẋ_d, ẍ_d)."""
        q = np.array(q_measured if self.q_d is None else self.q_d, dtype=float)
        q_rest = np.asarray(values.get("q_rest", self.robot.q_rest), dtype=float)
        for _ in range(self.ITERATIONS):
            J, _ = self._jacobian(q)
            pinv = J.T @ np.linalg.inv(J @ J.T + self.DAMPING * np.eye(len(J)))
            null = np.eye(self.model.nv) - pinv @ J
            step = pinv @ self._task_error(q, values) + self.NULL_GAIN * null @ pin.difference(self.model, q, q_rest)
            q = pin.integrate(self.model, q, step)
            if np.linalg.norm(step) < 1e-13:
                break
        self.q_d = q
        J, _ = self._jacobian(q)
        pinv = np.linalg.pinv(J)
        dq_d = pinv @ np.asarray(values["v1_d"], dtype=float)
        _, dJdq = self._jacobian(q, dq_d)
        ddq_d = pinv @ (np.asarray(values["a1_d"], dtype=float) - dJdq)
        return q, dq_d, ddq_d

    def __call__(self, q, dq, **values) -> dict:
        q_d, dq_d, ddq_d = self.joint_references(values, q)
        out = self._call(q=q, dq=dq, q_d=q_d, dq_d=dq_d, ddq_d=ddq_d, **values)
        return {"tau": out["tau"], "status": np.zeros(1)}


class MultiRatePolicy:
    """``mrosc``: outer loop (Vuong eqs. 25-27, 31-32) every ``outer_every`` control steps,
    inner PI computed-torque loop (eqs. 28-30) at every step of period ``dt``."""

    stateful = True

    def __init__(self, outer, inner, dt: float, outer_every: int):
        if outer_every < 1:
            raise InputError(f"mrosc: the outer period must be a multiple >= 1 of the inner period {dt} s")
        self.inputs = outer.inputs + [p for p in inner.inputs if p["name"] not in
                                      ("q", "dq", "ddq_d", "dq_d0", "elapsed", "z", "dt")]
        self._outer, self._inner = _filtered(outer), _filtered(inner)
        self.dt, self.outer_every = dt, outer_every
        self.step = 0
        self.z = None
        self.last = None

    def __call__(self, q, dq, **values) -> dict:
        if self.step % self.outer_every == 0:
            self.last = self._outer(q=q, dq=dq, **values)
        if self.z is None:
            self.z = np.zeros_like(np.asarray(dq, dtype=float))
        elapsed = (self.step % self.outer_every) * self.dt
        out = self._inner(q=q, dq=dq, ddq_d=self.last["ddq_d"], dq_d0=self.last["dq_d0"],
                          elapsed=[elapsed], z=self.z, dt=[self.dt], **values)
        self.z = out["z_next"]
        self.step += 1
        return {"tau": out["tau"], "status": self.last["status"]}


class AdmittancePolicy:
    """Admittance control (the admittance paper, Fig. 1): outer admittance model, inner law.

    Each control step:

    1. ``admittance(wrench, state, q_ref)`` → x_r, ẋ_r, ẍ_r, ``state_next`` and the
       references ``q_r, dq_r, ddq_r`` (eq. 7 read as an increment per step: q_r = q_ref +
       S x_r) and, with an orientation model, ``O_r, dO_r, ddO_r`` (eqs. 8-10), all three
       angles (α, β, γ); a law that takes fewer gets the kept rows of the robot's first
       euler task (else of its first orientation task);
    2. ``tau(q, dq, ...)``: every input of the law is fed by name, first from the
       admittance outputs, then from the law's state, then from the scenario's inputs
       and gain overrides; an input still missing without a default is taken from the
       output of the same name of the ``regressor`` or ``opspace`` function at (q, q̇);
    3. state: ``state_next`` → ``state``, ``q_r`` → ``q_ref``, and the generic rule for the
       law: an output named ``X_next`` feeds its input ``X`` at the next call.

    Initial state: q_ref = the first measured q; the filter state 0 (at rest); a law state
    input X its meta.json default if it has one, else the regressor's nominal ``theta``
    (meta.json) when X starts with ``theta`` and has its size, else 0.

    The policy reports per-step ``signals``: the admittance outputs ``x_r``, ``q_r``,
    ``dq_r`` and, when present, ``O_r``, ``dO_r`` (recorded by the loop).
    """

    stateful = True
    SIGNALS = ("x_r", "q_r", "dq_r", "O_r", "dO_r")

    def __init__(self, controller, robot: RobotModel):
        self.admittance, self.tau = controller.admittance, controller.tau
        angular = [t for t in robot.tasks if t.kind == "euler"] or [t for t in robot.tasks if t.has_orientation]
        self.angle_rows = [r % 3 for r in angular[0].rows] if angular else [0, 1, 2]
        roles = controller.roles
        self.helpers = [getattr(controller, role) for role in ("regressor", "opspace") if role in roles]
        self._helpers = [_filtered(function) for function in self.helpers]
        self.admittance_outputs = {p["name"] for p in self.admittance.outputs}
        tau_in = {p["name"]: p for p in self.tau.inputs}
        tau_out = {p["name"] for p in self.tau.outputs}
        self.tau_sizes = {name: int(np.prod(p["shape"])) for name, p in tau_in.items()}
        self.law_state = {name: self._initial(tau_in[name], controller) for name in tau_in
                          if f"{name}_next" in tau_out}
        helper_outputs = {p["name"] for f in self.helpers for p in f.outputs}
        self.from_helpers = [name for name, p in tau_in.items() if "default" not in p
                             and name not in self.admittance_outputs | set(self.law_state) | {"q", "dq"}
                             and name in helper_outputs]
        provided = self.admittance_outputs | set(self.law_state) | set(self.from_helpers) | {"state", "q_ref"}
        self.inputs = ([p for p in self.admittance.inputs if p["name"] not in provided]
                       + [p for p in self.tau.inputs if p["name"] not in provided])
        self._admittance, self._tau = _filtered(self.admittance), _filtered(self.tau)
        self.state = np.zeros(int(np.prod(next(p["shape"] for p in self.admittance.inputs if p["name"] == "state"))))
        self.q_ref = None

    @staticmethod
    def _initial(port: dict, controller) -> np.ndarray:
        size = int(np.prod(port["shape"]))
        if "default" in port:
            return np.asarray(port["default"], dtype=float).reshape(-1)
        if port["name"].startswith("theta") and "regressor" in controller.roles:
            entry = next(e for e in controller.meta["functions"] if e["role"] == "regressor")
            theta = np.asarray(entry.get("theta", []), dtype=float)
            if theta.size == size:
                return theta.copy()
        return np.zeros(size)

    def __call__(self, q, dq, **values) -> dict:
        if self.q_ref is None:
            self.q_ref = np.array(q, dtype=float)
        adm = self._admittance(**{**values, "state": self.state, "q_ref": self.q_ref})
        feed = {**values, **{name: adm[name] for name in self.admittance_outputs if name != "status"},
                **self.law_state}
        for name in ("O_r", "dO_r", "ddO_r"):
            if name in adm and name in self.tau_sizes and self.tau_sizes[name] < adm[name].size:
                feed[name] = adm[name].reshape(-1)[self.angle_rows]
        if self.from_helpers:
            helped = {}
            for function in self._helpers:
                helped.update(function(q=q, dq=dq, **values))
            feed.update({name: helped[name] for name in self.from_helpers})
        out = self._tau(q=q, dq=dq, **feed)
        self.state, self.q_ref = adm["state_next"], adm["q_r"]
        for name in self.law_state:
            self.law_state[name] = out[f"{name}_next"]
        bits = int(np.max(out.get("status", 0.0))) | int(np.max(adm.get("status", 0.0)))  # bit fields
        return {"tau": out["tau"], "status": np.array([float(bits)]),
                "signals": {name: adm[name] for name in self.SIGNALS if name in adm}}


def make_policy(controller, robot: RobotModel, control_dt: float, outer_dt: float | None = None):
    """The closed-loop policy of a loaded generated controller.

    Args:
        controller: a :class:`symosc.codegen.load.Controller`.
        robot: the controller's robot (for the inverse kinematics of ``ct_joint``).
        control_dt: the loop's control period (s) — the inner period of multi-rate laws.
        outer_dt: outer period of multi-rate laws (s); default from meta.json.
    """
    roles = controller.roles
    if "outer_loop" in roles and "inner_loop" in roles:
        outer_dt = outer_dt or controller.meta["config"]["outer_dt"]
        every = int(round(outer_dt / control_dt))
        if every < 1 or abs(every * control_dt - outer_dt) > 1e-9 * outer_dt:
            raise InputError(f"mrosc: outer period {outer_dt} s is not a multiple of the control period {control_dt} s")
        return MultiRatePolicy(controller.outer_loop, controller.inner_loop, control_dt, every)
    if "admittance" in roles and "tau" in roles:
        return AdmittancePolicy(controller, robot)
    if "tau" not in roles:
        raise InputError(f"controller has no 'tau' or outer/inner loop functions (roles: {', '.join(roles)})")
    names = {p["name"] for p in controller.tau.inputs}
    if {"q_d", "dq_d", "ddq_d"} <= names:
        return JointReferencePolicy(controller.tau, robot)
    return SingleRatePolicy(controller.tau)
