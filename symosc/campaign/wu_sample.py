"""A campaign sample that is Wu, Ott, Dietrich's Experiment #1 (Sec. IV, Tables II/III).

The scenario ``wu_experiment1`` of :data:`symosc.campaign.spec.EXPERIMENTS`: the fast
asynchronous references of :func:`symosc.reproduce.wu_scenarios.experiment1_path` from
q_rest, run by :func:`symosc.reproduce.wu.closed_loop` (nominal plant, momentum observer,
the law's default gains = Wu Table I Experiments #1, 1 kHz, torques unclipped) and
measured by :func:`symosc.reproduce.wu.summary`: the same functions as the reproduction
(``python -m symosc.reproduce wu``), so a sample equals its Table II/III entry for the
same law, model error and duration.
"""

from __future__ import annotations

import html
import json
import shlex
from pathlib import Path

import numpy as np

from symosc.campaign.spec import AXES, EXPERIMENTS
from symosc.controllers.wu import LAWS
from symosc.reproduce import wu_scenarios as sc
from symosc.reproduce.wu import EXP1_DURATION, closed_loop, summary
from symosc.reproduce.wu_report import ROWS, TABLE_II, TABLE_III, level_table
from symosc.robot import RobotModel

#: Tabulated references per (robot model, duration), kept per process (a few MB each).
_REFERENCES: dict = {}
_KEEP = 4
#: Column suffix of a level_rms part: position (m), angle (rad), joint level (rad).
_UNITS = {"pos": "pos_m", "ang": "ang_rad", "": "rad"}


def references(robot: RobotModel, duration: float):
    """Experiment #1's task references for ``robot`` over ``duration`` s, tabulated once per process."""
    key = (robot.name, robot.source_sha256, duration)
    if key not in _REFERENCES:
        if len(_REFERENCES) >= _KEEP:
            _REFERENCES.clear()
        _REFERENCES[key] = sc.tabulate(robot, sc.experiment1_path(), duration, robot.control_dt)
    return _REFERENCES[key]


def level_metric(level: str) -> str:
    """The result column of a :func:`~symosc.reproduce.wu.level_rms` key: ``"L1 pos"`` →
    ``L1_pos_m``, ``"L1 ang"`` → ``L1_ang_rad``, ``"L4"`` (a joint level) → ``L4_rad``."""
    name, _, part = level.partition(" ")
    return f"{name}_{_UNITS[part]}"


def run(robot: RobotModel, folder: Path, duration: float | None, metrics: tuple[str, ...]) -> tuple[str, dict]:
    """Experiment #1 with the controller in ``folder`` on the nominal plant of ``robot``.

    Args:
        robot: the nominal robot with its hierarchy (the plant and the references).
        folder: the generated law (its model may carry the mass error).
        duration: s (None: :data:`~symosc.reproduce.wu.EXP1_DURATION`, the paper's 10 s).
        metrics: the columns asked for; those this run has no value for are None.

    Returns:
        (verdict ``tracked`` or ``diverged``, {metric: value}): per-level RMS (m, rad),
        ``diverged`` (0 or 1), ``sigma_min_J`` (σ_min of the stacked J along the run, Wu eq. 3),
        ``max_abs_tau`` (N·m), ``simulated_time`` (s), ``status_max`` (the largest status bit field).
    """
    duration = duration or EXP1_DURATION
    record = closed_loop(robot, folder, references(robot, duration), duration)
    result = summary(robot, record)
    values = {"diverged": float(result["diverged"]), "sigma_min_J": result["sigma_min_J"],
              "max_abs_tau": result["max_abs_tau"], "simulated_time": result["simulated_s"],
              "status_max": float(np.max(record.status, initial=0)),
              **{level_metric(level): value for level, value in result["rms"].items()}}
    return ("diverged" if result["diverged"] else "tracked"), {m: values.get(m) for m in metrics}


def replay_command(spec, sample, out: Path) -> str:
    """Write a one-sample campaign spec (the sample's key and seed) to ``out/replay/`` and
    return the ``symosc campaign`` command that reruns it (experiments and arm-link model
    errors have no ``symosc simulate`` form)."""
    name = f"sample-{sample.index:05d}"
    path = out / "replay" / f"{name}.toml"
    path.parent.mkdir(parents=True, exist_ok=True)
    params = dict(sample.params)
    settings = {"name": f"{spec.name}-{name}", "seed": spec.seed, "metrics": list(spec.metrics),
                "duration": spec.duration, "control_dt": spec.control_dt, "effort_limits": spec.effort_limits,
                "gain_reference": spec.gain_reference}
    axes = {k: v for k, v in params.items() if v != AXES[k] or k in ("robot", "controller")}
    lines = ["[campaign]", *(f"{k} = {json.dumps(v)}" for k, v in settings.items() if v is not None),
             "", "[[grid]]", *(f"{k} = {json.dumps(v)}" for k, v in axes.items())]
    path.write_text("\n".join(lines) + "\n")
    return shlex.join(["symosc", "campaign", str(path), "--workers", "0", "--out", str(out / "replay" / name)])


def experiment1_doc(rows: list[dict]) -> dict | None:
    """Experiment #1 rows (with every level metric) as :func:`symosc.reproduce.wu.experiment1`'s
    ``{case: {law: [run]}}`` (cases ``nominal``, ``20%``, ...), for its report's tables; None if none."""
    levels = {level: level_metric(level) for level in ROWS}
    chosen = [r for r in rows if r["scenario"] in EXPERIMENTS and r["status"] == "ok"
              and all(r.get(m) is not None for m in levels.values())]
    if not chosen:
        return None
    cases: dict = {}
    for r in sorted(chosen, key=lambda r: (r["mass_error"], r["mass_seed"])):
        case = "nominal" if r["mass_error"] == 0 else f"{r['mass_error']:.0%}"
        run = {"rms": {level: r[m] for level, m in levels.items()}, "diverged": bool(r.get("diverged")),
               "seed": r["mass_seed"]}
        cases.setdefault(case, {}).setdefault(r["controller"], []).append(run)
    laws = [law for law in LAWS if any(law in c for c in cases.values())]
    laws += sorted({r["controller"] for r in chosen} - set(laws))
    return {"laws": laws, "experiment1": cases}


def tables_html(rows: list[dict]) -> list[str]:
    """The report's Wu Tables II/III section: per case (nominal, each e) the reproduction's
    table (:mod:`symosc.reproduce.wu_report`, mean ± half-range over seeds, beside the
    paper's numbers for the nominal and 20 % cases); empty without Experiment #1 rows."""
    doc = experiment1_doc(rows)
    if doc is None:
        return []
    parts = ["<h2>Wu Experiment #1 (Tables II/III): RMS task errors per level</h2>"]
    for case, runs in doc["experiment1"].items():
        if not all(law in runs for law in doc["laws"]):
            continue  # a case without every law has no comparable row
        paper = {"nominal": TABLE_II, "20%": TABLE_III}.get(case)
        lines = [line.strip("|").split("|") for line in level_table(doc, case, paper).splitlines()]
        head, body = lines[0], lines[2:]
        cells = "".join("<tr>" + "".join(f"<{t}>{html.escape(c.strip())}</{t}>" for c in line) + "</tr>"
                        for t, line in [("th", head)] + [("td", b) for b in body])
        parts += [f"<h3>{html.escape(case)} arm-link mass error</h3>", f"<table>{cells}</table>"]
    return parts
