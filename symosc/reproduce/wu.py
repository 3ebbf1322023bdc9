"""Wu, Ott, Dietrich's Experiments #1 and #2 (Sec. IV, Tables I-III, Figs. 2-7) in MuJoCo.

Robot ``g1_upper`` with its four-level hierarchy (``robots/g1_upper/hierarchy.toml``: L1 left
hand pose, L2 right hand pose, L3 torso point x, y and yaw, L4 the shoulder rolls), the plant
rebuilt from the nominal Pinocchio model (:func:`symosc.sim.plant.build_plant`, implicitfast,
1 ms physics step = the 1 kHz control period, no contacts, torques unclipped), every law of
:data:`symosc.controllers.wu.LAWS`. Each tick the momentum observer (K_O = 25 1/s) runs
before the law (:class:`symosc.sim.hierarchy_policy.HierarchyPolicy`).

1. **Experiment #1** (free motion, Table I Experiments #1 gains = the laws' defaults): the
   fast asynchronous references of :func:`~symosc.reproduce.wu_scenarios.experiment1_path`
   from q_rest, :data:`EXP1_DURATION`; RMS of ‖x̃_i,pos‖ and ‖x̃_i,ang‖ per level (Wu's
   measure, Sec. IV), nominal (Table II) and with the masses and inertias of the 14 arm links
   scaled by factors uniform in [1 − e, 1 + e] in the controller's model, e = 0.2 (Table III)
   and 0.3, :data:`SEEDS` (:func:`arm_perturbation`; the plant keeps the nominal model, the
   observer is the perturbed controller's).
2. **Experiment #2** (interaction, Table I Experiments #2 gains :data:`EXP2_GAINS`): slow
   references and the block, waist, shoulder-roll and push interactions of
   :mod:`symosc.reproduce.wu_scenarios`; the law's τ_ext from the observer, and a
   ground-truth variant. Recorded: task errors x̃_i, the expected deviation K_i⁻¹ F̂_ext,i
   (F̂_ext = J⁻ᵀ τ̂_ext, Wu eq. 4; Fig. 6), Λ_1's diagonal against Λ_1,des (Fig. 7).
3. **Decoupling** (:func:`decoupling`): ground-truth τ_ext, a torque on the left shoulder
   roll (L4) alone, against the same run without it: PDMT's closed loop is Wu eq. (15), so
   L1 does not change.

Each generated controller is built once per (model, law) and reused from the cache while
the generator's sources are unchanged (:func:`law_folder`). Claims, tables and plots:
:mod:`symosc.reproduce.wu_report`. Run: ``python -m symosc.reproduce wu --out DIR [--quick]``.
"""

from __future__ import annotations

import hashlib
import math
import time
from pathlib import Path

import numpy as np

from symosc._paths import robots_dir, templates_dir
from symosc.api import load
from symosc.controllers.wu import LAWS
from symosc.hierarchy import numeric_stacked_jacobian
from symosc.reproduce import wu_scenarios as sc
from symosc.robot import RobotModel, load_robot
from symosc.sim.hierarchy_policy import HierarchyPolicy
from symosc.sim.loop import LoopOptions, SimRecord, StateMap, run_loop
from symosc.sim.metrics import position_angle_norms
from symosc.sim.perturb import MassPerturbation, apply_perturbation, link_factors
from symosc.sim.plant import PlantOptions, build_plant
from symosc.sim.run import controller_folder, sim_cache_dir

ROBOT = "g1_upper"
MASS_ERRORS = (0.2, 0.3)
SEEDS = (0, 1, 2)
EXP1_DURATION, EXP1_QUICK = 10.0, 2.0  # s
#: Experiment #2's schedule (36 s) is scaled by this in the quick run (9 s).
EXP2_DURATION, EXP2_QUICK_SCALE = 36.0, 0.25
#: Wu Table I, Experiments #2: K_1 = diag((200, 200, 200) N/m, (50, 50, 50) N·m/rad),
#: K_2 = diag(400 ×3, 100 ×3), K_3 = diag(1200, 1200, 100), ζ = 0.7 on L1-L3;
#: K_4 = diag(100, 100) N·m/rad, D_4 = diag(20, 20) N·m·s/rad.
EXP2_GAINS = {"K1": [200.0] * 3 + [50.0] * 3, "K2": [400.0] * 3 + [100.0] * 3, "K3": [1200.0, 1200.0, 100.0],
              "K4": [100.0, 100.0], "D4": [20.0, 20.0]}
#: Decoupling run: the torque on the left shoulder roll (N·m; 10 N·m moves L4 by K_4⁻¹ τ =
#: 0.1 rad: 35 N·m held at q_rest drove OSF's arm through its singularity), switched on at
#: DECOUPLING_ON s (0.3 s ramp), and the run's length (s; quick run 2 s).
DECOUPLING_TORQUE, DECOUPLING_ON, DECOUPLING_DURATION = 10.0, 1.2, 3.0
#: Every how many control steps Experiment #2's F̂_ext and Λ are evaluated (10 ms).
EXP2_EVERY = 10
#: Generator sources whose bytes key the cached controllers (symosc/<entry>; folders: every
#: .py): the modules ``build_wu`` and ``render`` import, and the C templates of ``render``.
GENERATOR_SOURCES = ("codegen", "symbolic", "controllers/wu.py", "controllers/spec.py", "controllers/osc.py",
                     "robot.py", "urdf.py", "mjcf.py", "metadata.py", "opspace.py", "hierarchy.py", "observer.py",
                     "damping.py", "linalg.py", "inertia.py")
GENERATOR_TEMPLATES = ("header.c.j2", "api.c.j2", "api.h.j2")


def hierarchy_robot() -> RobotModel:
    """``g1_upper`` with its shipped four-level hierarchy."""
    return load_robot(ROBOT, config=robots_dir() / ROBOT / "hierarchy.toml")


def arm_joints(robot: RobotModel) -> list[str]:
    """The joints of the 14 arm links (shoulder, elbow, wrist joints of both arms)."""
    return [name for name in list(robot.model.names)[1:] if name.startswith(("left_", "right_"))]


def arm_factors(robot: RobotModel, scale: float, seed: int) -> MassPerturbation:
    """Every arm link's factor U[1 − scale, 1 + scale] (numpy ``default_rng(seed)``, one draw
    per arm joint in model order), the waist links' 1 (Wu Sec. IV-A: "all fourteen arm links")."""
    names = arm_joints(robot)
    factors = np.random.default_rng(seed).uniform(1.0 - scale, 1.0 + scale, len(names))
    return link_factors(robot, factors=dict(zip(names, factors.tolist())))


def arm_perturbation(robot: RobotModel, scale: float | None, seed: int) -> RobotModel:
    """The controller's model: the arm links' masses and inertias × :func:`arm_factors`;
    ``robot`` itself for None."""
    return robot if scale is None else apply_perturbation(robot, arm_factors(robot, scale, seed))


def generator_fingerprint() -> str:
    """sha256 of the sources generated code depends on (:data:`GENERATOR_SOURCES`, :data:`GENERATOR_TEMPLATES`)."""
    package = Path(__file__).resolve().parents[1]
    files = sorted(f for entry in GENERATOR_SOURCES
                   for f in ([package / entry] if entry.endswith(".py") else package.glob(f"{entry}/**/*.py")))
    files += [templates_dir() / name for name in GENERATOR_TEMPLATES]
    digest = hashlib.sha256()
    for path in files:
        digest.update(path.name.encode() + path.read_bytes())
    return digest.hexdigest()


def law_folder(robot: RobotModel, law: str, fingerprint: str) -> Path:
    """The generated ``law`` for ``robot``: reused from the sim cache if it was generated for
    this robot model and the same generator sources (``fingerprint``), else generated."""
    folder = sim_cache_dir() / robot.name / law
    stamp = folder.parent / f".{law}.generator"
    if stamp.is_file() and stamp.read_text() == fingerprint and (folder / "meta.json").is_file():
        return controller_folder(robot, law, folder)
    folder = controller_folder(robot, law)
    stamp.write_text(fingerprint)
    return folder


def closed_loop(robot: RobotModel, folder: Path, references, duration: float, gains: dict | None = None,
                interaction=None, ground_truth: bool = False) -> SimRecord:
    """One run on the nominal plant of ``robot`` (the controller from ``folder``)."""
    plant = build_plant(robot.model, PlantOptions(timestep=robot.control_dt))
    controller = load(folder)
    policy = HierarchyPolicy(controller, robot.control_dt, interaction, ground_truth)
    names = {p["name"] for p in controller.tau.inputs}
    fixed = {name: np.asarray(value, float) for name, value in (gains or {}).items() if name in names}
    options = LoopOptions(duration=duration, control_dt=robot.control_dt)
    return run_loop(robot, plant, policy, references, options, extra_inputs=fixed,
                    states=StateMap(robot.model, plant))


def smallest_singular_value(robot: RobotModel, q: np.ndarray) -> float:
    """σ_min of the square stacked J (Wu eq. 3) at q (Pinocchio frame Jacobians, world axes)."""
    return float(np.linalg.svd(numeric_stacked_jacobian(robot, q), compute_uv=False)[-1])


def level_rms(robot: RobotModel, record: SimRecord) -> dict:
    """{"L<i> pos"/"L<i> ang"/"L<i>": RMS over the run} (m, rad; Wu Sec. IV's measure)."""
    out = {}
    for i, task in enumerate(robot.tasks):
        pos, ang = position_angle_norms(robot, record, i)
        key = f"L{i + 1}"
        if task.kind == "joints":
            out[key] = float(np.sqrt(np.mean(pos**2)))
            continue
        out[f"{key} pos"] = float(np.sqrt(np.mean(pos**2)))
        out[f"{key} ang"] = float(np.sqrt(np.mean(ang**2)))
    return out


def summary(robot: RobotModel, record: SimRecord) -> dict:
    """The metrics of one run: level RMS, divergence, singularity indicators."""
    sigma = [smallest_singular_value(robot, q) for q in record.q[::50]]
    return {"rms": level_rms(robot, record), "diverged": bool(record.diverged), "reason": record.reason,
            "simulated_s": float(record.t[-1]), "sigma_min_J": float(min(sigma)),
            "status_steps": int(np.count_nonzero(record.status)), "max_abs_tau": float(np.max(np.abs(record.tau))),
            "wall_s": float(record.wall_time)}


def experiment1(robot: RobotModel, laws, folders: dict, duration: float, mass_errors, seeds) -> tuple[dict, dict]:
    """Experiment #1: {case: {law: [summary per seed]}} (case "nominal", "20%", "30%") and traces."""
    references = sc.tabulate(robot, sc.experiment1_path(), duration, robot.control_dt)
    cases = [("nominal", None, (0,))] + [(f"{e:.0%}", e, seeds) for e in mass_errors]
    results, traces = {"reference_peak_speeds": sc.peak_speeds(references)}, {}
    for case, error, case_seeds in cases:
        for law in laws:
            for seed in case_seeds:
                record = closed_loop(robot, folders[error, seed, law], references, duration)
                results.setdefault(case, {}).setdefault(law, []).append(summary(robot, record) | {"seed": seed})
                if seed == case_seeds[0]:
                    traces[case, law] = record
    return results, traces


def _hierarchy_samples(robot: RobotModel, folder: Path, record: SimRecord, every: int) -> dict:
    """F̂_ext = J⁻ᵀ τ̂_ext (Wu eq. 4), its true value and diag Λ_1 at every ``every``-th step."""
    function = load(folder).hierarchy
    k = np.arange(0, len(record.tau), every)
    hat, true, lam = [], [], []
    for j in k:
        q, dq = record.q[j], record.dq[j]
        out = function(q=q, dq=dq, tau_ext=record.signals["tau_ext_hat"][j])
        hat.append(np.asarray(out["F_ext"]).ravel())
        lam.append(np.diag(np.asarray(out["Lambda"]))[:robot.tasks[0].dim])
        true.append(np.asarray(function(q=q, dq=dq, tau_ext=record.signals["tau_ext_true"][j])["F_ext"]).ravel())
    return {"k": k, "F_hat": np.array(hat), "F_true": np.array(true), "Lambda1_diag": np.array(lam)}


def impedance(robot: RobotModel, record: SimRecord, samples: dict, K: np.ndarray) -> dict:
    """Per level: x̃_i (= −(x_d ⊖ x), the laws' coordinates) and the expected deviation
    K_i⁻¹ F̂_ext,i (Fig. 6) at the sampled steps, and the RMS of both and of their difference."""
    error = np.hstack([e[samples["k"]] for e in record.task_errors]) * -1.0
    expected = samples["F_hat"] / K
    out, offset = {}, 0
    for i, task in enumerate(robot.tasks, start=1):
        rows = np.arange(offset, offset + task.dim)
        offset += task.dim
        parts = {"": rows} if task.kind == "joints" else {
            " pos": rows[np.asarray(task.rows) < 3], " ang": rows[np.asarray(task.rows) >= 3]}
        for suffix, r in parts.items():
            out[f"L{i}{suffix}"] = {
                "rms_error": float(np.sqrt(np.mean(np.sum(error[:, r] ** 2, axis=1)))),
                "rms_expected": float(np.sqrt(np.mean(np.sum(expected[:, r] ** 2, axis=1)))),
                "rms_mismatch": float(np.sqrt(np.mean(np.sum((error[:, r] - expected[:, r]) ** 2, axis=1))))}
    return out


def experiment2(robot: RobotModel, laws, folders: dict, scale: float) -> tuple[dict, dict]:
    """Experiment #2 with the observer and with ground truth: {variant: {law: row}} and traces."""
    duration = EXP2_DURATION * scale
    references = sc.tabulate(robot, sc.experiment2_path(scale), duration, robot.control_dt)
    wall = sc.wall_position(references, 12.0 * scale, sc.BLOCK_DEPTH)
    interaction = sc.Interaction.paper(wall, scale)
    K = np.concatenate([np.asarray(EXP2_GAINS[f"K{i}"], float) for i in range(1, len(robot.tasks) + 1)])
    dt, results, traces = robot.control_dt, {"wall_x_m": wall, "duration_s": duration}, {}
    left_roll = robot.model.joints[robot.model.getJointId("left_shoulder_roll_joint")].idx_v
    l4_rows = list(robot.tasks[-1].rows)
    # the left roll's torque after its ramp and 7.5 observer time constants (1/K_O = 0.04 s)
    window = (int(round((28.0 * scale + 0.6) / dt)), int(round(33.0 * scale / dt)))
    for variant, truth in (("observer", False), ("ground truth", True)):
        for law in laws:
            folder = folders[None, 0, law]
            record = closed_loop(robot, folder, references, duration, EXP2_GAINS,
                                 sc.InteractionTorque(robot, interaction), truth)
            samples = _hierarchy_samples(robot, folder, record, EXP2_EVERY)
            hat, applied = record.signals["tau_ext_hat"], record.signals["tau_ext_true"]
            a, b = min(window[0], len(hat) - 1), min(window[1], len(hat))
            row = summary(robot, record) | {
                "impedance": impedance(robot, record, samples, K),
                "observer_rms_Nm": float(np.sqrt(np.mean(np.sum((hat - applied) ** 2, axis=1)))),
                "left_roll_applied_Nm": float(np.mean(applied[a:b, left_roll])) if b > a else None,
                "left_roll_estimated_Nm": float(np.mean(hat[a:b, left_roll])) if b > a else None,
                # x̃ = q − q_d of the left roll at the end of its torque (rad): K_4⁻¹ τ at steady state
                "left_roll_deviation_rad": -float(record.task_errors[-1][b - 1, l4_rows.index(left_roll)])
                if b > a else None,
                "L1_peak_pos_in_L4_window_m": _peak_in(robot, record, 0, 28.0 * scale, 33.0 * scale + 0.3)}
            results.setdefault(variant, {})[law] = row
            traces[variant, law] = (record, samples)
    return results, traces


def _peak_in(robot: RobotModel, record: SimRecord, index: int, start: float, end: float) -> float | None:
    pos, _ = position_angle_norms(robot, record, index)
    inside = (record.t >= start) & (record.t <= end)
    return float(pos[inside].max()) if inside.any() else None


def decoupling(robot: RobotModel, laws, folders: dict, duration: float) -> dict:
    """Ground-truth τ_ext; the elbows bend by :data:`~symosc.reproduce.wu_scenarios.ELBOW_BEND`
    in 1 s, then hold; a :data:`DECOUPLING_TORQUE` pulse on the left shoulder roll (L4) from
    :data:`DECOUPLING_ON`. Per law the peak change of the L1 position / angle error and of the
    L4 error between the runs with and without the torque."""
    path = tuple((f"{side}_elbow_joint", (sc.Pulse(sc.ELBOW_BEND, 0.0, math.inf, 1.0),)) for side in ("left", "right"))
    references = sc.tabulate(robot, path, duration, robot.control_dt)
    pulse = sc.Pulse(DECOUPLING_TORQUE, DECOUPLING_ON, math.inf)
    out = {}
    for law in laws:
        errors = []
        for torques in ((), (("left_shoulder_roll_joint", pulse),)):
            interaction = sc.InteractionTorque(robot, sc.Interaction(joint_torques=torques))
            record = closed_loop(robot, folders[None, 0, law], references, duration, EXP2_GAINS, interaction, True)
            errors.append((record.task_errors, record.diverged))
        (free, free_div), (loaded, loaded_div) = errors
        n = min(len(free[0]), len(loaded[0]))
        task, l4 = robot.tasks[0], len(robot.tasks) - 1
        rows = np.asarray(task.rows)
        delta = loaded[0][:n] - free[0][:n]
        out[law] = {"L1_peak_pos_m": float(np.linalg.norm(delta[:, rows < 3], axis=1).max()),
                    "L1_peak_ang_rad": float(np.linalg.norm(delta[:, rows >= 3], axis=1).max()),
                    "L4_peak_rad": float(np.linalg.norm(loaded[l4][:n] - free[l4][:n], axis=1).max()),
                    "diverged": bool(free_div or loaded_div)}
    return out


def reproduce(out: Path | None = None, quick: bool = False, laws: tuple[str, ...] = LAWS,
              mass_errors: tuple[float, ...] = MASS_ERRORS, seeds: tuple[int, ...] = SEEDS) -> tuple[dict, Path | None]:
    """Run Experiments #1, #2 and the decoupling check for ``laws``; write the report to ``out``.

    Args:
        out: report folder (None: no report).
        quick: short runs (Experiment #1 :data:`EXP1_QUICK` s, Experiment #2's schedule ×
            :data:`EXP2_QUICK_SCALE`, decoupling 1 s).
        laws: laws to run (default every law of :data:`symosc.controllers.wu.LAWS`).
        mass_errors: half-widths of the arm-link mass factors of Experiment #1.
        seeds: seeds of the mass factors.

    Returns:
        (document, report path or None). The document holds ``experiment1``, ``experiment2``,
        ``decoupling``, ``claims``, ``wall_times_s`` and the setup.
    """
    from symosc.reproduce import wu_report as report

    start = time.perf_counter()
    robot = hierarchy_robot()
    fingerprint = generator_fingerprint()
    models = {(None, 0): robot} | {(e, s): arm_perturbation(robot, e, s) for e in mass_errors for s in seeds}
    folders = {(e, s, law): law_folder(model, law, fingerprint) for (e, s), model in models.items() for law in laws}
    times = {"generate_or_cache": time.perf_counter() - start}
    doc = {"robot": ROBOT, "laws": list(laws), "quick": quick, "mass_errors": list(mass_errors), "seeds": list(seeds),
           "control_dt_s": robot.control_dt, "exp2_gains": EXP2_GAINS}
    t0 = time.perf_counter()
    doc["experiment1"], traces1 = experiment1(robot, laws, folders, EXP1_QUICK if quick else EXP1_DURATION,
                                              mass_errors, seeds)
    times["experiment1"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    doc["experiment2"], traces2 = experiment2(robot, laws, folders, EXP2_QUICK_SCALE if quick else 1.0)
    times["experiment2"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    doc["decoupling"] = decoupling(robot, laws, folders, 2.0 if quick else DECOUPLING_DURATION)
    times["decoupling"] = time.perf_counter() - t0
    doc["lambda1_des"] = next(p["default"] for p in load(folders[None, 0, "osf"]).tau.inputs
                              if p["name"] == "Lambda1_des") if "osf" in laws else None
    doc["claims"] = report.claims(doc)
    times["total"] = time.perf_counter() - start
    doc["wall_times_s"] = times
    if out is None:
        return doc, None
    return doc, report.write(Path(out), doc, traces1, traces2)

