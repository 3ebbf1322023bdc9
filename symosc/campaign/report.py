"""``DIR/report.html``: one self-contained file (plots inline as base64 PNG).

Sections: outcome counts per robot and controller; agreement of the verdicts with the
discrete-time prediction (w < w_max(λ, T, delay), Vuong eq. 24, as ``symosc verify``
computes it); stability-region maps (w / w_max of the exact model × λ, coloured by
outcome, the predicted boundary w_max(λ)/w_max(1) drawn as a curve); error distributions
per controller; the worst samples with the ``symosc simulate`` command that replays each
(its scenario written to ``DIR/replay/``).
"""

from __future__ import annotations

import base64
import dataclasses
import html
import io
import json
import shlex
from collections import Counter
from pathlib import Path

import numpy as np

from symosc.campaign import wu_sample
from symosc.campaign.results import read_results
from symosc.campaign.sample import Settings, gains_of, nominal_robot, scenario_of
from symosc.campaign.spec import EXPERIMENTS, CampaignSpec
from symosc.gains.discrete import w_max_closed_form
from symosc.plotting import pyplot
from symosc.sim.scenario import SENSOR_AXES, Scenario

VERDICTS = ("stable", "tracked", "bounded", "diverged", "error")
COLOURS = {"stable": "tab:green", "tracked": "tab:blue", "bounded": "tab:orange", "diverged": "tab:red",
           "error": "black"}
WORST = 10


def outcome(row: dict) -> str:
    return row["verdict"] if row["status"] == "ok" else "error"


#: Controllers whose loop is the PD computed torque of Vuong eqs. 6-7 at the control period
#: (mrosc's task loop runs at its outer period: eq. 24 at T does not apply).
PREDICTED = ("ct_joint", "ct_task", "osc")


def predicted_stable(row: dict) -> bool | None:
    """Vuong eq. 24 for Ω = λ I: w < w_max(λ, T, delay); None without a PD bandwidth, for
    random link factors (Ω is not λ I) or a controller outside :data:`PREDICTED`."""
    if row["w_used"] is None or row["mass_error"] > 0 or row["controller"] not in PREDICTED:
        return None
    return row["w_used"] < row["w_max_predicted"]


def agrees(row: dict) -> bool | None:
    """The verdict matches the prediction: stable below the limit, diverged above it."""
    prediction = predicted_stable(row)
    if prediction is None or row["status"] != "ok":
        return None
    return row["verdict"] in (("stable", "tracked") if prediction else ("diverged",))


def _png(figure) -> str:
    plt = pyplot()
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=90)
    plt.close(figure)
    return f'<img src="data:image/png;base64,{base64.b64encode(buffer.getvalue()).decode()}">'


def _table(header: list[str], rows: list[list]) -> str:
    head = "".join(f"<th>{html.escape(str(h))}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{c}</td>" for c in row) + "</tr>" for row in rows)
    return f"<table><tr>{head}</tr>{body}</table>"


def _groups(rows: list[dict], *names: str) -> dict:
    out: dict = {}
    for row in rows:
        out.setdefault(tuple(row[n] for n in names), []).append(row)
    return dict(sorted(out.items(), key=lambda item: str(item[0])))


def stability_maps(rows: list[dict]) -> list[str]:
    """One map per (robot, controller, delay) whose samples vary w and λ."""
    plt = pyplot()
    images = []
    for (robot, controller, delay), group in _groups([r for r in rows if predicted_stable(r) is not None],
                                                     "robot", "controller", "delay_steps").items():
        if len({r["mass_scale"] for r in group}) < 2 or len({r["w_used"] for r in group}) < 2:
            continue
        figure, axis = plt.subplots(figsize=(5.5, 4))
        for verdict in VERDICTS:
            chosen = [r for r in group if outcome(r) == verdict]
            if chosen:
                axis.scatter([r["w_used"] / r["w_max_exact"] for r in chosen], [r["mass_scale"] for r in chosen],
                             c=COLOURS[verdict], label=verdict, s=28)
        lam = np.linspace(min(r["mass_scale"] for r in group), max(r["mass_scale"] for r in group), 200)
        T, late = group[0]["control_dt"], bool(delay)
        axis.plot([w_max_closed_form(x, T, late) / w_max_closed_form(1.0, T, late) for x in lam], lam, "k--",
                  label="predicted limit (eq. 24)")
        axis.set(xlabel="w / w_max (exact model)", ylabel="λ (controller mass scale, Ω = λ I)",
                 title=f"{robot} {controller}, delay {delay or 0}")
        axis.grid(True)
        axis.legend(fontsize=7)
        figure.tight_layout()
        images.append(_png(figure))
    return images


def error_distribution(rows: list[dict], metric: str) -> str | None:
    """Histogram of ``metric`` per controller over the samples that did not diverge."""
    plt = pyplot()
    groups = {c: [r[metric] for r in g if outcome(r) in ("stable", "tracked", "bounded") and r[metric] is not None and r[metric] > 0]
              for (c,), g in _groups(rows, "controller").items()}
    groups = {c: v for c, v in groups.items() if v}
    if not groups:
        return None
    figure, axis = plt.subplots(figsize=(6, 3.5))
    axis.boxplot(list(groups.values()), orientation="horizontal")
    axis.set_yticks(range(1, len(groups) + 1), list(groups))
    axis.set(xscale="log", xlabel=metric, title=f"{metric} per controller (samples that did not diverge)")
    figure.tight_layout()
    return _png(figure)


def scenario_toml(scenario: Scenario) -> str:
    """A scenario as a TOML file :func:`~symosc.sim.scenario.load_scenario` reads back."""
    data = dataclasses.asdict(scenario)
    data.pop("source")
    if data["operator"] is not None:
        data["operator"]["amplitude"] = dict(zip(SENSOR_AXES, data["operator"]["amplitude"]))
    top = [f"{k} = {_toml(v)}" for k, v in data.items() if v is not None and not isinstance(v, dict)]
    tables = [f"\n[{k}]\n" + "\n".join(f"{kk} = {_toml(vv)}" for kk, vv in v.items() if vv is not None)
              for k, v in data.items() if isinstance(v, dict)]
    return "\n".join(top) + "\n" + "\n".join(tables) + "\n"


def _toml(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{k} = {_toml(v)}" for k, v in value.items()) + " }"
    return json.dumps(value) if isinstance(value, str) else repr(value)


def replay_command(spec: CampaignSpec, row: dict, out: Path) -> str:
    """The ``symosc simulate`` command that reruns the sample of ``row`` (writes its scenario)."""
    sample = next(s for s in spec.samples if s.key == row["key"])
    if sample.get("scenario") in EXPERIMENTS or sample.get("config") is not None or sample.get("mass_links") != "all":
        return wu_sample.replay_command(spec, sample, out)  # no `symosc simulate` form
    settings = Settings.of(spec)
    scenario = scenario_of(settings, sample)
    path = out / "replay" / f"sample-{sample.index:05d}.toml"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(scenario_toml(scenario))
    robot = nominal_robot(row["robot"])
    control_dt = settings.control_dt or robot.control_dt
    gains, _ = gains_of(settings, sample, robot, control_dt, scenario.delay_steps)
    words = ["symosc", "simulate", row["robot"], "--controller", row["controller"], "--scenario", str(path),
             "--control-dt", repr(control_dt)]
    for name, values in (gains or {}).items():
        words += ["--gain", f"{name}=" + ",".join(repr(float(v)) for v in values)]
    if row["mass_scale"] != 1.0 or row["mass_error"] > 0:
        words += ["--mass-scale", repr(row["mass_scale"])]
        words += ["--mass-error", repr(row["mass_error"])] if row["mass_error"] > 0 else []
        words += ["--seed", str(row["mass_seed"])]
    words += [] if spec.effort_limits else ["--no-effort-limits"]
    return shlex.join(words)


def worst(rows: list[dict], metric: str) -> list[dict]:
    """Errors first, then diverged samples, then the largest ``metric``."""
    rank = {"error": 0, "diverged": 1, "bounded": 2, "tracked": 3, "stable": 3}
    return sorted(rows, key=lambda r: (rank[outcome(r)], -(r.get(metric) or 0.0), r["index"]))[:WORST]


def write_report(spec: CampaignSpec, results_path: str | Path) -> Path:
    """Write ``report.html`` next to the results table; returns its path."""
    out = Path(results_path).parent
    rows = read_results(results_path, spec).to_pylist()
    counts = [[html.escape(f"{robot} / {controller}"), len(group),
               *[sum(outcome(r) == v for r in group) for v in VERDICTS]]
              for (robot, controller), group in _groups(rows, "robot", "controller").items()]
    judged = [(r, agrees(r)) for r in rows if agrees(r) is not None]
    agreement = _table(["robot", "controller", "λ", "delay", "w / w_max(λ)", "predicted", "MuJoCo", "agrees"], [
        [r["robot"], r["controller"], f"{r['mass_scale']:.3g}", r["delay_steps"] or 0,
         f"{r['w_used'] / r['w_max_predicted']:.3f}", "stable" if predicted_stable(r) else "unstable",
         r["verdict"], "yes" if a else "<b>no</b>"] for r, a in judged]) if judged else ""
    metric = spec.metrics[0] if spec.metrics else None
    distribution = error_distribution(rows, metric) if metric else None
    worst_rows = [[r["index"], html.escape(r["key"]), outcome(r), "" if metric is None or r.get(metric) is None
                   else f"{r[metric]:.4g}", html.escape(r["error"] or ""),
                   f"<code>{html.escape(replay_command(spec, r, out))}</code>"] for r in worst(rows, metric)]
    errors = Counter(r["error"] for r in rows if r["status"] != "ok")
    body = [f"<h1>Campaign {html.escape(spec.name)}</h1>",
            f"<p>{len(rows)} samples, seed {spec.seed}, spec {html.escape(spec.source)} "
            f"(sha256 {spec.sha256[:12]}), symosc {html.escape(str(rows[0]['symosc_version']) if rows else '')}.</p>",
            "<h2>Outcomes</h2>", _table(["robot / controller", "samples", *VERDICTS], counts),
            *wu_sample.tables_html(rows)]
    if judged:
        body += [f"<h2>Prediction (Vuong eq. 24) vs MuJoCo: {sum(a for _, a in judged)}/{len(judged)} agree</h2>",
                 "<p>Stable: the error over the last quarter is below 1 % of the initial one; diverged: it "
                 "reached the threshold or exceeds the initial error.</p>", agreement]
    maps = stability_maps(rows)
    if maps:
        body += ["<h2>Stability regions</h2>", *maps]
    if distribution:
        body += ["<h2>Error distribution</h2>", distribution]
    body += ["<h2>Worst samples</h2>", _table(["#", "key", "outcome", metric or "", "error", "replay"], worst_rows)]
    if errors:
        body += ["<h2>Errors</h2>", _table(["error", "samples"], [[html.escape(e), n] for e, n in errors.items()])]
    style = ("body{font-family:sans-serif;max-width:1100px;margin:auto}table{border-collapse:collapse}"
             "td,th{border:1px solid #bbb;padding:2px 6px;font-size:13px}code{font-size:11px}")
    page = f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{html.escape(spec.name)}</title>" \
           f"<style>{style}</style></head><body>{''.join(body)}</body></html>\n"
    path = out / "report.html"
    path.write_text(page)
    return path
