"""Report of :mod:`symosc.reproduce.basso`: ``basso.json``, ``basso.md`` and the figures.

Figures (PNG, written through a temporary sibling and ``os.replace``, like the text files):

- ``basso_fig2.png``: end-effector and base positions with their references (Basso Fig. 2);
- ``basso_fig3.png``: joint angles θ and the end effector's roll-pitch-yaw, measured and
  desired (Fig. 3);
- ``basso_fig4.png``: τ (base wrench, joint torques) with the E changes marked (Fig. 4);
- ``basso_mcheck.png``: m̌_i = Σ E_i over time.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from symosc.plotting import pyplot
from symosc.reproduce.basso import EQ100_TOLERANCE, GROWTH_FLOOR, JUMP_RATIO, MIN_SEGMENT


def _replace(path: Path, write) -> None:
    """``write(temporary)`` then ``os.replace`` onto ``path`` (no half-written file)."""
    temporary = path.with_name(f".{path.name}.part{path.suffix}")
    try:
        write(temporary)
        os.replace(temporary, path)
    finally:
        temporary.unlink(missing_ok=True)


def _mark_changes(ax, trace: dict) -> None:
    for t in np.asarray(trace["t"])[np.flatnonzero(np.any(trace["E"][1:] != trace["E"][:-1], axis=1)) + 1]:
        ax.axvline(t, color="0.5", linestyle=":", linewidth=1)


def _figure(path: Path, trace: dict, panels) -> str:
    """Write a figure of ``panels`` (title, [(label, values)], ylabel) over t; its file name."""
    plt = pyplot()
    fig, axes = plt.subplots(len(panels), 1, figsize=(9, 2.6 * len(panels)), sharex=True, squeeze=False)
    for ax, (title, lines, ylabel) in zip(axes[:, 0], panels):
        for label, values, style in lines:
            ax.plot(trace["t"], values, style, label=label, linewidth=1)
        _mark_changes(ax, trace)
        ax.set_title(title, fontsize=9)
        ax.set_ylabel(ylabel)
        ax.legend(fontsize=7, ncol=4, loc="best")
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("t (s)")
    fig.tight_layout()
    _replace(path, lambda p: fig.savefig(p, dpi=100, format="png"))
    plt.close(fig)
    return path.name


def plots(out: Path, trace: dict) -> list[str]:
    """The four figures of the basso run (module docstring)."""
    axes = "xyz"
    fig2 = [("end-effector position p_ie (m, world; dashed: reference)",
             [(f"p_e {a}", trace["ee_p"][:, i], "-") for i, a in enumerate(axes)]
             + [(f"p_d,e {a}", trace["ee_ref"][:, i], "--") for i, a in enumerate(axes)], "m"),
            ("base position p_ib (m, world; dashed: reference)",
             [(f"p_b {a}", trace["q"][:, i], "-") for i, a in enumerate(axes)]
             + [(f"p_d,b {a}", np.full(len(trace["t"]), trace["base_ref"][i]), "--") for i, a in enumerate(axes)], "m")]
    joints = range(trace["q"].shape[1] - 7)
    fig3 = [("joint angles θ (rad)", [(f"θ{j + 1}", trace["q"][:, 7 + j], "-") for j in joints], "rad"),
            ("end-effector roll-pitch-yaw (rad; dashed: desired)",
             [(name, trace["ee_rpy"][:, i], "-") for i, name in enumerate(("ϕ", "θ", "ψ"))]
             + [(f"{name}_d", np.full(len(trace["t"]), trace["rpy_ref"][i]), "--")
                for i, name in enumerate(("ϕ", "θ", "ψ"))], "rad")]
    tau = trace["tau"]
    fig4 = [("base wrench τ[0:6] (N, N·m, base-link axes)", [(f"τ{i + 1}", tau[:, i], "-") for i in range(6)],
             "N, N·m"),
            ("joint torques τ[6:] (N·m)", [(f"τ{i + 1}", tau[:, i], "-") for i in range(6, tau.shape[1])], "N·m")]
    bounds = np.cumsum([0] + trace["sizes"])
    mcheck = [("controllable dimensions m̌_i = ΣE_i (Algorithm 1)",
               [(f"m̌_{i + 1} ({name})", trace["E"][:, lo:hi].sum(axis=1), "-")
                for i, (name, lo, hi) in enumerate(zip(trace["names"], bounds[:-1], bounds[1:]))], "rows")]
    return [_figure(out / f"basso_{name}.png", trace, panels)
            for name, panels in (("fig2", fig2), ("fig3", fig3), ("fig4", fig4), ("mcheck", mcheck))]


def _verdict(holds: bool) -> str:
    return "**holds**" if holds else "**fails**"


def _eq100_table(claim: dict) -> str:
    lines = ["| interval (s) | task | m̌_i | max deviation | RMS deviation |", "|---|---|---|---|---|"]
    for segment in claim["segments"]:
        for task in segment["tasks"]:
            lines.append(f"| {segment['t0']:.2f}-{segment['t1']:.2f} | {task['task']} | {task['m_check']} | "
                         f"{task['max']:.3g} | {task['rms']:.3g} |")
    return "\n".join(lines)


def _g1_text(g1: dict | None) -> str:
    if g1 is None:
        return ("not run. `reproduce(g1=True)` generates its tpfl (measured once, 2026-12-16: 279 s of CPU, "
                "2.3 GB peak memory, a 73 MB C file and a 9.4 MB library: too heavy for the default run); "
                "`reproduce(g1=FOLDER)` runs an already generated one.")
    cost = g1["generation"]
    made = ("" if cost is None else f"generated in {cost['seconds']:.0f} s, files "
            f"{ {k: f'{v / 1e6:.1f} MB' for k, v in cost['files_bytes'].items()} }; ")
    a = g1["eq100"]
    worst = max((s["max_rel"] for s in a["segments"]), default=float("nan"))
    return (f"{made}{g1['duration']:g} s at {g1['control_dt'] * 1e3:g} ms, both hand references 5 cm off, "
            f"m̌ = {g1['m_check_start']} at the start, {g1['changes']} E changes (first: "
            f"{[(round(c['t'], 2), c['m_check']) for c in g1['first_changes']]}), diverged {g1['diverged']}, "
            f"max |τ| {g1['max_abs_tau']:.3g}; eq. (100) "
            f"{_verdict(a['holds'] and not g1['diverged'])} (worst max deviation {worst:.3g} of the initial "
            f"error {a['scale']:.3g}).")


def _default_text(default: dict | None) -> str:
    if default is None:
        return "- Run 2 (the controller's default rank tolerance) was not run."
    changes = [(round(ch["t"], 2), ch["m_check"]) for ch in default["changes"]]
    return (f"- With the controller's default rank tolerance (quick scenario): diverged {default['diverged']} "
            f"({default['reason']}) at t = {default['simulated_time']:.2f} s, max |τ| {default['max_abs_tau']:.3g}; "
            f"E changes (t, m̌) {changes}: base x is kept while the arm straightens, and τ reaches the "
            "effort limits before Algorithm 1 drops it.")


def markdown(doc: dict, figures: list[str]) -> str:
    """The report text."""
    c, spec = doc["claims"], doc["scenario"]
    a, b, jump, default = c["eq100"], c["base_loss"], c["tau_jump"], c.get("default_tolerance")
    worst = max((s["max_rel"] for s in a["segments"]), default=float("nan"))
    metrics = doc["metrics"]["basso"]
    changes = metrics["compatibility"]["changes"]
    change_text = "; ".join(f"t = {ch['t']:.2f} s: m̌ = {ch['m_check']}, dropped rows {ch['dropped']}"
                            for ch in changes) or "none"
    g1_text = _g1_text(doc.get("g1"))
    return f"""# Basso & Pettersen, Sec. 5: task-priority feedback linearization of the AIAUV

Robot `aiauv` (floating base + 8 joints, hydrodynamic plant: buoyancy, damping, added
mass), controller `tpfl` (Algorithm 1, eqs. 86, 98-99), tasks y1 = end-effector pose
(91), y2 = base position, y3 = θ; K_p,i = 0.04 I, K_d,i = 0.4 I; control period =
physics step = {metrics['control_dt'] * 1e3:g} ms. Scenario `basso`{' (quick)' if doc['quick'] else ''}:
{spec['duration']:g} s, the ee reference moves along the arm axis at {spec['speed'] * 1e3:g} mm/s
and reaches the straight-arm reach from the held base reference at t_c =
{spec['crossing_time']:g} s; start: arm bent, base {spec['base_offset']} m off, rolled by
{spec['base_rotation']} rad. Rank tolerance of Algorithm 1: {spec['rank_tolerance']}.

E changes: {change_text}. Max |τ| {metrics['max_abs_tau']:.3g} (N, N·m); diverged:
{metrics['diverged_reason'] or 'no'}.

## Claims

- (a) decoupled linear error dynamics (100) while E is constant: {_verdict(a['holds'])}
  (worst interval max deviation {worst:.3g} of the largest initial error {a['scale']:.3g};
  bound {EQ100_TOLERANCE:g}, intervals ≥ {MIN_SEGMENT:g} s).
- (b) the base task loses exactly the dimensions Algorithm 1 reports: {_verdict(b['holds'])}
  (after t = {b['t_change']:.2f} s E_2 drops rows {b['dropped']}; rows whose |y2| grows
  above {GROWTH_FLOOR * 1e3:g} mm: {b['growing']}; |y2| at the change {np.round(b['at_change_abs_m'], 6).tolist()}
  m, at the end {np.round(b['final_abs_m'], 6).tolist()} m).
- (c) τ's discontinuity comes at the compatibility change: {_verdict(jump['holds'])}
  (largest ‖Δτ‖ {jump['max_jump']:.3g} at t = {jump['t_max_jump']:.2f} s, E changes at
  {[round(t, 2) for t in jump['t_changes']]} s; median ‖Δτ‖ {jump['median_jump']:.3g}, ratio required
  > {JUMP_RATIO:g}).
{_default_text(default)}
- (d) the same law on the free-flying G1: {g1_text}

### Eq. (100) per interval (m, rad)

{_eq100_table(a)}

{chr(10).join(f"![{f}]({f})" for f in figures)}

Reproduce: `python -m symosc.reproduce basso --out DIR` (80 s path: `--quick`; the G1: `reproduce(out, g1=True)`).
"""


def write(out: Path, doc: dict, traces: dict) -> Path:
    """Write ``basso.json``, ``basso.md`` and the figures into ``out``; the .md path."""
    out.mkdir(parents=True, exist_ok=True)
    figures = plots(out, traces["basso"])
    _replace(out / "basso.json", lambda p: p.write_text(json.dumps(doc, indent=2, default=float) + "\n"))
    path = out / "basso.md"
    _replace(path, lambda p: p.write_text(markdown(doc, figures)))
    return path
