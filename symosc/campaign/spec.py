"""Campaign specs: TOML → frozen :class:`CampaignSpec` → a list of keyed :class:`Sample`.

Schema (documented with examples in ``docs/campaigns.md``)::

    [campaign]
    name = "smoke"                # default: file stem
    seed = 7                      # campaign seed: each sample's seed = hash(seed, key)
    metrics = ["rms_pos_m"]       # kept per sample, see METRICS
    control_dt = 0.005            # s, control period (default: each robot's)
    duration = 4.0                # s, overrides the scenario's duration
    effort_limits = false         # false: lift the robots' effort limits (Vuong's model had none)
    gain_reference = "predicted"  # w = w_ratio × w_max(λ, T, delay) ("predicted", Vuong eq. 24)
                                  #   or × w_max(1, T, delay) ("exact")
    max_failures = 3              # worker deaths tolerated per sample before it is recorded failed

    [[grid]]                      # a cartesian product over the AXES given as lists
    robot = ["arm1"]
    controller = ["ct_joint", "ct_task"]
    w_ratio = [0.98, 1.02]
    mass_scale = [1.0, 1.2]

    [[random]]                    # seeded draws: lists are choices, {uniform = [a, b]} or
    count = 20                    #   {integers = [a, b]} (inclusive) are drawn per sample
    robot = ["arm1"]
    w_ratio = { uniform = [0.5, 1.5] }

    [[grid]]                      # Wu Experiment #1 (Tables II/III) on g1_upper's hierarchy
    robot = ["g1_upper"]
    config = ["hierarchy"]        # robots/g1_upper/hierarchy.toml (or any TOML path)
    controller = ["osf", "pdmt"]
    scenario = ["wu_experiment1"] # an EXPERIMENTS name: no gains, delay, noise or friction axes
    mass_links = ["arms"]         # the 14 arm links' factors U[1 - e, 1 + e], waist exact
    mass_error = [0.2]
    mass_seed = [0, 1, 2]

A sample's key names its robot, controller and every axis that differs from its default;
its seed hashes the campaign seed with that key, so neither depends on execution order.
"""

from __future__ import annotations

import hashlib
import itertools
import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from symosc._paths import robots_dir
from symosc.errors import InputError

#: Sample axes and their defaults. w/w_ratio None: the robot's default gains.
AXES = {
    "robot": "arm1", "controller": "osc", "scenario": "line",
    "config": None,       # robot config: a name (robots/<robot>/<name>.toml) or a TOML path
    "w": None,            # rad/s: PD bandwidth, k_p = w², k_v = 2w (Vuong eq. 24)
    "w_ratio": None,      # w / w_max (see gain_reference)
    "mass_scale": 1.0,    # λ: every link's mass and inertia × λ in the controller (Ω = λ I)
    "mass_error": 0.0,    # e: link factors uniform in [1 - e, 1 + e] (times λ)
    "mass_seed": 0,       # seed of those factors
    "mass_links": "all",  # links those factors apply to: "all", or "arms" (the left_*/right_* joints)
    "delay_steps": None,  # 0 or 1 (None: the scenario's)
    "q_std": 0.0,         # rad, sensor noise on q (seeded by the sample seed)
    "dq_std": 0.0,        # rad/s, sensor noise on dq
    "joint_damping": 0.0,       # N·m·s/rad, plant only
    "joint_frictionloss": 0.0,  # N·m, plant only
}
_TEXT = {"robot", "controller", "scenario", "config", "mass_links"}
MASS_LINKS = ("all", "arms")
#: Closed loops that are not scenario files: Wu, Ott, Dietrich's Experiment #1 (free-motion
#: tracking, :mod:`symosc.campaign.wu_sample`) on a robot with its hierarchy config.
EXPERIMENTS = ("wu_experiment1",)
#: Axes an experiment does not take (its gains are the laws' defaults, Wu Table I; its plant
#: has no delay, noise or friction).
_NOT_IN_EXPERIMENTS = ("w", "w_ratio", "mass_scale", "delay_steps", "q_std", "dq_std",
                       "joint_damping", "joint_frictionloss")
_INTEGER = {"mass_seed", "delay_steps"}
#: Metrics a spec may keep: top-level fields of the simulate JSON (DESIGN contract 4)
#: and task 1's error fields, plus the Fig. 2 errors (initial and late, m or rad).
METRICS = ("max_abs_tau", "saturation_count", "status_max", "chattering_index_Nm", "simulated_time",
           "rms_pos_m", "max_pos_m", "final_pos_m", "rms_ang_rad", "max_ang_rad", "final_ang_rad",
           "initial_error", "late_error", "diverged", "sigma_min_J")
#: Per-level RMS metrics of an experiment (Wu Sec. IV): ``L<i>_pos_m``, ``L<i>_ang_rad``
#: (pose levels), ``L<i>_rad`` (joint levels).
LEVEL_METRIC = re.compile(r"L[1-9][0-9]*_(pos_m|ang_rad|rad)")
GAIN_REFERENCES = ("predicted", "exact")


@dataclass(frozen=True)
class Sample:
    """One closed loop of a campaign.

    Attributes:
        index: position in the expanded campaign (report order only).
        key: canonical ``name=value`` text of the non-default axes.
        seed: 63-bit seed from the campaign seed and ``key``.
        params: every axis of :data:`AXES`, as a sorted tuple of (name, value).
    """

    index: int
    key: str
    seed: int
    params: tuple

    def get(self, name: str):
        return dict(self.params)[name]

    def build_key(self) -> tuple:
        """(robot, controller, model error, config, mass links): samples sharing it share a
        generated controller (the arguments of :func:`symosc.campaign.sample.build`)."""
        p = dict(self.params)
        return p["robot"], p["controller"], p["mass_scale"], p["mass_error"], p["mass_seed"], p["config"], p["mass_links"]


@dataclass(frozen=True)
class CampaignSpec:
    """A parsed campaign: settings and its expanded samples."""

    name: str
    seed: int
    metrics: tuple[str, ...]
    samples: tuple[Sample, ...]
    control_dt: float | None = None
    duration: float | None = None
    effort_limits: bool = True
    gain_reference: str = "predicted"
    max_failures: int = 3
    source: str = ""
    sha256: str = field(default="", compare=False)


def sample_key(params: dict) -> str:
    """Canonical key: robot and controller always, other axes where not default."""
    parts = [f"{name}={params[name]!r}" if name not in _TEXT else f"{name}={params[name]}"
             for name in AXES if name in ("robot", "controller") or params[name] != AXES[name]]
    return " ".join(parts)


def sample_seed(campaign_seed: int, key: str) -> int:
    """Seed of a sample: the first 63 bits of SHA-256(campaign seed, key)."""
    digest = hashlib.sha256(f"{campaign_seed}\x00{key}".encode()).digest()
    return int.from_bytes(digest[:8], "big") >> 1


def config_file(robot: str, config: str | None) -> Path | None:
    """The TOML file of a ``config`` axis value: a path ending in ``.toml``, else the file
    ``<config>.toml`` of the robot's folder (``robots/<robot>/`` or the robot path itself)."""
    if config is None:
        return None
    if config.endswith(".toml"):
        return Path(config)
    folder = Path(robot) if Path(robot).is_dir() else robots_dir() / robot
    return folder / f"{config}.toml"


def _value(name: str, value, where: str):
    """Check one axis value."""
    if name in _TEXT:
        if not isinstance(value, str) or not value:
            raise InputError(f"{where}: expected a name, got {value!r}")
        if name == "mass_links" and value not in MASS_LINKS:
            raise InputError(f"{where}: expected one of {', '.join(MASS_LINKS)}, got {value!r}")
        return value
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise InputError(f"{where}: expected a finite number, got {value!r}")
    if value < 0 or (name == "mass_scale" and value == 0) or (name == "mass_error" and value >= 1):
        raise InputError(f"{where}: out of range: {value!r}")
    if name in _INTEGER:
        if value != int(value) or (name == "delay_steps" and value not in (0, 1)):
            raise InputError(f"{where}: expected {'0 or 1' if name == 'delay_steps' else 'an integer'}, got {value!r}")
        return int(value)
    return float(value)


def _check_axes(table: dict, where: str, allowed: set) -> None:
    for name in table:
        if name not in allowed:
            raise InputError(f"{where}: unknown field '{name}' (axes: {', '.join(AXES)})")


def _grid(table: dict, where: str) -> list[dict]:
    _check_axes(table, where, set(AXES))
    axes = []
    for name, values in table.items():
        values = values if isinstance(values, list) else [values]
        if not values:
            raise InputError(f"{where}.{name}: empty list")
        axes.append([(name, _value(name, v, f"{where}.{name}")) for v in values])
    return [{**AXES, **dict(combo)} for combo in itertools.product(*axes)]


def _random(table: dict, where: str, rng: np.random.Generator) -> list[dict]:
    _check_axes(table, where, set(AXES) | {"count"})
    count = table.get("count")
    if isinstance(count, bool) or not isinstance(count, int) or count < 1:
        raise InputError(f"{where}.count: expected a positive integer, got {count!r}")
    out = []
    for _ in range(count):
        params = dict(AXES)
        for name, rule in table.items():
            if name == "count":
                continue
            at = f"{where}.{name}"
            if isinstance(rule, list):
                if not rule:
                    raise InputError(f"{at}: empty list")
                value = rule[int(rng.integers(len(rule)))]
            elif isinstance(rule, dict) and len(rule) == 1 and next(iter(rule)) in ("uniform", "integers"):
                kind, bounds = next(iter(rule.items()))
                if not (isinstance(bounds, list) and len(bounds) == 2 and all(
                        isinstance(b, (int, float)) and not isinstance(b, bool) for b in bounds) and bounds[0] <= bounds[1]):
                    raise InputError(f"{at}.{kind}: expected [low, high] with low <= high, got {bounds!r}")
                value = float(rng.uniform(*bounds)) if kind == "uniform" else int(rng.integers(bounds[0], bounds[1] + 1))
            else:
                value = rule
            params[name] = _value(name, value, at)
        out.append(params)
    return out


def _check_sample(p: dict, where: str, settings: dict) -> None:
    """Cross-axis checks of one sample: its config file exists; an experiment has its own
    gains, plant and period (see :data:`EXPERIMENTS`) and needs the hierarchy config."""
    config = config_file(p["robot"], p["config"])
    if config is not None and not config.is_file():
        raise InputError(f"{where}.config: no file {config} (config '{p['config']}' of robot '{p['robot']}')")
    if p["scenario"] not in EXPERIMENTS:
        return
    for name in _NOT_IN_EXPERIMENTS:
        if p[name] != AXES[name]:
            raise InputError(f"{where}.{name}: scenario {p['scenario']} does not take it "
                             "(its gains are the laws' defaults, Wu Table I; no delay, noise or friction)")
    if "control_dt" in settings:
        raise InputError(f"{where}.scenario: {p['scenario']} runs at the robot's control period; "
                         "remove campaign.control_dt")
    if p["config"] is None:
        raise InputError(f"{where}.config: scenario {p['scenario']} needs the robot's hierarchy config "
                         "(e.g. config = \"hierarchy\")")


def parse_spec(path: str | Path) -> CampaignSpec:
    """Read and expand a campaign TOML file.

    Raises:
        InputError: unreadable file, unknown field, bad value (one line naming the field).
    """
    path = Path(path)
    try:
        raw = path.read_bytes()
        data = tomllib.loads(raw.decode())
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as error:
        raise InputError(f"{path}: {error}") from None
    where = str(path)
    for name in data:
        if name not in ("campaign", "grid", "random"):
            raise InputError(f"{where}: unknown table '{name}' (campaign, grid, random)")
    settings = data.get("campaign", {})
    known = {"name", "seed", "metrics", "control_dt", "duration", "effort_limits", "gain_reference", "max_failures"}
    if not isinstance(settings, dict):
        raise InputError(f"{where}: field campaign: expected a table")
    for name in settings:
        if name not in known:
            raise InputError(f"{where}: field campaign.{name}: unknown (known: {', '.join(sorted(known))})")
    seed = settings.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise InputError(f"{where}: field campaign.seed: expected an integer, got {seed!r}")
    metrics = settings.get("metrics", ["rms_pos_m", "max_pos_m", "max_abs_tau"])
    if not isinstance(metrics, list) or any(not isinstance(m, str) or (
            m not in METRICS and not LEVEL_METRIC.fullmatch(m)) for m in metrics):
        raise InputError(f"{where}: field campaign.metrics: expected a list of {', '.join(METRICS)}, "
                         "L<i>_pos_m, L<i>_ang_rad, L<i>_rad")
    optional = {}
    for name in ("control_dt", "duration"):
        if name in settings:
            optional[name] = _value(name, settings[name], f"{where}: field campaign.{name}")
            if optional[name] <= 0:
                raise InputError(f"{where}: field campaign.{name}: must be > 0")
    effort = settings.get("effort_limits", True)
    reference = settings.get("gain_reference", "predicted")
    failures = settings.get("max_failures", 3)
    if not isinstance(effort, bool):
        raise InputError(f"{where}: field campaign.effort_limits: expected true or false")
    if reference not in GAIN_REFERENCES:
        raise InputError(f"{where}: field campaign.gain_reference: expected one of {', '.join(GAIN_REFERENCES)}")
    if isinstance(failures, bool) or not isinstance(failures, int) or failures < 1:
        raise InputError(f"{where}: field campaign.max_failures: expected a positive integer")
    grids, draws = data.get("grid", []), data.get("random", [])
    if not isinstance(grids, list) or not isinstance(draws, list) or not (grids or draws):
        raise InputError(f"{where}: needs at least one [[grid]] or [[random]] table")
    params = [(f"{where}: field grid[{i}]", p) for i, g in enumerate(grids)
              for p in _grid(g, f"{where}: field grid[{i}]")]
    for i, table in enumerate(draws):
        rng = np.random.default_rng(sample_seed(seed, f"random[{i}]") % 2**32)
        params += [(f"{where}: field random[{i}]", p) for p in _random(table, f"{where}: field random[{i}]", rng)]
    samples, seen = [], set()
    for at, p in params:
        _check_sample(p, at, optional)
        if p["w"] is not None and p["w_ratio"] is not None:
            raise InputError(f"{where}: a sample sets both w and w_ratio ({sample_key(p)})")
        key = sample_key(p)
        if key not in seen:
            seen.add(key)
            samples.append(Sample(len(samples), key, sample_seed(seed, key), tuple(sorted(p.items()))))
    return CampaignSpec(name=settings.get("name", path.stem), seed=seed, metrics=tuple(metrics),
                        samples=tuple(samples), effort_limits=effort, gain_reference=reference,
                        max_failures=failures, source=str(path), sha256=hashlib.sha256(raw).hexdigest(), **optional)
