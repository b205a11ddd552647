"""The closed loop: a digital controller on a simulated arm, and the log of the run.

Digital control as on a real arm: at each control instant t_k = k·dt the controller reads q, q̇ and the
task signals, its torque is held over [t_k, t_k+1), and the plant is integrated with Pinocchio's ABA
(RK4 by default, or semi-implicit Euler, with optional sub-steps). Data flows one way:
robot → task signals → controller → τ → plant → log.
"""

from __future__ import annotations

import json
import math
import os
import sys
import tempfile
import time as wallclock
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from nnac.controllers.base import Controller, TaskSignals
from nnac.exceptions import ConfigurationError, NnacError, NnacWarning, SimulationDivergedError
from nnac.robot import Robot
from nnac.stability import (
    MARGINAL,
    UNSTABLE,
    LoopStiffness,
    joint_loop_stiffness,
    loop_stiffness,
)
from nnac.tasks import Task

INTEGRATORS = ("rk4", "euler", "implicit")
#: Largest λ·h each explicit integrator is allowed on the plant's own friction: RK4 is stable to
#: 2.78 on the negative real axis, semi-implicit Euler (q̇ ← (1 − λh) q̇) to 2.
EXPLICIT_LIMITS = {"rk4": 2.5, "euler": 1.8}
#: A joint speed beyond this is taken as a runaway, not a motion [rad/s].
RUNAWAY_SPEED = 1.0e3


class Plant:
    """The simulated arm: ground-truth forward dynamics with the URDF's effort limits.

    Args:
        robot: The arm (its ground-truth model is used here and nowhere in the controller).
        integrator: ``"rk4"`` (default), ``"euler"`` (semi-implicit: q̇ first, then q), or
            ``"implicit"``: semi-implicit Euler with the joint friction taken implicitly, for arms
            whose URDF friction is stiff against a light joint (xArm7's last joint: 10⁻⁴ kg·m² against
            2 N·m·s/rad of damping). It solves (M + hD) q̈ = τ − b − F(q̇), D = d + f/ε the friction's
            largest slope, with ABA on a copy of the model whose armature is raised by hD.
        substeps: Integration steps per control period, ≥ 1.
        saturate: Clip the commanded torque to the URDF effort limits (counted in the log).
        payload_mass: A point mass [kg] fixed to the tool frame at ``payload_time`` [s]: a
            disturbance of the plant alone (the controller is not told).
        payload_time: When the payload is attached [s].
    """

    def __init__(
        self,
        robot: Robot,
        integrator: str = "rk4",
        substeps: int = 1,
        saturate: bool = True,
        payload_mass: float = 0.0,
        payload_time: float = math.inf,
    ):
        if integrator not in INTEGRATORS:
            raise ConfigurationError(
                "integrator", f"unknown {integrator!r}; valid: {', '.join(INTEGRATORS)}"
            )
        if not isinstance(substeps, int) or substeps < 1:
            raise ConfigurationError("substeps", f"must be a whole number >= 1, got {substeps!r}")
        self.robot = robot
        self.integrator = integrator
        self.substeps = substeps
        self.saturate = saturate
        self._model = robot.model
        self._data = robot.model.createData()
        self._limits = robot.effort_limits
        self._friction = robot.has_friction
        if not (math.isfinite(payload_mass) and payload_mass >= 0):
            raise ConfigurationError("payload_mass", f"must be >= 0 kg, got {payload_mass!r}")
        self.payload_mass, self.payload_time = float(payload_mass), float(payload_time)
        self._payload = None  # (model, data) with the payload, built in prepare

    def friction_rate(self, q: np.ndarray) -> float:
        """The fastest decay rate the URDF friction gives the plant at q [1/s]: max eig M⁻¹D."""
        if not self._friction:
            return 0.0
        slope = self.robot.damping + self.robot.coulomb_friction / self.robot.coulomb_smoothing
        mass = self.robot.mass_matrix(q)
        return float(np.max(np.linalg.eigvals(np.linalg.solve(mass, np.diag(slope))).real))

    def prepare(self, q0: np.ndarray, period: float) -> None:
        """Check the integrator against the plant's own stiffness, and set up the implicit scheme.

        Raises:
            ConfigurationError: if an explicit integrator would be unstable on the URDF friction,
                with the rate, the step and what to change.
        """
        h = period / self.substeps
        model = self.robot.model
        if self.integrator == "implicit":
            slope = self.robot.damping + self.robot.coulomb_friction / self.robot.coulomb_smoothing
            model = model.copy()
            model.armature = model.armature + h * slope
        self._model, self._data = model, model.createData()
        self._payload = self._with_payload(model) if self.payload_mass > 0 else None
        if self.integrator == "implicit":
            return
        rate = self.friction_rate(q0)
        limit = EXPLICIT_LIMITS[self.integrator]
        if rate * h > limit:
            needed = int(np.ceil(rate * period / limit))
            raise ConfigurationError(
                "integrator",
                f"the URDF's joint friction makes {self.robot.name}'s plant stiff: its fastest rate "
                f"is {rate:.3g} 1/s, so {self.integrator} at h = {h:.3g} s has λ·h = {rate * h:.3g} > "
                f"{limit}; use integrator = 'implicit', or substeps >= {needed}",
            )

    def applied_torque(self, tau: np.ndarray) -> tuple[np.ndarray, bool]:
        """The torque the actuators deliver (clipped to the effort limits) and whether it was clipped."""
        if not self.saturate:
            return tau, False
        clipped = np.clip(tau, -self._limits, self._limits)
        return clipped, bool(np.any(clipped != tau))

    def _with_payload(self, model):
        """A copy of ``model`` with the payload as a point mass at the tool frame."""
        frame = model.frames[self.robot.tool_frame_id]
        heavier = model.copy()
        point = pin.Inertia(self.payload_mass, frame.placement.translation, np.zeros((3, 3)))
        heavier.inertias[frame.parentJoint] = heavier.inertias[frame.parentJoint] + point
        return heavier, heavier.createData()

    def _acceleration(self, q, qd, tau, model=None, data=None):
        if self._friction:
            tau = tau - self.robot.friction(qd)
        return pin.aba(model or self._model, data or self._data, q, qd, tau)

    def step(
        self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray, period: float, time: float = 0.0
    ):
        """Advance (q, q̇) over one control period [s] from ``time`` [s] with τ held; new (q, q̇)."""
        h = period / self.substeps
        accel = self._acceleration
        if self._payload is not None and time >= self.payload_time:
            model, data = self._payload

            def accel(q, qd, tau):
                return self._acceleration(q, qd, tau, model, data)

        for _ in range(self.substeps):
            if self.integrator != "rk4":  # euler, or implicit (friction inside the ABA solve)
                qd = qd + h * accel(q, qd, tau)
                q = q + h * qd
                continue
            a1 = accel(q, qd, tau)
            v2 = qd + 0.5 * h * a1
            a2 = accel(q + 0.5 * h * qd, v2, tau)
            v3 = qd + 0.5 * h * a2
            a3 = accel(q + 0.5 * h * v2, v3, tau)
            v4 = qd + h * a3
            a4 = accel(q + h * v3, v4, tau)
            q = q + (h / 6.0) * (qd + 2.0 * v2 + 2.0 * v3 + v4)
            qd = qd + (h / 6.0) * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        return q, qd


@dataclass
class SimulationLog:
    """Everything recorded during a run, one row per control instant (the last row: final state).

    Attributes:
        t: Times [s], shape (N,).
        q: Joint positions [rad], (N, n).  qd: joint velocities [rad/s], (N, n).
        x: Task coordinates [m], (N, m).  xd: desired task coordinates [m], (N, m).
        tau: Torque applied over [t_k, t_k+1) [N·m], (N, n) (the last row repeats the one before).
        saturated: Whether the commanded torque was clipped at step k, (N,).
        diagnostics: The controller's per-step quantities (for the neural controller e, s, u and
            theta_norm), each (N, size) or (N,).
        task_values: The task's per-step quantities (for the augmented task h and the criterion's
            value), each (N, size) or (N,).
        omega: Ω(q) = ½qᵀq [rad²], (N,).
        metadata: Scenario, robot and controller description (JSON-serialisable).
        status: ``"complete"``, ``"interrupted"`` (Ctrl-C) or ``"diverged"``.
        snapshots: Where asked for, the controller's state at sampled times: ``t`` (K,) and
            ``state`` (K, dim).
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

    def __post_init__(self):
        if self.omega is None:
            self.omega = 0.5 * np.sum(self.q**2, axis=1)

    @property
    def e(self) -> np.ndarray:
        """Tracking error x − x_d [m], (N, m)."""
        return self.x - self.xd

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

    def rms_error(self, last: float = 5.0) -> float:
        """RMS of the tool-position error ‖x − x_d‖ over the last ``last`` seconds [m]."""
        error = self.e[self.window(last)]
        return float(np.sqrt(np.mean(np.sum(error**2, axis=1))))

    def summary(self, last: float = 5.0) -> dict:
        """The run's metrics as a JSON-serialisable dict."""
        norm = np.linalg.norm(self.e, axis=1)
        summary = {
            "status": self.status,
            "duration_s": self.duration,
            "steps": int(self.t.size - 1),
            f"rms_error_last_{last:g}s_m": self.rms_error(last),
            "peak_error_m": float(norm.max()),
            "final_error_m": float(norm[-1]),
            "peak_torque_Nm": float(np.abs(self.tau).max()),
            "saturated_steps": int(self.saturated.sum()),
            "omega_mean": float(self.omega.mean()),
            "omega_final": float(self.omega[-1]),
        }
        if self.theta_norm is not None:
            window = self.window(last)
            start = float(self.theta_norm[window][0])
            summary.update(
                theta_norm_final=float(self.theta_norm[-1]),
                theta_norm_growth_last_window=float(self.theta_norm[-1] / start - 1.0)
                if start
                else 0.0,
            )
        if self.h is not None:
            h_norm = np.linalg.norm(self.h, axis=1)
            summary.update(
                h_final_abs=float(h_norm[-1]),
                h_max_abs_last_window=float(h_norm[self.window(last)].max()),
                criterion_mean=float(self.task_values["criterion"].mean()),
            )
        summary.update({k: v for k, v in self.metadata.items() if k == "wall_time_s"})
        return summary

    # ----------------------------------------------------------------- files

    def save(self, path: str | Path) -> tuple[Path, Path]:
        """Write ``<path>.npz`` (arrays) and ``<path>.json`` (summary and metadata), atomically.

        Each file is written to a temporary name in the same folder and then renamed, so an
        interrupted save never leaves a torn file. Returns the two paths.
        """
        base = Path(path)
        base = base.with_suffix("") if base.suffix in (".npz", ".json") else base
        base.parent.mkdir(parents=True, exist_ok=True)
        arrays = {
            "t": self.t, "q": self.q, "qd": self.qd, "x": self.x, "xd": self.xd,
            "tau": self.tau, "saturated": self.saturated, "omega": self.omega,
        }  # fmt: skip
        arrays.update({f"diag_{k}": v for k, v in self.diagnostics.items()})
        arrays.update({f"task_{k}": v for k, v in self.task_values.items()})
        arrays.update({f"snap_{k}": v for k, v in self.snapshots.items()})
        npz_path, json_path = base.with_suffix(".npz"), base.with_suffix(".json")
        with _AtomicFile(npz_path, "wb") as handle:
            np.savez(handle, **arrays)
        document = {"summary": self.summary(), "metadata": self.metadata, "status": self.status}
        with _AtomicFile(json_path, "w") as handle:
            json.dump(document, handle, indent=2, default=_json_default)
        return npz_path, json_path

    @classmethod
    def load(cls, path: str | Path) -> SimulationLog:
        """Read a log written by :meth:`save` (give either file or the common stem).

        Raises:
            NnacError: if the files are missing or not an nnac log.
        """
        base = Path(path)
        base = base.with_suffix("") if base.suffix in (".npz", ".json") else base
        npz_path, json_path = base.with_suffix(".npz"), base.with_suffix(".json")
        if not npz_path.is_file():
            raise NnacError(f"{npz_path}: no such log file")
        try:
            with np.load(npz_path, allow_pickle=False) as data:
                arrays = {k: data[k] for k in data.files}
            document = json.loads(json_path.read_text()) if json_path.is_file() else {}
            diagnostics = {k[5:]: v for k, v in arrays.items() if k.startswith("diag_")}
            task_values = {k[5:]: v for k, v in arrays.items() if k.startswith("task_")}
            snapshots = {k[5:]: v for k, v in arrays.items() if k.startswith("snap_")}
            return cls(
                t=arrays["t"], q=arrays["q"], qd=arrays["qd"], x=arrays["x"], xd=arrays["xd"],
                tau=arrays["tau"], saturated=arrays["saturated"], omega=arrays["omega"],
                diagnostics=diagnostics, task_values=task_values,
                metadata=document.get("metadata", {}),
                status=document.get("status", "complete"), snapshots=snapshots,
            )  # fmt: skip
        except Exception as error:  # zip, pickle, JSON and shape errors all mean the same here
            raise NnacError(
                f"{npz_path}: not a readable nnac log ({type(error).__name__}: {error})"
            ) from None


class _AtomicFile:
    """Open a temporary file beside ``path``; rename it onto ``path`` only once fully written."""

    def __init__(self, path: Path, mode: str):
        self.path, self.mode = path, mode

    def __enter__(self):
        fd, self.tmp = tempfile.mkstemp(dir=self.path.parent, prefix=f".{self.path.name}.")
        self.handle = os.fdopen(fd, self.mode)
        return self.handle

    def __exit__(self, kind, value, traceback):
        self.handle.close()
        if kind is None:
            os.chmod(self.tmp, 0o644)  # mkstemp makes it private; a log is an ordinary file
            os.replace(self.tmp, self.path)
        else:
            os.unlink(self.tmp)
        return False


def _json_default(value):
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"cannot serialise {type(value).__name__}")


class _Progress:
    """A one-line progress bar on stderr, shown only once a run has taken ``after`` s of wall time."""

    def __init__(self, total_time: float, enabled: bool, after: float = 2.0):
        self.total, self.enabled, self.after = total_time, enabled, after
        self.start = wallclock.perf_counter()
        self.shown = False

    def update(self, sim_time: float) -> None:
        if not self.enabled:
            return
        elapsed = wallclock.perf_counter() - self.start
        if elapsed < self.after:
            return
        fraction = min(sim_time / self.total, 1.0)
        bar = "#" * int(30 * fraction)
        sys.stderr.write(
            f"\r  [{bar:<30}] {sim_time:7.2f}/{self.total:.2f} s sim, {elapsed:5.1f} s wall"
        )
        sys.stderr.flush()
        self.shown = True

    def close(self) -> None:
        if self.shown:
            sys.stderr.write("\n")


def simulate(
    task: Task,
    controller: Controller,
    q0,
    qd0=None,
    duration: float = 20.0,
    period: float = 1e-3,
    plant: Plant | None = None,
    progress: bool = False,
    metadata: dict | None = None,
    observer=None,
    observer_rate: float = 30.0,
    observer_errors: str = "continue",
    velocity_noise: float = 0.0,
    noise_seed: int = 0,
    snapshot_every: float | None = None,
) -> SimulationLog:
    """Run the closed loop and return its log.

    Args:
        task: What is controlled and its desired trajectory.
        controller: Any :class:`Controller`; it is reset for this run.
        q0: Initial joint positions [rad], shape (n,).  qd0: initial velocities [rad/s] (zero).
        duration: Simulated time [s], > 0.
        period: Control period dt [s], > 0; the torque is held over each period.
        plant: The simulated arm (RK4, effort limits applied) by default.
        progress: Show a progress bar on stderr once the run takes more than 2 s of wall time.
        metadata: Extra entries for the log's metadata.
        observer: ``callback(t, q, task_values)`` called ``observer_rate`` times per simulated
            second (a live viewer, see :meth:`nnac.visualization.Viewer.observer`); it may sleep to
            pace the run, and only reads.
        observer_errors: If the observer raises: ``"continue"`` (warn once and run on without it)
            or ``"stop"`` (end the run there, as for Ctrl-C, and re-raise).
        velocity_noise: Standard deviation of white noise on the q̇ the controller measures
            [rad/s] (the plant and the log keep the true q̇); seeded by ``noise_seed``.
        snapshot_every: Record the controller's internal state (:meth:`Controller.state`: the
            network weights, a parameter estimate) every this many seconds, for diagnostics.

    Returns:
        The log; ``status`` is ``"interrupted"`` if Ctrl-C stopped the run (the log keeps what ran).

    Raises:
        SimulationDivergedError: on a non-finite or runaway state, torque or weight; its ``log``
            attribute holds the run up to the last finite step.
        ConfigurationError / ShapeError / TrajectoryError: for bad input, before the run starts.
    """
    robot = task.robot
    q0 = robot.check_configuration(q0, "q0")
    qd0 = np.zeros(robot.n) if qd0 is None else robot.check_configuration(qd0, "qd0")
    for name, value in (("duration", duration), ("period", period)):
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            raise ConfigurationError(name, f"must be > 0 s, got {value!r}")
    if period > duration:
        raise ConfigurationError("period", f"{period} s is longer than the run ({duration} s)")
    if observer_errors not in ("continue", "stop"):
        raise ConfigurationError(
            "observer_errors", f"must be 'continue' or 'stop', got {observer_errors!r}"
        )
    if not (math.isfinite(velocity_noise) and velocity_noise >= 0):
        raise ConfigurationError("velocity_noise", f"must be >= 0 rad/s, got {velocity_noise!r}")
    plant = plant or Plant(robot)
    steps = round(duration / period)
    times = np.arange(steps + 1) * period
    desired = task.desired(times)
    n, m = robot.n, task.dimension
    plant.prepare(q0, period)
    task.reset(q0)
    controller.reset(n, m, period, task.row_gains())
    stiffness = check_loop(task, controller, q0, period)

    fields = controller.diagnostic_fields()
    width = _width(fields)
    log_q, log_qd = np.empty((steps + 1, n)), np.empty((steps + 1, n))
    tool = task.tool_dimension
    log_x, log_tau = np.empty((steps + 1, tool)), np.empty((steps + 1, n))
    log_diag = np.empty((steps + 1, width))
    task_fields = task.log_fields()
    log_task = np.empty((steps + 1, _width(task_fields)))
    saturated = np.zeros(steps + 1, dtype=bool)
    log_q[0], log_qd[0] = q0, qd0
    xd, xd_dot, xd_ddot = desired

    observe_every = max(1, round(1.0 / (observer_rate * period))) if observer is not None else 0
    noise = (
        np.random.default_rng(noise_seed).normal(0.0, velocity_noise, (steps + 1, n))
        if velocity_noise > 0
        else None
    )
    snap_every = 0 if snapshot_every is None else max(1, round(snapshot_every / period))
    snap_t, snap_state = [], []
    measure, compute, step = task.measure, controller.compute, plant.step
    applied = plant.applied_torque
    bar = _Progress(duration, progress)
    status, failure, observer_failure = "complete", None, None
    q, qd = q0, qd0
    start = wallclock.perf_counter()
    k = done = 0  # rows 0..done-1 of the log are complete
    try:
        for k in range(steps + 1):
            x, jacobian = measure(q)
            log_x[k] = x[:tool]
            log_task[k] = task.log_vector
            measured = qd if noise is None else qd + noise[k]
            if snap_every and k % snap_every == 0:
                snap_t.append(k * period)
                snap_state.append(controller.state())
            tau = compute(TaskSignals(q, measured, x, jacobian, xd[k], xd_dot[k], xd_ddot[k]))
            log_diag[k] = controller.diagnostic_vector
            tau, saturated[k] = applied(tau)
            log_tau[k] = tau
            if not math.isfinite(tau.sum()):
                what, stiff = "the controller returned a non-finite torque", True
                if not (np.all(np.isfinite(x)) and np.all(np.isfinite(jacobian))):
                    what, stiff = (
                        (
                            f"the task's coordinates or Jacobian became non-finite at q = "
                            f"{np.round(q, 4).tolist()} (for strategy 2: is the criterion defined "
                            "there, e.g. inside its joint-limit barrier?)"
                        ),
                        False,
                    )
                failure = _diagnose(k * period, what, log_diag[k], fields, stiffness, stiff)
                break
            done = k + 1
            if observe_every and k % observe_every == 0:
                try:
                    observer(
                        k * period,
                        q,
                        {
                            name: v[0]
                            for name, v in _unpack(log_task[k : k + 1], task_fields).items()
                        },
                    )
                except Exception as error:  # the viewer is optional: never lose the run to it
                    if observer_errors == "stop":
                        status = "interrupted"
                        observer_failure = error
                        break
                    warnings.warn(
                        f"the viewer failed and is left out: {error}", NnacWarning, stacklevel=2
                    )
                    observe_every = 0
            if k == steps:
                break
            q, qd = step(q, qd, tau, period, k * period)
            if not (math.isfinite(q.sum()) and math.isfinite(qd.sum())):
                failure = _diagnose(
                    (k + 1) * period,
                    "the joint state became non-finite",
                    log_diag[k],
                    fields,
                    stiffness,
                )
                break
            if np.abs(qd).max() > RUNAWAY_SPEED:
                failure = _diagnose(
                    (k + 1) * period,
                    f"a joint speed exceeded {RUNAWAY_SPEED:g} rad/s",
                    log_diag[k],
                    fields,
                    stiffness,
                )
                break
            log_q[k + 1], log_qd[k + 1] = q, qd
            if k % 1000 == 0:
                bar.update(k * period)
    except KeyboardInterrupt:
        status = "interrupted"
    except NnacError as error:  # the task or controller refused mid-run: keep what ran
        failure = SimulationDivergedError(k * period, str(error))
    finally:
        bar.close()
    wall = wallclock.perf_counter() - start
    info = {
        "robot": robot.name,
        "urdf": str(robot.urdf_path.resolve()),
        "tool_frame": robot.tool_frame,
        "axes": robot.axes,
        "joint_names": list(robot.joint_names),
        "q0": q0.tolist(),
        "duration_s": duration,
        "period_s": period,
        "integrator": plant.integrator,
        "substeps": plant.substeps,
        "task": task.to_dict(),
        "controller": controller.to_dict(),
        "wall_time_s": wall,
    }
    if stiffness is not None:
        info["loop_rate_per_s"] = stiffness.rate
    info.update(metadata or {})
    rows = max(done, 1)  # only complete rows; never the unwritten rest of the buffers
    log = SimulationLog(
        t=times[:rows], q=log_q[:rows], qd=log_qd[:rows], x=log_x[:rows], xd=xd[:rows, :tool].copy(),
        tau=log_tau[:rows], saturated=saturated[:rows],
        diagnostics=_unpack(log_diag[:rows], fields), task_values=_unpack(log_task[:rows], task_fields),
        metadata=info, status=status,
    )  # fmt: skip
    kept = [i for i, t in enumerate(snap_t) if t <= log.t[-1] + 1e-12]  # rows the log still has
    if kept:
        log.snapshots = {"t": np.array(snap_t)[kept], "state": np.array(snap_state)[kept]}
    if failure is not None:
        log.status = "diverged"
        failure.log = log
        raise failure
    if observer_failure is not None:
        raise ViewerStoppedError(log, observer_failure)
    return log


class ViewerStoppedError(NnacError):
    """The run stopped because its viewer failed (``observer_errors="stop"``).

    Attributes:
        log: The run up to the stop.
    """

    def __init__(self, log: SimulationLog, cause: Exception):
        self.log = log
        super().__init__(
            f"the run stopped at t = {log.t[-1]:.3f} s because the viewer failed: {cause}"
        )


def check_loop(task: Task, controller: Controller, q0: np.ndarray, period: float):
    """Refuse gains the digital loop cannot hold; warn near the limit. Returns the LoopStiffness.

    The controller must have been reset for this task and period.

    Raises:
        ConfigurationError: above λ·dt = 2, with the figure, the joint and what to change.
    """
    damping = controller.feedback_damping()
    _, jacobian = task.measure(q0)
    task.reset(q0)  # measure may have advanced the task's state (the aligned null space)
    joint = controller.joint_damping(q0, jacobian)
    if joint is not None:
        stiffness = joint_loop_stiffness(task.robot, joint, q0, period)
    elif damping is not None:
        stiffness = loop_stiffness(task.robot, jacobian, damping, q0, period)
    else:
        return None
    if stiffness.product > UNSTABLE:
        raise ConfigurationError(
            "gains",
            f"too stiff for the control period: {stiffness.describe()}; "
            f"{stiffness.advice(task.tool_dimension)}",
        )
    if stiffness.product > MARGINAL:
        warnings.warn(
            f"gains close to what the control period can hold: {stiffness.describe()}; "
            f"{stiffness.advice(task.tool_dimension)}",
            NnacWarning,
            stacklevel=3,
        )
    return stiffness


def _width(fields: dict[str, int | None]) -> int:
    return sum(1 if size is None else size for size in fields.values())


def _unpack(block: np.ndarray, fields: dict[str, int | None]) -> dict[str, np.ndarray]:
    """Split a (N, width) block into named arrays: (N, size), or (N,) for a scalar (size None)."""
    out, offset = {}, 0
    for name, size in fields.items():
        if size is None:
            out[name] = block[:, offset].copy()
            offset += 1
        else:
            out[name] = block[:, offset : offset + size].copy()
            offset += size
    return out


def _diagnose(
    time: float,
    what: str,
    diag_row: np.ndarray,
    fields: dict[str, int],
    stiffness: LoopStiffness | None,
    stiff: bool = True,
) -> SimulationDivergedError:
    """A divergence error with the likely cause spelt out."""
    hints = []
    if "theta_norm" in fields:
        offset = 0
        for name, size in fields.items():
            if name == "theta_norm":
                hints.append(f"‖θ̂‖ = {diag_row[offset]:.3g}")
            offset += 1 if size is None else size
    if stiff and stiffness is not None:
        hints.append(f"at the start {stiffness.describe()}")
    if stiff:
        hints.append(
            "likely gains too stiff for the control period (lower K_v, Λ or Γ, or shorten the "
            "period) or a singular configuration"
        )
    return SimulationDivergedError(time, f"{what}; " + "; ".join(hints))
