"""Outputs asked for that cannot be made (issue #30, part 5): an --export-html page, the figures, the
log where --out says, a replayed page, a sweep's --keep-logs and figure.png. Each run is still made
and its log saved; the exit status is 4 (``OUTPUT_EXIT``), in one line naming what is missing and
why, with the run's own status; nothing is left half-written (no page, no temporary file).

And a few cases through a real ``nnac`` process, for what only a process shows: its arguments as
the system gives them (bytes that are not UTF-8), its exit status, its stderr.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from hostile import alarm  # noqa: F401 (alarm: autouse, ALARM_SECONDS a case)

from nnac.app.cli import main
from nnac.app.commands import OUTPUT_EXIT
from nnac.sim.log import SimulationLog

SHORT = ["--duration", "0.2", "--quiet"]
ROBOTS = Path(__file__).resolve().parent.parent / "robots"
NNAC = [sys.executable, "-m", "nnac.app.cli"]


#: What a case may take before the alarm fails it [s] (hostile.alarm).
ALARM_SECONDS = 120


def missing(capsys, arguments: list[str]) -> str:
    """Run ``nnac ARGUMENTS``: status 4, one stderr line saying what is missing, no traceback."""
    code = main(arguments)
    err = capsys.readouterr().err
    assert code == OUTPUT_EXIT, err
    assert err.count("\n") == 1 and err.startswith("nnac: error: "), err
    assert "Traceback" not in err and len(err) < 1000 and " not written: " in err, err
    return err


def _complete_log(folder: Path) -> None:
    """The run's log is in ``folder``, whole, and says the run completed."""
    assert SimulationLog.load(folder / "log").status == "complete"
    assert json.loads((folder / "log.json").read_text())["status"] == "complete"


def _no_temporary_files(*folders: Path) -> None:
    for folder in folders:
        assert not [p.name for p in folder.iterdir() if p.name.startswith(".")], folder


def _refused_mesh_arm(folder: Path) -> Path:
    """planar3r with a visual mesh that points outside its folder: nnac runs it, the viewer
    refuses to load it."""
    text = (ROBOTS / "planar3r.urdf").read_text()
    mesh = '<visual><geometry><mesh filename="../../outside.stl"/></geometry></visual>'
    text = text.replace('<link name="link1">', f'<link name="link1">{mesh}', 1)
    (folder / "arm").mkdir()
    (folder / "arm" / "arm.urdf").write_text(text)
    return folder / "arm" / "arm.urdf"


def test_an_export_of_an_arm_whose_mesh_nnac_refuses(capsys, tmp_path):
    urdf, page, out = _refused_mesh_arm(tmp_path), tmp_path / "x.html", tmp_path / "out"
    err = missing(capsys, ["run", "--urdf", str(urdf), "--tool", "tool", "--axes", "xz", "--q0",
                           "0.3,0.9,0.9", "--export-html", str(page), "--out", str(out),
                           "--no-figures", *SHORT])  # fmt: skip
    assert f"--export-html {page} not written: cannot load" in err and "points outside" in err
    assert f"(the run itself is complete, its log saved in {out}/)" in err
    _complete_log(out)
    assert not page.exists()
    _no_temporary_files(tmp_path)


@pytest.mark.parametrize("blocker", ["a folder in the way", "a file for its folder"])
def test_an_export_that_cannot_be_written(blocker, capsys, tmp_path):
    if blocker == "a folder in the way":
        page = tmp_path / "x.html"
        page.mkdir()
        reason = "Is a directory"
    else:
        (tmp_path / "file").write_text("not a folder")
        page = tmp_path / "file" / "x.html"
        reason = f"{tmp_path / 'file'} is a file, not a folder"
    out = tmp_path / "out"
    err = missing(capsys, ["run", "--export-html", str(page), "--out", str(out), "--no-figures",
                           *SHORT])  # fmt: skip
    assert f"--export-html {page} not written: {reason}" in err, err
    _complete_log(out)
    assert not page.is_file()
    _no_temporary_files(tmp_path, out)


def test_a_figure_with_a_folder_in_its_place(capsys, tmp_path):
    out = tmp_path / "out"
    (out / "tool_path.png").mkdir(parents=True)
    err = missing(capsys, ["run", "--out", str(out), *SHORT])
    assert f"figure {out}/tool_path.png not written: Is a directory" in err, err
    _complete_log(out)
    assert (out / "configurations.png").is_file() and (out / "tracking_error.png").is_file()
    _no_temporary_files(out)


def test_figures_that_matplotlib_cannot_draw(capsys, tmp_path, monkeypatch):
    from matplotlib.figure import Figure

    def broken(self, *args, **kwargs):
        raise RuntimeError("the renderer is gone\nfor good")

    monkeypatch.setattr(Figure, "savefig", broken)
    out = tmp_path / "out"
    err = missing(capsys, ["run", "--out", str(out), *SHORT])
    assert "figure" in err and "RuntimeError: the renderer is gone for good" in err, err
    _complete_log(out)
    assert sorted(p.name for p in out.iterdir()) == ["log.json", "log.npz"]


def test_both_strategies_with_figures_that_cannot_be_drawn(capsys, tmp_path, monkeypatch):
    from nnac.output import plots

    def broken(*args, **kwargs):
        raise MemoryError("no room for the figure")

    monkeypatch.setattr(plots, "plot_omega_comparison", broken)
    out = tmp_path / "out"
    err = missing(capsys, ["run", "--strategy", "both", "--robot", "planar3r", "--out", str(out),
                           *SHORT])  # fmt: skip
    assert f"figure {out}/omega_comparison.png not written: MemoryError" in err, err
    assert "(the run itself is complete, its log saved in " in err, err
    _complete_log(out / "cartesian")
    _complete_log(out / "augmented")


def test_a_replayed_export_that_cannot_be_written(capsys, tmp_path):
    assert main(["run", "--out", str(tmp_path / "run"), "--no-figures", *SHORT]) == 0
    capsys.readouterr()
    before = (tmp_path / "run" / "log.npz").read_bytes()
    page = tmp_path / "x.html"
    page.mkdir()
    replay = ["replay", str(tmp_path / "run" / "log.npz"), "--speed", "inf", "--export-html",
              str(page)]  # fmt: skip
    err = missing(capsys, replay)
    assert f"--export-html {page} not written: Is a directory" in err, err
    assert (tmp_path / "run" / "log.npz").read_bytes() == before
    _no_temporary_files(tmp_path)


SPEC = '[simulation]\nduration = 0.2\n\n[sweep]\n"controller.seed" = [0, 1]\n'


def test_a_sweep_figure_that_cannot_be_drawn(capsys, tmp_path, monkeypatch):
    """A finished sweep rerun: no case to run (no cluster starts), its figure redrawn, and
    refused by matplotlib."""
    from nnac.sweep import run
    from nnac.sweep.report import write_rows
    from nnac.sweep.spec import load_spec

    (tmp_path / "spec.toml").write_text(SPEC)
    spec, out = load_spec(tmp_path / "spec.toml"), tmp_path / "out"
    out.mkdir()
    rows = [{"case": c.index, "case_key": c.key, **c.values, "status": "complete",
             "rms_error_last_5s_m": 0.004, "wall_time_s": 1.0} for c in spec.cases]  # fmt: skip
    write_rows(out / "results.csv", spec.keys, rows)

    def broken(path, keys, rows, window):
        raise ValueError("cannot draw")

    monkeypatch.setattr(run, "write_figure", broken)
    err = missing(capsys, ["sweep", str(tmp_path / "spec.toml"), "--out", str(out), "--quiet"])
    assert f"figure {out}/figure.png not written: ValueError: cannot draw" in err, err
    assert (out / "summary.md").is_file() and not (out / "figure.png").exists()


def test_sweep_logs_that_cannot_be_kept(tmp_path):
    """--keep-logs where cases/ is a file: every case runs and keeps its status in results.csv,
    the exit status is 4, and no worker process outlives the sweep (nnac closes its cluster)."""
    (tmp_path / "spec.toml").write_text(SPEC)
    out = tmp_path / "out"
    out.mkdir()
    (out / "cases").write_text("a file where the case logs would go")
    done = subprocess.run([*NNAC, "sweep", str(tmp_path / "spec.toml"), "--out", str(out),
                           "--workers", "1", "--keep-logs", "--quiet"], capture_output=True,
                          text=True, timeout=110, env={**os.environ, "MPLBACKEND": "agg"})  # fmt: skip
    assert done.returncode == OUTPUT_EXIT, done.stderr
    lines = [line for line in done.stderr.splitlines() if line.startswith("nnac:")]
    assert lines == [line for line in done.stderr.splitlines() if line.strip()], done.stderr
    assert len(lines) == 1 and "Traceback" not in done.stderr, done.stderr
    assert f"--keep-logs: 2 case log(s) not written into {out}/cases (case " in lines[0]
    table = (out / "results.csv").read_text()
    assert table.count(",complete,") == 2 and "log not kept" in table
    assert "2 of 2 cases finished (2 complete)" in done.stdout


# ------------------------------------------------ through a real process: its argv, its status

PROCESS = {
    "an escape in --out": (["run", "--out", "out\x1b[2J"], "--out: holds a control character "
                           "('\\x1b') at position 3"),
    "a byte that is not UTF-8": ([b"run", b"--out", b"out\xff"], "--out: holds a byte that is not "
                                 "UTF-8 ('\\udcff') at position 3"),
    "a 100,000-character --tool": (["run", "--tool", "t" * 100_000], "… (100000 characters)"),
    "a 100,000-character --scenario": (["run", "--scenario", "s" * 100_000],
                                       "--scenario: is 100000 characters long"),
    "a newline in a SPEC's name": (["sweep", "spec\n.toml"], "SPEC: holds a control character"),
}  # fmt: skip


@pytest.mark.parametrize("case", list(PROCESS))
def test_a_real_nnac_process_refuses_in_one_line(case, tmp_path):
    arguments, words = PROCESS[case]
    command = [os.fsencode(part) for part in NNAC] + arguments if isinstance(arguments[0], bytes) \
        else [*NNAC, *arguments]  # fmt: skip
    done = subprocess.run(command, capture_output=True, cwd=tmp_path, timeout=60,
                          env={**os.environ, "MPLBACKEND": "agg"})  # fmt: skip
    err = done.stderr.decode("utf-8", "backslashreplace")
    assert done.returncode == 2, err
    assert err.count("\n") == 1 and err.startswith("nnac: error: ") and len(err) < 600, err
    assert words in err and "\x1b" not in err, err
    assert not any(tmp_path.iterdir())  # no results folder
