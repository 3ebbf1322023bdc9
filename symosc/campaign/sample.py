"""One campaign sample in a worker: its generated controller (by spec hash), the closed
loop, its verdict and metrics as one result row.

Workers receive plain data (the settings, a :class:`~symosc.campaign.spec.Sample`, the
expected spec hash and the folder where the driver built it) and load the generated
library themselves: library handles never cross processes.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import traceback
from pathlib import Path

import numpy as np

import symosc
from symosc.campaign import wu_sample
from symosc.campaign.spec import EXPERIMENTS, CampaignSpec, Sample, config_file
from symosc.errors import InputError
from symosc.gains.discrete import w_max_closed_form
from symosc.reproduce.vuong import is_diverging, is_stable, late_error
from symosc.reproduce.wu import arm_factors, arm_joints
from symosc.robot import RobotModel, load_robot
from symosc.sim.perturb import MassPerturbation, link_factors
from symosc.sim.run import controller_folder, controller_robot, simulate
from symosc.sim.scenario import Scenario, load_scenario


@dataclasses.dataclass(frozen=True)
class Settings:
    """The campaign-wide settings a worker needs (a picklable subset of the spec)."""

    metrics: tuple[str, ...]
    control_dt: float | None
    duration: float | None
    effort_limits: bool
    gain_reference: str
    campaign_sha256: str

    @classmethod
    def of(cls, spec: CampaignSpec) -> "Settings":
        return cls(spec.metrics, spec.control_dt, spec.duration, spec.effort_limits, spec.gain_reference, spec.sha256)


def without_effort_limits(robot: RobotModel) -> RobotModel:
    """``robot`` with infinite effort limits (Vuong's simulation model had none)."""
    return dataclasses.replace(robot, effort_limits=np.full(robot.nv, np.inf))


@functools.lru_cache(maxsize=16)
def nominal_robot(name: str, effort_limits: bool = True, config: str | None = None) -> RobotModel:
    """The plant's robot with its ``config`` axis (:func:`~symosc.campaign.spec.config_file`),
    loaded once per process; without effort limits if asked."""
    robot = load_robot(name, config=config_file(name, config))
    return robot if effort_limits else without_effort_limits(robot)


def model_error(robot: RobotModel, mass_scale: float = 1.0, mass_error: float = 0.0,
                mass_seed: int = 0, mass_links: str = "all") -> MassPerturbation | None:
    """The controller's model error: link factors U[1 − e, 1 + e] (seeded) times λ, on every
    link, or on the arm links only (``mass_links = "arms"``: :func:`symosc.reproduce.wu.arm_factors`).

    Returns None for the exact model (λ = 1, e = 0).

    Raises:
        InputError: ``mass_links = "arms"`` on a robot without left_*/right_* joints.
    """
    if mass_scale == 1.0 and mass_error == 0.0:
        return None
    if mass_links == "arms" and mass_error > 0:
        if not arm_joints(robot):
            raise InputError(f"mass_links: robot '{robot.name}' has no arm joints (left_*, right_*)")
        base = arm_factors(robot, mass_error, mass_seed)
    else:
        base = link_factors(robot, scale=mass_error if mass_error > 0 else None, seed=mass_seed)
    return MassPerturbation(tuple((name, f * mass_scale) for name, f in base.factors),
                            base.scale, base.seed)


def build(robot: str, controller: str, mass_scale: float, mass_error: float, mass_seed: int,
          config: str | None = None, mass_links: str = "all") -> tuple[str, str]:
    """Generate (or reuse from the cache) the controller of one build key
    (:meth:`~symosc.campaign.spec.Sample.build_key`).

    Returns:
        (generated folder, its spec_sha256).
    """
    nominal = nominal_robot(robot, config=config)
    _, ctrl_robot = controller_robot(nominal, model_error(nominal, mass_scale, mass_error, mass_seed, mass_links))
    folder = controller_folder(ctrl_robot, controller)
    return str(folder), json.loads((folder / "meta.json").read_text())["spec_sha256"]


def _folder(sample: Sample, folder: str, spec_sha256: str) -> Path:
    """``folder`` if it holds the controller with ``spec_sha256``, else rebuilt here."""
    meta = Path(folder) / "meta.json"
    if meta.is_file() and json.loads(meta.read_text()).get("spec_sha256") == spec_sha256:
        return Path(folder)
    rebuilt, sha = build(*sample.build_key())
    if sha != spec_sha256:
        raise RuntimeError(f"controller rebuilt on this worker has spec hash {sha[:12]}, not {spec_sha256[:12]}")
    return Path(rebuilt)


def scenario_of(settings: Settings, sample: Sample) -> Scenario:
    """The sample's scenario: duration, delay, sensor noise (seeded by the sample) and
    plant friction from the sample's axes."""
    p = dict(sample.params)
    spec = load_scenario(p["scenario"])
    noise = dataclasses.replace(spec.noise, q_std=p["q_std"], dq_std=p["dq_std"], seed=sample.seed % 2**32)
    plant = dataclasses.replace(spec.plant, joint_damping=spec.plant.joint_damping + p["joint_damping"],
                                joint_frictionloss=spec.plant.joint_frictionloss + p["joint_frictionloss"])
    delay = spec.delay_steps if p["delay_steps"] is None else p["delay_steps"]
    return dataclasses.replace(spec, duration=settings.duration or spec.duration, delay_steps=delay,
                               noise=noise, plant=plant)


def gains_of(settings: Settings, sample: Sample, robot: RobotModel, control_dt: float, delay: int) -> tuple[dict | None, dict]:
    """PD gains k_p = w², k_v = 2w (Vuong eq. 24) and the limits they are scaled by.

    Returns:
        (gains for :func:`~symosc.sim.run.simulate` or None for the robot's own,
        {"w", "w_max_exact", "w_max_predicted"} in rad/s; λ = mass_scale).
    """
    p = dict(sample.params)
    exact = w_max_closed_form(1.0, control_dt, bool(delay))
    predicted = w_max_closed_form(p["mass_scale"], control_dt, bool(delay))
    w = p["w"]
    if p["w_ratio"] is not None:
        w = p["w_ratio"] * (predicted if settings.gain_reference == "predicted" else exact)
    limits = {"w": w, "w_max_exact": exact, "w_max_predicted": predicted}
    if w is None:
        return None, limits
    if p["controller"] == "ct_joint":
        return {"kp": [w * w] * robot.nv, "kd": [2 * w] * robot.nv}, limits
    m = robot.tasks[0].dim
    return {"kp1": [w * w] * m, "kd1": [2 * w] * m}, limits


def _metrics(result, names: tuple[str, ...]) -> dict:
    task = result.metrics["tasks"][0] if result.metrics.get("tasks") else {}
    initial, late = late_error(result)
    extra = {"initial_error": initial, "late_error": late, "diverged": float(result.diverged)}
    out = {}
    for name in names:
        value = extra.get(name, task.get(name, result.metrics.get(name)))
        out[name] = None if value is None else float(value)
    return out


def verdict(result) -> str:
    """``stable``, ``diverged`` or ``bounded`` after a step (the Fig. 2 verdicts of
    :mod:`symosc.reproduce.vuong`); a run that starts on its reference (initial error 0,
    e.g. ``line``) is ``tracked`` unless it reached the divergence threshold."""
    initial, _ = late_error(result)
    if result.diverged or initial > 0.0:
        return "stable" if is_stable(result) else "diverged" if is_diverging(result) else "bounded"
    return "tracked"


def run_sample(settings: Settings, sample: Sample, folder: str | None, spec_sha256: str | None,
               build_error: str | None = None) -> dict:
    """Run one sample; every exception becomes the row's ``error`` (status ``error``).

    Returns:
        The result row (see :func:`symosc.campaign.results.schema`).
    """
    p = dict(sample.params)
    row = {"index": sample.index, "key": sample.key, "seed": sample.seed, **p,
           "symosc_version": symosc.__version__, "campaign_sha256": settings.campaign_sha256,
           "spec_sha256": spec_sha256, "library_sha256": None, "status": "error", "verdict": None,
           "error": build_error, "w_used": None, "w_max_exact": None, "w_max_predicted": None,
           "control_dt": None, **{m: None for m in settings.metrics}}
    if build_error is not None:
        return row
    try:
        generated = _folder(sample, folder, spec_sha256)
        meta = json.loads((generated / "meta.json").read_text())
        row["library_sha256"] = hashlib.sha256((generated / meta["library"]).read_bytes()).hexdigest()
        if p["scenario"] in EXPERIMENTS:
            robot = nominal_robot(p["robot"], config=p["config"])
            verdict_, metrics = wu_sample.run(robot, generated, settings.duration, settings.metrics)
            row.update(status="ok", verdict=verdict_, control_dt=robot.control_dt, **metrics)
            return row
        robot = nominal_robot(p["robot"], settings.effort_limits, p["config"])
        scenario = scenario_of(settings, sample)
        control_dt = settings.control_dt or robot.control_dt
        gains, limits = gains_of(settings, sample, robot, control_dt, scenario.delay_steps)
        result = simulate(robot, p["controller"], scenario, model_error=model_error(
            robot, p["mass_scale"], p["mass_error"], p["mass_seed"], p["mass_links"]), folder=generated, gains=gains,
            control_dt=control_dt)
        row["verdict"] = verdict(result)
        row.update(status="ok", w_used=limits["w"], w_max_exact=limits["w_max_exact"],
                   w_max_predicted=limits["w_max_predicted"], control_dt=control_dt,
                   **_metrics(result, settings.metrics))
    except Exception as error:  # noqa: BLE001 - a failing sample is a result, the campaign goes on
        last = traceback.extract_tb(error.__traceback__)[-1]
        row["error"] = f"{type(error).__name__}: {error} ({Path(last.filename).name}:{last.lineno})".replace("\n", " ")
    return row
