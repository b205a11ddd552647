"""`nnac sweep`: the SPEC's checks, Dask's results against direct runs, a separate scheduler and
workers on loopback, failures recorded, resumption, and signals that keep the finished rows."""

from __future__ import annotations

import csv
import logging
import os
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import pytest

from nnac.exceptions import ConfigurationError, NnacWarning
from nnac.sweep import case as sweep_case
from nnac.sweep.case import run_case
from nnac.sweep.run import run_sweep
from nnac.sweep.spec import load_spec, spec_from_tables
from nnac.viewer.screenshot import free_port

NNAC = [sys.executable, "-m", "nnac.app.cli"]
SHORT = {"simulation": {"duration": 0.3}}
#: Columns that depend on the machine's load, not on the computation.
TIMING = {"wall_time_s"}


def _rows(folder: Path) -> list[dict]:
    with open(folder / "results.csv", newline="", encoding="utf-8") as handle:
        return list(csv.DictReader(handle))


def _values(rows: list[dict]) -> dict[str, dict]:
    return {row["case_key"]: {k: v for k, v in row.items() if k not in TIMING} for row in rows}


def _spec(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "spec.toml"
    path.write_text(text, encoding="utf-8")
    return path


def test_a_grid_combines_every_value_and_zip_pairs_them():
    grid = spec_from_tables(
        SHORT, {"controller.seed": [0, 1, 2], "strategy.kind": ["cartesian", "augmented"]}
    )
    assert [case.values for case in grid.cases] == [
        {"controller.seed": s, "strategy.kind": k}
        for s in (0, 1, 2)
        for k in ("cartesian", "augmented")
    ]
    assert len({case.key for case in grid.cases}) == 6  # a distinct scenario each
    assert grid.cases[3].table["controller"]["seed"] == 1 and grid.cases[3].table["simulation"] == {
        "duration": 0.3
    }
    zipped = spec_from_tables(
        SHORT, {"mode": "zip", "controller.seed": [0, 1], "controller.kv": [10.0, 30.0]}
    )
    assert [case.values for case in zipped.cases] == [
        {"controller.seed": 0, "controller.kv": 10.0},
        {"controller.seed": 1, "controller.kv": 30.0},
    ]
    again = spec_from_tables(
        SHORT, {"controller.seed": [0, 1, 2], "strategy.kind": ["cartesian", "augmented"]}
    )
    assert [c.key for c in again.cases] == [c.key for c in grid.cases]  # stable: reruns find them


@pytest.mark.parametrize(
    ("sweep", "message"),
    [
        ({"controller.sed": [0]}, r"^sweep.controller.sed: unknown key 'sed' of \[controller\]; valid: "),
        ({"controler.seed": [0]}, r"^sweep.controler.seed: unknown table 'controler'; valid: "),
        ({"seed": [0]}, r'^sweep.seed: a swept key is "table.key"'),
        ({"controller.seed": []}, r"^sweep.controller.seed: must be a non-empty list of values, got \[\]$"),
        ({"controller.seed": 3}, r"^sweep.controller.seed: must be a non-empty list of values, got 3$"),
        ({"controller.kv": [20.0, "fast"]}, r"^sweep case 1 \(controller.kv = 'fast'\): controller.kv: must be"),
        ({"mode": "zip", "controller.seed": [0, 1], "controller.kv": [1.0]},
         r"^sweep: zipped lists must have one length, got controller.seed 2, controller.kv 1$"),
        ({"mode": "cross", "controller.seed": [0]}, r"^sweep.mode: unknown 'cross'; valid: grid, zip$"),
        ({}, r"^sweep: names no key to sweep"),
        ({"robot.name": ["panda", "no_such_arm"]}, r"robot 'no_such_arm' is neither a name nnac knows"),
        ({"controller.seed": list(range(400)), "controller.kv": list(range(1, 400))},
         r"^sweep: 159600 cases, more than the 100000 a sweep takes$"),
    ],
)  # fmt: skip
def test_a_bad_spec_is_one_error_before_any_case_runs(sweep, message):
    with pytest.raises(ConfigurationError, match=message):
        spec_from_tables(SHORT, sweep)


def test_a_spec_file_needs_a_sweep_table_and_bad_ones_exit_2(tmp_path, capsys):
    from nnac.app.cli import main

    with pytest.raises(ConfigurationError, match=r"no \[sweep\] table"):
        load_spec(_spec(tmp_path, "[simulation]\nduration = 1.0\n"))
    code = main(["sweep", str(_spec(tmp_path, '[sweep]\n"controller.seed" = []\n')), "--out",
                 str(tmp_path / "out")])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "must be a non-empty list" in err
    assert not (tmp_path / "out").exists()  # nothing ran, nothing written


def test_the_local_cluster_gives_what_the_cases_give_run_one_by_one(tmp_path):
    spec = spec_from_tables(SHORT, {"controller.seed": [0, 1], "strategy.kind": ["cartesian", "augmented"],
                                    "disturbance.payload_kg": [0.0, 0.5]})  # fmt: skip
    result = run_sweep(spec, tmp_path / "out", workers=2, progress=False)
    assert result.ran == 8 and not result.interrupted and result.statuses == {"complete": 8}
    rows = _rows(tmp_path / "out")
    assert [int(r["case"]) for r in rows] == list(range(8))
    for case, row in zip(spec.cases, rows):
        direct = run_case(case.table)  # the same case, in this process
        assert row["case_key"] == case.key and row["controller.seed"] == str(
            case.values["controller.seed"]
        )
        assert row["rms_error_last_5s_m"] == repr(direct["rms_error_last_5s_m"])  # every digit
        assert row["theta_norm_final"] == repr(direct["theta_norm_final"])
    # the payload reached the plant, not the controller: it changes the error
    assert rows[0]["rms_error_last_5s_m"] != rows[1]["rms_error_last_5s_m"]
    summary = (tmp_path / "out" / "summary.md").read_text()
    assert "# Sweep: 8 of 8 cases finished" in summary and "## disturbance.payload_kg" in summary
    duration = SHORT["simulation"]["duration"]  # under 5 s: the RMS is over the whole run
    assert f"| median RMS, whole {duration:.3g} s run [mm] |" in summary
    assert (tmp_path / "out" / "figure.png").stat().st_size > 10_000


def test_run_sweep_returns_once_the_local_cluster_processes_have_ended(tmp_path, monkeypatch):
    from nnac.sweep import run as sweep

    monkeypatch.setattr(sweep, "_write", lambda *args: [])  # the cluster closes during the report
    before = {child.pid for child in _alive(_children(os.getpid()))}
    spec = spec_from_tables(SHORT, {"controller.seed": [0, 1]})
    assert run_sweep(spec, tmp_path / "out", workers=2, progress=False).ran == 2
    left = [c.cmdline() for c in _alive(_children(os.getpid())) if c.pid not in before]
    assert not [line for line in left if "resource_tracker" not in " ".join(line)], left


def test_the_figure_modules_load_while_the_last_case_runs(tmp_path, monkeypatch):
    """Once a worker has no case left, matplotlib's import for the report starts in a thread on
    the core it leaves free: after the next-to-last row, before the last; never with one worker."""
    from nnac.sweep import run as sweep

    finished, seen = [], []
    row_of = sweep._row
    monkeypatch.setattr(sweep, "_row", lambda case, f: finished.append(case) or row_of(case, f))
    monkeypatch.setattr(sweep, "load_figure_modules", lambda: seen.append(len(finished)))
    spec = spec_from_tables(SHORT, {"controller.seed": [0, 1, 2, 3]})
    assert run_sweep(spec, tmp_path / "two", workers=2, progress=False).ran == 4
    assert seen == [3]
    assert (tmp_path / "two" / "figure.png").stat().st_size > 10_000
    seen.clear()
    run_sweep(spec, tmp_path / "one", workers=1, progress=False)
    assert seen == []


def test_the_local_cluster_runs_with_its_settings():
    from nnac.sweep import run as sweep

    client, cluster = sweep._connect(2, None)
    try:
        # one case at a time per worker, so that none idles at the end while another has two
        saturation = client.run_on_scheduler(
            lambda dask_scheduler: dask_scheduler.WORKER_SATURATION
        )
        assert saturation == 1.0
        assert "stealing" not in client.run_on_scheduler(
            lambda dask_scheduler: list(dask_scheduler.extensions)
        )

        def settings():
            import dask

            return {key: dask.config.get(key) for key in sweep.WORKER_CONFIG}

        assert list(client.run(settings).values()) == [sweep.WORKER_CONFIG] * 2

        # closing, a heartbeat in flight logs an ERROR with a traceback: not on the user's terminal
        def terminal_levels():
            handlers = logging.getLogger("distributed").handlers
            return [h.level for h in handlers if isinstance(h, logging.StreamHandler)]

        levels = [level for found in client.run(terminal_levels).values() for level in found]
        assert levels and min(levels) > logging.ERROR
    finally:
        sweep._close(client, cluster)


#: A script that starts the local cluster and asks its worker which heavy modules it has loaded.
WORKER_MODULES = """
import sys
from nnac.sweep import run as sweep

if __name__ == "__main__":
    client, cluster = sweep._connect(1, None)
    try:
        found = client.run(lambda: sorted({"matplotlib", "nnac"} & set(sys.modules)))
        print(list(found.values()))
    finally:
        sweep._close(client, cluster)
"""


def test_a_worker_does_not_load_matplotlib_when_the_main_module_imports_nnac_sweep(tmp_path):
    script = tmp_path / "main.py"
    script.write_text(WORKER_MODULES, encoding="utf-8")
    done = subprocess.run(
        [sys.executable, str(script)], capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr
    # the worker imported the main module (so nnac), and not matplotlib
    assert done.stdout.strip() == "[['nnac']]"


def test_a_scheduler_and_two_workers_started_apart_give_the_same_results(tmp_path):
    spec = spec_from_tables(
        SHORT, {"controller.seed": [0, 1, 2], "strategy.kind": ["cartesian", "augmented"]}
    )
    port = free_port()
    address = f"tcp://127.0.0.1:{port}"
    env = {**os.environ, "DASK_DISTRIBUTED__WORKER__DAEMON": "False"}
    dask = [sys.executable, "-m", "distributed.cli.dask_scheduler"]
    processes = [subprocess.Popen([*dask, "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
                                  env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]  # fmt: skip
    try:
        for _ in range(2):
            processes.append(subprocess.Popen(
                [sys.executable, "-m", "distributed.cli.dask_worker", address, "--nthreads", "1",
                 "--host", "127.0.0.1", "--no-dashboard"],
                env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            ))  # fmt: skip
        from distributed import Client

        with Client(address, timeout=30) as client:
            client.wait_for_workers(2, timeout=60)
        remote = run_sweep(spec, tmp_path / "remote", scheduler=address, progress=False)
    finally:
        for process in processes:
            process.terminate()
        for process in processes:
            process.wait(timeout=30)
    local = run_sweep(spec, tmp_path / "local", workers=2, progress=False)
    assert remote.statuses == local.statuses == {"complete": 6}
    assert _values(_rows(tmp_path / "remote")) == _values(_rows(tmp_path / "local"))


def test_a_failing_case_is_recorded_and_a_rerun_skips_what_is_done(tmp_path):
    # K_v = 1e9 makes the loop far too stiff for its period: nnac refuses that case, not the sweep
    spec = spec_from_tables(SHORT, {"controller.kv": [20.0, 1e9, 30.0]})
    first = run_sweep(spec, tmp_path / "out", workers=1, progress=False)
    assert first.ran == 3 and first.statuses == {"complete": 2, "refused": 1}
    rows = _rows(tmp_path / "out")
    assert rows[1]["status"] == "refused" and "λ·dt" in rows[1]["message"]
    before = _values(rows)
    again = run_sweep(spec, tmp_path / "out", workers=1, progress=False)
    assert again.ran == 0 and again.skipped == 3 and _values(_rows(tmp_path / "out")) == before
    # a case whose row was lost is run again, and only that one
    lines = (tmp_path / "out" / "results.csv").read_text().splitlines()
    (tmp_path / "out" / "results.csv").write_text("\n".join([lines[0], lines[1], lines[3]]) + "\n")
    third = run_sweep(spec, tmp_path / "out", workers=1, progress=False)
    assert third.ran == 1 and _values(_rows(tmp_path / "out")) == before
    # a wider sweep into the same folder runs only its new cases
    wider = spec_from_tables(SHORT, {"controller.kv": [20.0, 1e9, 30.0, 40.0]})
    assert run_sweep(wider, tmp_path / "out", workers=1, progress=False).ran == 1
    # a narrower one would drop finished rows: refused, the file untouched
    kept = (tmp_path / "out" / "results.csv").read_text()
    with pytest.raises(ConfigurationError, match=r"holds 2 case\(s\) this SPEC does not have"):
        run_sweep(spec_from_tables(SHORT, {"controller.kv": [20.0, 30.0]}), tmp_path / "out")
    assert (tmp_path / "out" / "results.csv").read_text() == kept


def _children(pid: int) -> list:
    import psutil

    try:
        return psutil.Process(pid).children(recursive=True)
    except psutil.NoSuchProcess:
        return []


def _alive(processes: list) -> list:
    import psutil

    def alive(process) -> bool:
        try:
            return process.is_running() and process.status() != "zombie"
        except psutil.NoSuchProcess:  # it ended between the two questions
            return False

    return [p for p in processes if alive(p)]


def _all_gone(processes: list, timeout: float = 60.0) -> list:
    """Wait until none of ``processes`` is alive, or ``timeout`` [s] has passed; those alive."""
    deadline = time.monotonic() + timeout
    while _alive(processes) and time.monotonic() < deadline:
        time.sleep(0.2)
    return _alive(processes)


def _wait_for_rows(folder: Path, process, count: int, timeout: float = 120.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if (folder / "results.csv").is_file() and len(_rows(folder)) >= count:
            return
        assert process.poll() is None, process.stderr.read()
        time.sleep(0.2)
    raise AssertionError("no rows came")


def _start_a_long_sweep(tmp_path: Path):
    """``nnac sweep`` of 40 two-second cases as a child process: (spec, folder, process)."""
    text = '[simulation]\nduration = 2.0\n[sweep]\n"controller.seed" = ' + str(list(range(40)))
    spec, out = _spec(tmp_path, text + "\n"), tmp_path / "out"
    process = subprocess.Popen([*NNAC, "sweep", str(spec), "--out", str(out), "--workers", "2"],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)  # fmt: skip
    return spec, out, process


@pytest.mark.parametrize("stop", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_keeps_the_finished_cases_and_ends_every_worker(tmp_path, stop):
    spec, out, process = _start_a_long_sweep(tmp_path)
    try:
        _wait_for_rows(out, process, 2)
        workers = _children(process.pid)
        assert len(workers) >= 2
        process.send_signal(stop)
        _, err = process.communicate(timeout=60)
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 128 + stop, err
    assert "a rerun into" in err
    rows = _rows(out)
    assert 2 <= len(rows) < 40 and all(row["status"] == "complete" for row in rows)
    alive = _all_gone(workers)  # a condition with a generous timeout, not a fixed sleep
    assert not alive, [w.cmdline() for w in alive]
    resumed = run_sweep(load_spec(spec), out, workers=2, progress=False)
    assert resumed.skipped == len(rows) and len(resumed.rows) == 40


def test_a_killed_nnac_leaves_no_worker_behind(tmp_path):
    _, out, process = _start_a_long_sweep(tmp_path)
    try:
        _wait_for_rows(out, process, 1)
        workers = _children(process.pid)
        assert len(workers) >= 2
        process.kill()  # SIGKILL: nnac cannot close its cluster
        process.wait(timeout=30)
        alive = _all_gone(workers)
        assert not alive, [w.cmdline() for w in alive]
    finally:
        if process.poll() is None:
            process.kill()
        for w in _children(process.pid):
            w.kill()
    assert _rows(out)  # the rows written before the kill are whole


def test_the_example_sweeps_are_valid_specs():
    root = Path(__file__).resolve().parents[1] / "examples"
    seeds = load_spec(root / "sweep_seeds.toml")
    assert len(seeds.cases) == 64 and seeds.keys == ("controller.seed", "strategy.kind")
    payload = load_spec(root / "sweep_payload.toml")
    assert len(payload.cases) == 36 and payload.base["robot"]["name"] == "panda"
    assert {case.values["disturbance.payload_kg"] for case in payload.cases} >= {0.0, 2.0}


UNGUARDED_SCRIPT = """
import sys
from nnac.exceptions import NnacError
from nnac.sweep.run import run_sweep
from nnac.sweep.spec import spec_from_tables


def sweep():
    spec = spec_from_tables({"simulation": {"duration": 0.3}}, {"controller.seed": [0, 1]})
    try:
        run_sweep(spec, sys.argv[1], workers=2, progress=False)
    except NnacError as error:
        sys.exit(f"caught: {error}")
    print("the sweep ran")


"""


DIRECT_CALL = """
try:
    run_sweep(spec_from_tables({"simulation": {"duration": 0.3}}, {"controller.seed": [0, 1]}),
              sys.argv[1], workers=2, progress=False)
except NnacError as error:
    sys.exit(f"caught: {error}")
"""


@pytest.mark.parametrize("call", ["sweep()", DIRECT_CALL], ids=["in a function", "directly"])
def test_a_script_calling_run_sweep_unguarded_gets_one_line_per_process(tmp_path, call):
    """Called from the script's top level (directly or not), not under `if __name__ == ...`."""
    from nnac.sweep.run import UNGUARDED

    script = tmp_path / "unguarded.py"
    script.write_text(UNGUARDED_SCRIPT + call + "\n", encoding="utf-8")
    done = subprocess.run([sys.executable, str(script), str(tmp_path / "out")],
                          capture_output=True, text=True, timeout=120)  # fmt: skip
    assert done.returncode == 1 and "the sweep ran" not in done.stdout
    lines = done.stderr.strip().splitlines()
    # each worker says why it stops; the main process's call fails with that in mind
    assert lines[:-1] == [UNGUARDED] * 2, done.stderr
    assert lines[-1] == "caught: local cluster: did not start (Nanny failed to start.)"


def test_progress_rewrites_one_line_on_a_terminal_and_writes_tenths_to_a_log():
    from nnac.sweep.run import _progress_line

    assert [_progress_line(n, 25, True) for n in (1, 2)] == [
        "\rnnac: 1/25 cases",
        "\rnnac: 2/25 cases",
    ]
    logged = [n for n in range(1, 26) if _progress_line(n, 25, False)]
    assert logged == [3, 5, 8, 10, 13, 15, 18, 20, 23, 25]  # the first count past each tenth
    assert [n for n in range(1, 4) if _progress_line(n, 3, False)] == [1, 2, 3]
    assert _progress_line(25, 25, False) == "nnac: 25/25 cases\n"


def test_a_sweep_whose_stderr_is_not_a_terminal_logs_whole_lines(tmp_path, capsys):
    spec = spec_from_tables(SHORT, {"controller.seed": list(range(12))})
    run_sweep(spec, tmp_path / "out", workers=2)
    err = capsys.readouterr().err
    assert "\r" not in err
    assert err.splitlines() == [f"nnac: {n}/12 cases" for n in (2, 3, 4, 5, 6, 8, 9, 10, 11, 12)]


def test_every_case_on_an_arm_reports_the_warnings_of_its_load(odd_arm):
    """A worker loads each arm once; the load's warnings still reach every case's row, so that a
    row does not depend on which cases its worker ran before."""
    table = {"robot": {"urdf": odd_arm, "tool": "tool", "axes": "xz"}, **SHORT}
    rows = [run_case({**table, "controller": {"seed": seed}}) for seed in (0, 1)]
    rows.append(run_case({**table, "controller": {"kv": 1e9}}))  # refused, with its message
    assert [row["status"] for row in rows] == ["complete", "complete", "refused"]
    assert all("breaks the triangle inequality" in row.get("warnings", "") for row in rows), rows
    assert rows[0]["warnings"] == rows[1]["warnings"] and rows[2]["message"]


def test_a_resource_warning_from_elsewhere_is_not_the_cases(monkeypatch):
    """A socket some other job left open, finalised while a case runs, warns in that case's
    process: the row keeps the case's own warnings and not that one."""

    def collected_mid_case(table):
        warnings.warn("unclosed <socket.socket laddr=('127.0.0.1', 1)>", ResourceWarning, 2)
        warnings.warn("the case's own remark", NnacWarning, 2)
        raise ConfigurationError("scenario", "refused for the test")

    monkeypatch.setattr(sweep_case, "scenario_from_table", collected_mid_case)
    row = run_case({})
    assert row["status"] == "refused" and row["warnings"] == "the case's own remark"


CHILD_SCRIPT = """
import multiprocessing, sys
from nnac.sweep.run import run_sweep
from nnac.sweep.spec import spec_from_tables


def sweep_in_a_child(out):  # this script's function, run as a spawned process's target
    spec = spec_from_tables({"simulation": {"duration": 0.3}}, {"controller.seed": [0, 1]})
    sys.exit(0 if run_sweep(spec, out, workers=1, progress=False).ran == 2 else 1)


if __name__ == "__main__":
    child = multiprocessing.get_context("spawn").Process(target=sweep_in_a_child, args=(sys.argv[1],))
    child.start()
    child.join(120)
    print("child exit", child.exitcode)
"""


def test_a_function_of_the_script_run_in_a_spawned_process_may_sweep(tmp_path):
    script = tmp_path / "child.py"
    script.write_text(CHILD_SCRIPT, encoding="utf-8")
    done = subprocess.run([sys.executable, str(script), str(tmp_path / "out")],
                          capture_output=True, text=True, timeout=180)  # fmt: skip
    assert done.stdout.strip() == "child exit 0", done.stderr
    assert len(_rows(tmp_path / "out")) == 2


def test_a_sweep_with_no_stderr_runs_without_progress(tmp_path, monkeypatch):
    monkeypatch.setattr(sys, "stderr", None)  # pythonw, a daemon
    spec = spec_from_tables(SHORT, {"controller.seed": [0, 1]})
    assert run_sweep(spec, tmp_path / "out", workers=1, progress=True).ran == 2


def test_a_spawned_worker_says_unguarded_in_one_write(monkeypatch, tmp_path):
    """Two workers stopping at once share stderr: each line must leave in one write, or the two
    run together (Python's own report of SystemExit(text) writes the text and the newline apart)."""
    from nnac.sweep import run as sweep
    from nnac.sweep.run import UNGUARDED

    class Writes:
        def __init__(self):
            self.calls = []

        def write(self, text):
            self.calls.append(text)
            return len(text)

        def flush(self):
            pass

    writes = Writes()
    monkeypatch.setattr(sweep, "_called_as_a_spawned_process_starts", lambda: True)
    monkeypatch.setattr(sweep.sys, "stderr", writes)
    spec = spec_from_tables({"simulation": {"duration": 0.3}}, {"controller.seed": [0]})
    with pytest.raises(SystemExit) as stopped:
        sweep.run_sweep(spec, tmp_path / "out", workers=1, progress=False)
    assert stopped.value.code == 1
    assert writes.calls == [UNGUARDED + "\n"]
