"""Tables, claims and plots of the Wu reproduction (:mod:`symosc.reproduce.wu`).

The paper's Tables II and III (Wu, Ott, Dietrich, Sec. IV-A: RMS absolute task errors of
Experiments #1 on Justin, nominal and with 20 % arm-link mass variations) are copied here as
data; the winner of a row is, as in the paper, the law whose RMS error is at least 5 % below
every other law's (:func:`winner`; none if no law is).
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

import numpy as np

from symosc.plotting import pyplot
from symosc.sim.metrics import position_angle_norms

ROWS = ("L1 pos", "L1 ang", "L2 pos", "L2 ang", "L3 pos", "L3 ang", "L4")
UNITS = {"pos": "m", "ang": "rad", "L4": "rad"}
#: Column order of the paper's tables: HPD+ w/o eff, HPD+ w/ eff, PDMT, OSF.
PAPER_LAWS = ("hpdplus", "hpdplus_eff", "pdmt", "osf")
#: Wu Table II, Experiments #1: RMS absolute task errors (m, rad), columns :data:`PAPER_LAWS`.
TABLE_II = {"L1 pos": (0.0054, 0.0083, 0.0085, 0.0074), "L1 ang": (0.0105, 0.0108, 0.0107, 0.0128),
            "L2 pos": (0.0095, 0.0107, 0.0107, 0.0101), "L2 ang": (0.0096, 0.0104, 0.0104, 0.0119),
            "L3 pos": (0.0207, 0.0193, 0.0182, 0.0199), "L3 ang": (0.0351, 0.0366, 0.0371, 0.0347),
            "L4": (0.0269, 0.0286, 0.0215, 0.0200)}
#: Wu Table III, Experiments #1 with 20 % variations of all arm link masses.
TABLE_III = {"L1 pos": (0.0067, 0.0075, 0.0076, 0.0073), "L1 ang": (0.0144, 0.0127, 0.0126, 0.0157),
             "L2 pos": (0.0099, 0.0120, 0.0120, 0.0117), "L2 ang": (0.0106, 0.0122, 0.0122, 0.0143),
             "L3 pos": (0.0369, 0.0357, 0.0346, 0.0382), "L3 ang": (0.0342, 0.0358, 0.0369, 0.0357),
             "L4": (0.0274, 0.0274, 0.0211, 0.0200)}
#: The paper's 5 % rule: a winner's RMS is at most this fraction of every other law's.
WIN_RATIO = 0.95
#: A run is "singular" when it diverged, its status reported a singular level, or σ_min of
#: the stacked J fell below this along it (at q_rest 0.0116; Experiment #1's path ≥ 0.0116).
SINGULAR_SIGMA = 1e-3
#: PDMT's decoupling "to numerical precision" at the 1 kHz loop: L1's peak change per rad of
#: L4 change (m/rad and rad/rad) below this. Eq. (15) holds at each tick; the zero-order hold
#: of τ over the step leaves an O(Δt) residue (OSF, also decoupled with ground truth:
#: 3.4e-5 m/rad at 1 ms, 1.7e-5 at 0.5 ms), against O(1) without (10e) (HPD+ w/o eff 0.97 m/rad).
DECOUPLED = 1e-3
#: Impedance claim: the external-force-feedback laws' L1 mismatch ‖x̃ − K⁻¹F̂_ext‖ is below
#: this fraction of HPD+ w/o eff's, and HPD+ w/o eff's peak L1 error during the left-arm L4
#: torque exceeds theirs by 1/this.
COUPLING_RATIO = 0.5


def winner(values: dict) -> str | None:
    """The law whose value is ≤ :data:`WIN_RATIO` × every other law's (None values lose), or None."""
    finite = {law: v for law, v in values.items() if v is not None and np.isfinite(v)}
    if len(values) < 2 or not finite:
        return None
    best = min(finite, key=finite.get)
    others = [v for law, v in values.items() if law != best]
    return best if all(v is None or not np.isfinite(v) or finite[best] <= WIN_RATIO * v for v in others) else None


def case_mean(runs: list[dict], row: str) -> float | None:
    """Mean RMS of ``row`` over seeds; None (loses) if any seed diverged."""
    if any(r["diverged"] for r in runs):
        return None
    return float(np.mean([r["rms"][row] for r in runs]))


def singular(runs: list[dict]) -> bool:
    return any(r["diverged"] or r["status_steps"] > 0 or r["sigma_min_J"] < SINGULAR_SIGMA for r in runs)


def _claim(claim: str, holds, numbers: dict) -> dict:
    return {"claim": claim, "holds": holds, "numbers": numbers}


def _not_run(claim: str, needed, laws) -> dict | None:
    missing = [law for law in needed if law not in laws]
    return _claim(claim, None, {"not run": f"law(s) {', '.join(missing)} not in the run"}) if missing else None


def claims(doc: dict) -> list[dict]:
    """The paper's claims in the issue's order, each holds True/False or None (not run)."""
    laws, e1, out = doc["laws"], doc["experiment1"], []
    nominal = {law: {row: case_mean(e1["nominal"][law], row) for row in ROWS} for law in laws}
    text = "HPD+ w/o eff is best on L1-L2 (Table II rows, 5 % rule)"
    rows = ROWS[:4]
    out.append(_not_run(text, PAPER_LAWS, laws) or _claim(
        text, all(winner({law: nominal[law][r] for law in laws}) == "hpdplus" for r in rows),
        {r: {law: nominal[law][r] for law in laws} | {"winner": winner({law: nominal[law][r] for law in laws})}
         for r in rows}))
    text = "OSF and PDMT are best on L4 (both ≥ 5 % below both HPD+)"
    out.append(_not_run(text, PAPER_LAWS, laws) or _claim(
        text, max(_inf(nominal["osf"]["L4"]), _inf(nominal["pdmt"]["L4"]))
        <= WIN_RATIO * min(_inf(nominal["hpdplus"]["L4"]), _inf(nominal["hpdplus_eff"]["L4"])),
        {law: nominal[law]["L4"] for law in laws}))
    text = "OSF degrades most on L1 orientation under 20 % mass error and becomes singular at 30 %"
    missing = _not_run(text, ("osf",), laws) or (None if "20%" in e1 and "30%" in e1 and len(laws) > 1 else
                                                  _claim(text, None, {"not run": "needs 20 % and 30 % runs and two laws"}))
    if missing:
        out.append(missing)
    else:
        ratio = {law: _inf(case_mean(e1["20%"][law], "L1 ang")) / nominal[law]["L1 ang"] for law in laws}
        sing = {law: singular(e1["30%"][law]) for law in laws}
        holds = max(ratio, key=ratio.get) == "osf" and sing["osf"] and not any(sing[law] for law in laws if law != "osf")
        out.append(_claim(text, holds, {"L1 ang RMS 20 % / nominal": ratio, "singular at 30 %": sing,
                                        "sigma_min_J at 30 %": {law: min(r["sigma_min_J"] for r in e1["30%"][law])
                                                                for law in laws},
                                        "compared": laws}))
    text = ("HPD+ w/ eff and PDMT keep the prescribed impedance under multiple interactions; HPD+ w/o eff "
            "shows bottom-up coupling (Experiment #2, observer)")
    e2 = doc["experiment2"]["observer"]
    needed = ("hpdplus", "hpdplus_eff", "pdmt")
    mismatch = {law: e2[law]["impedance"]["L1 pos"]["rms_mismatch"] for law in laws}
    peak = {law: e2[law]["L1_peak_pos_in_L4_window_m"] for law in laws}
    if _not_run(text, needed, laws):
        out.append(_claim(text, None, _not_run(text, needed, laws)["numbers"] | {"L1 pos mismatch RMS (m)": mismatch}))
    else:
        good = max(mismatch["hpdplus_eff"], mismatch["pdmt"])
        holds = (good < COUPLING_RATIO * mismatch["hpdplus"]
                 and COUPLING_RATIO * _inf(peak["hpdplus"]) > max(_inf(peak["hpdplus_eff"]), _inf(peak["pdmt"])))
        out.append(_claim(text, holds, {"L1 pos mismatch RMS (m)": mismatch, "L1 peak in L4 window (m)": peak}))
    text = "PDMT's closed loop (15) is exactly decoupled: with ground-truth τ_ext a torque on L4 leaves L1 unaffected"
    dec = doc["decoupling"]
    if "pdmt" not in dec:
        out.append(_claim(text, None, {"not run": "pdmt not in the run"}))
    else:
        per = {law: {"L1 pos / L4 (m/rad)": r["L1_peak_pos_m"] / r["L4_peak_rad"],
                     "L1 ang / L4 (rad/rad)": r["L1_peak_ang_rad"] / r["L4_peak_rad"], "L4 peak (rad)": r["L4_peak_rad"]}
               for law, r in dec.items()}
        out.append(_claim(text, bool(max(per["pdmt"]["L1 pos / L4 (m/rad)"], per["pdmt"]["L1 ang / L4 (rad/rad)"])
                                     < DECOUPLED), per))
    return out


def _inf(value) -> float:
    return float("inf") if value is None else float(value)


def _fmt(value, spread=None) -> str:
    if value is None:
        return "div."
    return f"{value:.3g}" if spread is None else f"{value:.3g} ± {spread:.2g}"


def level_table(doc: dict, case: str, paper: dict | None) -> str:
    laws, runs = doc["laws"], doc["experiment1"][case]
    head = "| level | " + " | ".join(f"ours {law}" for law in laws) + " | ours winner |"
    if paper:
        head += " " + " | ".join(f"paper {law}" for law in PAPER_LAWS) + " | paper winner |"
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    for row in ROWS:
        means = {law: case_mean(runs[law], row) for law in laws}
        cells = []
        for law in laws:
            values = [r["rms"][row] for r in runs[law]]
            spread = None if len(values) < 2 else (max(values) - min(values)) / 2
            cells.append(_fmt(means[law], spread) + (" (div.)" if means[law] is None else ""))
        unit = UNITS.get(row.split()[-1], "rad")
        line = f"| {row} [{unit}] | " + " | ".join(cells) + f" | {winner(means) or '—'} |"
        if paper:
            line += " " + " | ".join(f"{v:.4f}" for v in paper[row]) + f" | {winner(dict(zip(PAPER_LAWS, paper[row])))} |"
        lines.append(line)
    return "\n".join(lines)


def _experiment2_table(doc: dict) -> str:
    lines = ["| τ_ext | law | level | RMS ‖x̃‖ | RMS ‖K⁻¹F̂_ext‖ | RMS ‖x̃ − K⁻¹F̂_ext‖ |", "|---|---|---|---:|---:|---:|"]
    for variant in ("observer", "ground truth"):
        for law, row in doc["experiment2"][variant].items():
            for level, v in row["impedance"].items():
                lines.append(f"| {variant} | {law} | {level} | {v['rms_error']:.4g} | {v['rms_expected']:.4g} | "
                             f"{v['rms_mismatch']:.4g} |")
    obs = ["| τ_ext | law | diverged | σ_min(J) | observer RMS ‖τ̂ − τ‖ (N·m) | left roll applied / estimated (N·m) |",
           "|---|---|---|---:|---:|---|"]
    for variant in ("observer", "ground truth"):
        for law, row in doc["experiment2"][variant].items():
            obs.append(f"| {variant} | {law} | {row['diverged']} | {row['sigma_min_J']:.3g} | {row['observer_rms_Nm']:.3g} |"
                       f" {row['left_roll_applied_Nm']:.3f} / {row['left_roll_estimated_Nm']:.3f} |")
    return "\n".join(lines) + "\n\n" + "\n".join(obs)


def _plots(out: Path, doc: dict, traces1: dict, traces2: dict, robot) -> list[str]:
    plt = pyplot()
    names = []
    figure, axes = plt.subplots(4, 2, figsize=(12, 11), sharex=True)
    for (case, law), record in traces1.items():
        if case != "nominal":
            continue
        for i in range(len(robot.tasks)):
            pos, ang = position_angle_norms(robot, record, i)
            axes[i, 0].plot(record.t, pos, lw=0.8, label=law)
            if ang is not None:
                axes[i, 1].plot(record.t, ang, lw=0.8, label=law)
    for i, task in enumerate(robot.tasks):
        axes[i, 0].set_ylabel(f"L{i + 1} ‖x̃_pos‖ [{'rad' if task.kind == 'joints' else 'm'}]")
        axes[i, 1].set_ylabel(f"L{i + 1} ‖x̃_ang‖ [rad]")
    names.append(_save(figure, axes, out, "wu_exp1_nominal.png", "Experiment #1, nominal model (Wu Fig. 3)"))
    figure, axes = plt.subplots(2, 2, figsize=(12, 6), sharex=True)
    for c, case in enumerate(("20%", "30%")):
        for (k, law), record in traces1.items():
            if k == case:
                pos, ang = position_angle_norms(robot, record, 0)
                axes[0, c].plot(record.t, pos, lw=0.8, label=law)
                axes[1, c].plot(record.t, ang, lw=0.8, label=law)
        axes[0, c].set_title(f"{case} arm-link mass error, seed {doc['seeds'][0]}")
        axes[0, c].set_ylabel("L1 ‖x̃_pos‖ [m]")
        axes[1, c].set_ylabel("L1 ‖x̃_ang‖ [rad]")
    names.append(_save(figure, axes, out, "wu_exp1_L1_mass_error.png", "Experiment #1, level 1 (Wu Fig. 4)"))
    K = np.concatenate([np.asarray(doc["exp2_gains"][f"K{i}"], float) for i in range(1, len(robot.tasks) + 1)])
    for variant in ("observer", "ground truth"):
        laws = [law for (v, law) in traces2 if v == variant]
        figure, axes = plt.subplots(len(ROWS), len(laws), figsize=(4 * len(laws), 14), sharex=True, squeeze=False)
        for c, law in enumerate(laws):
            record, samples = traces2[variant, law]
            t = record.t[samples["k"]]
            error = -np.hstack([e[samples["k"]] for e in record.task_errors])
            expected = samples["F_hat"] / K
            offset, r = 0, 0
            for i, task in enumerate(robot.tasks):
                rows = np.arange(offset, offset + task.dim)
                offset += task.dim
                parts = [rows] if task.kind == "joints" else [rows[np.asarray(task.rows) < 3], rows[np.asarray(task.rows) >= 3]]
                for part in parts:
                    axes[r, c].plot(t, np.linalg.norm(error[:, part], axis=1), lw=0.8, label="‖x̃‖")
                    axes[r, c].plot(t, np.linalg.norm(expected[:, part], axis=1), "--", lw=0.8, label="‖K⁻¹F̂_ext‖")
                    axes[r, c].set_ylabel(ROWS[r])
                    r += 1
            axes[0, c].set_title(law)
        slug = variant.replace(" ", "_")
        names.append(_save(figure, axes, out, f"wu_exp2_fig6_{slug}.png", f"Experiment #2, τ_ext from {variant} (Wu Fig. 6)"))
    if ("observer", "osf") in traces2 and doc.get("lambda1_des") is not None:
        record, samples = traces2["observer", "osf"]
        figure, axes = plt.subplots(2, 3, figsize=(12, 6), sharex=True)
        t = record.t[samples["k"]]
        for k, axis in enumerate(axes.ravel()):
            axis.plot(t, samples["Lambda1_diag"][:, k], lw=0.8, label="Λ_1 (natural)")
            axis.axhline(np.ravel(doc["lambda1_des"])[k], color="k", ls="--", lw=0.8, label="Λ_1,des")
            axis.set_ylabel(f"Λ_1({k + 1},{k + 1})")
        names.append(_save(figure, axes, out, "wu_exp2_fig7.png", "Experiment #2, OSF: Λ_1 diagonal vs Λ_1,des (Wu Fig. 7)"))
    return names


def _save(figure, axes, out: Path, name: str, title: str) -> str:
    for axis in np.ravel(axes):
        axis.grid(True, lw=0.3)
        if axis.get_legend_handles_labels()[0]:
            axis.legend(fontsize=6)
    for axis in np.ravel(axes)[-2:]:
        axis.set_xlabel("t [s]")
    figure.suptitle(title)
    figure.tight_layout()
    figure.savefig(out / name, dpi=90)
    pyplot().close(figure)
    return name


def write_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary sibling and ``os.replace``."""
    handle, temporary = tempfile.mkstemp(prefix=f".{path.name}-", dir=path.parent)
    try:
        with os.fdopen(handle, "w") as stream:
            stream.write(text)
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


def _verdict(value) -> str:
    return {True: "holds", False: "fails", None: "not run"}[value]


def write(out: Path, doc: dict, traces1: dict, traces2: dict) -> Path:
    """Write ``wu.json``, ``wu.md`` and the PNGs to ``out``; returns the Markdown path."""
    from symosc.reproduce.wu import hierarchy_robot

    out.mkdir(parents=True, exist_ok=True)
    robot = hierarchy_robot()
    plots = _plots(out, doc, traces1, traces2, robot)
    e1 = doc["experiment1"]
    speeds = ", ".join(f"L{i + 1} {v:.3f}" for i, v in enumerate(e1["reference_peak_speeds"]))
    parts = [
        "# Wu, Ott, Dietrich: Experiments #1 and #2 on g1_upper (MuJoCo)", "",
        f"Laws: {', '.join(doc['laws'])}; quick: {doc['quick']}; mass errors {doc['mass_errors']} × seeds "
        f"{doc['seeds']} (arm links only, controller model). Reference peak speeds (m/s; L4 rad/s): {speeds}.", "",
        "## Experiment #1, nominal model (beside Wu Table II)", "", level_table(doc, "nominal", TABLE_II), ""]
    for case in (c for c in e1 if c.endswith("%")):
        paper = TABLE_III if case == "20%" else None
        parts += [f"## Experiment #1, {case} arm-link mass error (mean ± half-range over seeds"
                  + (", beside Wu Table III)" if paper else ")"), "", level_table(doc, case, paper), ""]
    parts += ["## Experiment #2 (Table I Experiments #2 gains)", "",
              f"Block face at x = {doc['experiment2']['wall_x_m']:.4f} m (world); duration "
              f"{doc['experiment2']['duration_s']:g} s.", "", _experiment2_table(doc), "",
              "## Decoupling (ground-truth τ_ext, a torque on the left shoulder roll; change against the run without it)", "",
              "| law | L1 Δ peak pos (m) | L1 Δ peak ang (rad) | L4 Δ peak (rad) |", "|---|---:|---:|---:|"]
    parts += [f"| {law} | {r['L1_peak_pos_m']:.3g} | {r['L1_peak_ang_rad']:.3g} | {r['L4_peak_rad']:.4g} |"
              for law, r in doc["decoupling"].items()]
    parts += ["", "## Claims", ""]
    parts += [f"{n}. **{_verdict(c['holds'])}** — {c['claim']}: `{json.dumps(c['numbers'], default=str)}`"
              for n, c in enumerate(doc["claims"], start=1)]
    parts += ["", "## Wall times (s)", "", ", ".join(f"{k} {v:.1f}" for k, v in doc["wall_times_s"].items()), "",
              "## Plots", ""] + [f"![{name}]({name})" for name in plots]
    write_atomic(out / "wu.json", json.dumps(doc, indent=1, default=_plain))
    path = out / "wu.md"
    write_atomic(path, "\n".join(parts) + "\n")
    return path


def _plain(value):
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    return str(value)
