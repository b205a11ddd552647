"""The ``nnac`` command line: its options, and the scenario they describe.

nnac run                      the default scenario (the paper's section 4) → results/<name>/
nnac run --urdf F --tool T    any serial arm, with a start posture, path and gains chosen from F
nnac run --scenario FILE.toml every option of a run in one file (see nnac.setup.scenario)
nnac run --viewer             the same, live in Meshcat (--speed, --export-html run.html)
nnac replay results/…/log.npz show a saved run again, or export it (--export-html)
nnac compare                  the neural controller against four baselines (--disturbance)
nnac info [ROBOT]             what nnac knows of a robot: joints, limits, start posture, loads
"""

from __future__ import annotations

import argparse
import os
import re
import sys
import warnings
from pathlib import Path

from nnac.app import commands, plain_text
from nnac.app.info import command_info
from nnac.app.stop_signals import exit_status, signal_name, stopping_on_signals
from nnac.checks import SHOWN_CHARS, checked_path, one_line, shown
from nnac.exceptions import NnacError, NnacWarning
from nnac.model.obstacles import TEXT_FORMS
from nnac.setup.criterion_choice import CRITERIA
from nnac.setup.criterion_loading import is_user_name, resolved_spec
from nnac.setup.scenario import GAIN_MODES, TASKS

#: Options whose value is a list of numbers: "-0.5,-1.0" there is a value, not an option.
NUMBER_LISTS = ("--q0", "--goal", "--weights")
_NUMBERS = re.compile(r"^[-+]?(\d|\.\d)")
#: Each subcommand's arguments that name a file or a folder, as its messages name them (a robot
#: may be a URDF path): each is checked (:func:`nnac.checks.checked_path`) before anything starts.
PATHS = {
    "run": {"scenario": "--scenario", "robot": "--robot", "urdf": "--urdf", "out": "--out",
            "export_html": "--export-html"},
    "replay": {"log": "LOG", "robot": "--robot", "export_html": "--export-html"},
    "compare": {"robot": "--robot", "scenario": "--scenario", "out": "--out"},
    "sweep": {"spec": "SPEC", "out": "--out"},
    "info": {"robot": "ROBOT"},
}  # fmt: skip


class _Parser(argparse.ArgumentParser):
    """argparse, but a refused option is one line like nnac's other errors (no usage block), cut
    where the value it echoes is long (argparse repeats it whole: ``invalid float value: 'aaa…'``)."""

    def error(self, message: str):
        text = one_line(message, 2 * SHOWN_CHARS)
        sys.stderr.write(f"nnac: error: {text} (see {self.prog} --help)\n")
        raise SystemExit(2)


def _numbers(text: str) -> list[float]:
    try:
        return [float(v) for v in text.replace(",", " ").split()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected numbers, got {shown(text)}") from None


def _lock(text: str) -> tuple[str, float]:
    name, _, value = text.partition("=")
    try:
        return name, float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected NAME=VALUE, got {shown(text)}") from None


def _criterion(text: str) -> str:
    """A built-in criterion's name, or ``module:Class`` / ``file.py:Class`` (a relative file made
    absolute against the working directory), or a sum of them joined by ``+``."""
    parts = text.split("+")
    if all(part in CRITERIA or is_user_name(part) for part in parts):
        try:
            return resolved_spec(text, Path.cwd())
        except NnacError as error:  # a file path no file can have: named as --criterion
            raise argparse.ArgumentTypeError(str(error).partition(": ")[2]) from None
    bad = next(part for part in parts if not (part in CRITERIA or is_user_name(part)))
    raise argparse.ArgumentTypeError(
        f"unknown criterion {shown(bad)}; valid: {', '.join(CRITERIA)}, or your own class as "
        "module:Class or path/to/file.py:Class, or a sum of them such as rest_posture+clearance"
    )


def joined_number_lists(argv: list[str]) -> list[str]:
    """``--q0 -0.5,-1.0`` as ``--q0=-0.5,-1.0``: argparse takes a leading '-' for an option."""
    out: list[str] = []
    index = 0
    while index < len(argv):
        word = argv[index]
        if word in NUMBER_LISTS and index + 1 < len(argv) and _NUMBERS.match(argv[index + 1]):
            out.append(f"{word}={argv[index + 1]}")
            index += 2
            continue
        out.append(word)
        index += 1
    return out


def _run_parser(commands) -> None:
    run = commands.add_parser("run", help="simulate a scenario and write its log and figures")
    run.add_argument(
        "--scenario", type=Path, help="a TOML scenario file (options below override it)"
    )
    where = run.add_argument_group("robot")
    where.add_argument("--robot", help="a name from `nnac info --list`, or a URDF path")
    where.add_argument("--urdf", type=Path, help="a URDF file (instead of --robot)")
    where.add_argument("--tool", help="tool frame name")
    where.add_argument("--axes", help="task axes, e.g. xz or xyz")
    where.add_argument("--task", choices=list(TASKS),
                       help="position (default): the tool's position along the axes; pose: its "
                       "position and orientation, 6 rows (needs 6 joints); pose5: its position "
                       "and approach axis, 5 rows, the turn about the axis free")  # fmt: skip
    where.add_argument("--lock", type=_lock, action="append", metavar="JOINT=VALUE",
                       help="lock a joint at a value [rad or m]; repeatable (joints off the "
                       "base→tool chain are locked at their neutral value anyway)")  # fmt: skip
    where.add_argument(
        "--q0", type=_numbers, help="initial joint positions [rad] (default: chosen)"
    )
    path = run.add_argument_group("trajectory")
    path.add_argument("--trajectory", choices=["circle", "line"])
    path.add_argument("--radius", type=float, help="circle radius [m] (default: from the reach)")
    path.add_argument("--circle-period", type=float, help="time for one turn [s]")
    path.add_argument("--goal", type=_numbers, help="line goal [m]")
    path.add_argument("--line-duration", type=float, help="line travel time [s]")
    path.add_argument("--orientation-goal", type=_numbers, metavar="RX,RY,RZ",
                      help="pose task: turn the tool to this rotation vector (world axes) [rad] "
                      "along a minimum-jerk slerp (default: hold the start orientation)")  # fmt: skip
    path.add_argument("--orientation-duration", type=float,
                      help="time of that turn [s] (default 2)")  # fmt: skip
    strategy = run.add_argument_group("strategy")
    strategy.add_argument("--strategy", choices=["auto", "cartesian", "augmented", "both"],
                          help="auto (default): 2 where the arm is redundant for its task, else 1 "
                          "(the paper's planar3r scenario: 1); cartesian: 1, τ = Jᵀu; augmented: "
                          "2, h = Nᵀ∇Ω driven to zero; both: run the two and compare (the "
                          "paper's figs. 3–6)")  # fmt: skip
    strategy.add_argument("--criterion", type=_criterion, metavar="CRITERION",
                          help=f"Ω for strategy 2: {', '.join(CRITERIA)}, or your own "
                          "RedundancyCriterion as module:Class or path/to/file.py:Class (the "
                          "file is executed as Python)")  # fmt: skip
    strategy.add_argument("--weights", type=_numbers,
                          help="rest_posture weights, one or one per joint")  # fmt: skip
    strategy.add_argument("--limit-guard", type=float, metavar="SHARE",
                          help="Ω rises in this share of each joint's range at its limits "
                          "(0: off; default 0.1 with auto gains, off with the paper's)")  # fmt: skip
    strategy.add_argument("--h-kv", type=float, help="K_v of the h rows (paper: 10)")
    strategy.add_argument("--h-lam", type=float, help="Λ of the h rows (paper: 5)")
    _obstacle_option(run.add_argument_group("obstacles"))
    sim = run.add_argument_group("simulation")
    sim.add_argument("--duration", type=float, help="simulated time [s] (default 20)")
    sim.add_argument("--period", type=float, help="control period [s] (default 0.001)")
    sim.add_argument("--integrator", choices=["auto", "rk4", "euler", "implicit", "implicitfast"],
                     help="auto: rk4 (implicit where the URDF friction is stiff); on MuJoCo "
                     "implicitfast (also implicit, euler, rk4)")  # fmt: skip
    sim.add_argument("--substeps", type=int)
    sim.add_argument("--no-joint-stops", action="store_true",
                     help="let the plant's joints pass the URDF's position limits")  # fmt: skip
    sim.add_argument("--max-log-gb", type=float,
                     help="the most memory the run's log may take [GiB] (default 4)")  # fmt: skip
    _plant_options(run.add_argument_group("plant"))
    ctl = run.add_argument_group("controller")
    ctl.add_argument("--gains", choices=list(GAIN_MODES),
                     help="paper: the paper's; auto: derived from the URDF (the default for "
                     "every arm but planar3r); the options below override either")  # fmt: skip
    ctl.add_argument(
        "--kv", type=float, help="K_v [N·s/m; N·m·s/rad on orientation rows] (paper: 20)"
    )
    ctl.add_argument("--lam", type=float, help="Λ [1/s] (paper: 10)")
    ctl.add_argument("--gamma", type=float, help="every adaptation gain Γ (paper: 5)")
    ctl.add_argument("--kappa", type=float, help="e-modification κ (paper: 0.01)")
    ctl.add_argument("--k-theta", type=float, help="robust gain K_θ (paper: 0.1)")
    ctl.add_argument("--theta-max", type=float, help="θ_max (paper: 10)")
    ctl.add_argument("--hidden", type=int, help="hidden neurons per network (paper: 5)")
    ctl.add_argument("--seed", type=int, help="seed of the first layers (default 0)")
    ctl.add_argument("--no-adaptation", action="store_true", help="Γ = 0: networks stay at zero")
    ctl.add_argument("--regressor-sign", choices=["derived", "paper"],
                     help="sign in eq. 11's regressor (default: derived)")  # fmt: skip
    ctl.add_argument("--backend", choices=["compiled", "numpy"])
    ctl.add_argument("--input-bias", choices=["auto", "on", "off"],
                     help="a constant 1 ending each network input (default auto: on with auto "
                          "gains, off with the paper's)")  # fmt: skip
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
    out.add_argument("--quiet", action="store_true",
                     help="no progress bar, no word of what a long preparation is doing")  # fmt: skip
    out.add_argument("--json", action="store_true",
                     help="print the summary as JSON on stdout (with --strategy both an object "
                     "keyed by strategy), the rest on stderr")  # fmt: skip


def _parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="nnac", description="Neural-network adaptive Cartesian control of robot arms."
    )
    commands = parser.add_subparsers(dest="command", required=True)
    _run_parser(commands)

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
    compare.add_argument("--task", choices=list(TASKS), help="position (default), pose or pose5")
    _obstacle_option(compare)
    _plant_options(compare.add_argument_group("plant"))
    compare.add_argument("--disturbance", action="store_true",
                         help="a 1 kg payload on the tool at t = 10 s and noise on the measured q̇")  # fmt: skip
    compare.add_argument("--learned-model", action="store_true",
                         help="also plot what the networks learned against the true model")  # fmt: skip
    compare.add_argument("--out", type=Path, help="results folder (default results/compare-<time>)")

    sweep = commands.add_parser(
        "sweep", help="run a scenario over lists of values (seeds, gains, payloads, arms) on Dask"
    )
    sweep.add_argument("spec", type=Path, help="a scenario file with a [sweep] table")
    sweep.add_argument("--out", type=Path, help="results folder (default results/sweep-<time>); "
                       "a rerun into it skips the cases already done")  # fmt: skip
    where = sweep.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int,
                       help="worker processes of the local cluster (default: one per core)")  # fmt: skip
    where.add_argument("--scheduler", metavar="ADDRESS",
                       help="run on an existing Dask cluster, e.g. tcp://host:8786")  # fmt: skip
    sweep.add_argument("--keep-logs", action="store_true", help="keep each case's log")
    sweep.add_argument("--quiet", action="store_true", help="no count of finished cases")

    info = commands.add_parser("info", help="describe a robot, or list the arms nnac knows by name")
    info.add_argument("robot", nargs="?",
                      help="a name from `nnac info --list`, or a URDF path (default planar3r)")  # fmt: skip
    info.add_argument("--list", action="store_true",
                      help="one line per named arm: joints n, reach, tool frame, axes")  # fmt: skip
    info.add_argument("--tool", help="tool frame")
    info.add_argument("--axes", help="task axes")
    info.add_argument("--task", choices=list(TASKS), help="position (default), pose or pose5")
    info.add_argument("--lock", type=_lock, action="append", metavar="JOINT=VALUE")
    return parser


def _obstacle_option(group) -> None:
    group.add_argument("--obstacle", action="append", metavar="SHAPE:NUMBERS",
                       help=f"a fixed obstacle, world axes [m]: {', '.join(TEXT_FORMS.values())} "
                       "(a box's full edge lengths; a capsule's radius, segment length and axis, z "
                       "by default); repeatable; added after a scenario file's [[obstacles]]; the "
                       "viewer draws them and the clearance criterion keeps clear of them")  # fmt: skip


def _plant_options(group) -> None:
    group.add_argument("--plant", choices=["pinocchio", "mujoco"],
                       help="the engine that simulates the arm (default pinocchio)")  # fmt: skip
    for name, unit in (("armature", "kg·m²"), ("joint-damping", "N·m·s/rad"),
                       ("joint-friction", "N·m")):  # fmt: skip
        group.add_argument(f"--{name}", type=_numbers, metavar="X[,X...]",
                           help=f"MuJoCo plant only: {name.replace('-', ' ')} [{unit}], one for "
                           "all joints or one per joint; the controller keeps the URDF's")  # fmt: skip
    group.add_argument("--mass-scale", type=float,
                       help="MuJoCo plant only: every link's mass and inertia times this")  # fmt: skip
    group.add_argument("--contacts", action="store_true",
                       help="MuJoCo plant only: a ground plane and the collision geometry")  # fmt: skip


def _viewer_options(group) -> None:
    group.add_argument(
        "--port", type=int, help="Meshcat web port, 1–65535 (default: the first free from 7000)"
    )
    group.add_argument("--host", default="127.0.0.1",
                       help="address the viewer listens on (default: this machine only)")  # fmt: skip
    group.add_argument("--speed", type=float, default=1.0,
                       help="simulated seconds per wall second in the viewer; 'inf' never waits")  # fmt: skip
    group.add_argument("--export-html", type=Path, metavar="FILE",
                       help="write the run as a self-contained HTML animation that plays offline")  # fmt: skip
    group.add_argument("--keep-open", action="store_true",
                       help="keep the Meshcat server up after the run, until Ctrl-C")  # fmt: skip


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    text = message.for_command_line() if isinstance(message, NnacWarning) else str(message)
    print(f"nnac: warning: {one_line(text)}", file=sys.stderr)


def os_error_text(error: OSError) -> str:
    """An OSError on one line, its file names cut (Python's own text repeats them whole)."""
    names = [shown(Path(os.fsdecode(name))) for name in (error.filename, error.filename2)
             if isinstance(name, (str, bytes))]  # fmt: skip
    reason = error.strerror or type(error).__name__
    return f"{' → '.join(names)}: {reason}" if names else one_line(str(error) or reason)


def check_paths(args: argparse.Namespace) -> None:
    """Refuse an argument of :data:`PATHS` that no file can be named (a control character, a
    path longer than any), naming the option, before the command starts."""
    for dest, option in PATHS.get(args.command, {}).items():
        value = getattr(args, dest, None)
        if value is not None:
            checked_path(value, option)


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``nnac`` command; returns the exit status."""
    argv = joined_number_lists(sys.argv[1:] if argv is None else list(argv))
    restore_streams = plain_text.install()  # ASCII where the terminal cannot write τ, Ω, ·
    previous, warnings.showwarning = warnings.showwarning, _show_warning  # one line, like errors
    try:
        args = _parser().parse_args(argv)  # an option's own check (--criterion) may raise
        check_paths(args)
        with stopping_on_signals():
            return _dispatch(commands, args)
    except NnacError as error:
        print(f"nnac: error: {one_line(str(error))}", file=sys.stderr)
        return 2
    except OSError as error:  # a results folder or file that cannot be written
        print(f"nnac: error: {os_error_text(error)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"nnac: interrupted ({signal_name()})", file=sys.stderr)
        return exit_status()
    finally:
        warnings.showwarning = previous
        restore_streams()


def _dispatch(commands, args: argparse.Namespace) -> int:
    if args.command == "run":
        return commands.command_run(args)
    if args.command == "replay":
        return commands.command_replay(args)
    if args.command == "compare":
        return commands.command_compare(args)
    if args.command == "sweep":
        return commands.command_sweep(args)
    return command_info(args)


if __name__ == "__main__":
    sys.exit(main())
