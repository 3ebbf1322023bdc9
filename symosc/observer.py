"""Observer stage: De Luca's momentum-based observer of the external joint torque.

For a robot M(q)q̈ + C(q, q̇)q̇ + g(q) = τ + τ_ext, the generalised momentum p = M q̇ obeys

    ṗ = τ + Cᵀ(q, q̇) q̇ − g(q) + τ_ext                          (since Ṁ = C + Cᵀ)

and the observer (De Luca et al.; Wu et al. use it with K_O = 25 1/s on every joint,
Wu Section IV, footnote 4)

    r(t) = K_O (p(t) − ∫₀ᵗ (τ + Cᵀq̇ − g + r) ds − p(0))

has the error dynamics ṙ = K_O(τ_ext − r): each joint's r is τ_ext through the
first-order filter K_O/(s + K_O), so a step of τ_ext from rest is estimated as
τ_ext (1 − e^{−K_O t}). Wu eq. (4) maps r to the task forces, F_ext = J⁻ᵀ τ_ext.

**Cᵀq̇ exactly.** With C from the Christoffel symbols of M (the C of
:meth:`symosc.symbolic.SymbolicModel.coriolis_matrix`, Ṁ − 2C skew-symmetric),

    (Cᵀq̇)_i = Σ_jk ½ ∂M_jk/∂q_i q̇_j q̇_k = ∂T/∂q_i,     T = ½ q̇ᵀ M(q) q̇,

because the other two Christoffel terms cancel by the symmetry of M. It is built as the
symbolic gradient of the kinetic energy T (one reverse sweep over M, no finite
differences of M); for Panda this is 1.5 k CasADi instructions against 3.2 k for Cᵀ
formed from C and multiplied by q̇ (g1_upper: 7.5 k against 22 k).

**Discretisation over the control period Δt.** The applied torque τ_k is held over
[t_k, t_{k+1}) (zero-order hold, so its integral Δt τ_k is exact); β = Cᵀq̇ − g and r are
integrated by the rectangle rule at the left end of each period. With the running
integral z_k = p(0) + Σ_{j<k} Δt (τ_j + β_j + r_j):

    r_k     = K_O (p_k − z_k)
    z_{k+1} = z_k + Δt (τ_k + β_k + r_k).

The controller needs r_k to compute τ_k, so the generated function is called once per
tick *before* τ_k is known: it takes the torque of the previous period, τ_{k−1}, and a
state that already holds this tick's β and r,

    s_k = z_k + Δt (β_k + r_k)        (``integral``/``integral_next``),

    inputs  q_k, q̇_k, tau = τ_{k−1}, integral = s_{k−1}, K_O, dt
    z_k = s_{k−1} + Δt τ_{k−1};  r_k = K_O (M(q_k) q̇_k − z_k)       → ``tau_ext``
    s_k = z_k + Δt (Cᵀ(q_k, q̇_k) q̇_k − g(q_k) + r_k)               → ``integral_next``.

**Initialisation.** At the first tick pass ``tau`` = 0 and ``integral`` = p(0) =
M(q_0) q̇_0 (zero for a robot at rest; M is the ``opspace`` function's output); then
r_0 = 0. If the momentum is consistent with the plant over each period,
p_{k+1} − p_k = Δt (τ_k + β_k + τ_ext), the estimate is the discrete first-order filter
r_{k+1} = (1 − K_O Δt) r_k + K_O Δt τ_ext, stable for 0 < K_O Δt < 2 (K_O = 25 1/s at
1 kHz: 0.025).

The observer needs nq = nv (∂T/∂q is over the coordinates; no free-flyer, spherical or
continuous joints).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from symosc.errors import InputError
from symosc.symbolic import SymbolicModel

#: The observer gain of Wu et al. (Section IV, footnote 4), 1/s, for every joint.
DEFAULT_GAIN = 25.0


def coriolis_transpose_dq(sym: SymbolicModel) -> ca.SX:
    """Cᵀ(q, q̇) q̇ (N·m) of the Christoffel C, as ∂T/∂q with T = ½ q̇ᵀ M q̇ (kinetic energy, J).

    Raises:
        InputError: the robot has nq ≠ nv.
    """
    robot = sym.robot
    if robot.nq != robot.nv:
        raise InputError(f"robot '{robot.name}': the momentum observer needs nq == nv "
                         f"(no free-flyer, spherical or continuous joints), got nq = {robot.nq}, nv = {robot.nv}")
    kinetic = 0.5 * ca.dot(sym.dq, ca.mtimes(sym.M, sym.dq))
    return ca.gradient(kinetic, sym.q)


def observer_draft(prefix: str, sym: SymbolicModel, gain: float = DEFAULT_GAIN) -> Draft:
    """The ``observer`` role ``<prefix>_observer``: one tick of the momentum observer.

    Args:
        prefix: C identifier prefix of the controller (``<robot>_<controller>``).
        sym: the symbolic model (its M, g and the exact Cᵀq̇ of
            :func:`coriolis_transpose_dq`).
        gain: default K_O (1/s) of every joint; Wu uses 25.

    Returns:
        A :class:`~symosc.controllers.spec.Draft` with inputs q, dq, ``tau`` (τ_{k−1}),
        ``integral`` (s_{k−1}), ``K_O``, ``dt`` and outputs ``tau_ext`` (r_k),
        ``integral_next`` (s_k), ``status`` (see the module docstring for the recursion).

    Raises:
        InputError: the robot has nq ≠ nv, or ``gain`` is not a positive finite number.
    """
    from symosc.controllers.spec import STATUS_DOC, Draft, state_inputs  # not at the top: an import cycle
    robot = sym.robot
    if not (np.isfinite(gain) and gain > 0):
        raise InputError(f"robot '{robot.name}': observer gain K_O must be a positive number (1/s), got {gain}")
    nv = robot.nv
    beta = coriolis_transpose_dq(sym) - sym.g  # Cᵀq̇ − g (N·m)
    tau_prev, s_prev = ca.SX.sym("tau", nv), ca.SX.sym("integral", nv)
    K_O, dt = ca.SX.sym("K_O", nv), ca.SX.sym("dt")
    p = ca.mtimes(sym.M, sym.dq)  # generalised momentum (N·m·s)
    z = s_prev + dt * tau_prev  # p(0) + ∫₀^{t_k} (τ + β + r) dt (N·m·s)
    r = K_O * (p - z)
    inputs = state_inputs(sym) + [
        ("tau", tau_prev, "joint torque applied over the previous control period, τ_{k−1} (N·m); "
                          "0 at the first tick"),
        ("integral", s_prev, "observer state s_{k−1} (N·m·s), the integral_next of the previous tick; "
                             "p(0) = M(q_0) q̇_0 at the first tick (0 at rest)"),
        ("K_O", K_O, "observer gain per joint (1/s), Wu Section IV: 25"),
        ("dt", dt, "control period Δt (s)"),
    ]
    outputs = [
        ("tau_ext", r, "estimated external joint torque r = K_O (p − ∫(τ + Cᵀq̇ − g + r) dt − p(0)) "
                       "(N·m), De Luca's momentum observer; Wu eq. (4) maps it to task forces"),
        ("integral_next", z + dt * (beta + r), "observer state s_k for the next tick (N·m·s)"),
        ("status", ca.SX(0), STATUS_DOC),
    ]
    defaults = {"tau": np.zeros(nv), "integral": np.zeros(nv), "K_O": np.full(nv, float(gain)),
                "dt": [robot.control_dt]}
    return Draft(f"{prefix}_observer", "observer", inputs, outputs, defaults)
