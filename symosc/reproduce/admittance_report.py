"""Verdicts and report of the admittance reproduction (:mod:`symosc.reproduce.admittance`).

Claims (the admittance paper, Section 4.1), each marked holds / fails / not decided with the
numbers of the run itself:

- classical PD loses precision under gravity and model error: adm_pd's worst-case RMS
  q − q_r is above 2× its best-scenario value and above adm_adaptive's;
- adaptive PD is smooth: adm_adaptive's chattering index is below adm_sliding's and
  adm_pd's in the same case (and it stays in the tracking ball);
- first-order sliding chatters: adm_sliding's index is above 10× adm_model's;
- super-twisting removes most of it: adm_twisting's index is below half adm_sliding's;
- PID needs a careful integral gain: over the K_i scan the best K_i improves the RMS task
  error of K_i = 0 by more than 10 % and some scanned K_i diverges, leaves the ball or has
  more than twice the best RMS; the sign finding compares the printed (positive) K_i with
  the conventional (negative) one;
- the tables' K_Θ loses tracking: with the table's K_Θ adm_adaptive leaves the tracking
  ball (peak q − q_r > :data:`E_MAX`) while a scanned K_Θ stays in it;
- theorem gains converge as the theorem says: not diverged and the peak error (q − q_r,
  task error for adm_twisting) inside the ball ``e_max`` the theorems are stated on.
"""

from __future__ import annotations

import json
from pathlib import Path

from symosc.gains.admittance import E_MAX
from symosc.gains.admittance_conditions import TASK_LAWS
from symosc.plotting import pyplot
from symosc.reproduce.admittance import (FRICTION, JOINT_LAWS, KI_FACTORS, MASS_ERROR, MASS_SEED, PLOTTED_JOINT,
                                         THEOREM, THEOREM_MARGIN)


def _ok(row: dict) -> bool:
    return bool(row) and "error" not in row and not row.get("diverged", True)


def _error_of(row: dict, law: str) -> float | None:
    """The peak tracking error a theorem speaks of: q − q_r, or the task error of task laws."""
    return row.get("peak_task_rad" if law in TASK_LAWS else "peak_q_rad")


def in_ball(row: dict, law: str) -> bool:
    """Run finished and its peak error is inside the tracking ball e_max."""
    peak = _error_of(row, law) if _ok(row) else None
    return peak is not None and peak <= E_MAX


def _claim(out, robot, claim, holds, numbers):
    out.append({"claim": claim, "robot": robot, "holds": holds, "numbers": numbers})


def _section41(out: list, robot: str, rows: dict) -> None:
    def get(case, law, key):
        row = rows.get(case, {}).get(law, {})
        return None if "error" in row else row.get(key)

    pd_best, pd_worst, ad_worst = get("best", "adm_pd", "rms_q_rad"), get("worst", "adm_pd", "rms_q_rad"), \
        get("worst", "adm_adaptive", "rms_q_rad")
    claim = "classical PD loses precision under gravity and model error"
    if None in (pd_best, pd_worst, ad_worst):
        _claim(out, robot, claim, None, "runs missing")
    else:
        _claim(out, robot, claim, pd_worst > 2 * pd_best and pd_worst > ad_worst and _ok(rows["worst"]["adm_pd"]),
               f"adm_pd RMS q-q_r best {pd_best:.3g} rad, worst {pd_worst:.3g} rad; adm_adaptive (table K_Θ) "
               f"worst {ad_worst:.3g} rad")
    for case in ("best", "worst"):
        c = {law: get(case, law, "chattering_Nm") for law in JOINT_LAWS + TASK_LAWS}
        adaptive = rows.get(case, {}).get("adm_adaptive", {})
        if None in (c["adm_adaptive"], c["adm_sliding"], c["adm_pd"]):
            _claim(out, robot, f"adaptive PD is smooth ({case})", None, "runs missing")
        else:
            _claim(out, robot, f"adaptive PD is smooth ({case})",
                   c["adm_adaptive"] < min(c["adm_sliding"], c["adm_pd"]) and in_ball(adaptive, "adm_adaptive"),
                   f"chattering adm_adaptive {c['adm_adaptive']:.3g}, adm_sliding {c['adm_sliding']:.3g}, adm_pd "
                   f"{c['adm_pd']:.3g} N·m" + ("" if in_ball(adaptive, "adm_adaptive") else
                                               " (adm_adaptive leaves the tracking ball)"))
        if None in (c["adm_sliding"], c["adm_model"]):
            _claim(out, robot, f"first-order sliding chatters ({case})", None, "runs missing")
        else:
            _claim(out, robot, f"first-order sliding chatters ({case})", c["adm_sliding"] > 10 * c["adm_model"],
                   f"chattering adm_sliding {c['adm_sliding']:.3g} vs adm_model {c['adm_model']:.3g} N·m")
        if None in (c["adm_twisting"], c["adm_sliding"]):
            _claim(out, robot, f"super-twisting removes most of the chattering ({case})", None, "runs missing")
        else:
            _claim(out, robot, f"super-twisting removes most of the chattering ({case})",
                   c["adm_twisting"] < 0.5 * c["adm_sliding"],
                   f"chattering adm_twisting {c['adm_twisting']:.3g} vs adm_sliding {c['adm_sliding']:.3g} N·m")


def _pid(out: list, robot: str, scan: dict) -> None:
    for case, rows in scan.items():
        claim = f"PID needs a careful integral gain ({case})"
        rms = {float(k): r["rms_task_rad"] for k, r in rows.items() if _ok(r)}
        if 0.0 not in rms or len(rms) < 2:
            _claim(out, robot, claim, None, "K_i = 0 or too many runs missing")
            continue
        best = min(rms, key=rms.get)
        bad = [k for k, r in rows.items() if not _ok(r) or not in_ball(r, "adm_task_pid") or r["rms_task_rad"] > 2 * rms[best]]
        positive = {k: v for k, v in rms.items() if k > 0}
        negative = {k: v for k, v in rms.items() if k < 0}
        sign = ""
        if positive and negative:
            p, n = min(positive, key=positive.get), min(negative, key=negative.get)
            sign = (f"; sign: best printed-sign K_i = {p:g} RMS {1e3 * positive[p]:.3g} mrad, best conventional "
                    f"K_i = {n:g} RMS {1e3 * negative[n]:.3g} mrad")
        _claim(out, robot, claim, rms[best] < 0.9 * rms[0.0] and bool(bad),
               f"RMS task error K_i = 0: {1e3 * rms[0.0]:.3g} mrad, best K_i = {best:g}: {1e3 * rms[best]:.3g} mrad; "
               f"diverged/out of ball/above 2x best: {', '.join(bad) or 'none'}{sign}")


def _k_theta(out: list, robot: str, scan: dict, table: float) -> None:
    for case, rows in scan.items():
        claim = f"the table's K_Θ loses tracking; a larger K_Θ tracks ({case})"
        key = f"{table:g}"
        if key not in rows:
            _claim(out, robot, claim, None, "table K_Θ not scanned")
            continue
        good = {k: r["rms_q_rad"] for k, r in rows.items() if in_ball(r, "adm_adaptive")}
        best = min(good, key=good.get) if good else None
        t = rows[key]
        _claim(out, robot, claim, not in_ball(t, "adm_adaptive") and best is not None,
               f"table K_Θ {key}: peak q-q_r {_fmt(t.get('peak_q_rad'))} mrad"
               + (f", diverged at {t['simulated_s']:.2f} s" if t.get("diverged") else "")
               + (f"; best K_Θ {best}: RMS {1e3 * good[best]:.3g} mrad, peak {1e3 * rows[best]['peak_q_rad']:.3g} mrad"
                  if best else "; no scanned K_Θ stays in the ball"))


def _theorems(out: list, robot: str, entries: dict, results: dict) -> None:
    for law, entry in entries.items():
        for case in ("best", "worst"):
            row, paper = entry.get(case, {}), results.get(case, {}).get(law, {})
            if not row:
                continue
            peak, paper_peak = _error_of(row, law), _error_of(paper, law)
            _claim(out, robot, f"{law}: {THEOREM[law]} gains converge as the theorem says ({case})",
                   in_ball(row, law),
                   f"gains {_gains(entry['gains'])}; peak error {_fmt(peak)} mrad (ball {1e3 * E_MAX:g} mrad), "
                   f"saturations {row.get('saturations')}, chattering {row.get('chattering_Nm', float('nan')):.3g} N·m"
                   f"{', diverged' if row.get('diverged') else ''}; discrete PD limit at 1 kHz "
                   f"{'holds' if entry['discrete_pd_holds'] else 'FAILS'}; table gains (theorem fails): peak "
                   f"{_fmt(paper_peak)} mrad, {'in' if in_ball(paper, law) else 'outside'} the ball")


def claims(doc: dict) -> list[dict]:
    """Every claim of the module docstring, per robot, each {claim, robot, holds, numbers}."""
    from symosc.controllers.admittance_gains import paper_gains

    out: list[dict] = []
    for robot, rows in doc["results"].items():
        _section41(out, robot, rows)
        if robot in doc.get("ki", {}):
            _pid(out, robot, doc["ki"][robot])
        if robot in doc.get("k_theta", {}):
            _k_theta(out, robot, doc["k_theta"][robot], paper_gains(robot, "adm_adaptive")["K_theta"].value)
        if robot in doc.get("theorem", {}):
            _theorems(out, robot, doc["theorem"][robot], rows)
    return out


def _fmt(value, scale=1e3):
    return "—" if value is None else f"{scale * value:.4g}"


def _gains(gains: dict) -> str:
    return ", ".join(f"{k} = {v:.4g}" for k, v in gains.items())


def _state(row: dict) -> str:
    if "error" in row:
        return f"not run: {row['error'][:100]}"
    return f"diverged at {row['simulated_s']:.2f} s" if row["diverged"] else "ok"


def _line(cells: list) -> str:
    return "| " + " | ".join(str(c) for c in cells) + " |"


def _run_cells(row: dict) -> list:
    if "error" in row:
        return [_state(row)] + [""] * 6
    return [_state(row), _fmt(row["rms_q_rad"]), _fmt(row["peak_q_rad"]), _fmt(row["rms_beta_rad"]),
            _fmt(row.get("rms_task_rad")), _fmt(row.get("peak_task_rad")),
            f"{row['chattering_Nm']:.4g} / {row['saturations']}"]


_HEAD = "| run | RMS q−q_r | peak q−q_r | RMS β−β_r | RMS task err | peak task err | chattering (N·m) / saturations |"


def _plots(out: Path, traces: dict, robots, case: str) -> list[str]:
    plt = pyplot()
    names = []
    for robot in robots:
        figure, axes = plt.subplots(1, 2, figsize=(12, 4))
        j = PLOTTED_JOINT[robot]
        mine = {law: v for (name, c, law), v in traces.items() if name == robot and c == case}
        for law, (t, q, q_r, beta, O_r) in mine.items():
            if law in JOINT_LAWS and q_r is not None:
                axes[0].plot(t, q[:, j], label=law)
            if law in TASK_LAWS and O_r is not None:
                axes[1].plot(t, beta, label=law)
        reference = next(((law, v) for law, v in mine.items() if law in JOINT_LAWS and v[2] is not None), None)
        if reference is not None:
            law, (t, _, q_r, _, _) = reference
            axes[0].plot(t, q_r[:, j], "k--", label=f"q_r ({law} run)")
        task_reference = next((v for law, v in mine.items() if law in TASK_LAWS and v[4] is not None), None)
        if task_reference is not None:
            axes[1].plot(task_reference[0], task_reference[4][:, 1], "k--", label="β_r")
        axes[0].set(xlabel="t (s)", ylabel=f"q{j + 1} (rad)", title=f"{robot}, {case}: q{j + 1} vs q_r (joint space)")
        axes[1].set(xlabel="t (s)", ylabel="β (rad)", title=f"{robot}, {case}: β vs β_r (task space)")
        for axis in axes:
            axis.grid(True)
            if axis.get_legend_handles_labels()[0]:
                axis.legend(fontsize=7)
        figure.tight_layout()
        path = f"admittance_{robot}_{case}.png"
        figure.savefig(out / path, dpi=100)
        plt.close(figure)
        names.append(path)
    return names


def _tables(doc: dict) -> str:
    main = [f"| robot | case | controller {_HEAD[1:]}", "|---|---|---|---|---:|---:|---:|---:|---:|---:|"]
    for robot, per_case in doc["results"].items():
        for case, rows in per_case.items():
            main += [_line([robot, case, law] + _run_cells(row)) for law, row in rows.items()]
    theorem = [f"| robot | law | theorem | gains (× {THEOREM_MARGIN:g} margin) | k̄ | verify: all hold / discrete PD "
               f"| case {_HEAD[1:]}", "|---|---|---|---|---:|---|---|---|---:|---:|---:|---:|---:|---:|"]
    for robot, entries in doc["theorem"].items():
        for law, e in entries.items():
            for case in ("best", "worst"):
                theorem.append(_line([robot, law, THEOREM[law], _gains(e["gains"]), f"{e['kbar']:.4g}",
                                      f"{e['all_hold']} / {e['discrete_pd_holds']} (w {e['w']:.3g}, w_max "
                                      f"{e['w_max']:.3g})", case] + _run_cells(e[case])))
    scans = []
    for study, law, key in (("ki", "adm_task_pid", "K_i"), ("k_theta", "adm_adaptive", "K_Θ")):
        lines = [f"| robot | case | {key} {_HEAD[1:]}", "|---|---|---:|---|---:|---:|---:|---:|---:|---:|"]
        for robot, per_case in doc[study].items():
            for case, rows in per_case.items():
                lines += [_line([robot, case, value] + _run_cells(row)) for value, row in rows.items()]
        scans.append("\n".join(lines))
    return "\n".join(main), "\n".join(theorem), scans


def write(out: Path, doc: dict, traces: dict) -> Path:
    """Write ``admittance.json``, ``admittance.md`` and the PNGs into ``out``; the .md path."""
    out.mkdir(parents=True, exist_ok=True)
    doc = doc | {"friction": FRICTION, "mass_error": MASS_ERROR, "mass_seed": MASS_SEED, "e_max_rad": E_MAX,
                 "theorem_margin": THEOREM_MARGIN, "ki_factors": list(KI_FACTORS)}
    (out / "admittance.json").write_text(json.dumps(doc, indent=2, default=float) + "\n")
    plots = [p for case in ("best", "worst") for p in _plots(out, traces, list(doc["results"]), case)]
    verdicts = "\n".join(f"- {v['robot']}: *{v['claim']}*: **{'holds' if v['holds'] else 'fails' if v['holds'] is False else 'not decided'}** "
                         f"({v['numbers']})" for v in doc["claims"])
    main, theorem, (ki, k_theta) = _tables(doc)
    text = f"""# The admittance paper, Section 4: admittance control of the pan-tilt and the exoskeleton

Operator: built-in scenario `operator` (seeded sum of 3 sinusoids per F/T axis, 0.15-0.5 Hz,
ramped in over 1 s; only the axes the robot's `[admittance]` reads), ideal F/T sensor at
the handle. The robots' own `[admittance]` tables: M_a = 1, B_a = 140, K_a = 4000 per axis,
eq. (7) as a per-step increment at 1 kHz; armature of the Harmonic Drive modules.

- **best scenario** (Figs. 7, 9): exact model, the wrench drives the sensor only;
- **worst case** (Figs. 8, 10-12): the wrench also loads the handle, plant joint friction
  {FRICTION['joint_damping']} N·m·s/rad viscous + {FRICTION['joint_frictionloss']} N·m dry
  (not modelled by any law), controller link masses and inertias × U[{1 - MASS_ERROR:.1f},
  {1 + MASS_ERROR:.1f}] (seed {MASS_SEED}).

Errors in mrad: q − q_r (norm over joints), β − β_r (β of the handle from the plant state,
β_r the β row of O_r = C q_r + d: on exo4 it includes the error of the linear model (10)),
task error x − x_r in the law's own orientation model (task laws: C(q − q_r) for the
linear model, O(q) − O_r for adm_task_model's Euler model). Chattering index: RMS of the
torque's step-to-step change (N·m). Tracking ball of the theorems: ‖e‖ ≤ {1e3 * E_MAX:g} mrad.

## Tables 1-4 gains

{main}

## Theorem gains (smallest gains of `symosc verify`, d̄ = the worst case's friction bound)

{theorem}

## adm_task_pid: K_i scan (× the table's K_i; K_i > 0 as printed in (51), K_i < 0 conventional)

{ki}

## adm_adaptive: K_Θ scan (eq. (29) adapts at rate K_Θ⁻¹)

{k_theta}

## Verdicts

{verdicts}

{chr(10).join(f"![{p}]({p})" for p in plots)}

Reproduce: `python -m symosc.reproduce admittance --out DIR`.
"""
    path = out / "admittance.md"
    path.write_text(text)
    return path
