"""Reproductions of Vuong et al.'s experiments in MuJoCo, each with a Markdown report.

- :func:`fig2`: the 1-DOF arm (Fig. 1) under joint-space (eq. 6) and task-space (eq. 7)
  PD computed torque at the discrete gain limit (Lemma 1, eq. 24): the sampling period
  that gives the paper's limit w < 200, MuJoCo stable at 0.98 × and diverging at 1.02 ×
  the predicted limit (exact model, Â = 1.2 A, one-step delay), and y_q − y_x (Fig. 2b).
- :func:`fig4`: the PA10 moves 0.2 m along y in 2 s (Fig. 4) under conventional OSC and
  the multi-rate OSC (eqs. 25-32), with link-mass errors in the controller and joint
  friction in the plant, each tuned to its largest stable task gain, compared at equal
  task-loop rates.

Run: ``python -m symosc.reproduce fig2|fig4 [--out DIR]`` (writes ``DIR/vuong_figN.md``
and ``.png``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from symosc.gains.discrete import period_for_limit, pi_k_max, w_max_closed_form
from symosc.plotting import pyplot
from symosc.reproduce import common
from symosc.robot import RobotModel, load_robot
from symosc.sim.metrics import position_angle_norms
from symosc.sim.run import simulate
from symosc.sim.scenario import load_scenario

#: Fig. 2: the paper's limit w < 200 rad/s (Vuong eq. 24).
PAPER_LIMIT = 200.0
#: Brackets around a predicted limit: stable below, diverging above (issue acceptance).
BRACKET = (0.98, 1.02)
#: Torque roughness (RMS of the second difference over RMS, worst joint) counted as
#: chattering: above this fraction, or above twice the controller's own roughness at the
#: lowest gain (the multi-rate law's torque has a sawtooth at the outer rate by design).
CHATTER = 0.5
#: Fig. 2: joint-space (Vuong eq. 6) and task-space (eq. 7) PD computed torque.
FIG2_CONTROLLERS = ("ct_joint", "ct_task")


def _unlimited(robot: RobotModel) -> RobotModel:
    """The robot without effort limits: the paper's simulation model had none."""
    return dataclasses.replace(robot, effort_limits=np.full(robot.nv, np.inf))


def _pd_gains(controller: str, robot: RobotModel, w: float) -> dict:
    """k_p = w², k_v = 2w (Vuong eq. 24) on the joints (ct_joint) or the task rows."""
    if controller == "ct_joint":
        return {"kp": [w * w] * robot.nv, "kd": [2 * w] * robot.nv}
    m = robot.tasks[0].dim
    return {"kp1": [w * w] * m, "kd1": [2 * w] * m}


@dataclass(frozen=True)
class StabilityCheck:
    """Predicted limit and the MuJoCo verdicts just below and above it."""

    robot: str
    case: str
    controller: str
    w_predicted: float
    stable_below: bool
    diverged_above: bool

    @property
    def agrees(self) -> bool:
        return self.stable_below and self.diverged_above


def late_error(result) -> tuple[float, float]:
    """(initial error, largest error over the last quarter of the run): norm of task 1's
    position rows (m), or of its angle rows for an orientation-only task
    (:func:`~symosc.sim.metrics.position_angle_norms`)."""
    position, angle = position_angle_norms(result.robot, result.record, 0)
    error = position if position is not None else angle
    return float(error[0]), float(error[3 * len(error) // 4:].max())


def is_stable(result) -> bool:
    """Converging: the error in the last quarter is below 1 % of the initial step."""
    initial, late = late_error(result)
    return not result.diverged and late < 0.01 * initial


def is_diverging(result) -> bool:
    """Diverging: stopped at the error threshold, or oscillating beyond the initial step
    (growth that the arm's nonlinearity turns into a limit cycle still counts)."""
    initial, late = late_error(result)
    return result.diverged or late > initial


def fig2(out: Path | None = None, robots: tuple[str, ...] = ("arm1", "pa10")) -> tuple[list[StabilityCheck], Path | None]:
    """Vuong Fig. 2 and Lemma 1: predicted discrete gain limits against MuJoCo.

    Args:
        out: report folder (None: no report).
        robots: robots to check (the 1-DOF arm of Fig. 1 first: the plots use it).
    """
    T = period_for_limit(PAPER_LIMIT)  # s: w_max T = 1 for Ω = I (ZOH, eq. 24)
    step = dataclasses.replace(load_scenario("step"), duration=4.0)  # s: slow modes near the limit
    checks, plotted = [], None
    for name in robots:
        nominal = _unlimited(load_robot(name))
        errors = {"exact": None, "heavier": {joint: 1.2 for joint in nominal.joint_names}}  # Â = 1.2 A: Ω = 1.2 I
        folders = common.folders(nominal, errors, FIG2_CONTROLLERS)
        cases = [("exact model", "exact", step, w_max_closed_form(1.0, T)),
                 ("Â = 1.2 A", "heavier", step, w_max_closed_form(1.2, T)),
                 ("one-step delay", "exact", dataclasses.replace(step, delay_steps=1),
                  w_max_closed_form(1.0, T, delay=True))]
        for case, error, scenario, w_max in cases:
            for controller in FIG2_CONTROLLERS:
                runs = [simulate(nominal, controller, scenario, control_dt=T, model_error=errors[error],
                                 folder=folders[error, controller], gains=_pd_gains(controller, nominal, f * w_max))
                        for f in BRACKET]
                checks.append(StabilityCheck(name, case, controller, w_max, is_stable(runs[0]), is_diverging(runs[1])))
        if plotted is None:  # the plots use the first robot, exact model
            plotted = nominal, {c: folders["exact", c] for c in FIG2_CONTROLLERS}
    path = None
    if out is not None:
        path = _fig2_report(Path(out), *plotted, T, checks)
    return checks, path


def _fig2_report(out: Path, robot: RobotModel, folders: dict, T: float, checks: list[StabilityCheck]) -> Path:
    """Write ``vuong_fig2.md`` and ``.png``; ``folders``: {controller: generated folder} of ``robot``."""
    plt = pyplot()
    out.mkdir(parents=True, exist_ok=True)
    figure, axes = plt.subplots(1, 2, figsize=(11, 4))
    for w in (50.0, 100.0, 150.0, 0.98 * PAPER_LIMIT):
        runs = {c: simulate(robot, c, "step", control_dt=T, folder=folders[c], gains=_pd_gains(c, robot, w))
                for c in FIG2_CONTROLLERS}
        t = runs["ct_joint"].record.t
        y = {c: -r.record.task_errors[0][:, 0] for c, r in runs.items()}  # y − y_d (m)
        axes[0].plot(t, 1e3 * (y["ct_joint"] + 0.05), label=f"w = {w:.0f}")
        axes[1].plot(t, 1e6 * (y["ct_joint"] - y["ct_task"]), label=f"w = {w:.0f}")
    axes[0].set(xlabel="t (s)", ylabel="y_q − y_0 (mm)", title="joint-space CT, 5 cm step", xlim=(0, 0.3))
    axes[1].set(xlabel="t (s)", ylabel="y_q − y_x (µm)", title="joint- minus task-space CT (Fig. 2b)", xlim=(0, 0.3))
    for axis in axes:
        axis.legend()
        axis.grid(True)
    figure.tight_layout()
    figure.savefig(out / "vuong_fig2.png", dpi=110)
    plt.close(figure)
    rows = "\n".join(
        f"| {c.robot} | {c.case} | {c.controller} | {c.w_predicted:.2f} | {'stable' if c.stable_below else 'NOT stable'} | "
        f"{'diverged' if c.diverged_above else 'did NOT diverge'} | {'yes' if c.agrees else 'no'} |" for c in checks)
    text = f"""# Vuong et al., Fig. 2: discrete gain limit of PD computed torque

Controllers `ct_joint` (Vuong eq. 6) and `ct_task` (eq. 7), gains k_v = 2w, k_p = w²
(eq. 24), zero-order hold with sampling period **T = {1e3 * T:.3f} ms**: the period at
which the predicted limit is the paper's w < {PAPER_LIMIT:.0f} (w_max T = 1/λ_max(Ω) for
the exact ZOH discretisation, Jury's test; `symosc.gains.discrete`). Plant: MuJoCo, RK4
with a 0.5 ms step (exact for a torque held over T on the constant-inertia arm1), no effort
limits (the paper's model had none); scenario `step` (5 cm step of the task's first row:
arm1's tip y, the PA10 tool's y; errors are norms of the position rows). On the PA10, `ct_task` is the full pose OSC of eq. (7)
with a damped null space; the limits use λ of Ω = A⁻¹Â (Ω = I, 1.2 I).

Verdicts (4 s runs): *stable* = the error over the last second is below 1 % of the initial
step; *diverged* = the error reached the 0.45 m threshold, or oscillates beyond the initial
step over the last second.

| robot | case | controller | predicted w_max (rad/s) | MuJoCo at 0.98 w_max | at 1.02 w_max | agrees |
|---|---|---|---:|---|---|---|
{rows}

Joint- and task-space limits coincide (Lemma 1) in every case. Model error Ω = A⁻¹Â
lowers the limit to 1/(λ T); a one-step computation delay lowers it further.

![responses](vuong_fig2.png)

Plots: {robot.name}. The right panel is Fig. 2(b): the difference of the tip responses of
the joint- and task-space controllers, which grows as w approaches the limit.

Reproduce: `python -m symosc.reproduce fig2 --out DIR`.
"""
    path = out / "vuong_fig2.md"
    path.write_text(text)
    return path


# --- Fig. 4 -----------------------------------------------------------------------------

@dataclass(frozen=True)
class TunedRun:
    """A controller tuned to its largest stable task bandwidth w, and its errors."""

    label: str
    controller: str
    w_max: float
    w_used: float
    rms_xyz_mm: tuple[float, float, float]
    max_xyz_mm: tuple[float, float, float]
    saturations: int


def _roughness(result) -> float:
    """max over joints of RMS(Δ²τ) / (RMS(τ) + 1e-3 N·m)."""
    tau = result.record.tau
    if len(tau) < 3:
        return np.inf
    return float(np.max(np.sqrt((np.diff(tau, 2, axis=0) ** 2).mean(0)) / (np.sqrt((tau ** 2).mean(0)) + 1e-3)))


def _fine(result, baseline: float) -> bool:
    """No divergence, no saturation, no chattering: the paper's "first sign of instability"."""
    return (not result.diverged and result.metrics["saturation_count"] == 0
            and _roughness(result) <= max(CHATTER, 2.0 * baseline))


def _largest_stable(run, low: float = 10.0, high: float = 3000.0, iterations: int = 10) -> float:
    """Bisection (geometric) on w for the largest w whose run is :func:`_fine`."""
    first = run(low)
    baseline = _roughness(first)
    if not _fine(first, baseline):
        return 0.0
    for _ in range(iterations):
        middle = np.sqrt(low * high)
        low, high = (middle, high) if _fine(run(middle), baseline) else (low, middle)
    return low


def fig4(out: Path | None = None, mass_error: float = 0.2, seed: int = 0, damping: float = 0.5,
         friction: float = 1.0, margin: float = 0.9, iterations: int = 10) -> tuple[list[TunedRun], Path | None]:
    """Vuong Fig. 4: PA10 line, conventional OSC vs multi-rate OSC under model error.

    Args:
        out: report folder (None: no report).
        mass_error: controller link masses/inertias scaled by U[1 − e, 1 + e] (seeded).
        seed: seed of the mass factors.
        damping, friction: plant-only joint viscous damping (N·m·s/rad) and dry friction (N·m).
        margin: each controller runs at ``margin`` × its largest stable w.
        iterations: bisection steps of the gain search (geometric, on [10, 3000] rad/s).

    The comparison pairs each multi-rate controller with the conventional OSC at the rate
    of its outer (task) loop; with equal outer and inner rates the multi-rate law reduces
    to the conventional one (q̇_d = q̇ at every sample), so the inner loop must be faster.
    """
    robot = load_robot("pa10")
    line = load_scenario("line")
    scenario = dataclasses.replace(line, plant=dataclasses.replace(line.plant, joint_damping=damping,
                                                                    joint_frictionloss=friction))
    dt = robot.control_dt  # 1 ms
    # Inner PI loop: half its discrete limit for Ω eigenvalues up to 1 + e (K_I = αK), at the
    # inner period. Friction estimate: the plant's viscous part only; a Coulomb estimate
    # (tanh(q̇/0.01) · f_c) acts as negative damping of slope f_c/0.01 while the plant's dry
    # friction sticks, and destabilises the light wrist joints.
    alpha = 0.5

    def inner(period):
        K = 0.5 * pi_k_max([1.0 - mass_error, 1.0 + mass_error], alpha, period)
        return {"K": [K] * robot.nv, "K_I": [alpha * K] * robot.nv,
                "fv_hat": [damping] * robot.nv, "fc_hat": [0.0] * robot.nv}

    # (label, controller, extra inputs, control period = torque rate, outer period)
    setups = [("conventional OSC, 250 Hz", "osc", {}, 4 * dt, None),
              ("multi-rate OSC, outer 250 Hz, inner 1 kHz", "mrosc", inner(dt), dt, 4 * dt),
              ("conventional OSC, 1 kHz", "osc", {}, dt, None),
              ("multi-rate OSC, outer 1 kHz, inner 4 kHz", "mrosc", inner(dt / 4), dt / 4, dt)]
    folders = common.folders(robot, {"mass error": mass_error}, ("osc", "mrosc"), seed)
    runs = []
    for label, controller, extra, control_dt, outer_dt in setups:
        def run(w, controller=controller, extra=extra, control_dt=control_dt, outer_dt=outer_dt):
            return simulate(robot, controller, scenario, model_error=mass_error, seed=seed, control_dt=control_dt,
                            outer_dt=outer_dt, folder=folders["mass error", controller],
                            gains={**_pd_gains(controller, robot, w), **extra})
        w_max = _largest_stable(run, iterations=iterations)
        result = run(margin * w_max)
        errors = np.asarray(result.record.task_errors[0])[:, :3]
        tuned = TunedRun(label, controller, w_max, margin * w_max,
                         tuple(1e3 * np.sqrt((errors ** 2).mean(0))), tuple(1e3 * np.abs(errors).max(0)),
                         int(result.metrics["saturation_count"]))
        runs.append((tuned, result))
    tuned = [t for t, _ in runs]
    if out is None:
        return tuned, None
    return tuned, _fig4_report(Path(out), runs, mass_error, seed, damping, friction, alpha)


def _fig4_report(out: Path, runs, mass_error, seed, damping, friction, alpha) -> Path:
    plt = pyplot()
    out.mkdir(parents=True, exist_ok=True)
    figure, axes = plt.subplots(1, 3, figsize=(13, 3.8), sharex=True)
    for tuned, result in runs:
        errors = np.asarray(result.record.task_errors[0])[:, :3]
        for axis, k in zip(axes, range(3)):
            axis.plot(result.record.t, 1e3 * errors[:, k], label=f"{tuned.label} (w = {tuned.w_used:.0f})")
    for axis, name in zip(axes, "xyz"):
        axis.set(xlabel="t (s)", ylabel=f"{name} error (mm)", title=f"tracking error in {name} (Fig. 4{'bcd'['xyz'.index(name)]})")
        axis.grid(True)
    axes[0].legend(fontsize=7)
    figure.tight_layout()
    figure.savefig(out / "vuong_fig4.png", dpi=110)
    plt.close(figure)
    rows = "\n".join(
        f"| {t.label} | {t.w_max:.0f} | {t.w_used:.0f} | " + " | ".join(f"{v:.4f}" for v in t.rms_xyz_mm)
        + " | " + " | ".join(f"{v:.4f}" for v in t.max_xyz_mm) + f" | {t.saturations} |" for t, _ in runs)
    pairs = [(runs[i][0], runs[i + 1][0]) for i in range(0, len(runs), 2)]
    better = [np.linalg.norm(m.rms_xyz_mm) < np.linalg.norm(c.rms_xyz_mm) for c, m in pairs]
    lines = "\n".join(f"- task loop at the rate of *{c.label}*: multi-rate RMS ‖e‖ "
                       f"{np.linalg.norm(m.rms_xyz_mm):.4f} mm vs conventional {np.linalg.norm(c.rms_xyz_mm):.4f} mm "
                       f"→ multi-rate {'better' if b else 'not better'}" for (c, m), b in zip(pairs, better))
    verdict = ("holds in simulation at both rates" if all(better) else
               "holds at some rates only" if any(better) else "does not hold in simulation")
    slow_multirate, fast_conventional = runs[1][0], runs[2][0]
    a, b = np.linalg.norm(fast_conventional.rms_xyz_mm), np.linalg.norm(slow_multirate.rms_xyz_mm)
    torque_rate = (f"At equal *torque* rate (1 kHz) the conventional OSC tracks better ({a:.4f} mm vs "
                   f"{b:.4f} mm for the multi-rate law with a 250 Hz task loop): the advantage needs the task "
                   f"loop at the conventional controller's rate and a faster inner loop." if a < b else
                   f"Even at equal torque rate (1 kHz) the multi-rate law with a 250 Hz task loop tracks better "
                   f"({b:.4f} mm vs {a:.4f} mm for the conventional OSC).")
    text = f"""# Vuong et al., Fig. 4: PA10, 0.2 m along y in 2 s, conventional vs multi-rate OSC

Plant: nominal PA10 in MuJoCo (1 ms step) with joint viscous damping {damping} N·m·s/rad and
dry friction {friction} N·m on every joint. Controllers: generated from the PA10 with every
link's mass and inertia scaled by U[{1 - mass_error:.2f}, {1 + mass_error:.2f}] (seed {seed}), the
"identified model" Â, Ĉ, ĝ. The multi-rate inner loop (Vuong eqs. 28-30) uses K at half the
PI loop's discrete limit for Ω eigenvalues in [{1 - mass_error:.1f}, {1 + mass_error:.1f}] at its period, K_I = {alpha} K,
and the plant's viscous friction as its estimate (no Coulomb estimate: its smoothed sign
acts as negative damping while the plant's dry friction sticks). Each multi-rate controller
is compared with the conventional OSC running at the rate of its outer (task) loop: with
equal rates the multi-rate law reduces to the conventional one. Each controller is tuned as in the paper to the
first sign of instability: the largest task bandwidth w (k_p = w², k_v = 2w on every task row)
with no divergence, no torque saturation and no chattering (RMS of the second difference of
τ below max({CHATTER}, 2 × its value at w = 10) of its RMS), found by bisection; it then runs at 0.9 of that w. Scenario `line`
(minimum-jerk, 2 s, plus 0.5 s settle).

| controller | largest stable w | w used | RMS x (mm) | RMS y | RMS z | max x | max y | max z | saturations |
|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|
{rows}

{lines}

The paper's claim (multi-rate tracks better under model error) **{verdict}**, when the
task loops run at the same rate. {torque_rate}

![errors](vuong_fig4.png)

Reproduce: `python -m symosc.reproduce fig4 --out DIR`.
"""
    path = out / "vuong_fig4.md"
    path.write_text(text)
    return path
