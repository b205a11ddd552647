"""The ``nnac`` subcommands: run, replay, compare, info (the options are in :mod:`nnac.app.cli`)."""

from __future__ import annotations

import argparse
import json
import signal
import sys
import time
from pathlib import Path

import numpy as np

from nnac.app import arm_list
from nnac.app.arguments import scenario_from_args, with_obstacles
from nnac.app.stop_signals import exit_status, received, signal_name
from nnac.exceptions import ConfigurationError, SimulationDivergedError, ViewerStoppedError
from nnac.model.obstacles import obstacles_from_texts
from nnac.output.results import ResultsFolder, write_results
from nnac.setup.overrides import apply_overrides
from nnac.setup.presets import scenario_for
from nnac.setup.scenario import Scenario, default_scenario
from nnac.setup.scenario_file import load_scenario
from nnac.sim.log import SimulationLog

#: The exit status of a run that ended but was not healthy (:mod:`nnac.sim.verdict`).
DEGRADED_EXIT = 3


def _results_folder(args: argparse.Namespace, scenario: Scenario) -> Path:
    if args.out:
        return args.out
    stem = Path(scenario.robot_name).stem
    return Path("results") / f"{stem}-{time.strftime('%Y%m%d-%H%M%S')}"


def _simulate(prepared, quiet: bool, observer=None):
    """Run a prepared scenario; a divergence is reported and its partial log returned (status 2)."""
    try:
        return prepared.run(progress=not quiet, observer=observer), 0
    except (SimulationDivergedError, ViewerStoppedError) as error:
        print(f"nnac: error: {error}", file=sys.stderr)
        return error.log, 2


def _open_viewer(robot, args):
    """A live viewer, or None: with --viewer-errors continue a viewer that cannot start is skipped."""
    from nnac.viewer.meshcat_viewer import Viewer, ViewerError

    try:
        viewer = Viewer(robot, port=args.port, host=args.host)
    except ViewerError as error:
        if getattr(args, "viewer_errors", "stop") == "stop":
            raise
        print(f"nnac: warning: {error}; running without the viewer", file=sys.stderr)
        return None
    print(f"nnac: viewer at {viewer.url}")
    return viewer


def _finish_viewer(viewer, log, args) -> list[Path]:
    """Export the run if asked and keep the server up if asked (the caller closes it)."""
    from nnac.viewer.meshcat_viewer import ViewerError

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
            if received() not in (None, signal.SIGINT):
                raise  # SIGTERM or SIGHUP: nnac was stopped, not the viewer closed
    return written


def _report(log: SimulationLog, label: str = "") -> None:
    summary = log.summary()
    if log.status == "interrupted":
        print(f"nnac: interrupted ({signal_name()}) at t = {log.t[-1]:.3f} s; the log keeps what "
              "was simulated")  # fmt: skip
    for reason in log.metadata.get("verdict", []):
        print(f"nnac: degraded run: {reason}", file=sys.stderr)
    shown = {k: summary[k] for k in summary if not k.startswith("theta_norm_growth")}
    print((f"{label}: " if label else "") + json.dumps(shown, indent=2))


def _prepare_all(scenario: Scenario, kinds: list[str]) -> dict:
    """Every requested strategy built and checked before any runs (a refusal stops them all)."""
    if len(kinds) == 1:  # the scenario's own strategy, "auto" kept so that its note says why
        return {kinds[0]: scenario.prepare()}
    prepared = {}
    for kind in kinds:
        try:
            prepared[kind] = scenario.with_strategy(kind).prepare()
        except ConfigurationError as error:
            if len(kinds) > 1:
                raise ConfigurationError(
                    "--strategy both", f"strategy {kind} cannot run, so neither runs: {error}"
                ) from None
            raise
    return prepared


def _strategies(args: argparse.Namespace, scenario: Scenario) -> list[str]:
    """The strategies to run: both, or strategy 1 alone where the arm has no redundancy."""
    if args.strategy != "both":
        return [scenario.strategy_kind]
    robot = scenario.robot()
    if robot.n == robot.m:
        print(f"nnac: {robot.name} has no redundancy (n = m = {robot.n}): strategy 2 does not "
              "apply, running strategy 1 alone")  # fmt: skip
        return ["cartesian"]
    return ["cartesian", "augmented"]


def _run_one(prepared, args, folder: Path, figures: bool):
    viewer = _open_viewer(prepared.robot, args) if args.viewer or args.export_html else None
    try:
        observer = None
        if viewer is not None:
            viewer.show_obstacles(prepared.scenario.obstacles)
        if viewer is not None and args.viewer:
            observer = viewer.observer(args.speed, errors=args.viewer_errors)
            viewer.show_desired_path(prepared.trajectory, prepared.q0, prepared.scenario.duration)
        log, code = _simulate(prepared, args.quiet, observer)
        written = write_results(log, prepared.robot, folder, figures)
        if viewer is not None:
            written += _finish_viewer(viewer, log, args)
    finally:
        if viewer is not None:
            viewer.close()
    _report(log)
    return log, code, written


def command_run(args: argparse.Namespace) -> int:
    """``nnac run``: prepare every requested strategy, then simulate, save and report each."""
    if not (args.speed > 0):
        raise ConfigurationError(
            "--speed", f"must be > 0 (inf: as fast as it goes), got {args.speed}"
        )
    if args.strategy == "both" and (args.viewer or args.export_html):
        raise ConfigurationError("--viewer", "shows one run: use --strategy cartesian or augmented")
    scenario = scenario_from_args(args)
    kinds = _strategies(args, scenario)
    prepared = _prepare_all(scenario, kinds)
    with ResultsFolder(_results_folder(args, scenario)) as folder:  # one run at a time in it
        return _run_all(prepared, args, folder)


def _run_all(prepared: dict, args: argparse.Namespace, folder: Path) -> int:
    """Simulate, save and report every prepared strategy; returns the exit status."""
    from nnac.output import plots

    first = next(iter(prepared.values()))
    robot, scenario = first.robot, first.scenario
    print(f"nnac: {robot.name} ({robot.n} joints, task {robot.axes!r} of {robot.tool_frame!r}), "
          f"{scenario.duration:g} s at dt = {scenario.period * 1e3:g} ms")  # fmt: skip
    shown: set[str] = set()
    for kind, run in prepared.items():
        for note in run.notes:
            if note not in shown:
                label = f"{kind}: " if len(prepared) > 1 and note.startswith("gains") else ""
                print(f"nnac: {label}{note}")
                shown.add(note)
    figures = not args.no_figures
    logs: dict[str, SimulationLog] = {}
    written: list[Path] = []
    code = 0
    if args.strategy != "both":
        logs["run"], code, written = _run_one(first, args, folder, figures)
    else:
        for kind, run in prepared.items():
            logs[kind], status = _simulate(run, args.quiet)
            code = max(code, status)
            written += write_results(logs[kind], robot, folder / kind, figures)
            _report(logs[kind], kind)
            if logs[kind].status == "interrupted":
                break
        if (
            figures
            and "augmented" in logs
            and "cartesian" in logs
            and logs["augmented"].h is not None
        ):
            written.append(plots.plot_omega_comparison(logs["augmented"], logs["cartesian"],
                                                       folder / "omega_comparison.png"))  # fmt: skip
    names = ", ".join(_shown_path(p, folder) for p in written)
    print(f"nnac: results in {folder}/ ({names})")
    return _exit_status(logs.values(), code)


def _shown_path(path: Path, folder: Path) -> str:
    """``path`` relative to the results folder where it is inside it, else as given."""
    try:
        return str(Path(path).resolve().relative_to(folder.resolve()))
    except ValueError:
        return str(path)


def _exit_status(logs, code: int) -> int:
    """Interrupted: 128 + the signal; an error (2) next; a degraded run: 3; else 0."""
    statuses = {log.status for log in logs}
    if "interrupted" in statuses:
        return exit_status()
    if code:
        return code
    return DEGRADED_EXIT if "degraded" in statuses else 0


def command_replay(args: argparse.Namespace) -> int:
    """``nnac replay``: show a saved run in Meshcat (or export it)."""
    from nnac.model.robot import Robot
    from nnac.viewer.meshcat_viewer import Viewer

    if not (args.speed > 0):
        raise ConfigurationError(
            "--speed", f"must be > 0 (inf: as fast as it goes), got {args.speed}"
        )
    log = SimulationLog.load(args.log)
    meta = log.metadata
    # the user's robot takes its own tool and axes; the viewer checks that the joints match
    robot = Robot.load(args.robot) if args.robot else Robot.load(*_logged_robot(meta))
    with Viewer(robot, port=args.port, host=args.host) as viewer:
        print(f"nnac: replaying {args.log} ({log.t[-1]:.2f} s) at {viewer.url}")
        viewer.play(log, args.speed)
        written = _finish_viewer(viewer, log, args)
    for path in written:
        print(f"nnac: wrote {path}")
    return 0


def _logged_robot(meta: dict) -> tuple:
    """(name, tool, axes, locked joints) of the robot a log's metadata names, each checked.

    Raises:
        ConfigurationError: a log that does not say its robot, or says it in the wrong types.
    """
    scenario = meta.get("scenario", {})
    scenario = scenario if isinstance(scenario, dict) else {}
    name = scenario.get("robot") or meta.get("urdf")
    tool, axes, locked = meta.get("tool_frame"), meta.get("axes"), scenario.get("locked_joints")
    if not name:
        raise ConfigurationError("--robot", "the log does not say its robot; name it with --robot")
    texts = {"robot": name, "tool_frame": tool, "axes": axes}
    for key, value in texts.items():
        if value is not None and not isinstance(value, str):
            raise ConfigurationError(
                "--robot", f"the log's {key} is {value!r}, not a name: name the robot with --robot"
            )
    if locked is not None and not (
        isinstance(locked, dict)
        and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in locked.values())
    ):
        raise ConfigurationError(
            "--robot", f"the log's locked joints {locked!r} are not joint = value"
        )
    return name, tool, axes, locked


def command_compare(args: argparse.Namespace) -> int:
    """``nnac compare``: the neural controller and four baselines on one scenario."""
    from nnac.app.compare import compare, learned_model_figure

    obstacles_from_texts(args.obstacle)  # a bad --obstacle refused before the file is read
    if args.scenario:
        scenario = load_scenario(args.scenario)
    elif args.robot:
        scenario = scenario_for(args.robot)
    else:
        scenario = default_scenario()
    if args.duration is not None:
        scenario = apply_overrides(scenario, {"simulation": {"duration": args.duration}})
    if args.task is not None:
        scenario = apply_overrides(scenario, {"robot": {"task": args.task}})
    scenario = with_obstacles(scenario, args.obstacle)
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


def command_sweep(args: argparse.Namespace) -> int:
    """``nnac sweep``: every case of a SPEC; 0 if all complete, 3 if any did not, 128 + N on a
    signal (the finished cases kept)."""
    from nnac.sweep.run import run_sweep
    from nnac.sweep.scheduler import scheduler_address
    from nnac.sweep.spec import load_spec

    if args.scheduler is not None:
        scheduler_address(args.scheduler)  # refused before the SPEC is read or anything starts
    spec = load_spec(args.spec)  # every key, type and list checked before any case runs
    folder = args.out or Path("results") / f"sweep-{time.strftime('%Y%m%d-%H%M%S')}"
    result = run_sweep(spec, folder, workers=args.workers, scheduler=args.scheduler,
                       keep_logs=args.keep_logs, progress=not args.quiet)  # fmt: skip
    counts = ", ".join(f"{n} {status}" for status, n in sorted(result.statuses.items()))
    print(f"nnac: {len(result.rows)} of {len(spec.cases)} cases finished ({counts}); "
          f"{result.ran} run now, {result.skipped} done before")  # fmt: skip
    print(f"nnac: results in {folder}/ (results.csv, summary.md, figure.png)")
    if result.interrupted:
        print(f"nnac: interrupted ({signal_name()}); a rerun into {folder} goes on from here",
              file=sys.stderr)  # fmt: skip
        return exit_status()
    return 0 if result.statuses.get("complete", 0) == len(spec.cases) else DEGRADED_EXIT


def command_info(args: argparse.Namespace) -> int:
    """``nnac info``: the joints, the start posture and its figures, the default path's margins.

    With ``--list``: one line per named arm instead (:mod:`nnac.app.arm_list`).

    Raises:
        ConfigurationError: ``--list`` with a robot name or a robot option.
    """
    if args.list:
        options = (("--tool", args.tool), ("--axes", args.axes), ("--task", args.task),
                   ("--lock", args.lock))  # fmt: skip
        given = [f"the robot {args.robot!r}"] if args.robot else []
        given += [option for option, value in options if value]
        if given:
            raise ConfigurationError(
                "--list",
                f"lists every arm: give it without {' and '.join(given)} "
                "(nnac info NAME describes one arm)",
            )
        print("\n".join(arm_list.arm_lines(arm_list.arm_rows())))
        return 0
    robot_name = args.robot or "planar3r"
    robot_table = {"name": robot_name}
    if args.tool:
        robot_table["tool"] = args.tool
    if args.axes:
        robot_table["axes"] = args.axes
    if args.task:
        robot_table["task"] = args.task
    if args.lock:
        robot_table["lock"] = dict(args.lock)
    scenario = apply_overrides(scenario_for(robot_name), {"robot": robot_table})
    prepared = scenario.prepare()
    robot, start, path = prepared.robot, prepared.start, prepared.path
    print(f"{robot.name}: {robot.urdf_path}")
    turn = {"none": "", "full": ", orientation (3 rows)", "axis": ", approach axis (2 rows)"}
    rows = f"position {robot.axes!r}{turn[robot.orientation]}"
    print(f"  tool frame {robot.tool_frame!r}, task rows: {rows} (m = {robot.m}), n = {robot.n}")
    if robot.auto_locked:
        print(f"  locked off the chain: {robot.auto_locked}")
    user_locked = {k: v for k, v in robot.locked_joints.items() if k not in robot.auto_locked}
    if user_locked:
        print(f"  locked: {user_locked}")
    gravity = robot.gravity(prepared.q0)
    print(f"  {'joint':<24}{'lower':>9}{'upper':>9}{'effort':>9}{'damping':>9}{'q0':>9}"
          f"{'gravity':>9}{'share':>7}")  # fmt: skip
    for k, name in enumerate(robot.joint_names):
        print(f"  {name:<24}{robot.lower_limits[k]:9.3f}{robot.upper_limits[k]:9.3f}"
              f"{robot.effort_limits[k]:9.1f}{robot.damping[k]:9.3f}{prepared.q0[k]:9.3f}"
              f"{gravity[k]:9.3f}{100 * start.gravity_share[k]:6.0f}%")  # fmt: skip
    source = (
        "given" if scenario.q0 is not None
        else "catalog" if robot.start_given
        else "chosen for the path" if scenario.path_start(robot) is not None
        else "chosen"
    )  # fmt: skip
    print(f"  start posture ({source}): σ_min(J) = {start.sigma_min:.4g} m/rad (reach "
          f"{start.reach:.3g} m), tool at {np.round(robot.tool_position(prepared.q0), 4).tolist()} m")  # fmt: skip
    print(
        f"  default path: {prepared.trajectory.to_dict()['kind']}, σ_min(J) along it ≥ "
        f"{path.sigma_min:.4g} m/rad, reach margin {path.reach_margin:.3g} m, largest gravity "
        f"load {100 * path.gravity_share:.0f} % (joint {path.gravity_joint!r})"
    )
    print(f"  redundancy n − m = {robot.n - robot.m}")
    return 0
