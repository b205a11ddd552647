"""The ``nnac`` command line.

nnac run                      the default scenario (the paper's section 4) → results/<name>/
nnac run --scenario FILE.toml every option of a run in one file (see nnac.scenario)
nnac run --viewer             the same, live in Meshcat (--speed, --export-html run.html)
nnac replay results/…/log.npz show a saved run again, or export it (--export-html)
nnac compare                  the neural controller against four baselines (--disturbance)
nnac info [ROBOT]             what nnac knows of a robot: joints, limits, tool frame, task axes
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from nnac.catalog import robot_names
from nnac.exceptions import ConfigurationError, NnacError, SimulationDivergedError
from nnac.scenario import (
    CRITERIA,
    Scenario,
    apply_overrides,
    default_scenario,
    load_scenario,
    scenario_for,
    validated,
)
from nnac.simulation import SimulationLog


def _numbers(text: str) -> list[float]:
    try:
        return [float(v) for v in text.replace(",", " ").split()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected numbers, got {text!r}") from None


def _lock(text: str) -> tuple[str, float]:
    name, _, value = text.partition("=")
    try:
        return name, float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected NAME=VALUE, got {text!r}") from None


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="nnac", description="Neural-network adaptive Cartesian control of robot arms."
    )
    commands = parser.add_subparsers(dest="command", required=True)

    run = commands.add_parser("run", help="simulate a scenario and write its log and figures")
    run.add_argument(
        "--scenario", type=Path, help="a TOML scenario file (options below override it)"
    )
    where = run.add_argument_group("robot")
    where.add_argument("--robot", help=f"catalog name ({', '.join(robot_names())}) or URDF path")
    where.add_argument("--urdf", type=Path, help="a URDF file (instead of --robot)")
    where.add_argument("--tool", help="tool frame name")
    where.add_argument("--axes", help="task axes, e.g. xz or xyz")
    where.add_argument("--lock", type=_lock, action="append", metavar="JOINT=VALUE",
                       help="lock a joint at a value [rad or m]; repeatable")  # fmt: skip
    where.add_argument("--q0", type=_numbers, help="initial joint positions [rad]")
    path = run.add_argument_group("trajectory")
    path.add_argument("--trajectory", choices=["circle", "line"])
    path.add_argument("--radius", type=float, help="circle radius [m]")
    path.add_argument("--circle-period", type=float, help="time for one turn [s]")
    path.add_argument("--goal", type=_numbers, help="line goal [m]")
    path.add_argument("--line-duration", type=float, help="line travel time [s]")
    strategy = run.add_argument_group("strategy")
    strategy.add_argument("--strategy", choices=["cartesian", "augmented", "both"],
                          help="1: cartesian (default); 2: augmented, h = Nᵀ∇Ω driven to zero; "
                          "both: run the two and compare (the paper's figs. 3–6)")  # fmt: skip
    strategy.add_argument("--criterion", choices=list(CRITERIA), help="Ω for strategy 2")
    strategy.add_argument("--h-kv", type=float, help="K_v of the h rows (paper: 10)")
    strategy.add_argument("--h-lam", type=float, help="Λ of the h rows (paper: 5)")
    sim = run.add_argument_group("simulation")
    sim.add_argument("--duration", type=float, help="simulated time [s] (default 20)")
    sim.add_argument("--period", type=float, help="control period [s] (default 0.001)")
    sim.add_argument("--integrator", choices=["rk4", "euler", "implicit"])
    sim.add_argument("--substeps", type=int)
    ctl = run.add_argument_group("controller")
    ctl.add_argument("--kv", type=float, help="K_v [N·s/m] (paper: 20)")
    ctl.add_argument("--lam", type=float, help="Λ [1/s] (paper: 10)")
    ctl.add_argument("--gamma", type=float, help="every adaptation gain Γ (paper: 5)")
    ctl.add_argument("--kappa", type=float, help="e-modification κ (paper: 0.01)")
    ctl.add_argument("--k-theta", type=float, help="robust gain K_θ (paper: 0.1)")
    ctl.add_argument("--theta-max", type=float, help="θ_max (paper: 10)")
    ctl.add_argument("--hidden", type=int, help="hidden neurons per network (paper: 5)")
    ctl.add_argument("--seed", type=int, help="seed of the first layers (default 0)")
    ctl.add_argument("--no-adaptation", action="store_true", help="Γ = 0: networks stay at zero")
    ctl.add_argument("--first-layer-sign", choices=["derived", "paper"],
                     help="sign in eq. 11's regressor (default: derived)")  # fmt: skip
    ctl.add_argument("--backend", choices=["compiled", "numpy"])
    view = run.add_argument_group("viewer")
    view.add_argument(
        "--viewer", action="store_true", help="show the run live in Meshcat (prints the URL)"
    )
    _viewer_options(view)
    view.add_argument("--viewer-errors", choices=["continue", "stop"], default="continue",
                      help="if the viewer fails: run on without it (default) or stop")  # fmt: skip
    out = run.add_argument_group("output")
    out.add_argument("--out", type=Path, help="results folder (default results/<robot>-<time>)")
    out.add_argument("--no-figures", action="store_true", help="write the log only")
    out.add_argument("--quiet", action="store_true", help="no progress bar")

    replay = commands.add_parser("replay", help="show a saved run in Meshcat, or export it as HTML")
    replay.add_argument("log", type=Path, help="a log.npz written by nnac run")
    replay.add_argument("--robot", help="the robot to replay on (default: the log's own)")
    _viewer_options(replay)

    compare = commands.add_parser(
        "compare", help="the neural controller against four baselines: one table, one figure"
    )
    compare.add_argument(
        "--robot", help="catalog name or URDF path (default: the paper's scenario)"
    )
    compare.add_argument("--scenario", type=Path, help="a TOML scenario file")
    compare.add_argument("--duration", type=float, help="simulated time [s] (default 20)")
    compare.add_argument("--disturbance", action="store_true",
                         help="a 1 kg payload on the tool at t = 10 s and noise on the measured q̇")  # fmt: skip
    compare.add_argument("--learned-model", action="store_true",
                         help="also plot what the networks learned against the true model")  # fmt: skip
    compare.add_argument("--out", type=Path, help="results folder (default results/compare-<time>)")

    info = commands.add_parser("info", help="describe a robot")
    info.add_argument("robot", nargs="?", default="planar3r", help="catalog name or URDF path")
    info.add_argument("--tool", help="tool frame")
    info.add_argument("--axes", help="task axes")
    info.add_argument("--lock", type=_lock, action="append", metavar="JOINT=VALUE")
    return parser


def _viewer_options(group) -> None:
    group.add_argument(
        "--port", type=int, help="Meshcat web port (default: the first free from 7000)"
    )
    group.add_argument("--speed", type=float, default=1.0,
                       help="simulated seconds per wall second in the viewer; 'inf' never waits")  # fmt: skip
    group.add_argument("--export-html", type=Path, metavar="FILE",
                       help="write the run as a self-contained HTML animation that plays offline")  # fmt: skip
    group.add_argument("--keep-open", action="store_true",
                       help="keep the Meshcat server up after the run, until Ctrl-C")  # fmt: skip


def scenario_from_args(args: argparse.Namespace) -> Scenario:
    """The scenario that ``nnac run`` options describe (file first, then the options on top)."""
    if args.robot and args.urdf:
        raise ConfigurationError("--robot/--urdf", "give one of them, not both")
    if args.scenario:
        scenario = load_scenario(args.scenario)
    elif args.robot or args.urdf:
        scenario = scenario_for(str(args.urdf or args.robot))
    else:
        scenario = default_scenario()
    robot: dict = {}
    if args.robot or args.urdf:
        robot["name"] = str(args.urdf or args.robot)
    for key, value in (("tool", args.tool), ("axes", args.axes), ("q0", args.q0)):
        if value is not None:
            robot[key] = value
    if args.lock:
        robot["lock"] = dict(args.lock)
    trajectory: dict = {}
    if args.trajectory:
        trajectory["kind"] = args.trajectory
    for key, value in (("radius", args.radius), ("period", args.circle_period),
                       ("goal", args.goal), ("duration", args.line_duration)):  # fmt: skip
        if value is not None:
            trajectory[key] = value
    simulation = {
        k: v
        for k, v in (
            ("duration", args.duration),
            ("period", args.period),
            ("integrator", args.integrator),
            ("substeps", args.substeps),
        )
        if v is not None
    }
    controller = {
        k: v
        for k, v in (
            ("kv", args.kv),
            ("lam", args.lam),
            ("gamma", args.gamma),
            ("kappa", args.kappa),
            ("k_theta", args.k_theta),
            ("theta_max", args.theta_max),
            ("hidden", args.hidden),
            ("seed", args.seed),
            ("first_layer_sign", args.first_layer_sign),
            ("backend", args.backend),
        )
        if v is not None
    }
    if args.no_adaptation:
        controller["adaptation"] = False
    strategy = {
        k: v
        for k, v in (
            ("kind", args.strategy if args.strategy != "both" else None),
            ("criterion", args.criterion),
            ("kv", args.h_kv),
            ("lam", args.h_lam),
        )
        if v is not None
    }
    table = {"robot": robot, "trajectory": trajectory, "strategy": strategy,
             "simulation": simulation, "controller": controller}  # fmt: skip
    return validated(apply_overrides(scenario, {k: v for k, v in table.items() if v}))


def _results_folder(args: argparse.Namespace, scenario: Scenario) -> Path:
    if args.out:
        return args.out
    stem = Path(scenario.robot_name).stem
    return Path("results") / f"{stem}-{time.strftime('%Y%m%d-%H%M%S')}"


def write_results(log: SimulationLog, robot, folder: Path, figures: bool) -> list[Path]:
    """Write the log, its summary and (optionally) the figures into ``folder``; return the files."""
    from nnac import plots

    npz, summary = log.save(folder / "log")
    written = [npz, summary]
    if figures and log.t.size > 1:
        written += [
            plots.plot_tool_path(log, folder / "tool_path.png"),
            plots.plot_configurations(log, robot, folder / "configurations.png"),
            plots.plot_tracking_error(log, folder / "tracking_error.png"),
        ]
        if log.h is not None:
            written.append(plots.plot_h(log, folder / "h.png"))
    return written


def _simulate(scenario: Scenario, quiet: bool, observer=None, viewer_errors="continue"):
    """Run a scenario; a divergence is reported and its partial log returned with exit status 2."""
    from nnac.simulation import ViewerStoppedError

    try:
        return scenario.run(progress=not quiet, observer=observer, observer_errors=viewer_errors), 0
    except SimulationDivergedError as error:
        print(f"nnac: error: {error}", file=sys.stderr)
        return error.log, 2
    except ViewerStoppedError as error:
        print(f"nnac: error: {error}", file=sys.stderr)
        return error.log, 2


def _open_viewer(robot, args):
    """A live viewer, or None: with --viewer-errors continue a viewer that cannot start is skipped."""
    from nnac.visualization import Viewer, ViewerError

    try:
        viewer = Viewer(robot, port=args.port)
    except ViewerError as error:
        if getattr(args, "viewer_errors", "stop") == "stop":
            raise
        print(f"nnac: warning: {error}; running without the viewer", file=sys.stderr)
        return None
    print(f"nnac: viewer at {viewer.url}")
    return viewer


def _finish_viewer(viewer, log, args) -> list[Path]:
    """Export the run if asked and keep the server up if asked (the caller closes it)."""
    from nnac.visualization import ViewerError

    written = []
    if args.export_html:
        try:
            written.append(viewer.export_html(log, args.export_html))
        except ViewerError as error:
            print(f"nnac: error: {error}", file=sys.stderr)
    if args.keep_open:
        print(f"nnac: viewer still at {viewer.url}; Ctrl-C to close")
        try:
            while True:
                time.sleep(1.0)
        except KeyboardInterrupt:
            pass
    return written


def _report(log: SimulationLog, label: str = "") -> None:
    summary = log.summary()
    if log.status == "interrupted":
        print(f"nnac: interrupted at t = {log.t[-1]:.3f} s; the log keeps what was simulated")
    shown = {k: summary[k] for k in summary if not k.startswith("theta_norm_growth")}
    print((f"{label}: " if label else "") + json.dumps(shown, indent=2))


def command_run(args: argparse.Namespace) -> int:
    if not (args.speed > 0):
        raise ConfigurationError(
            "--speed", f"must be > 0 (inf: as fast as it goes), got {args.speed}"
        )
    scenario = scenario_from_args(args)
    robot = scenario.robot()
    folder = _results_folder(args, scenario)
    folder.mkdir(parents=True, exist_ok=True)  # a bad --out fails now, not after the run
    if args.strategy == "both" and (args.viewer or args.export_html):
        raise ConfigurationError("--viewer", "shows one run: use --strategy cartesian or augmented")
    print(f"nnac: {robot.name} ({robot.n} joints, task {robot.axes!r} of {robot.tool_frame!r}), "
          f"{scenario.duration:g} s at dt = {scenario.period * 1e3:g} ms")  # fmt: skip
    figures = not args.no_figures
    logs: dict[str, SimulationLog] = {}
    written: list[Path] = []
    code = 0
    if args.strategy != "both":
        viewer = _open_viewer(robot, args) if args.viewer or args.export_html else None
        try:
            observer = None
            if viewer is not None and args.viewer:
                observer = viewer.observer(args.speed)
                viewer.show_desired_path(scenario)
            logs["run"], code = _simulate(scenario, args.quiet, observer, args.viewer_errors)
            written = write_results(logs["run"], robot, folder, figures)
            if viewer is not None:
                written += _finish_viewer(viewer, logs["run"], args)
        finally:
            if viewer is not None:
                viewer.close()
        _report(logs["run"])
    else:
        from nnac import plots

        for kind in ("cartesian", "augmented"):
            logs[kind], status = _simulate(scenario.with_strategy(kind), args.quiet)
            code = max(code, status)
            written += write_results(logs[kind], robot, folder / kind, figures)
            _report(logs[kind], kind)
            if logs[kind].status == "interrupted":
                break
        if figures and "augmented" in logs and logs["augmented"].h is not None:
            written.append(plots.plot_omega_comparison(logs["augmented"], logs["cartesian"],
                                                       folder / "omega_comparison.png"))  # fmt: skip
    if any(log.status == "interrupted" for log in logs.values()):
        code = 130
    names = ", ".join(str(p.relative_to(folder)) for p in written)
    print(f"nnac: results in {folder}/ ({names})")
    return code


def command_replay(args: argparse.Namespace) -> int:
    from nnac.robot import Robot
    from nnac.visualization import Viewer

    if not (args.speed > 0):
        raise ConfigurationError(
            "--speed", f"must be > 0 (inf: as fast as it goes), got {args.speed}"
        )
    log = SimulationLog.load(args.log)
    meta = log.metadata
    if args.robot:  # the user's robot: its own tool and axes; the viewer checks the joints match
        robot = Robot.load(args.robot)
    else:
        name = meta.get("scenario", {}).get("robot") or meta.get("urdf")
        if not name:
            raise ConfigurationError(
                "--robot", "the log does not say its robot; name it with --robot"
            )
        robot = Robot.load(name, meta.get("tool_frame"), meta.get("axes"),
                           meta.get("scenario", {}).get("locked_joints"))  # fmt: skip
    with Viewer(robot, port=args.port) as viewer:
        print(f"nnac: replaying {args.log} ({log.t[-1]:.2f} s) at {viewer.url}")
        viewer.play(log, args.speed)
        written = _finish_viewer(viewer, log, args)
    for path in written:
        print(f"nnac: wrote {path}")
    return 0


def command_compare(args: argparse.Namespace) -> int:
    from nnac.compare import compare, learned_model_figure

    if args.scenario:
        scenario = load_scenario(args.scenario)
    elif args.robot:
        scenario = scenario_for(args.robot)
    else:
        scenario = default_scenario()
    if args.duration is not None:
        scenario = apply_overrides(scenario, {"simulation": {"duration": args.duration}})
    folder = args.out or Path("results") / f"compare-{time.strftime('%Y%m%d-%H%M%S')}"
    compare(scenario, folder, disturbance=args.disturbance)
    print((folder / "table.md").read_text(), end="")
    if args.learned_model:
        summary = learned_model_figure(scenario, folder / "learned_model.png")
        print("learned model, relative errors over the last 5 s: " + ", ".join(
            f"{k} {v:.3g}" for k, v in summary.items()))  # fmt: skip
    print(f"nnac: results in {folder}/ (table.md, table.csv, figure.png"
          + (", learned_model.png)" if args.learned_model else ")"))  # fmt: skip
    return 0


def command_info(args: argparse.Namespace) -> int:
    from nnac.robot import Robot

    robot = Robot.load(args.robot, args.tool, args.axes, dict(args.lock) if args.lock else None)
    print(f"{robot.name}: {robot.urdf_path}")
    print(
        f"  tool frame {robot.tool_frame!r}, task axes {robot.axes!r} (m = {robot.m}), n = {robot.n}"
    )
    if robot.locked_joints:
        print(f"  locked: {robot.locked_joints}")
    print(f"  {'joint':<24}{'lower':>9}{'upper':>9}{'effort':>9}{'damping':>9}")
    for k, name in enumerate(robot.joint_names):
        print(f"  {name:<24}{robot.lower_limits[k]:9.3f}{robot.upper_limits[k]:9.3f}"
              f"{robot.effort_limits[k]:9.1f}{robot.damping[k]:9.3f}")  # fmt: skip
    q = np.zeros(robot.n)
    print(f"  tool at q = 0: {np.round(robot.tool_position(q), 4).tolist()} m")
    print(f"  redundancy n − m = {robot.n - robot.m}")
    return 0


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    print(f"nnac: warning: {message}", file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``nnac`` command; returns the exit status."""
    import warnings

    args = _parser().parse_args(argv)
    previous, warnings.showwarning = warnings.showwarning, _show_warning  # one line, like errors
    try:
        if args.command == "run":
            return command_run(args)
        if args.command == "replay":
            return command_replay(args)
        if args.command == "compare":
            return command_compare(args)
        return command_info(args)
    except NnacError as error:
        print(f"nnac: error: {error}", file=sys.stderr)
        return 2
    except OSError as error:  # a results folder or file that cannot be written
        print(f"nnac: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("nnac: interrupted", file=sys.stderr)
        return 130
    finally:
        warnings.showwarning = previous


if __name__ == "__main__":
    sys.exit(main())
