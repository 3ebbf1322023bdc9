"""The ``symosc`` command line: each subcommand is a few lines over the public API.

Exit codes: 0 success, 1 a check or condition failed, 2 bad input or usage. Errors are
one line on stderr naming the file, element or field; warnings (MuJoCo's compiler, the
URDF parser) one line each.
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from pathlib import Path

from symosc.api import DEFAULT_OUT
from symosc.errors import SymoscError, one_line
from symosc.robot import DEFAULT_ROBOT


def progress(message: str) -> None:
    """Progress line on stderr, only when stderr is a terminal."""
    if sys.stderr.isatty():
        print(f"symosc: {message}", file=sys.stderr, flush=True)


def _robots(args: argparse.Namespace) -> int:
    from symosc.robot import builtin_robots, load_robot

    print(f"{'robot':<10} {'nq':>3} {'nv':>3}  task frames")
    for name in builtin_robots():
        robot = load_robot(name)
        frames = ", ".join(f"{t.frame or t.name} ({t.kind})" for t in robot.tasks)
        print(f"{name:<10} {robot.nq:>3} {robot.nv:>3}  {frames}")
    return 0


def _generate(args: argparse.Namespace) -> int:
    from symosc.api import generate
    from symosc.robot import load_robot

    start = time.perf_counter()
    progress(f"loading {args.robot}")
    robot = load_robot(args.robot, frame=args.frame, config=args.config)
    progress(f"generating {args.controller} for {robot.name} ({robot.nv} DOF)"
             + ("" if args.no_build else " and compiling"))
    folder = generate(robot, args.controller, out=args.out, build=not args.no_build)
    progress(f"done in {time.perf_counter() - start:.1f} s")
    print(folder)
    return 0


def _simulate(args: argparse.Namespace) -> int:
    from symosc.robot import load_robot
    from symosc.sim.run import simulate

    from symosc.sim.render import check_request

    check_request(args.video, args.snapshot, args.view, args.snapshot_time)  # refused before the run
    progress(f"loading {args.robot}")
    robot = load_robot(args.robot, frame=args.frame, config=args.config)
    model_error = args.mass_error
    if args.no_effort_limits or args.mass_scale is not None:
        from symosc.campaign.sample import model_error as scaled_error, without_effort_limits

        robot = without_effort_limits(robot) if args.no_effort_limits else robot
        if args.mass_scale is not None:
            model_error = scaled_error(robot, args.mass_scale, args.mass_error or 0.0, args.seed)
    progress(f"simulating {args.controller} on {robot.name}, scenario {args.scenario}")
    result = simulate(robot, args.controller, args.scenario, model_error=model_error, seed=args.seed,
                      json_path=args.json, plot_path=args.plot, control_dt=args.control_dt,
                      outer_dt=args.outer_dt, plant=args.plant, contacts=args.contacts, actuation=args.actuation,
                      gains=dict(args.gain) or None)
    print(result.summary())
    _pictures(args, result)
    return 1 if result.diverged else 0


def _pictures(args: argparse.Namespace, result) -> None:
    """``simulate``'s --video, --snapshot and --view (:mod:`symosc.sim.render`)."""
    from symosc.sim import render

    options = render.RenderOptions(*args.size)
    if args.video:
        progress(f"{render.write_video(result, args.video, options)} frames written to {args.video}")
    if args.snapshot:
        render.write_snapshot(result, args.snapshot, args.snapshot_time, options)
    if args.view:
        render.view_run(result, options)


def _size(text: str) -> tuple[int, int]:
    width, _, height = text.lower().partition("x")
    if not (width.isdigit() and height.isdigit() and 16 <= int(width) <= 4096 and 16 <= int(height) <= 4096):
        raise argparse.ArgumentTypeError(f"'{text}' is not WIDTHxHEIGHT with sides 16..4096 pixels")
    return int(width), int(height)


def _verify(args: argparse.Namespace) -> int:
    from symosc.gains.verify import run_verify

    progress(f"verifying the gain conditions of {args.controller} on {args.robot}")
    result = run_verify(args.robot, args.controller, config=args.config, dt=args.dt, frame=args.frame,
                        mass_error=args.mass_error, seed=args.seed, report=args.report, json_path=args.json,
                        progress=progress)
    print(result.summary())
    return 0 if result.all_hold else 1


def _campaign(args: argparse.Namespace) -> int:
    from symosc.campaign import parse_spec, run_campaign
    from symosc.campaign.report import write_report

    spec = parse_spec(args.spec)
    progress(f"campaign {spec.name}: {len(spec.samples)} samples")
    run = run_campaign(spec, args.out, scheduler=args.scheduler, workers=args.workers, resume=args.resume,
                       fmt=args.format)
    report = write_report(spec, run.path)
    print(f"{run.path}\n{report}\n{run.ran} run, {run.skipped} already done, {run.failed} failed")
    return 1 if run.failed else 0


def _gain(text: str) -> tuple[str, list[float]]:
    """``NAME=V[,V...]`` of ``simulate --gain``."""
    name, _, values = text.partition("=")
    try:
        return name, [float(v) for v in values.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected NAME=V[,V...], got '{text}'") from None


def _bench(args: argparse.Namespace) -> int:
    from symosc.benchmarking.bench import bench, format_table, write_json

    result = bench(args.robot, args.controller, states=args.states, repeats=args.repeats,
                   pinocchio_cpp=not args.no_cpp, python=not args.no_python, batch=not args.no_batch,
                   progress=progress, config=args.config)
    print(format_table(result))
    if args.json:
        write_json(result, args.json)
    return 0


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="symosc",
        description="Symbolic code generation of operational-space controllers.")
    from symosc import __version__
    from symosc.controllers import CONTROLLERS
    from symosc.sim.scenario import builtin_scenarios

    controller_help = f"controller name (default: osc): {', '.join(CONTROLLERS)}"

    parser.add_argument("--version", action="version", version=f"symosc {__version__}")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    robots = commands.add_parser("robots", help="list the built-in robots, DOF and task frames")
    robots.set_defaults(run=_robots)

    generate = commands.add_parser("generate", help="generate and compile a controller",
                                   description="Generate C for a controller, compile it, and print its folder.")
    generate.add_argument("robot", nargs="?", default=DEFAULT_ROBOT,
                          help=f"built-in robot name, robot folder, URDF or MJCF file (default: {DEFAULT_ROBOT})")
    generate.add_argument("--controller", default="osc", help=controller_help)
    generate.add_argument("--frame", help="task frame, for a URDF/MJCF given by path")
    generate.add_argument("--config", type=Path,
                          help="TOML overriding tasks, gains, posture, q_rest (schema: robots/README.md)")
    generate.add_argument("--out", type=Path, default=DEFAULT_OUT, help=f"output directory (default: {DEFAULT_OUT}/)")
    generate.add_argument("--no-build", action="store_true", help="write the C files only, do not compile")
    generate.set_defaults(run=_generate)

    bench = commands.add_parser("bench", help="time the generated controller against Pinocchio and MuJoCo",
                                description="Time the generated functions (C loop, batched, from Python) against a "
                                            "Pinocchio C++ baseline, Pinocchio/MuJoCo + numpy; print ns/call and ratios.")
    bench.add_argument("robot", nargs="?", default=DEFAULT_ROBOT,
                       help=f"built-in robot, robot folder, URDF/MJCF, or 'talos' (default: {DEFAULT_ROBOT})")
    bench.add_argument("--controller", default="osc", help=controller_help)
    bench.add_argument("--json", type=Path, help="write the results and ratios to this JSON file")
    bench.add_argument("--states", type=int, default=64, help="number of random states (default: 64)")
    bench.add_argument("--repeats", type=int, default=15, help="timing repeats, median reported (default: 15)")
    bench.add_argument("--no-cpp", action="store_true", help="skip the Pinocchio C++ baselines (torque, opspace)")
    bench.add_argument("--no-python", action="store_true", help="skip the Python contenders")
    bench.add_argument("--no-batch", action="store_true", help="skip the batched evaluation")
    bench.add_argument("--config", type=Path,
                       help="TOML overriding tasks and gains, e.g. robots/g1_upper/hierarchy.toml for the Wu laws")
    bench.set_defaults(run=_bench)

    simulate = commands.add_parser("simulate", help="run a controller on the MuJoCo plant (closed loop)",
                                   description="Closed-loop MuJoCo run of a generated controller; prints a "
                                               "summary; exit 1 if the run diverged.")
    simulate.add_argument("robot", help="built-in robot name, robot folder, URDF or MJCF file")
    simulate.add_argument("--controller", default="osc", help=controller_help)
    simulate.add_argument("--frame", help="task frame, for a URDF/MJCF given by path")
    simulate.add_argument("--config", type=Path,
                          help="TOML overriding tasks, gains, posture, q_rest (schema: robots/README.md)")
    simulate.add_argument("--scenario", default="line",
                          help=f"built-in scenario ({', '.join(builtin_scenarios())}; default: line) "
                               "or a scenario TOML file")
    simulate.add_argument("--json", type=Path, help="write the metrics as JSON to FILE")
    simulate.add_argument("--plot", type=Path, help="write a PNG of errors and torques to FILE.png")
    simulate.add_argument("--mass-error", type=float, metavar="FRACTION",
                          help="generate the controller with link masses/inertias scaled by random "
                               "factors in [1-FRACTION, 1+FRACTION]; the plant stays nominal")
    simulate.add_argument("--seed", type=int, default=0, help="seed of the mass-error factors (default: 0)")
    simulate.add_argument("--control-dt", type=float, metavar="T",
                          help="control period in s (default: the robot's; mrosc: the inner-loop period)")
    simulate.add_argument("--outer-dt", type=float, metavar="T", help="mrosc outer-loop period in s (default: 4 × control)")
    simulate.add_argument("--plant", choices=("auto", "file", "rebuilt"), default="auto",
                          help="auto (default): an MJCF file runs on its own compiled model (damping, friction, "
                               "limits, actuators, other bodies), others on the plant rebuilt from the model")
    simulate.add_argument("--contacts", action="store_true",
                          help="MJCF file plant: keep the file's contacts (default: contacts disabled)")
    simulate.add_argument("--actuation", choices=("motors", "direct"), default="motors",
                          help="MJCF file plant: motors (default: ctrl = tau / gear on the file's torque motors; "
                               "other actuators on the robot are refused) or direct (tau as qfrc_applied, the "
                               "file's actuators on the robot disabled)")
    simulate.add_argument("--video", type=Path, metavar="FILE.mp4",
                          help="render the run offscreen to an MP4 (30 frames per simulated second, task "
                               "frames and references drawn; headless: EGL, see docs/visualisation.md)")
    simulate.add_argument("--snapshot", type=Path, metavar="FILE.png", help="render one frame of the run to a PNG")
    simulate.add_argument("--snapshot-time", type=float, metavar="T", help="time of the snapshot in s (default: the end)")
    simulate.add_argument("--size", type=_size, default=(640, 480), metavar="WxH",
                          help="image size of --video and --snapshot in pixels (default: 640x480)")
    simulate.add_argument("--view", action="store_true", help="replay the run in MuJoCo's viewer (needs a display)")
    simulate.add_argument("--gain", type=_gain, action="append", default=[], metavar="NAME=V[,V...]",
                          help="constant controller input overriding the robot's, e.g. kp1=40000 (repeatable)")
    simulate.add_argument("--mass-scale", type=float, metavar="LAMBDA",
                          help="scale every link's mass and inertia in the controller by LAMBDA (times the "
                               "--mass-error factors, if given); the plant stays nominal")
    simulate.add_argument("--no-effort-limits", action="store_true", help="lift the robot's effort limits")
    simulate.set_defaults(run=_simulate)

    campaign = commands.add_parser("campaign", help="run many closed loops from a spec on Dask, with a report",
                                   description="Expand SPEC.toml into samples (docs/campaigns.md), run them on a "
                                               "Dask LocalCluster or an existing scheduler, write DIR/results.parquet "
                                               "and DIR/report.html.")
    campaign.add_argument("spec", type=Path, help="campaign TOML (examples in campaigns/)")
    campaign.add_argument("--scheduler", metavar="ADDRESS", help="existing Dask scheduler, e.g. tcp://host:8786")
    campaign.add_argument("--workers", type=int, metavar="N",
                          help="LocalCluster workers (default: one per core); 0: serially in this process")
    campaign.add_argument("--out", type=Path, default=Path("campaign"), help="output folder (default: campaign/)")
    campaign.add_argument("--resume", action="store_true", help="keep the finished samples in --out, run the rest")
    campaign.add_argument("--format", choices=("parquet", "csv"), default="parquet", help="results table format")
    campaign.set_defaults(run=_campaign)

    verify = commands.add_parser("verify", help="check the gain conditions of a controller (Vuong et al.; "
                                                 "the admittance paper for adm_*)",
                                 description="Discrete-time gain limits and Lyapunov conditions with robot "
                                             "constants bounded over the joint-limit box; exit 1 if a "
                                             "required condition fails.")
    verify.add_argument("robot", help="built-in robot name, robot folder, URDF or MJCF file")
    verify.add_argument("--controller", default="osc", help=controller_help)
    verify.add_argument("--frame", help="task frame, for a URDF/MJCF given by path")
    verify.add_argument("--config", type=Path, help="TOML with [gains]/[mrosc] kp, kv, k, alpha, inner_dt, "
                                                    "outer_dt (adm_*: Kp, Kv, Lambda, Ks, Km, K_theta, Ki, k1, k2, p), "
                                                    "[verify] samples, seed, mass_error (adm_*: wrench_max, e_max, "
                                                    "v_max, d_max), and robot overrides")
    verify.add_argument("--dt", type=float, metavar="T",
                        help="sampling period in s (default: the robot's control_dt; mrosc: the inner-loop period)")
    verify.add_argument("--report", type=Path, help="write the report to FILE.md, or FILE.html with plots")
    verify.add_argument("--json", type=Path, help="write the result as JSON to FILE (DESIGN.md contract 5)")
    verify.add_argument("--mass-error", type=float, metavar="FRACTION",
                        help="controller model Â with link masses/inertias scaled by random factors in "
                             "[1-FRACTION, 1+FRACTION] (default: Â = A)")
    verify.add_argument("--seed", type=int, help="seed of the sampled states and mass-error factors (default: 0)")
    verify.set_defaults(run=_verify)
    return parser


def _warning_line(message, category, filename, lineno, line=None) -> str:
    """A warning as one ``symosc: warning:`` line (not Python's two, with a source line)."""
    return "symosc: warning: " + "; ".join(str(message).splitlines()) + "\n"


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``symosc`` console script."""
    warnings.formatwarning = _warning_line
    parser = _parser()
    args = parser.parse_args(argv)
    try:
        return args.run(args)
    except SymoscError as error:
        print(f"symosc: error: {one_line(str(error))}", file=sys.stderr)  # one line, whatever a name holds
        return error.exit_code
    except KeyboardInterrupt:
        print("symosc: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
