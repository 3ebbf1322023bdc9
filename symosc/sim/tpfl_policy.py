"""The generated ``tpfl`` law as a closed-loop policy, recording Algorithm 1's masks.

Each control step the ``tau`` function (Basso eqs. 71, 86, 98) gives τ, and the
``opspace`` function at the same state and references gives, per task i, the error y_i
(the controller's coordinates: y1 of Basso eq. (91), y2 = p − p_d, y3 = θ − θ_d), its
Jacobian J_i and the kept-row mask E_i. The policy reports them as per-step
``signals`` (recorded by :func:`symosc.sim.loop.run_loop`):

- ``E``: the masks E_1, …, E_k stacked (Σm_i; 1 kept, 0 dropped), so m̌_i = Σ E_i;
- ``y``: the errors y_i stacked (Σm_i; m, rad);
- ``dy``: ẏ_i = J_i q̇ − σ̇_{d,i} stacked (Σm_i; m/s, rad/s), Basso eq. (99).
"""

from __future__ import annotations

import numpy as np

from symosc.sim.policies import _filtered


class TpflPolicy:
    """``policy(q=, dq=, **references) → {tau, status, signals}`` of a loaded tpfl controller."""

    stateful = False
    SIGNALS = ("E", "y", "dy")

    def __init__(self, controller):
        self.inputs = controller.tau.inputs
        self.tasks = len([p for p in controller.opspace.outputs if p["name"].startswith("E")])
        self._tau, self._opspace = _filtered(controller.tau), _filtered(controller.opspace)

    def __call__(self, q, dq, **values) -> dict:
        out = self._tau(q=q, dq=dq, **values)
        ops = self._opspace(q=q, dq=dq, **values)
        dq = np.asarray(dq, dtype=float)
        E, y, dy = [], [], []
        for i in range(1, self.tasks + 1):
            E.append(ops[f"E{i}"])
            y.append(ops[f"y{i}"])
            rate = values.get(f"v{i}_d")
            dy.append(ops[f"J{i}"] @ dq - (0.0 if rate is None else np.asarray(rate, dtype=float)))
        return {"tau": out["tau"], "status": out["status"],
                "signals": {"E": np.concatenate(E), "y": np.concatenate(y), "dy": np.concatenate(dy)}}
