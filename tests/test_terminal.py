"""What ``nnac run`` prints (issue #29): a table a person reads, JSON a script parses, progress
that a log file can hold, a word when preparation is long, ASCII where the terminal needs it,
and labels that say what they measure (the RMS window of a short run, a pose task's rows, the
units of an orientation row's gain).

The figures are checked against the saved arrays (x − x_d recomputed from log.npz), not against
what the code printed before.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from nnac import _stages as stages
from nnac.app.cli import main
from nnac.app.plain_text import PlainStream, plain
from nnac.sim.log import SimulationLog
from nnac.sim.simulation import _Progress

ROOT = Path(__file__).resolve().parent.parent
NNAC = [sys.executable, "-m", "nnac.app.cli"]
ENV = {**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "agg"}


def rms_over_all_rows(folder: Path) -> float:
    """‖x − x_d‖'s RMS over every logged row, from the saved arrays [m]."""
    log = SimulationLog.load(folder / "log")
    p = log.position_rows
    error = log.x[:, :p] - log.xd[:, :p]
    return float(np.sqrt(np.mean(np.sum(error**2, axis=1))))


def table_rows(out: str, title: str = "run") -> dict[str, str]:
    """The ``label  value`` rows under ``nnac: <title>:``, and the column the values start at."""
    lines = out.splitlines()
    start = lines.index(f"nnac: {title}:") + 1
    rows, columns = {}, set()
    for line in lines[start:]:
        if not line.startswith("  "):
            break
        found = re.match(r"  (\S.*?)  +(\S.*)$", line)
        rows[found.group(1)] = found.group(2)
        columns.add(found.start(2))
    rows["_columns"] = columns
    return rows


def test_nnac_run_prints_an_aligned_table(tmp_path, capsys):
    out = tmp_path / "run"
    argv = ["run", "--strategy", "augmented", "--duration", "3", "--no-figures", "--quiet",
            "--out", str(out)]  # fmt: skip
    assert main(argv) == 0, capsys.readouterr().err
    printed = capsys.readouterr().out
    rows = table_rows(printed)
    assert len(rows.pop("_columns")) == 1  # every value starts in the same column
    assert rows["status"] == "complete"
    rms, window = re.fullmatch(r"([\d.]+) mm over the (.*)", rows["RMS error"]).groups()
    assert float(rms) == pytest.approx(rms_over_all_rows(out) * 1e3, rel=5e-3)  # 3 digits
    assert window == "whole 3 s run"
    assert rows["clipped steps"].startswith("0 of 3000 ")
    log = SimulationLog.load(out / "log")
    peak = np.max(np.linalg.norm(log.x - log.xd, axis=1))
    assert float(rows["peak error"].removesuffix(" mm")) == pytest.approx(peak * 1e3, rel=5e-3)
    omega = float(re.search(r"Ω mean ([\d.]+)", rows["criterion"]).group(1))
    assert omega == pytest.approx(np.mean(log.omega), rel=5e-4)  # strategy 2's own Ω
    assert rows["results"] == f"{out}/" and "wall time" in rows
    assert '"status"' not in printed and "{" not in printed  # no JSON blob any more


def test_json_prints_one_document_that_parses(tmp_path, capsys):
    out = tmp_path / "both"
    argv = ["run", "--strategy", "both", "--duration", "0.3", "--no-figures", "--quiet", "--json",
            "--out", str(out)]  # fmt: skip
    assert main(argv) == 0, capsys.readouterr().err
    captured = capsys.readouterr()
    document = json.loads(captured.out)  # stdout is the JSON alone
    assert sorted(document) == ["augmented", "cartesian"]
    for kind, summary in document.items():
        saved = json.loads((out / kind / "log.json").read_text())["summary"]
        assert summary.pop("results") == str(out / kind)
        assert summary == saved
    assert "nnac: results in" in captured.err  # the chatter moved to stderr
    assert main(["run", "--duration", "0.2", "--no-figures", "--quiet", "--json",
                 "--out", str(tmp_path / "one")]) == 0  # fmt: skip
    single = json.loads(capsys.readouterr().out)
    assert single["status"] == "complete" and single["results"] == str(tmp_path / "one")


@pytest.fixture(scope="module")
def piped_run(tmp_path_factory) -> bytes:
    """A real nnac process's stderr written to a file (no terminal), as bytes."""
    folder = tmp_path_factory.mktemp("piped")
    with open(folder / "stderr.txt", "wb") as err:
        done = subprocess.run([*NNAC, "run", "--duration", "2", "--no-figures", "--out",
                               str(folder / "run")], stdout=subprocess.DEVNULL, stderr=err,
                              env=ENV, timeout=300, cwd=folder)  # fmt: skip
    assert done.returncode == 0
    return (folder / "stderr.txt").read_bytes()


def test_stderr_piped_to_a_file_has_no_carriage_return(piped_run):
    assert b"\r" not in piped_run and piped_run.endswith(b"\n")


def test_progress_off_a_terminal_is_a_line_at_each_tenth(piped_run):
    lines = piped_run.decode().splitlines()
    shares = [int(m.group(1)) for line in lines if (m := re.match(r"nnac: +(\d+) %, ", line))]
    assert shares == list(range(10, 101, 10))
    simulated = [float(m.group(1)) for line in lines if (m := re.search(r"([\d.]+)/2.00 s", line))]
    np.testing.assert_allclose(simulated, np.linspace(0.2, 2.0, 10))  # each tenth of 2 s


class _Terminal:
    """A stream that says it is a terminal, keeping what is written."""

    def __init__(self):
        self.text = ""

    def isatty(self) -> bool:
        return True

    def write(self, text: str) -> None:
        self.text += text

    def flush(self) -> None:
        pass


def test_progress_on_a_terminal_is_a_bar_rewritten_in_place():
    screen = _Terminal()
    bar = _Progress(2.0, 2000, enabled=True, stream=screen)
    assert bar.terminal and bar.next_step == 20  # every hundredth
    bar.update(1000)
    bar.close()
    assert screen.text.startswith("\r  [" + "#" * 15) and screen.text.endswith("\n")
    assert screen.text.count("\n") == 1


def test_a_long_preparation_says_what_it_is_doing(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(stages, "AFTER", 0.0)  # every preparation is "long": no waiting
    argv = ["run", "--robot", "ur5", "--gains", "auto", "--duration", "0.1", "--no-figures",
            "--out", str(tmp_path / "run")]  # fmt: skip
    assert main(argv) == 0
    err = capsys.readouterr().err
    said = re.findall(r"^nnac: preparing: (.+) \([\d.]+ s so far\)$", err, flags=re.M)
    assert "path check" in said and "gain tuning" in said and len(said) == len(set(said))
    assert re.search(r"^nnac: prepared in [\d.]+ s$", err, flags=re.M)
    assert main([*argv, "--quiet"]) == 0
    assert "preparing" not in capsys.readouterr().err  # --quiet silences it


def test_a_stage_is_said_only_once_the_preparation_runs_late():
    now = [0.0]
    screen = _Terminal()
    with stages.announcing(after=60.0, stream=screen, clock=lambda: now[0]):
        with stages.stage("posture search"):
            pass  # at 0 s of 60: silent
        now[0] = 61.0
        with stages.stage("path check"):
            pass
    assert screen.text.splitlines() == [
        "nnac: preparing: path check (61.0 s so far)",
        "nnac: prepared in 61.0 s",
    ]


def test_a_preparation_that_fails_does_not_say_it_was_prepared():
    """A failed preparation says the stage it was in, then its error: never "prepared in"."""
    now = [0.0]
    screen = _Terminal()
    with (
        pytest.raises(ValueError),
        stages.announcing(after=1.0, stream=screen, clock=lambda: now[0]),
    ):
        now[0] = 2.0
        with stages.stage("path check"):
            raise ValueError("the path is out of reach")
    assert screen.text.splitlines() == ["nnac: preparing: path check (2.0 s so far)"]


def test_the_ascii_fallback_transliterates_the_symbols():
    assert plain("τ = Jᵀu, Ω, N·s/m, m², q̇, θ̂, ‖e‖ → 0") == (
        "tau = J^Tu, Omega, N*s/m, m^2, qdot, theta_hat, ||e|| -> 0"
    )


def test_nnac_prints_ascii_where_the_terminal_needs_it(tmp_path):
    argv = [*NNAC, "run", "--strategy", "augmented", "--gains", "auto", "--duration", "0.3",
            "--no-figures", "--out", str(tmp_path / "run")]  # fmt: skip
    done = subprocess.run(argv, capture_output=True, timeout=300, cwd=tmp_path,
                          env={**ENV, "PYTHONIOENCODING": "ascii"})  # fmt: skip
    assert done.returncode == 0, done.stderr.decode("ascii", "replace")[-2000:]
    out, err = done.stdout.decode("ascii"), done.stderr.decode("ascii")  # plain ASCII, both
    assert "Omega mean" in out and "N*s/m" in out and "lambda*dt" in out
    assert "\\u" not in out + err  # every symbol nnac prints has its spelling: no escapes


def test_a_plain_stream_keeps_the_streams_own_attributes(capsys):
    stream = PlainStream(sys.stdout)
    assert stream.write("Ω") == 1 and stream.encoding == sys.stdout.encoding
    assert capsys.readouterr().out == "Omega"


def test_the_rms_window_of_a_short_run(tmp_path, capsys):
    for seconds, window in ((3.0, 3.0), (6.0, 5.0)):
        out = tmp_path / f"run{seconds:g}"
        argv = ["run", "--duration", f"{seconds:g}", "--no-figures", "--quiet", "--out", str(out)]
        assert main(argv) == 0
        printed = capsys.readouterr().out
        summary = json.loads((out / "log.json").read_text())["summary"]
        assert summary["rms_window_s"] == window
        words = "whole 3 s run" if seconds < 5 else "last 5 s"
        assert table_rows(printed)["RMS error"].endswith(f"mm over the {words}")
        if seconds < 5:  # the old key keeps its name, and is over every row
            assert summary["rms_error_last_5s_m"] == pytest.approx(rms_over_all_rows(out), 1e-12)


def test_a_pose_runs_header_names_its_rows(tmp_path, capsys):
    argv = ["run", "--robot", "ur5", "--task", "pose", "--duration", "0.1", "--no-figures",
            "--quiet", "--out", str(tmp_path / "run")]  # fmt: skip
    assert main(argv) == 0
    header = capsys.readouterr().out.splitlines()[0]
    assert "task rows: position 'xyz', orientation (3 rows) of 'tool0'" in header, header
    assert "task 'xyz'" not in header


def test_derived_gains_carry_each_rows_unit(tmp_path, capsys):
    out = tmp_path / "run"
    argv = ["run", "--robot", "ur5", "--task", "pose", "--gains", "auto", "--duration", "0.1",
            "--no-figures", "--quiet", "--out", str(out)]  # fmt: skip
    assert main(argv) == 0
    printed = capsys.readouterr().out
    kv = SimulationLog.load(out / "log").metadata["tuning"]["gains"]["kv"]
    assert len(kv) == 6

    def listed(values):
        return "(" + ", ".join(f"{v:.3g}" for v in values) + ")"

    assert (
        f"K_v = {listed(kv[:3])} N·s/m on position rows, {listed(kv[3:])} N·m·s/rad on "
        "orientation rows" in printed
    ), printed


def test_a_short_runs_figure_says_its_rms_window(tmp_path, monkeypatch):
    from nnac.output import plots

    out = tmp_path / "run"
    assert main(["run", "--duration", "3", "--no-figures", "--quiet", "--out", str(out)]) == 0
    log = SimulationLog.load(out / "log")
    drawn = {}
    monkeypatch.setattr(plots, "save_figure", lambda figure, path: drawn.setdefault("f", figure))
    plots.plot_tracking_error(log, tmp_path / "e.png")
    title = drawn["f"].axes[0].get_title()
    assert (
        title.startswith("Tracking error (RMS over the whole 3 s run: ") and "last 5" not in title
    )


def test_the_table_names_a_guarded_sum_by_its_terms(tmp_path, capsys):
    """Strategy 2's criterion row names what the user asked for (the terms of a sum with their
    weights, and that the limit guard wraps them), not the guard's own kind."""
    code = main(["run", "--robot", "panda", "--strategy", "augmented", "--criterion",
                 "rest_posture+joint_displacement", "--duration", "0.2", "--no-figures",
                 "--quiet", "--out", str(tmp_path / "run")])  # fmt: skip
    assert code in (0, 3)  # a 0.2 s run may end degraded; its table is printed all the same
    row = table_rows(capsys.readouterr().out)["criterion"]
    assert row.startswith("rest_posture + joint_displacement, guarded near the joint limits, Ω")
