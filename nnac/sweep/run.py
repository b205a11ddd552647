"""``nnac sweep``: every case of a SPEC on Dask distributed, local by default, resumable.

:func:`run_sweep` takes a :class:`~nnac.sweep.spec.SweepSpec` and a results folder. It submits
every case not already in the folder's ``results.csv`` (keyed by the hash of its scenario) to a
Dask cluster: by default an embedded ``LocalCluster`` of worker processes (one thread each, one per
core unless ``workers`` says otherwise) bound to 127.0.0.1 with no dashboard; or, with
``scheduler``, an existing cluster at that address (:mod:`nnac.sweep.scheduler` checks it before
anything starts, and probes it before Dask's client is given it). Each case runs in a worker
(:func:`nnac.sweep.case.run_case`); its row is on disk within :data:`WRITE_EVERY`. A case that
fails is a row, and the sweep goes on. Ctrl-C, SIGTERM and SIGHUP cancel what has not finished, keep every
finished row, and close the local cluster; its processes also end at once if nnac is killed
(Dask's nannies are children of nnac that end with their parent; a test kills nnac to check).
"""

from __future__ import annotations

import logging
import os
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from nnac.checks import SHOWN_CHARS, positive, shown
from nnac.exceptions import ConfigurationError
from nnac.output.results import Outputs, ResultsFolder, add_figure
from nnac.setup.scenario_file import scenario_from_table
from nnac.sweep.case import run_case
from nnac.sweep.report import (
    load_figure_modules,
    rms_window,
    write_figure,
    write_rows,
    write_summary,
)
from nnac.sweep.resume import earlier_rows
from nnac.sweep.scheduler import CONNECT_TIMEOUT, probe, scheduler_address
from nnac.sweep.spec import SweepSpec

#: results.csv is rewritten whole, at most this often while cases come in [s], and at the end (a
#: signal included): a SIGKILL loses at most this much of the finished cases, which a rerun redoes.
WRITE_EVERY = 1.0
#: Dask settings of the local cluster (its scheduler and workers). A case is a Python loop of tens
#: of microseconds a step, which the statistical profiler's stack sample every 10 ms, the event
#: loop's 20 ms tick and the monitors' wake-ups interrupt (benchmarks/bench_sweep.py: 1.44-1.50x over
#: one process with them, 1.55-1.7x without). Cases are alike and independent, so work stealing only
#: moves them about. (For a cluster of your own, the same settings go into its scheduler's and
#: workers' environment: DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED=False, and so on.)
WORKER_CONFIG = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    # The system monitor feeds the dashboard, which the local cluster has not. Its samples (/proc
    # reads, each a wait for the GIL that the running case holds) come once an hour, not every 2 s:
    # with them every 2 s the two workers' cases took 4-7 % longer in two of three paired trials.
    "distributed.admin.system-monitor.interval": "1h",
    "distributed.worker.memory.monitor-interval": "1s",
    "distributed.scheduler.work-stealing": False,
    # One case at a time per worker thread (Dask's default, 1.1, gives each a second one in wait):
    # at the end no worker sits idle while another still has a case queued.
    "distributed.scheduler.worker-saturation": 1.0,
}


#: What a worker process says as it stops, when the script it re-runs as it starts (Python's
#: ``spawn``) calls run_sweep outside ``if __name__ == "__main__":``.
UNGUARDED = (
    "nnac: the script calls run_sweep where each worker process, re-running it as it starts, "
    'calls it again: put the call under `if __name__ == "__main__":`'
)


@dataclass
class SweepResult:
    """What a sweep did.

    Attributes:
        rows: Every finished case's row (this run's and the earlier ones kept), by case.
        ran: Cases this run ran.  skipped: cases an earlier run had finished.
        interrupted: Whether a signal stopped it before every case finished.
        folder: The results folder.
        missing: What it was asked for and could not write, one phrase each: the logs of
            ``keep_logs`` (how many, and why the first), ``figure.png``. Empty when all was written.
    """

    rows: list[dict]
    ran: int
    skipped: int
    interrupted: bool
    folder: Path
    missing: list[str] = field(default_factory=list)

    @property
    def statuses(self) -> dict[str, int]:
        """Finished cases by status."""
        counts: dict[str, int] = {}
        for row in self.rows:
            counts[row["status"]] = counts.get(row["status"], 0) + 1
        return counts


def run_sweep(
    spec: SweepSpec,
    out: str | Path,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    keep_logs: bool = False,
    progress: bool = True,
    connect_timeout: float = CONNECT_TIMEOUT,
) -> SweepResult:
    """Run the cases of ``spec`` not yet in ``out``; write results.csv, summary.md, figure.png.

    Args:
        workers: Worker processes of the local cluster (default: one per core). Not with
            ``scheduler``.
        scheduler: The address of an existing Dask scheduler, e.g. ``tcp://host:8786``.
        connect_timeout: Seconds for that scheduler to accept the connection and send Dask's
            handshake, together (:func:`nnac.sweep.scheduler.probe`).
        keep_logs: Also keep each case's log in ``out/cases/<case key>/``.
        progress: A count of finished cases on stderr (on a terminal, at every case; otherwise a
            line at each tenth of the cases).

    Raises:
        ConfigurationError: both ``workers`` and ``scheduler``, a bad worker count, a scheduler
            address that is not ``tcp://HOST:PORT``, a scheduler that does not answer within
            ``connect_timeout`` or a peer that is not one, a local cluster whose workers do not start, a results folder
            another nnac uses, or one whose results.csv is not what nnac wrote for this SPEC or
            holds cases it does not have (:func:`nnac.sweep.resume.earlier_rows`; the file is
            left as it is).
        SystemExit: called by a script's top level outside ``if __name__ == "__main__":``, in
            each worker process that re-runs the script as it starts (:data:`UNGUARDED` says so;
            the call in the main process then fails with the ConfigurationError above).
    """
    if _called_as_a_spawned_process_starts():
        # one write: Python's own report of SystemExit(text) writes the text and its newline
        # apart, and two workers stopping at once then run their lines together
        sys.stderr.write(UNGUARDED + "\n")
        sys.stderr.flush()
        raise SystemExit(1)
    if workers is not None and scheduler is not None:
        raise ConfigurationError("--workers/--scheduler", "give one of them, not both")
    if workers is not None and not (isinstance(workers, int) and 1 <= workers <= 1024):
        raise ConfigurationError(
            "--workers", f"must be a whole number 1–1024, got {shown(workers)}"
        )
    if scheduler is not None:
        scheduler = scheduler_address(scheduler)
    connect_timeout = positive(connect_timeout, "connect_timeout", "s")
    with ResultsFolder(out) as folder:
        # every row checked against the SPEC (refused: the file left as it is) before any is kept
        rows = earlier_rows(folder / "results.csv", spec)
        finished = {row["case"] for row in rows}
        todo = [case for case in spec.cases if case.index not in finished]
        interrupted, waiting = False, []
        try:
            if todo:
                where = (workers, scheduler, connect_timeout)
                interrupted, waiting = _run_cases(spec, todo, rows, folder, where, keep_logs,
                                                  progress)  # fmt: skip
            missing = _write(spec, rows, folder)  # while the local cluster's processes end
        finally:
            for thread in waiting:
                thread.join()
        missing = _logs_not_kept(rows, folder) + missing
        return SweepResult(rows, len(todo), len(spec.cases) - len(todo), interrupted, folder,
                           missing)  # fmt: skip


def _run_cases(spec, todo, rows, folder, where, keep_logs, progress):
    """Submit ``todo`` and collect rows as they come.

    Returns:
        Whether a signal stopped it, and the threads to join: the one closing the client and the
        local cluster (the worker processes have ended when it has), and the figure modules'
        import if it started.
    """
    from distributed import as_completed

    client, cluster = _connect(*where)
    futures = {}
    progress = progress and sys.stderr is not None  # none under pythonw, or a daemon's
    terminal = progress and sys.stderr.isatty()
    # Not a daemon: interrupted, the process still waits for the import at exit, never cuts it.
    preloading = threading.Thread(target=load_figure_modules, name="nnac-sweep-preload")
    try:
        for case in todo:
            logs = str(folder / "cases" / case.key) if keep_logs else None
            future = client.submit(run_case, case.table, logs, key=f"nnac-case-{case.key}",
                                   pure=False)  # fmt: skip
            futures[future] = case
        written = time.monotonic()
        threads = sum(worker["nthreads"] for worker in client.scheduler_info()["workers"].values())
        for count, future in enumerate(as_completed(futures), start=1):
            case = futures[future]
            rows.append(_row(case, future))
            if len(todo) - count == threads - 1 and threads > 1:  # a worker has no case left
                preloading.start()
            if time.monotonic() - written >= WRITE_EVERY:  # the whole table: not per case
                write_rows(folder / "results.csv", spec.keys, rows)
                written = time.monotonic()
            line = _progress_line(count, len(todo), terminal) if progress else None
            if line:
                sys.stderr.write(line)
                sys.stderr.flush()
        interrupted = False
    except KeyboardInterrupt:
        client.cancel(list(futures))
        interrupted = True
    except BaseException:
        _close(client, cluster)
        if preloading.ident is not None:
            preloading.join()
        raise
    finally:
        if progress and terminal:
            print(file=sys.stderr)
    # Closing takes about half a second of waiting on the workers: the report is written meanwhile.
    # Not a daemon thread: should a second signal stop the join, Python still waits for it at exit.
    closing = threading.Thread(target=_close, args=(client, cluster), name="nnac-sweep-close")
    closing.start()
    return interrupted, [closing] + ([preloading] if preloading.ident is not None else [])


def _progress_line(count: int, total: int, terminal: bool) -> str | None:
    """What the progress shows once ``count`` of ``total`` cases are done: on a terminal, the count
    rewritten in place at every case; in a log (a file, a pipe), a line at each tenth of them."""
    if terminal:
        return f"\rnnac: {count}/{total} cases"
    if count == total or count * 10 // total != (count - 1) * 10 // total:
        return f"nnac: {count}/{total} cases\n"
    return None


def _close(client, cluster) -> None:
    client.close()
    if cluster is not None:
        cluster.close()


def _row(case, future) -> dict:
    try:
        result = future.result()
    except Exception as error:  # the worker died, or the task could not be run at all
        result = {"status": "error", "message": f"{type(error).__name__}: {error}"[:500]}
    return {"case": case.index, "case_key": case.key, **case.values, **result}


def _connect(workers: int | None, scheduler: tuple | None, timeout: float = CONNECT_TIMEOUT):
    """A Dask client, and the local cluster it owns (None for a given scheduler: the
    ``(address, host, port)`` of :func:`~nnac.sweep.scheduler.scheduler_address`, probed here
    before Dask's client is given it, within ``timeout`` seconds for both)."""
    from distributed import Client, LocalCluster

    if scheduler is not None:
        address = scheduler[0]
        start = time.monotonic()
        probe(*scheduler, timeout=timeout)
        try:
            left = max(timeout - (time.monotonic() - start), 1.0)
            return Client(address, timeout=left), None
        except (OSError, TimeoutError) as error:
            raise ConfigurationError(
                "--scheduler", f"no Dask scheduler answers at {address}: {str(error)[:SHOWN_CHARS]}"
            ) from None
    import dask

    # Dask's own log silenced through ERROR: closing, a worker's heartbeat in flight as the
    # scheduler ends is logged with a traceback. A case's failure is its row, and so is a lost
    # worker's (its case's future fails with the message).
    with dask.config.set(WORKER_CONFIG):  # the nannies hand it to the worker processes
        try:
            cluster = LocalCluster(
                n_workers=workers or os.cpu_count() or 1, threads_per_worker=1, processes=True,
                host="127.0.0.1", dashboard_address=None, silence_logs=logging.CRITICAL,
            )  # fmt: skip
        except RuntimeError as error:  # Dask's "Nanny failed to start.", "Cluster failed to …"
            raise ConfigurationError("local cluster", f"did not start ({error})") from error
    return Client(cluster), cluster


def _called_as_a_spawned_process_starts() -> bool:
    """Whether the call comes from the main script's top level as a spawned child process re-runs
    it (Python names the script ``__mp_main__`` then): a run_sweep there would start a cluster of
    its own in every worker. A function of the script that a child process runs as its target,
    the script's top level not on the stack, may call run_sweep."""
    frame = sys._getframe(1)
    while frame is not None:
        if frame.f_code.co_name == "<module>" and frame.f_globals.get("__name__") == "__mp_main__":
            return True
        frame = frame.f_back
    return False


def _write(spec: SweepSpec, rows: list[dict], folder: Path) -> list[str]:
    """results.csv and summary.md (an error that stops the sweep: they are its result), then
    figure.png; returns why the figure was not drawn, if it was not."""
    write_rows(folder / "results.csv", spec.keys, rows)
    window = rms_window(scenario_from_table(case.table).duration for case in spec.cases)
    write_summary(folder / "summary.md", spec.keys, rows, len(spec.cases), window)
    outputs = Outputs()
    if rows:
        add_figure(outputs, folder / "figure.png",
                   lambda path: write_figure(path, spec.keys, rows, window))  # fmt: skip
    return outputs.missing


def _logs_not_kept(rows: list[dict], folder: Path) -> list[str]:
    """The phrase for the cases of this run whose log ``keep_logs`` could not keep, if any."""
    lost = [row for row in rows if row.get("log_error")]
    if not lost:
        return []
    first = lost[0]
    return [f"--keep-logs: {len(lost)} case log(s) not written into {shown(folder / 'cases')} "
            f"(case {first['case']}: {first['log_error']})"]  # fmt: skip
