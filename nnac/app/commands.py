"""The ``nnac`` subcommands: run, replay, compare, info (the options are in :mod:`nnac.app.cli`)."""

from __future__ import annotations

import argparse
import contextlib
import signal
import sys
import time
from pathlib import Path

from nnac import _stages as stages
from nnac.app.arguments import plant_table, scenario_from_args, with_obstacles
from nnac.app.run_summary import json_document, printed_summary, summary_table
from nnac.app.stop_signals import exit_status, received, signal_name
from nnac.checks import one_line
from nnac.exceptions import (
    ConfigurationError,
    SimulationDivergedError,
    ViewerError,
    ViewerStoppedError,
)
from nnac.model.obstacles import obstacles_from_texts
from nnac.output.results import Outputs, ResultsFolder, add_figure, write_results
from nnac.setup.overrides import apply_overrides
from nnac.setup.presets import scenario_for
from nnac.setup.row_wording import task_rows
from nnac.setup.scenario import Scenario, default_scenario
from nnac.setup.scenario_file import load_scenario
from nnac.sim.log import SimulationLog, window_words
from nnac.viewer.logged_robot import logged_robot
from nnac.viewer.page import export_page

#: The exit status of a run that ended but was not healthy (:mod:`nnac.sim.verdict`).
DEGRADED_EXIT = 3
#: The exit status of a command that did its work but could not write an output asked for (an
#: --export-html page, a figure, the log where --out says, a sweep's --keep-logs): the log is
#: saved all the same, and one line names what is missing and why. It outranks 3 (a degraded run
#: still says so on stderr and in log.json); an error (2) and a signal (128 + N) outrank it.
OUTPUT_EXIT = 4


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
        print(f"nnac: error: {one_line(str(error))}", file=sys.stderr)
        return error.log, 2


def _open_viewer(robot, args, outputs: Outputs):
    """A live viewer, or None: with --viewer-errors continue a viewer that cannot start is skipped
    (the run goes on; an --export-html it would have written is in ``outputs.missing``)."""
    from nnac.viewer.meshcat_viewer import Viewer, ViewerError

    try:
        viewer = Viewer(robot, port=args.port, host=args.host)
    except ViewerError as error:
        if getattr(args, "viewer_errors", "stop") == "stop":
            raise
        if args.viewer:
            print(f"nnac: warning: {one_line(str(error))}; running without the viewer",
                  file=sys.stderr)  # fmt: skip
        if args.export_html:
            outputs.miss("--export-html", args.export_html, error)
        return None
    print(f"nnac: viewer at {viewer.url}")
    return viewer


def _export_page(robot, log, args, outputs: Outputs, missing=(OSError,)) -> None:
    """Write the --export-html page with no server (into ``outputs``: the page, or why not, for
    the errors ``missing`` names; others, such as a replayed log that is not the robot's, raise)."""
    try:
        outputs.written.append(export_page(robot, log, args.export_html))
    except missing as error:  # a folder in the way, a full disk
        outputs.miss("--export-html", args.export_html, error)


def _finish_viewer(viewer, log, args, outputs: Outputs) -> None:
    """Export the run if asked (into ``outputs``: the page, or why not) and keep the server up if
    asked (the caller closes it)."""
    from nnac.viewer.meshcat_viewer import ViewerError

    if args.export_html:
        try:
            outputs.written.append(viewer.export_html(log, args.export_html))
        except (ViewerError, OSError) as error:  # the server gone; a folder in the way, a full disk
            outputs.miss("--export-html", args.export_html, error)
    if args.keep_open:
        print(f"nnac: viewer still at {viewer.url}; Ctrl-C to close")
        try:
            while True:
                time.sleep(1.0)
        except KeyboardInterrupt:
            if received() not in (None, signal.SIGINT):
                raise  # SIGTERM or SIGHUP: nnac was stopped, not the viewer closed


def _report(log: SimulationLog, folder: Path, args: argparse.Namespace, label: str = "") -> None:
    """Say how the run ended (an interruption; on stderr a degraded run's reasons and why a run came
    near an obstacle) and, unless --json gathers the summaries for the end, print its table."""
    if log.status == "interrupted":
        print(f"nnac: interrupted ({signal_name()}) at t = {log.t[-1]:.3f} s; the log keeps what "
              "was simulated")  # fmt: skip
    for reason in log.metadata.get("verdict", []):
        print(f"nnac: degraded run: {reason}", file=sys.stderr)
    note = (log.metadata.get("closest_approach") or {}).get("note")
    if note:
        print(f"nnac: clearance: {note}", file=sys.stderr)
    if not args.json:
        title = f"strategy {1 if label == 'cartesian' else 2} ({label})" if label else "run"
        print(summary_table(log, folder, title))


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
    outputs = Outputs()
    viewer = None
    if args.viewer:  # a page (--export-html) needs no server
        viewer = _open_viewer(prepared.robot, args, outputs)
    try:
        observer = None
        if viewer is not None:
            viewer.show_obstacles(prepared.scenario.obstacles)
        if viewer is not None and args.viewer:
            observer = viewer.observer(args.speed, errors=args.viewer_errors)
            viewer.show_desired_path(prepared.trajectory, prepared.q0, prepared.scenario.duration)
        log, code = _simulate(prepared, args.quiet, observer)
        missing, outputs.missing = outputs.missing, []  # the log's and the figures' first
        outputs.add(write_results(log, prepared.robot, folder, figures))
        outputs.missing += missing
        if viewer is not None:
            _finish_viewer(viewer, log, args, outputs)
        elif args.export_html:
            _export_page(prepared.robot, log, args, outputs, missing=(ViewerError, OSError))
    finally:
        if viewer is not None:
            viewer.close()
    _report(log, folder, args)
    return log, code, outputs


def command_run(args: argparse.Namespace) -> int:
    """``nnac run``: prepare every requested strategy, then simulate, save and report each."""
    if not (args.speed > 0):
        raise ConfigurationError(
            "--speed", f"must be > 0 (inf: as fast as it goes), got {args.speed}"
        )
    if args.strategy == "both" and (args.viewer or args.export_html):
        raise ConfigurationError("--viewer", "shows one run: use --strategy cartesian or augmented")
    if not args.json:
        return _prepare_and_run(args)
    stdout, summaries = sys.stdout, {}
    with contextlib.redirect_stdout(sys.stderr):  # stdout holds the JSON alone
        code = _prepare_and_run(args, summaries)
    if summaries:
        print(json_document(summaries), file=stdout)
    return code


def _prepare_and_run(args: argparse.Namespace, summaries: dict | None = None) -> int:
    """Prepare, then run every strategy; each run's --json summary into ``summaries``."""
    with stages.announcing(enabled=not args.quiet):  # a long preparation says what it does
        scenario = scenario_from_args(args)
        kinds = _strategies(args, scenario)
        prepared = _prepare_all(scenario, kinds)
    with ResultsFolder(_results_folder(args, scenario)) as folder:  # one run at a time in it
        code, logs = _run_all(prepared, args, folder)
    if summaries is not None:
        for key, log in logs.items():
            summaries[key] = printed_summary(log, folder if key == "run" else folder / key)
    return code


def _run_all(prepared: dict, args: argparse.Namespace, folder: Path) -> tuple[int, dict]:
    """Simulate, save and report every prepared strategy; returns the exit status and the logs
    (by strategy; ``"run"`` for one strategy)."""
    from nnac.output import plots

    first = next(iter(prepared.values()))
    robot, scenario = first.robot, first.scenario
    print(f"nnac: {robot.name} ({robot.n} joints, task rows: {task_rows(robot)} of "
          f"{robot.tool_frame!r}), {scenario.duration:g} s at dt = {scenario.period * 1e3:g} ms")  # fmt: skip
    noted: set[str] = set()
    for kind, run in prepared.items():
        for note in run.notes:
            if note not in noted:
                label = f"{kind}: " if len(prepared) > 1 and note.startswith("gains") else ""
                print(f"nnac: {label}{note}")
                noted.add(note)
    figures = not args.no_figures
    logs: dict[str, SimulationLog] = {}
    outputs = Outputs()
    code = 0
    if args.strategy != "both":
        logs["run"], code, outputs = _run_one(first, args, folder, figures)
    else:
        for kind, run in prepared.items():
            logs[kind], status = _simulate(run, args.quiet)
            code = max(code, status)
            outputs.add(write_results(logs[kind], robot, folder / kind, figures))
            _report(logs[kind], folder / kind, args, kind)
            if logs[kind].status == "interrupted":
                break
        if (
            figures
            and "augmented" in logs
            and "cartesian" in logs
            and logs["augmented"].h is not None
        ):
            add_figure(outputs, folder / "omega_comparison.png", lambda path:
                       plots.plot_omega_comparison(logs["augmented"], logs["cartesian"], path))  # fmt: skip
    names = ", ".join(_shown_path(p, folder) for p in outputs.written)
    print(f"nnac: results in {folder}/ ({names})")
    _say_missing(outputs, logs.values())
    return _exit_status(logs.values(), code, bool(outputs.missing)), logs


def _say_missing(outputs: Outputs, logs) -> None:
    """One line naming every output asked for and not written, and what the run itself is."""
    if not outputs.missing:
        return
    statuses = " and ".join(sorted({log.status for log in logs}))
    where = ", ".join(sorted({f"{p.parent}/" for p in outputs.written if p.name == "log.npz"}))
    saved = f", its log saved in {where}" if where else ""
    print("nnac: error: " + one_line("; ".join(outputs.missing) + f" (the run itself is "
          f"{statuses}{saved})"), file=sys.stderr)  # fmt: skip


def _shown_path(path: Path, folder: Path) -> str:
    """``path`` relative to the results folder where it is inside it, else as given."""
    try:
        return str(Path(path).resolve().relative_to(folder.resolve()))
    except ValueError:
        return str(path)


def _exit_status(logs, code: int, missing: bool = False) -> int:
    """Interrupted: 128 + the signal; an error (2) next; an output asked for and not written (4);
    a degraded run: 3; else 0."""
    statuses = {log.status for log in logs}
    if "interrupted" in statuses:
        return exit_status()
    if code:
        return code
    if missing:
        return OUTPUT_EXIT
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
    robot = Robot.load(args.robot) if args.robot else Robot.load(*logged_robot(meta))
    outputs = Outputs()
    if args.export_html and not args.keep_open:  # the page alone: no server, no real-time replay
        _export_page(robot, log, args, outputs)
    else:
        with Viewer(robot, port=args.port, host=args.host) as viewer:
            print(f"nnac: replaying {args.log} ({log.t[-1]:.2f} s) at {viewer.url}")
            viewer.play(log, args.speed)
            _finish_viewer(viewer, log, args, outputs)
    for path in outputs.written:
        print(f"nnac: wrote {path}")
    if outputs.missing:
        print(f"nnac: error: {one_line('; '.join(outputs.missing))}", file=sys.stderr)
        return OUTPUT_EXIT
    return 0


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
    if plant_table(args):
        scenario = apply_overrides(scenario, {"plant": plant_table(args)})
    scenario = with_obstacles(scenario, args.obstacle)
    folder = args.out or Path("results") / f"compare-{time.strftime('%Y%m%d-%H%M%S')}"
    compare(scenario, folder, disturbance=args.disturbance)
    print((folder / "table.md").read_text(), end="")
    if args.learned_model:
        summary = learned_model_figure(scenario, folder / "learned_model.png")
        print(f"learned model, relative errors over the {window_words(scenario.duration)}: " + ", ".join(
            f"{k} {v:.3g}" for k, v in summary.items()))  # fmt: skip
    print(f"nnac: results in {folder}/ (table.md, table.csv, figure.png"
          + (", learned_model.png)" if args.learned_model else ")"))  # fmt: skip
    return 0


def command_sweep(args: argparse.Namespace) -> int:
    """``nnac sweep``: every case of a SPEC; 0 if all complete, 3 if any did not, 4 if an output
    could not be written (a --keep-logs log, figure.png), 128 + N on a signal (the finished cases
    kept)."""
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
    if result.missing:
        print(f"nnac: error: {one_line('; '.join(result.missing))} (the cases' rows are in "
              "results.csv all the same)", file=sys.stderr)  # fmt: skip
    if result.interrupted:
        print(f"nnac: interrupted ({signal_name()}); a rerun into {folder} goes on from here",
              file=sys.stderr)  # fmt: skip
        return exit_status()
    if result.missing:
        return OUTPUT_EXIT
    return 0 if result.statuses.get("complete", 0) == len(spec.cases) else DEGRADED_EXIT
