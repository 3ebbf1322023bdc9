"""Closed-loop accuracy table of the generated `osc` in MuJoCo (README, issue acceptance).

Run:  python benchmarks/closed_loop_table.py
"""

from __future__ import annotations

from symosc.sim.run import simulate

CASES = [("panda", "line", None, 0), ("ur5", "line", None, 0), ("pa10", "line", None, 0),
         ("g1_upper", "line", None, 0), ("panda", "hold", None, 0), ("panda", "sine", None, 0),
         ("panda", "push", None, 0), ("panda", "line", 0.3, 0), ("panda", "line", 0.3, 1), ("panda", "line", 0.3, 2)]


def main() -> None:
    print("| robot | scenario | mass error | pos RMS / max / final (mm) | angle RMS / max / final (mrad) | sat. | wall (s) |")
    print("|---|---|---|---|---|---:|---:|")
    for robot, scenario, error, seed in CASES:
        result = simulate(robot, "osc", scenario, model_error=error, seed=seed)
        task = result.metrics["tasks"][0]
        pos = " / ".join(f"{1e3 * task[k]:.3g}" for k in ("rms_pos_m", "max_pos_m", "final_pos_m"))
        ang = " / ".join(f"{1e3 * task[k]:.3g}" for k in ("rms_ang_rad", "max_ang_rad", "final_ang_rad"))
        label = "none" if error is None else f"±{error:.0%} (seed {seed})"
        print(f"| {robot} | {scenario} | {label} | {pos} | {ang} | {result.metrics['saturation_count']} | "
              f"{result.metrics['wall_time_s']:.2f} |")


if __name__ == "__main__":
    main()
