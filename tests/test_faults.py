"""Faults: signals mid-run, a killed nnac with its viewer, two runs in one folder, writes that fail.

The signal and kill tests run ``nnac`` as a child process, as a user's shell or a scheduler would.
"""

from __future__ import annotations

import errno
import json
import os
import re
import signal
import socket
import subprocess
import sys
import threading
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from nnac.app.cli import main
from nnac.exceptions import NnacWarning
from nnac.output.results import LOCK_NAME, ResultsFolder
from nnac.sim.log import SimulationLog
from nnac.sim.plant import Plant
from nnac.viewer.screenshot import free_port

NNAC = [sys.executable, "-m", "nnac.app.cli"]


def _wait_for(predicate, timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError(f"{what} within {timeout} s")
        time.sleep(0.1)


def _gone_within(predicate, timeout: float) -> bool:
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.1)
    return True


def _read_until(stream, text: str, timeout: float, what: str) -> str:
    """What ``stream`` gave until ``text`` appeared in it (read a character at a time: a progress
    bar's line has no end), read in a thread so that the deadline holds."""
    seen, found = [], threading.Event()

    def read():
        while not found.is_set():
            character = stream.read(1)
            if not character:
                return
            seen.append(character)
            if "".join(seen[-len(text) :]) == text:
                found.set()

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    if not found.wait(timeout):
        raise AssertionError(f"{what} within {timeout} s: {''.join(seen)[-300:]!r}")
    reader.join()
    return "".join(seen)


def _listening(port: int) -> bool:
    with socket.socket() as probe:
        probe.settimeout(5.0)  # a busy machine must not pass for a closed port
        return probe.connect_ex(("127.0.0.1", port)) == 0


@pytest.mark.parametrize("name", ["SIGTERM", "SIGHUP"])
def test_a_signal_mid_run_keeps_the_log_and_says_which(name, tmp_path):
    out = tmp_path / "run"
    child = subprocess.Popen([*NNAC, "run", "--duration", "400", "--out", str(out)],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)  # fmt: skip
    try:
        # into the simulation: off a terminal its progress is a line at each tenth of the run
        stderr = _read_until(child.stderr, "s sim", 120, "the simulation did not start")
        child.send_signal(getattr(signal, name))
        stdout, rest = child.communicate(timeout=120)
        stderr += rest
    finally:
        child.kill()
    assert child.returncode == 128 + getattr(signal, name), stderr
    assert f"interrupted ({name})" in stdout
    document = json.loads((out / "log.json").read_text())
    assert document["status"] == "interrupted" and 0 < document["summary"]["steps"] < 400_000
    log = SimulationLog.load(out / "log")
    assert log.t.size == document["summary"]["steps"] + 1
    # every file whole, no temporary one and no lock left behind
    assert sorted(p.name for p in out.iterdir()) == [
        "configurations.png", "log.json", "log.npz", "tool_path.png", "tracking_error.png",
    ]  # fmt: skip


def test_the_viewer_server_dies_with_a_killed_nnac(tmp_path):
    port = free_port()
    child = subprocess.Popen(
        [*NNAC, "run", "--viewer", "--keep-open", "--duration", "0.3", "--port", str(port),
         "--out", str(tmp_path / "run"), "--quiet", "--no-figures"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        _wait_for(lambda: _listening(port), 120, "the viewer did not start")
        _wait_for(lambda: (tmp_path / "run" / "log.json").exists(), 120, "the run did not end")
        child.send_signal(signal.SIGKILL)  # nothing in nnac runs: only the server can act
        child.wait(timeout=30)
        gone = _gone_within(lambda: not _listening(port), 60)  # generous: the machine may be busy
    finally:
        child.kill()
    leftovers = subprocess.run(["pgrep", "-f", f"_meshcat_server.*--parent {child.pid}"],
                               capture_output=True, text=True).stdout.split()  # fmt: skip
    for pid in leftovers:  # a failing run must not leave its own orphan behind either
        os.kill(int(pid), signal.SIGKILL)
    assert gone, "the Meshcat server still listens 60 s after nnac was killed"
    assert leftovers == []


def test_a_second_run_into_a_folder_in_use_is_refused(tmp_path, capsys):
    folder = tmp_path / "shared"
    with ResultsFolder(folder):
        code = main(["run", "--duration", "0.1", "--out", str(folder), "--quiet"])
        err = capsys.readouterr().err
        assert code == 2
        assert err == (
            f"nnac: error: --out: {folder} is in use by another nnac run (pid {os.getpid()}): "
            "choose another folder, or wait for that run to end\n"
        )
        assert not (folder / "log.npz").exists()
    assert not (folder / LOCK_NAME).exists()
    assert main(["run", "--duration", "0.1", "--out", str(folder), "--quiet"]) == 0


def test_two_nnac_processes_cannot_share_a_results_folder(tmp_path):
    folder = tmp_path / "shared"
    first = subprocess.Popen([*NNAC, "run", "--duration", "400", "--out", str(folder), "--quiet"],
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip
    try:
        _wait_for(lambda: (folder / LOCK_NAME).exists(), 120, "the first run did not start")
        # --quiet: on a loaded machine a preparation past 2 s says its stages on stderr first
        second = subprocess.run([*NNAC, "run", "--duration", "0.1", "--out", str(folder), "--quiet"],
                                capture_output=True, text=True, timeout=120)  # fmt: skip
    finally:
        first.send_signal(signal.SIGTERM)
        first.wait(timeout=120)
    assert second.returncode == 2
    assert second.stderr == (f"nnac: error: --out: {folder} is in use by another nnac run "
                             f"(pid {first.pid}): choose another folder, or wait for that run to "
                             "end\n")  # fmt: skip
    assert first.returncode == 143
    assert SimulationLog.load(folder / "log").status == "interrupted"  # the first run's, whole


def test_a_run_without_figures_leaves_no_stale_ones(tmp_path):
    folder = tmp_path / "run"
    assert main(["run", "--duration", "0.2", "--out", str(folder), "--quiet"]) == 0
    assert (folder / "tool_path.png").exists()
    assert main(["run", "--duration", "0.2", "--out", str(folder), "--quiet", "--no-figures"]) == 0
    assert sorted(p.name for p in folder.iterdir()) == ["log.json", "log.npz"]


def test_a_figure_interrupted_mid_write_leaves_the_old_one_whole(tmp_path, monkeypatch):
    from matplotlib.figure import Figure

    from nnac.output import plots

    path = tmp_path / "figure.png"
    path.write_bytes(b"the previous figure")
    real = Figure.savefig

    def torn(self, handle, **kwargs):
        real(self, handle, **kwargs)
        handle.truncate(132)  # a write cut short, as a kill would leave it
        raise KeyboardInterrupt

    monkeypatch.setattr(Figure, "savefig", torn)
    with pytest.raises(KeyboardInterrupt):
        plots.save_figure(Figure(), path)
    assert path.read_bytes() == b"the previous figure"
    assert [p.name for p in tmp_path.iterdir()] == ["figure.png"]


def test_a_log_that_cannot_be_saved_where_asked_is_saved_elsewhere(tmp_path, monkeypatch, capsys):
    folder = tmp_path / "full"
    real = np.savez

    def disk_full(handle, **arrays):
        if os.readlink(f"/proc/self/fd/{handle.fileno()}").startswith(str(folder)):
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(handle, **arrays)

    monkeypatch.setattr(np, "savez", disk_full)
    # the log is not where --out asked, nor the figures: status 4, in one line that says where it is
    assert main(["run", "--duration", "0.2", "--out", str(folder), "--quiet"]) == 4
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "the figures were not drawn" in err, err
    rescue = Path(err.split("it is saved in ")[1].split("/ instead")[0])
    assert f"could not write the log into {folder} (No space left on device)" in err
    assert SimulationLog.load(rescue / "log").t.size == 201
    # nothing torn or temporary where the save failed
    assert [p.name for p in folder.iterdir()] == []


def test_joints_stop_at_their_limits_and_lose_the_velocity_into_them(planar3r):
    plant = Plant(planar3r, 1e-3)
    upper = planar3r.upper_limits
    q = upper - 1e-4
    qd = np.array([5.0, 0.0, 0.0])  # into joint 1's upper limit
    q, qd = plant.step(q, qd, planar3r.gravity(q))
    assert plant.stopped and q[0] == upper[0] and qd[0] == 0.0
    away = np.array([-1.0, 0.0, 0.0])  # leaving the limit is free
    q2, qd2 = plant.step(q, away, planar3r.gravity(q))
    assert not plant.stopped and q2[0] < upper[0] and qd2[0] < 0
    free = Plant(planar3r, 1e-3, joint_stops=False)
    q3, _ = free.step(upper - 1e-4, np.array([5.0, 0.0, 0.0]), planar3r.gravity(q))
    assert q3[0] > upper[0] and not free.stopped


def test_a_run_that_keeps_hitting_the_joint_limits_is_degraded():
    # strategy 1 leaves the Panda's self-motion to gravity: it falls into its joint limits
    from nnac.setup.presets import scenario_for

    with pytest.warns(NnacWarning, match="self-motion of panda .* it is not at rest there"):
        log = replace(scenario_for("panda"), duration=1.0).with_strategy("cartesian").run()
    stopped = int(log.stopped.sum())
    assert stopped > 0.01 * log.t.size
    assert log.status == "degraded"
    assert any(r.startswith(f"{stopped / log.t.size:.1%} of the steps with a joint held at a "
                            "position limit") for r in log.metadata["verdict"])  # fmt: skip
    robot = scenario_for("panda").robot()
    assert np.all(log.q >= robot.lower_limits) and np.all(log.q <= robot.upper_limits)
    # the reason names the joints held, each with its limit and share, and the remedy
    (reason,) = [r for r in log.metadata["verdict"] if "position limit" in r]
    named = re.findall(
        r"'(\w+)' at its (lower|upper) limit (\S+) rad in (\S+)% of the steps", reason
    )
    assert named
    for joint, side, limit, share in named:
        k = robot.joint_names.index(joint)
        bound = (robot.lower_limits if side == "lower" else robot.upper_limits)[k]
        assert float(limit) == pytest.approx(bound, rel=1e-3)
        held = np.count_nonzero(log.q[:, k] == bound)  # the stop holds q exactly at the limit
        assert float(share) == pytest.approx(100 * held / log.t.size, abs=0.051)
    # the joints named are those held longest, longest first
    held = [np.count_nonzero(np.isin(log.q[:, k], (robot.lower_limits[k], robot.upper_limits[k])))
            for k in range(robot.n)]  # fmt: skip
    shares = [float(share) for *_, share in named]
    assert shares == sorted(shares, reverse=True)
    assert min(shares) >= 100 * sorted(held)[-len(named)] / log.t.size - 0.051
    assert reason.endswith('strategy 2 ("augmented") controls it')
