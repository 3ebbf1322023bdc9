"""A Wu task-hierarchy law in the closed loop: momentum observer, then the law, every tick.

Each control step k (period Δt, :mod:`symosc.observer`):

1. ``observer(q_k, q̇_k, tau = τ_{k−1}, integral = s_{k−1})`` → τ̂_ext,k, s_k, where τ_{k−1} is
   the law's own command of the previous step (0 at the first, with s = M(q_0)q̇_0 = 0 at
   rest);
2. ``tau(q_k, q̇_k, references, tau_ext, gains)`` → τ_k, with ``tau_ext`` = τ̂_ext,k, or the
   true external torque (``ground_truth``), the laws' two sources (Wu Sec. IV); a law
   without a ``tau_ext`` input (``hpdplus``) gets neither;
3. the plant receives τ_k + τ_ext,true(t_k, q_k, q̇_k): the external torque of an
   ``interaction`` (e.g. :class:`symosc.reproduce.wu_scenarios.InteractionTorque`) enters
   at the actuators, as the paper generated its artificial joint torques ("using motor
   commands", Sec. IV-B), and is unknown to the law except through the observer.

With a control period equal to the physics step the held τ_ext,true is the force a plant
element updated every physics step would apply. Run it with unclipped torques (the
interaction is not the motors').

Recorded per step (``signals``): ``tau_ext_hat`` (the observer's estimate) and
``tau_ext_true`` (N·m).
"""

from __future__ import annotations

import numpy as np


class HierarchyPolicy:
    """``policy(q=, dq=, **inputs) → {tau, status, signals}`` for a generated Wu law
    (roles ``tau`` and ``observer``); called once per control step (it has state).

    Args:
        controller: the loaded generated controller.
        dt: control period (s), the observer's Δt.
        interaction: ``f(t, q, dq) → τ_ext`` (N·m) acting on the plant, or None.
        ground_truth: feed the law the true τ_ext instead of the observer's.
    """

    stateful = True

    def __init__(self, controller, dt: float, interaction=None, ground_truth: bool = False):
        self.tau, self.observer = controller.tau, controller.observer
        self.names = {p["name"] for p in self.tau.inputs}
        self.inputs = [p for p in self.tau.inputs if p["name"] != "tau_ext"]
        self.dt, self.interaction, self.ground_truth = float(dt), interaction, ground_truth
        nv = next(int(np.prod(p["shape"])) for p in self.tau.inputs if p["name"] == "q")
        self.tau_prev, self.integral = np.zeros(nv), np.zeros(nv)
        self.step = 0

    def __call__(self, q, dq, **values) -> dict:
        observed = self.observer(q=q, dq=dq, tau=self.tau_prev, integral=self.integral, dt=[self.dt])
        self.integral = observed["integral_next"]
        t = self.step * self.dt
        true = np.zeros_like(self.tau_prev) if self.interaction is None else self.interaction(t, q, dq)
        tau_ext = true if self.ground_truth else observed["tau_ext"]
        feed = {name: value for name, value in values.items() if name in self.names}
        if "tau_ext" in self.names:  # hpdplus takes no external torque
            feed["tau_ext"] = tau_ext
        out = self.tau(q=q, dq=dq, **feed)
        self.tau_prev = np.asarray(out["tau"], dtype=float).reshape(-1)
        self.step += 1
        return {"tau": self.tau_prev + true, "status": out["status"],
                "signals": {"tau_ext_hat": observed["tau_ext"], "tau_ext_true": true}}
