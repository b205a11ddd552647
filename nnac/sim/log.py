"""The record of a run: one row per control instant, its metrics, and its files (written atomically).

:class:`~nnac.sim.log_recorder.LogRecorder` fills preallocated rows while a loop runs;
:class:`SimulationLog` is what it hands back, with the metrics (RMS error, Ω), :meth:`SimulationLog.save` / :meth:`SimulationLog.load`
and :func:`write_results` (the log, its summary and the figures in one folder).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from nnac.atomic import AtomicFile
from nnac.checks import SHOWN_CHARS, checked_path, one_line, shown
from nnac.exceptions import NnacError
from nnac.sim.log_checks import log_problem

#: How a notebook shows a log: [a function of the log that returns HTML], or empty (the plain
#: repr). The viewer, a layer above, fills it (:mod:`nnac.viewer.notebook`): a log cannot import it.
HTML_VIEWS: list = []


@dataclass
class SimulationLog:
    """Everything recorded during a run, one row per control instant (the last row: final state).

    Attributes:
        t: Times [s], shape (N,).
        q: Joint positions [rad], (N, n).  qd: joint velocities [rad/s], (N, n).
        x: Task coordinates [m], (N, m).  xd: desired task coordinates [m], (N, m). For a pose
            task rows 3–5 are what the controller saw: the orientation error e_o = log₃(R R_dᵀ)
            [rad] in ``x`` and zeros in ``xd`` (:meth:`nnac.tasks.cartesian.Task.relative`).
        tau: Torque applied over [t_k, t_k+1) [N·m], (N, n) (the last row repeats the one before).
        saturated: Whether the commanded torque was clipped at step k, (N,).
        stopped: Whether the plant held a joint at a position limit to reach row k, (N,); None
            for a log of a run without joint stops (or from before they existed).
        diagnostics: The controller's per-step quantities (for the neural controller e, s, u and
            theta_norm), each (N, size) or (N,).
        task_values: The task's per-step quantities (for the augmented task h and the criterion's
            value), each (N, size) or (N,).
        omega: The run's criterion Ω(q) per row, (N,), where the run has one: the augmented task's
            (taken from ``task_values``), or the one :meth:`attach_criterion` evaluated; else None.
            ½qᵀq is :attr:`half_q_squared`, whatever the criterion.
        metadata: Scenario, robot and controller description (JSON-serialisable).
        status: ``"complete"``; ``"degraded"`` (it ended, but unhealthy: :mod:`nnac.sim.verdict`,
            the reasons in ``metadata["verdict"]``); ``"interrupted"`` (Ctrl-C, SIGTERM, SIGHUP);
            ``"diverged"``.
        snapshots: Where asked for, the controller's state at sampled times: ``t`` (K,) and
            ``state`` (K, dim).
        clearance: Where the run had obstacles, the arm's clearance per row [m], (N,): the least
            distance between its collision shapes and the obstacles
            (:func:`nnac.model.collision.clearances`, from the logged q after the run); else None.
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    x: np.ndarray
    xd: np.ndarray
    tau: np.ndarray
    saturated: np.ndarray
    diagnostics: dict[str, np.ndarray] = field(default_factory=dict)
    task_values: dict[str, np.ndarray] = field(default_factory=dict)
    omega: np.ndarray | None = None
    metadata: dict = field(default_factory=dict)
    status: str = "complete"
    snapshots: dict[str, np.ndarray] = field(default_factory=dict)
    stopped: np.ndarray | None = None
    clearance: np.ndarray | None = None

    def __post_init__(self):
        if self.omega is None and "criterion" in self.task_values:
            self.omega = self.task_values["criterion"]

    def _repr_html_(self) -> str | None:
        """The run in a notebook: the animated arm, its figures and summary (:func:`nnac.show`)."""
        return HTML_VIEWS[0](self) if HTML_VIEWS else None

    def attach_criterion(self, criterion) -> None:
        """Evaluate ``criterion`` (a :class:`~nnac.tasks.criteria.RedundancyCriterion`) along the run as Ω.

        For a run whose task does not log a criterion (strategy 1), so that it compares with a
        strategy-2 run of the same criterion. A log that already has Ω keeps it.
        """
        if self.omega is not None:
            return
        self.omega = criterion.values(self.q)
        self.metadata["criterion"] = criterion.to_dict()

    @property
    def criterion_description(self) -> dict | None:
        """The description (``to_dict``) of the criterion :attr:`omega` is of, where known."""
        task = self.metadata.get("task", {})
        return task.get("criterion") or self.metadata.get("criterion")

    @property
    def half_q_squared(self) -> np.ndarray:
        """½qᵀq [rad²] per row, (N,)."""
        return 0.5 * np.sum(self.q**2, axis=1)

    @property
    def position_rows(self) -> int:
        """How many leading rows of x are the tool's position (all but a pose task's last 3)."""
        return int(self.metadata.get("position_rows", self.x.shape[1]))

    @property
    def e(self) -> np.ndarray:
        """Tool position error x − x_d [m], (N, position rows)."""
        p = self.position_rows
        return self.x[:, :p] - self.xd[:, :p]

    @property
    def e_orientation(self) -> np.ndarray | None:
        """A pose task's orientation error log₃(R R_dᵀ) [rad], (N, 3), or an axis task's approach-
        axis error in its chart (≈ the angle between the axes for small errors), (N, 2); None for
        a position task."""
        p = self.position_rows
        if p == self.x.shape[1]:
            return None
        return self.x[:, p:] - self.xd[:, p:]

    @property
    def s(self) -> np.ndarray | None:
        """The sliding variable s [m/s], (N, m), where the controller logged it."""
        return self.diagnostics.get("s")

    @property
    def h(self) -> np.ndarray | None:
        """The augmented task's h = Nᵀ∇Ω, (N, n − m), where the task logged it."""
        return self.task_values.get("h")

    @property
    def theta_norm(self) -> np.ndarray | None:
        """‖θ̂‖_F per step, (N,), where the controller logged it."""
        return self.diagnostics.get("theta_norm")

    @property
    def duration(self) -> float:
        """Simulated time covered [s]."""
        return float(self.t[-1] - self.t[0]) if self.t.size else 0.0

    # ----------------------------------------------------------------- metrics

    def window(self, seconds: float) -> np.ndarray:
        """Boolean mask of the rows within the last ``seconds`` of the run."""
        return self.t >= self.t[-1] - seconds - 1e-12

    def rms_window_s(self, last: float = 5.0) -> float:
        """The time the RMS figures over the last ``last`` seconds cover [s]: ``last``, or the
        whole run where it is shorter."""
        return min(float(last), self.duration)

    def rms_error(self, last: float = 5.0) -> float:
        """RMS of the tool-position error ‖x − x_d‖ over the last ``last`` seconds [m]."""
        error = self.e[self.window(last)]
        return float(np.sqrt(np.mean(np.sum(error**2, axis=1))))

    def rms_orientation_error(self, last: float = 5.0) -> float | None:
        """RMS of a pose task's orientation error angle ‖log₃(R R_dᵀ)‖ over the last ``last``
        seconds [rad]; None for a position task."""
        error = self.e_orientation
        if error is None:
            return None
        return float(np.sqrt(np.mean(np.sum(error[self.window(last)] ** 2, axis=1))))

    def summary(self, last: float = 5.0) -> dict:
        """The run's metrics as a JSON-serialisable dict (Ω where the run has a criterion, the steps
        whose h rows' torque yielded to the effort limits (α < 1: fitted to them, or rising back
        after) where the controller logs its share α, the mean manipulability and the wall time
        where :func:`~nnac.sim.simulation.simulate` gave them).

        ``rms_error_last_5s_m`` keeps its name (scripts and sweeps read it) on a run shorter than
        ``last``, whose RMS is then over the whole run: ``rms_window_s`` says the time it covers."""
        norm = np.linalg.norm(self.e, axis=1)
        summary = {
            "status": self.status,
            "duration_s": self.duration,
            "steps": int(self.t.size - 1),
            f"rms_error_last_{last:g}s_m": self.rms_error(last),
            "rms_window_s": self.rms_window_s(last),  # the key's "last 5 s", or a shorter run
            "peak_error_m": float(norm.max()),
            "final_error_m": float(norm[-1]),
            "peak_torque_Nm": float(np.abs(self.tau).max()),
            "saturated_steps": int(self.saturated.sum()),
        }
        if self.e_orientation is not None:
            angle = np.linalg.norm(self.e_orientation, axis=1)
            summary.update({
                f"rms_orientation_error_last_{last:g}s_rad": self.rms_orientation_error(last),
                "peak_orientation_error_rad": float(angle.max()),
                "final_orientation_error_rad": float(angle[-1]),
            })  # fmt: skip
        if self.stopped is not None:
            summary["stopped_steps"] = int(self.stopped.sum())
        if self.metadata.get("verdict"):
            summary["verdict"] = list(self.metadata["verdict"])
        if self.omega is not None:
            summary.update(omega_mean=float(self.omega.mean()), omega_final=float(self.omega[-1]))
        summary["half_q_squared_mean"] = float(self.half_q_squared.mean())
        if self.theta_norm is not None:
            window = self.window(last)
            start = float(self.theta_norm[window][0])
            summary.update(
                theta_norm_final=float(self.theta_norm[-1]),
                theta_norm_growth_last_window=float(self.theta_norm[-1] / start - 1.0)
                if start
                else 0.0,
            )
        share = self.diagnostics.get("h_torque_share")
        if share is not None:  # α < 1: yielded to the effort limits, or rising back after
            summary["h_torque_shared_steps"] = int(np.count_nonzero(share < 1.0))
        if self.h is not None:
            h_norm = np.linalg.norm(self.h, axis=1)
            summary.update(
                h_final_abs=float(h_norm[-1]),
                h_max_abs_last_window=float(h_norm[self.window(last)].max()),
            )
        if self.clearance is not None:
            summary["min_clearance_m"] = float(self.clearance.min())
        # from the logged q after the run (the last: the clock)
        taken = ("mean_manipulability", "closest_approach", "wall_time_s")
        summary.update({k: self.metadata[k] for k in taken if k in self.metadata})
        return summary

    # ----------------------------------------------------------------- files

    def save(self, path: str | Path) -> tuple[Path, Path]:
        """Write ``<path>.npz`` (arrays) and ``<path>.json`` (summary and metadata), atomically.

        Each file is written to a temporary name in the same folder and then renamed, so an
        interrupted save never leaves a torn file. Returns the two paths.

        Raises:
            ConfigurationError: a path with a control character (:func:`nnac.checks.checked_path`).
            OSError: files that cannot be written there.
        """
        base = _stem(path)
        base.parent.mkdir(parents=True, exist_ok=True)
        arrays = {
            "t": self.t, "q": self.q, "qd": self.qd, "x": self.x, "xd": self.xd,
            "tau": self.tau, "saturated": self.saturated,
        }  # fmt: skip
        if self.omega is not None:
            arrays["omega"] = self.omega
        if self.stopped is not None:
            arrays["stopped"] = self.stopped
        if self.clearance is not None:
            arrays["clearance"] = self.clearance
        arrays.update({f"diag_{k}": v for k, v in self.diagnostics.items()})
        arrays.update({f"task_{k}": v for k, v in self.task_values.items()})
        arrays.update({f"snap_{k}": v for k, v in self.snapshots.items()})
        npz_path, json_path = base.with_suffix(".npz"), base.with_suffix(".json")
        with AtomicFile(npz_path, "wb") as handle:
            np.savez(handle, **arrays)
        document = {"summary": self.summary(), "metadata": self.metadata, "status": self.status}
        with AtomicFile(json_path, "w") as handle:
            json.dump(document, handle, indent=2, default=json_default)
        return npz_path, json_path

    @classmethod
    def load(cls, path: str | Path) -> SimulationLog:
        """Read a log written by :meth:`save` (give either file or the common stem).

        Raises:
            NnacError: if the files are missing or not an nnac log.
            ConfigurationError: a path with a control character (:func:`nnac.checks.checked_path`).
        """
        base = _stem(path)
        npz_path, json_path = base.with_suffix(".npz"), base.with_suffix(".json")
        if not npz_path.is_file():
            raise NnacError(f"{shown(npz_path)}: no such log file")
        try:
            with np.load(npz_path, allow_pickle=False) as data:
                arrays = {k: data[k] for k in data.files}
            document = json.loads(json_path.read_text()) if json_path.is_file() else {}
            problem = log_problem(arrays, document)
            if problem:
                raise NnacError(f"{shown(npz_path)}: not a valid nnac log: {problem}")

            def prefixed(prefix):
                return {k[len(prefix) :]: v for k, v in arrays.items() if k.startswith(prefix)}

            return cls(
                t=arrays["t"], q=arrays["q"], qd=arrays["qd"], x=arrays["x"], xd=arrays["xd"],
                tau=arrays["tau"], saturated=arrays["saturated"], omega=arrays.get("omega"),
                stopped=arrays.get("stopped"), clearance=arrays.get("clearance"),
                diagnostics=prefixed("diag_"), task_values=prefixed("task_"),
                metadata=document.get("metadata", {}),
                status=document.get("status", "complete"), snapshots=prefixed("snap_"),
            )  # fmt: skip
        except NnacError:
            raise
        except Exception as error:  # zip, pickle, JSON and shape errors all mean the same here
            raise NnacError(
                f"{shown(npz_path)}: not a readable nnac log ({type(error).__name__}: "
                f"{one_line(str(error), SHOWN_CHARS)})"
            ) from None


def _stem(path: str | Path) -> Path:
    base = checked_path(path, "log path")
    return base.with_suffix("") if base.suffix in (".npz", ".json") else base


def window_words(duration: float, last: float = 5.0) -> str:
    """What "the last ``last`` seconds" of a run of ``duration`` [s] covers, in words: "last 5 s",
    or "whole 3 s run" (a run no longer than ``last``; its RMS is taken over every row)."""
    if duration > last:
        return f"last {last:g} s"
    return f"whole {duration:.3g} s run"


def json_default(value):
    """JSON for numpy arrays and scalars and for paths (``json.dump(..., default=json_default)``)."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"cannot serialise {type(value).__name__}")
