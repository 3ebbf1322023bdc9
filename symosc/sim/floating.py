"""Closed loop of a floating-base robot: ``symosc simulate aiauv --controller tpfl --scenario basso``.

Stages: robot → generated ``tpfl`` controller (cached folder) → plant (with a
``hydro.toml``: :mod:`symosc.sim.hydro_plant`, buoyancy, damping and the added-mass
reaction applied at every physics step; without: the rebuilt rigid plant, τ as
``qfrc_applied = T τ``) → scenario (:mod:`symosc.sim.floating_scenario`: start state and
references) → loop (:func:`symosc.sim.loop.run_loop`, policy
:class:`~symosc.sim.tpfl_policy.TpflPolicy`) → metrics (contract 4, plus
``compatibility``), JSON, plot.

State conventions: Pinocchio's free flyer q = (p, quaternion x, y, z, w), velocity
(v, ω) both in base-link axes; MuJoCo's free joint qpos = (p, quaternion w, x, y, z),
qvel = (v in world axes, ω in body axes); the maps are
:func:`symosc.sim.plant.pinocchio_state_from_mujoco` and
:func:`~symosc.sim.plant.velocity_map` (tested in tests/sim/test_floating_loop.py).

Timing: the control period is the robot's ``control_dt`` (aiauv: 10 ms; the closed
loop of Basso Sec. 5 has time constants ~5 s, K_p = 0.04, K_d = 0.4). The physics step
defaults to the control period (:data:`PHYSICS_STEPS` = 1; aiauv: 10 ms), not 1 ms:
the hydrodynamic forces are evaluated in Python at every physics step (~1.5 ms each
here), and the plant's fastest passive mode (a link's pitch restoring mode, estimated
sqrt(m g 0.02 m / (I + I_A)) ≈ 2.4 rad/s) has ω h ≈ 0.024. Measured (tests/sim/test_floating_loop.py, constant
references, 30 s): the kept error rows deviate from the solution of Basso eq. (100) by
3.1e-4, 6.2e-4, 1.25e-3 of the initial error at T = h = 5, 10, 20 ms, first order in T.
"""

from __future__ import annotations

import dataclasses
import json
from functools import partial
from pathlib import Path

import numpy as np

from symosc.api import load
from symosc.errors import InputError
from symosc.hydro import hydro_model
from symosc.robot import RobotModel
from symosc.sim.floating_scenario import FloatingScenario, basso_setup, load_floating_scenario
from symosc.sim.hydro_plant import build_hydro_plant, step as hydro_step
from symosc.sim.loop import LoopOptions, SimRecord, StateMap, run_loop
from symosc.sim.metrics import summarize
from symosc.sim.plant import PlantOptions, build_plant
from symosc.sim.tpfl_policy import TpflPolicy

PHYSICS_STEPS = 1  # physics steps per control period by default


def compatibility(record: SimRecord, sizes: list[int]) -> dict:
    """Changes of Algorithm 1's masks over a run, and where τ jumps most.

    Args:
        record: a run of :class:`~symosc.sim.tpfl_policy.TpflPolicy` (signal ``E``).
        sizes: m_i per task.

    Returns:
        ``changes``: per control step k where E differs from step k − 1: {``t`` (s),
        ``m_check`` (m̌_i after), ``dropped`` (per task, the dropped rows after)};
        ``m_check_start``, ``m_check_end``; ``max_dtau``: the largest ‖τ_k − τ_(k−1)‖ (N, N·m)
        and its time ``t_max_dtau`` (s, time of step k).
    """
    E = record.signals["E"]
    bounds = np.cumsum([0] + sizes)

    def split(mask):
        m_check = [int(mask[a:b].sum()) for a, b in zip(bounds[:-1], bounds[1:])]
        dropped = [[int(r) for r in np.flatnonzero(mask[a:b] == 0)] for a, b in zip(bounds[:-1], bounds[1:])]
        return m_check, dropped

    changes = []
    for k in np.flatnonzero(np.any(E[1:] != E[:-1], axis=1)) + 1:
        m_check, dropped = split(E[k])
        changes.append({"t": float(record.t[k]), "m_check": m_check, "dropped": dropped})
    jumps = np.linalg.norm(np.diff(record.tau_cmd, axis=0), axis=1)
    k = int(np.argmax(jumps)) + 1 if jumps.size else 0
    return {"changes": changes, "m_check_start": split(E[0])[0], "m_check_end": split(E[-1])[0],
            "dropped_start": split(E[0])[1], "max_dtau": float(jumps.max()) if jumps.size else 0.0,
            "t_max_dtau": float(record.t[k])}


def tpfl_folder(robot: RobotModel, rank_tolerance: float | None = None) -> Path:
    """The tpfl controller of ``robot`` in the sim cache, generated with Algorithm 1's
    ``rank_tolerance`` (None: the controller's default, folder ``<cache>/sim``; else
    ``<cache>/sim/rank<tol>``)."""
    from symosc.codegen.render import render, write_folder
    from symosc.controllers.tpfl import build_tpfl
    from symosc.sim.run import controller_folder, sim_cache_dir

    if rank_tolerance is None:
        return controller_folder(robot, "tpfl")
    spec = build_tpfl(robot, rank_tolerance=rank_tolerance)
    return write_folder(render(spec), sim_cache_dir() / f"rank{rank_tolerance:g}" / robot.name / "tpfl")


def floating_plant(robot: RobotModel, timestep: float):
    """(MuJoCo model, plant_step or None): the hydro plant when the robot has a hydro.toml."""
    if hydro_model(robot) is None:
        return build_plant(robot.model, PlantOptions(timestep=timestep)), None
    plant = build_hydro_plant(robot, options=PlantOptions(timestep=timestep))
    return plant.mj_model, partial(hydro_step, plant)


def simulate_floating(robot: RobotModel, controller: str = "tpfl",
                      scenario: str | Path | FloatingScenario = "basso", *,
                      folder: str | Path | None = None, json_path: str | Path | None = None,
                      plot_path: str | Path | None = None, control_dt: float | None = None,
                      timestep: float | None = None, duration: float | None = None,
                      gains: dict | None = None):
    """Run ``tpfl`` on the floating-base plant of ``robot`` through a floating scenario.

    Args:
        robot: a floating-base robot whose tasks are (pose, base position, joints).
        controller: ``tpfl`` (the only law with Algorithm 1's outputs).
        scenario: built-in floating scenario name (``basso``), a TOML path or a
            :class:`FloatingScenario`.
        folder: a generated tpfl folder of ``robot`` (default: generate into the sim cache).
        json_path, plot_path: where to write the metrics JSON and the PNG.
        control_dt: control period (s), default the robot's.
        timestep: physics step (s), default control_dt / :data:`PHYSICS_STEPS`.
        duration: simulated time (s), default the scenario's.
        gains: constant inputs overriding the defaults (``Kp<i>``, ``Kd<i>``).

    Returns:
        A :class:`symosc.sim.run.SimulationResult` (``scenario`` the :class:`FloatingScenario`).

    Raises:
        InputError: another controller; a scenario or robot the scenario does not fit.
    """
    from symosc.sim.run import SimulationResult, _gains, controller_folder

    if controller != "tpfl":
        raise InputError(f"robot '{robot.name}' has a floating base: simulate runs controller 'tpfl' on it "
                         f"(Basso & Pettersen), not '{controller}'")
    spec = scenario if isinstance(scenario, FloatingScenario) else load_floating_scenario(scenario)
    if duration is not None:
        spec = dataclasses.replace(spec, duration=float(duration))
    q_start, references = basso_setup(robot, spec)
    run_robot = dataclasses.replace(robot, q_start=q_start)
    control_dt = control_dt or robot.control_dt
    mj_model, plant_step = floating_plant(robot, timestep or control_dt / PHYSICS_STEPS)
    generated = tpfl_folder(robot, spec.rank_tolerance) if folder is None else controller_folder(
        robot, controller, folder)
    policy = TpflPolicy(load(generated))
    overrides = _gains(robot, gains, policy.inputs)
    options = LoopOptions(duration=spec.duration, control_dt=control_dt,
                          effort_limits=tuple(np.asarray(robot.effort_limits, float).tolist()),
                          divergence=spec.divergence)
    try:
        record = run_loop(run_robot, mj_model, policy, references, options, extra_inputs=overrides,
                          states=StateMap(robot.model, mj_model), plant_step=plant_step)
    except ValueError as error:
        raise InputError(f"scenario '{spec.name}' on robot '{robot.name}': {error}") from None
    metrics = summarize(run_robot, record, controller=controller, scenario=spec.name, duration=spec.duration)
    metrics.update(implementation="generated", model_error=None, scenario_description=spec.description,
                   gains={k: v.tolist() for k, v in overrides.items()},
                   plant="hydro" if plant_step is not None else "rebuilt",
                   compatibility=compatibility(record, [task.dim for task in robot.tasks]))
    if json_path is not None:
        path = Path(json_path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(metrics, indent=2) + "\n")
    if plot_path is not None:
        from symosc.sim.plot import plot_record

        plot_record(run_robot, record, plot_path, title=f"{robot.name} {controller} {spec.name}")
    return SimulationResult(metrics, record, spec, run_robot, robot, generated)
