"""One case of a sweep, as a Dask worker runs it: the scenario built from its tables, run, summed up.

:func:`run_case` is all a worker needs: it is a plain module function (Dask ships it by reference),
takes the case's scenario tables (a small dict) and returns its row of results. The robot is built
once per worker process and reused by every case on the same arm (:mod:`nnac.model.robot_cache`, which
also gives each case the warnings of the arm's load), so nothing heavy travels per case. A case
that nnac refuses, that diverges, or that fails in any other way is a row with its status and
message, never an exception that stops the sweep.
"""

from __future__ import annotations

import time
import traceback
from pathlib import Path

from nnac.exceptions import NnacError, SimulationDivergedError
from nnac.output.results import reason
from nnac.setup.scenario_file import scenario_from_table

#: The log summary's figures a results row keeps, under the same names as log.json's summary.
FIGURES = ("status", "rms_error_last_5s_m", "rms_orientation_error_last_5s_rad", "peak_error_m",
           "final_error_m", "peak_torque_Nm", "saturated_steps", "stopped_steps", "omega_mean",
           "theta_norm_final", "mean_manipulability", "min_clearance_m")  # fmt: skip


def run_case(table: dict, log_folder: str | None = None) -> dict:
    """Run the scenario of ``table`` (scenario-file tables) and return its results row.

    Args:
        log_folder: Where to save the case's log (``log.npz``, ``log.json``), or None.

    Returns:
        ``status`` (complete, degraded, diverged, refused or error), the summary's figures, the
        verdict's reasons or the error's ``message``, the ``warnings`` the case gave (the URDF's
        included, joined by " | "), and ``wall_time_s``; where the log could not be kept in
        ``log_folder``, ``log_error`` says why (and the warnings say so too): the case's own status
        stands.
    """
    import warnings

    start = time.perf_counter()
    row: dict = {}
    log = None
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        # an object the garbage collector finalises during the case (a socket another job left
        # open in this process) is not the case's: its ResourceWarning would make rows differ
        warnings.simplefilter("ignore", ResourceWarning)
        try:
            log = scenario_from_table(table).prepare().run()
        except SimulationDivergedError as error:
            log = error.log
            row["message"] = str(error)
        except NnacError as error:
            row.update(status="refused", message=str(error))
        except Exception as error:  # a bug must not stop the sweep: the case records it
            last = traceback.extract_tb(error.__traceback__)[-1]
            row.update(status="error", message=f"{type(error).__name__}: {error} "
                       f"({Path(last.filename).name}:{last.lineno})")  # fmt: skip
    if log is not None:
        summary = log.summary()
        row.update({key: summary[key] for key in FIGURES if key in summary})
        row["status"] = log.status
        if summary.get("verdict"):
            row.setdefault("message", "; ".join(summary["verdict"]))
        problem = _kept(log, Path(log_folder)) if log_folder is not None else None
        if problem:
            row["log_error"] = problem
    kept = [f"log not kept: {row['log_error']}"] if "log_error" in row else []
    if caught or kept:  # beside a verdict or an error too: a URDF's oddities may explain them
        row["warnings"] = " | ".join(kept + sorted({str(w.message) for w in caught}))[:500]
    row["wall_time_s"] = time.perf_counter() - start
    return row


def _kept(log, folder: Path) -> str | None:
    """Save ``log`` into ``folder``: None, or why it could not be (a full disk, a file in the way)."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
        log.save(folder / "log")
    except OSError as error:
        return reason(error)
    return None
