"""Public entry of the closed-loop harness: :func:`simulate` (``symosc simulate``).

Stages: robot (+ optional model error, :mod:`symosc.sim.perturb`) → generated controller
(cached folder) → plant (the nominal robot: an MJCF robot's own file,
:mod:`symosc.sim.mjcf_plant`; else rebuilt from the Pinocchio model, :mod:`symosc.sim.plant`)
→ references (:mod:`symosc.sim.trajectory`) → loop (:mod:`symosc.sim.loop`) → metrics
(with the file plant's ``plant_model_error``), JSON, plot.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from symosc.api import generate, load
from symosc.codegen.build import cache_dir
from symosc.errors import InputError
from symosc.robot import DEFAULT_ROBOT, RobotModel, load_robot
from symosc.sim.loop import LoopOptions, SimRecord, StateMap, run_loop, start_poses
from symosc.sim.metrics import plant_model_error, summarize, summary_text
from symosc.sim.mjcf_plant import FilePlant, applied_torque, build_file_plant, dynamics_difference, is_mjcf
from symosc.sim.operator import operator_wrench
from symosc.sim.perturb import MassPerturbation, apply_perturbation, link_factors
from symosc.sim.plant import PlantOptions, build_plant
from symosc.sim.policies import make_policy
from symosc.sim.reference import ReferenceOSC
from symosc.sim.scenario import Scenario, load_scenario
from symosc.sim.trajectory import References, build_references

MAX_TIMESTEP = 1e-3  # s: default physics step is the largest <= 1 ms dividing control_dt
PLANTS = ("auto", "file", "rebuilt")


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """Outcome of :func:`simulate`.

    Attributes:
        metrics: the JSON document (DESIGN contract 4 plus extra fields).
        record: the time series.
        scenario: the scenario run.
        robot: the nominal robot (plant).
        controller_robot: the robot the controller was generated from (perturbed or not).
        folder: the generated controller folder (None for the numpy implementation).
        plant: the file plant (None for a rebuilt plant).
        references: the reference trajectories of the run (what :mod:`symosc.sim.render`
            draws as markers).
    """

    metrics: dict
    record: SimRecord
    scenario: Scenario
    robot: RobotModel
    controller_robot: RobotModel
    folder: Path | None
    plant: FilePlant | None = None
    references: References | None = None

    @property
    def diverged(self) -> bool:
        return bool(self.metrics["diverged"])

    def summary(self) -> str:
        """Human-readable summary (what ``symosc simulate`` prints)."""
        return summary_text(self.metrics)


def sim_cache_dir() -> Path:
    """Where :func:`simulate` generates controllers: ``$SYMOSC_CACHE/sim`` (default
    ``~/.cache/symosc/sim``): the ``sim`` folder of :func:`symosc.codegen.build.cache_dir`."""
    return cache_dir() / "sim"


def default_timestep(control_dt: float) -> float:
    """Largest physics step <= 1 ms that divides ``control_dt`` (s)."""
    return control_dt / max(1, math.ceil(control_dt / MAX_TIMESTEP - 1e-9))


def rebuilt_plant(robot: RobotModel, spec: Scenario, step: float):
    """The MuJoCo plant rebuilt from ``robot``'s Pinocchio model with ``spec``'s plant
    options (integrator, joint damping and frictionloss) and physics step ``step`` (s).

    Raises:
        InputError: MuJoCo cannot build it (e.g. a joint type it has no counterpart for).
    """
    try:
        return build_plant(robot.model, PlantOptions(
            timestep=step, integrator=spec.plant.integrator, joint_damping=spec.plant.joint_damping,
            joint_frictionloss=spec.plant.joint_frictionloss))
    except (ValueError, NotImplementedError) as error:
        raise InputError(f"plant of robot '{robot.name}': {error}") from None


def controller_folder(robot: RobotModel, controller: str, folder: str | Path | None = None) -> Path:
    """Generate ``controller`` for ``robot`` into the sim cache, or check a given folder.

    Raises:
        InputError: ``folder`` was generated for another robot, model or controller.
    """
    if folder is None:
        return generate(robot, controller, out=sim_cache_dir())
    folder = Path(folder)
    meta_path = folder / "meta.json"
    if not meta_path.is_file():
        raise InputError(f"{folder}: not a generated folder (no meta.json)")
    meta = json.loads(meta_path.read_text())
    if (meta.get("robot", {}).get("source_sha256") != robot.source_sha256
            or meta.get("controller") != controller or meta["robot"].get("name") != robot.name):
        raise InputError(f"{meta_path}: generated for robot '{meta.get('robot', {}).get('name')}' "
                         f"controller '{meta.get('controller')}', not '{robot.name}' '{controller}' "
                         f"(or its model/mass error differs)")
    return folder


def _model_error(robot: RobotModel, model_error, seed: int) -> MassPerturbation | None:
    if model_error is None:
        return None
    if isinstance(model_error, MassPerturbation):
        return model_error
    if isinstance(model_error, dict):
        return link_factors(robot, factors=model_error, seed=seed)
    return link_factors(robot, scale=float(model_error), seed=seed)


def controller_robot(robot: RobotModel, model_error=None, seed: int = 0) -> tuple[MassPerturbation | None, RobotModel]:
    """The robot :func:`simulate` generates the controller from.

    With :func:`controller_folder` this gives the ``folder`` for repeated runs of one
    controller (e.g. a gain search) without regenerating it at every call.

    Args:
        robot: the nominal robot.
        model_error, seed: as in :func:`simulate`.

    Returns:
        The mass perturbation (None for the exact model) and the controller's robot
        (``robot`` itself for the exact model).
    """
    perturbation = _model_error(robot, model_error, seed)
    return perturbation, robot if perturbation is None else apply_perturbation(robot, perturbation)


#: Inputs that are references or state, never gain overrides.
_NOT_GAINS = {"q", "dq", "q_rest"}
#: Gains that may be negative: adm_task_pid's K_i (a negative K_i gives the conventional
#: integral of eq. (51), :mod:`symosc.controllers.admittance_task`).
_SIGNED_GAINS = {"Ki"}


def _gains(robot: RobotModel, gains: dict | None, inputs: list | None = None) -> dict:
    """Validate constant input overrides (gains, friction estimates) and broadcast sizes.

    Names are the policy's inputs that have defaults (e.g. ``kp1``, ``kd_null``, mrosc's
    ``K``, ``K_I``, ``fv_hat``); without ``inputs`` the task and posture gains.
    """
    if inputs is None:
        sizes = {"kp_null": robot.nv, "kd_null": robot.nv}
        for i, task in enumerate(robot.tasks, start=1):
            sizes.update({f"kp{i}": task.dim, f"kd{i}": task.dim})
    else:
        sizes = {p["name"]: p["shape"][0] * p["shape"][1] for p in inputs
                 if "default" in p and p["name"] not in _NOT_GAINS and not p["name"].endswith("_d")}
    out = {}
    for name, value in (gains or {}).items():
        if name not in sizes:
            raise InputError(f"gains: unknown gain '{name}' (known: {', '.join(sizes)})")
        array = np.asarray(value, dtype=float)
        negative = name not in _SIGNED_GAINS and np.any(array < 0)
        if array.size not in (1, sizes[name]) or not np.all(np.isfinite(array)) or negative:
            raise InputError(f"gains: '{name}' needs 1 or {sizes[name]} finite values"
                             + ("" if name in _SIGNED_GAINS else " >= 0"))
        out[name] = np.broadcast_to(array.reshape(-1), (sizes[name],)).copy()
    return out


def simulate(robot: str | Path | RobotModel = DEFAULT_ROBOT, controller: str = "osc",
             scenario: str | Path | Scenario = "line", *, model_error=None, seed: int = 0,
             json_path: str | Path | None = None, plot_path: str | Path | None = None,
             implementation: str = "generated", compare_reference: bool = False,
             probe_null_space: bool = False, folder: str | Path | None = None,
             timestep: float | None = None, gains: dict | None = None,
             control_dt: float | None = None, outer_dt: float | None = None, plant: str = "auto",
             contacts: bool = False, actuation: str = "motors") -> SimulationResult:
    """Run a controller on the MuJoCo plant of ``robot`` through ``scenario``.

    Args:
        robot: built-in name, robot folder, URDF/MJCF path or a loaded robot (nominal);
            a floating-base robot runs :func:`symosc.sim.floating.simulate_floating`
            (controller ``tpfl``, floating scenarios such as ``basso``).
        controller: controller name (``osc``, ``ct_task``, ``ct_joint``, ``mrosc``; see
            :func:`symosc.sim.policies.make_policy` for how each is driven).
        scenario: built-in scenario name (``line``, ``hold``, ``sine``, ``push``,
            ``nullspace``), a scenario TOML path, or a :class:`Scenario`.
        model_error: None (exact model); a fraction s: every link's mass and inertia
            scaled by a factor uniform in [1 - s, 1 + s] (seeded); a {link: factor}
            dict; or a :class:`~symosc.sim.perturb.MassPerturbation`. Controller only:
            the plant keeps the nominal model.
        seed: seed of the random mass factors.
        json_path: write the metrics JSON here.
        plot_path: write a PNG of errors and torques here.
        implementation: ``generated`` (the compiled library) or ``numpy``
            (:class:`~symosc.sim.reference.ReferenceOSC` on MuJoCo's dynamics; exact model only).
        compare_reference: also evaluate the numpy reference on every measurement and
            report the torque difference (``reference_agreement`` in the metrics).
        probe_null_space: record the null-space probe (``null_space`` in the metrics).
        folder: an already generated controller folder for this (possibly perturbed)
            robot; default: generate into :func:`sim_cache_dir`.
        timestep: physics step (s); default the scenario's, else :func:`default_timestep`.
        gains: constant controller inputs overriding the robot's defaults, e.g.
            ``{"kp_null": (nv,), "kd_null": (nv,)}`` or ``{"kp1": ..., "kd1": ...}``
            (gains are run-time inputs of the generated function: no regeneration);
            also mrosc's ``K``, ``K_I``, ``fv_hat``, ``fc_hat`` and ct_joint's ``kp``, ``kd``.
        control_dt: control period (s), default the robot's (the inner period of mrosc).
        outer_dt: outer-loop period of mrosc (s), default its meta.json ``outer_dt``.
        plant: ``auto`` (default): an MJCF robot runs on its own file's compiled model
            (:mod:`symosc.sim.mjcf_plant`: its damping, friction, limits, actuators and
            other trees; the integrator is the file's, the physics step chosen as for
            any robot), a URDF or built-in robot on the plant rebuilt from its Pinocchio
            model; ``file`` or ``rebuilt`` to choose.
        contacts: the file plant keeps the file's contacts (default: disabled).
        actuation: the file plant's ``motors`` (default: ctrl = τ / gear on the file's
            torque motors, other actuators on the robot refused) or ``direct``
            (τ as ``qfrc_applied``, the file's actuators on the robot disabled).

    Returns:
        The :class:`SimulationResult`.

    Raises:
        InputError: unknown robot, controller, scenario or implementation; bad options.
    """
    nominal = robot if isinstance(robot, RobotModel) else load_robot(robot)
    if nominal.floating_base:  # tpfl on the hydro (or rigid) plant, floating scenarios
        from symosc.sim.floating import simulate_floating

        extra = {"model_error": model_error is not None, "implementation": implementation != "generated",
                 "compare_reference": compare_reference, "probe_null_space": probe_null_space,
                 "outer_dt": outer_dt is not None, "plant": plant != "auto", "contacts": contacts,
                 "actuation": actuation != "motors"}
        if any(extra.values()):
            raise InputError(f"robot '{nominal.name}' has a floating base: option "
                             f"{next(k for k, v in extra.items() if v)} is not supported for it")
        return simulate_floating(nominal, controller, scenario, folder=folder, json_path=json_path,
                                 plot_path=plot_path, control_dt=control_dt, timestep=timestep, gains=gains)
    spec = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    if implementation not in ("generated", "numpy"):
        raise InputError(f"unknown implementation '{implementation}' (generated, numpy)")
    perturbation, ctrl_robot = controller_robot(nominal, model_error, seed)
    control_dt = control_dt or nominal.control_dt
    step = timestep or spec.plant.timestep or default_timestep(control_dt)
    file_plant = _file_plant(nominal, plant, step, spec, contacts, actuation)
    if file_plant is not None:
        mj_model = file_plant.model
    else:
        mj_model = rebuilt_plant(nominal, spec, step)
    states = StateMap(nominal.model, mj_model, None if file_plant is None else file_plant.drive)

    generated = None
    if implementation == "generated":
        generated = controller_folder(ctrl_robot, controller, folder)
        policy = make_policy(load(generated), ctrl_robot, control_dt, outer_dt)
        if probe_null_space and policy.stateful:
            raise InputError(f"controller '{controller}': the null-space probe needs a stateless 'tau' law")
    else:
        if controller != "osc" or perturbation is not None:
            raise InputError("implementation 'numpy' exists for controller 'osc' with the exact model only")
        policy = ReferenceOSC(nominal, mj_model)
    shadow = ReferenceOSC(nominal, mj_model) if compare_reference else None

    poses = start_poses(nominal, mj_model, states)
    q0 = pin.difference(nominal.model, pin.neutral(nominal.model), np.asarray(nominal.q_start, float))
    references = build_references(nominal, spec, poses, q0)
    operator = None if spec.operator is None else operator_wrench(spec.operator, nominal)
    if implementation == "generated":
        provided = {"q", "dq", *references.at(0.0)[0], *(gains or {}), *(["wrench"] if operator else [])}
        missing = [p["name"] for p in policy.inputs if "default" not in p and p["name"] not in provided]
        if missing:
            raise InputError(f"controller '{controller}' needs input(s) {', '.join(missing)} that scenario "
                             f"'{spec.name}' does not provide (scenarios give task references x/R/v/a_d, q_rest, "
                             f"and with an [operator] table the F/T sensor's 'wrench')")
    options = LoopOptions(
        duration=spec.duration, control_dt=control_dt, delay_steps=spec.delay_steps,
        q_std=spec.noise.q_std, dq_std=spec.noise.dq_std, noise_seed=spec.noise.seed,
        effort_limits=tuple(np.asarray(nominal.effort_limits, float).tolist()), wrench=spec.wrench,
        operator=operator, divergence=spec.divergence, probe_null_space=probe_null_space)
    overrides = _gains(nominal, gains, getattr(policy, "inputs", None))
    try:
        record = run_loop(nominal, mj_model, policy, references, options, shadow=shadow, extra_inputs=overrides,
                          states=states)
    except ValueError as error:
        raise InputError(f"scenario '{spec.name}' on robot '{nominal.name}': {error}") from None

    name = controller if implementation == "generated" else f"{controller} (numpy reference)"
    metrics = summarize(nominal, record, controller=name, scenario=spec.name, duration=spec.duration)
    metrics["implementation"] = implementation
    metrics["model_error"] = None if perturbation is None else {
        "kind": "link mass and inertia scale", **perturbation.as_dict(),
        "controller_robot": ctrl_robot.name}
    metrics["scenario_description"] = spec.description
    metrics["gains"] = {k: v.tolist() for k, v in overrides.items()}
    metrics["plant"] = "rebuilt" if file_plant is None else "file"
    if file_plant is not None:
        q_start = np.asarray(nominal.q_start, dtype=float)
        metrics["plant_model_error"] = plant_model_error(
            nominal, file_plant, record, applied_torque(file_plant, record.tau),
            dynamics_difference(file_plant, ctrl_robot.model, q_start))
    if json_path is not None:
        path = Path(json_path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(metrics, indent=2) + "\n")
    if plot_path is not None:
        from symosc.sim.plot import plot_record

        error = "" if perturbation is None else (
            f", mass error ±{perturbation.scale:.0%} seed {perturbation.seed}" if perturbation.scale is not None
            else ", mass error (given factors)")
        plot_record(nominal, record, plot_path, title=f"{nominal.name} {name} {spec.name}{error}")
    return SimulationResult(metrics, record, spec, nominal, ctrl_robot, generated, file_plant, references)


def _file_plant(robot: RobotModel, plant: str, step: float, spec: Scenario, contacts: bool,
                actuation: str) -> FilePlant | None:
    """The MJCF file plant :func:`simulate` runs on, or None for the rebuilt plant.

    Raises:
        InputError: unknown ``plant``; ``file`` for a robot that is not an MJCF file;
            file-plant options (``contacts``, ``actuation``) on a rebuilt plant; what
            :func:`~symosc.sim.mjcf_plant.build_file_plant` refuses.
    """
    if plant not in PLANTS:
        raise InputError(f"unknown plant '{plant}' (expected one of {', '.join(PLANTS)})")
    mjcf = is_mjcf(Path(robot.source))
    if plant == "file" and not mjcf:
        raise InputError(f"{robot.source}: plant 'file' needs an MJCF robot (this is not a <mujoco> file)")
    if plant == "rebuilt" or not mjcf:
        if contacts or actuation != "motors":
            raise InputError("--contacts and --actuation apply to the plant of an MJCF file; the plant "
                             f"rebuilt from robot '{robot.name}' has no geoms and one gear-1 motor per dof")
        return None
    return build_file_plant(robot, step, contacts=contacts, actuation=actuation,
                            extra_damping=spec.plant.joint_damping, extra_frictionloss=spec.plant.joint_frictionloss)
