"""Meshcat views of a run: live in the browser, replayed from a log, or exported as an offline page.

The viewer is the last stage of the data flow (robot → task signals → controller → τ → plant → log →
viewer): it only reads joint positions and logged values. It draws the arm from its URDF visuals
(meshes where the URDF has them, the URDF's boxes, cylinders and spheres otherwise), the desired path,
the tool's actual trace, the scenario's obstacles (semi-transparent purple:
:mod:`nnac.viewer.obstacles`), and for strategy 2 two bars beside the base: Ω (grey, its height) and
|h| (orange, its height), so that the optimisation can be watched. For a pose task it also draws the
tool's frame and the desired frame as triads (x red, y green, z blue; the desired one half as long)
and a red bar of the orientation error's angle (5 cm per degree).

The geometry of each link hangs under one Meshcat node per joint, so one update sends one transform per
joint rather than one per visual.

Everything here needs a Meshcat server; without one (meshcat missing, the port taken, no network
socket) :class:`Viewer` raises :class:`ViewerError` and the simulation itself never depends on it.
"""

from __future__ import annotations

import contextlib
import io
import math
import time
import warnings
from pathlib import Path

import numpy as np
import pinocchio as pin

from nnac.atomic import AtomicFile
from nnac.checks import checked_path, shown
from nnac.exceptions import ViewerError
from nnac.model.orientation import desired_rotation
from nnac.model.reach import reach
from nnac.model.robot import Robot
from nnac.sim.log import SimulationLog
from nnac.sim.observer import Observer
from nnac.viewer.camera import aim_camera
from nnac.viewer.meshcat_process import LOOPBACK, MeshcatServer, server_errors
from nnac.viewer.obstacles import NODE, draw_obstacles, logged_obstacles

#: Frames per second of simulated time sent to the viewer (live) or to an exported animation.
FRAME_RATE = 30.0
#: Points per Meshcat object of the tool's trace: an update resends only the newest chunk.
TRACE_CHUNK = 100
#: The trace is redrawn every this many frames (packing its points costs more than moving the arm).
TRACE_EVERY = 3
#: Seconds a Meshcat request may take before the server counts as gone.
REQUEST_TIMEOUT = 5.0
#: Length of the tool frame's triad as a share of the arm's reach, and the error bar's scale.
TRIAD_SHARE = 0.15
ERROR_BAR_PER_DEGREE = 0.05  # [m/°]
_ROOT = "nnac"


def _scaled(transform: np.ndarray, scale: np.ndarray) -> np.ndarray:
    out = transform.copy()
    out[:3, :3] = out[:3, :3] * np.asarray(scale)[None, :]
    return out


class Viewer:
    """The arm in Meshcat, with its desired path, the tool's trace and, for strategy 2, h and Ω.

    Args:
        robot: The arm to draw.
        port: The web port, 1–65535; None takes the first free one from 7000.
        host: The address the server listens on: this machine only by default; another one is
            warned about (anyone who reaches it can watch).

    Raises:
        ViewerError: if the server cannot start or the URDF's visuals cannot be loaded.
        ConfigurationError: a port outside 1–65535.
    """

    def __init__(self, robot: Robot, port: int | None = None, host: str = LOOPBACK):
        try:
            import meshcat
            from pinocchio.visualize import MeshcatVisualizer
        except ImportError as error:
            raise ViewerError(f"the viewer needs meshcat: {error}") from None
        self.robot = robot
        self.server = MeshcatServer(port, host=host)
        try:
            import zmq

            with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints the URL; nnac does
                self.meshcat = meshcat.Visualizer(zmq_url=self.server.zmq_url)
            # a request to a dead server must fail, not hang the simulation
            self.meshcat.window.zmq_socket.setsockopt(zmq.RCVTIMEO, int(REQUEST_TIMEOUT * 1000))
            self.meshcat.window.zmq_socket.setsockopt(zmq.LINGER, 0)
            self._load(MeshcatVisualizer)
        except ViewerError:
            self.server.close()
            raise
        except Exception as error:  # zmq and meshcat raise assorted errors
            self.server.close()
            raise ViewerError(f"cannot load {robot.name} into Meshcat: {error}") from None
        self._data = robot.model.createData()
        self._trace: list[np.ndarray] = []
        self._pace_start: float | None = None
        self._bars: set[str] = set()
        self._pose_path = None  # a pose task's desired trajectory, for the desired frame live
        self.pose = robot.orientation == "full"
        if self.pose:
            self._draw_triads()

    @property
    def url(self) -> str:
        """Where to point a browser."""
        return self.server.web_url

    def _load(self, visualizer_class) -> None:
        geometry = self.robot.visual_geometry()

        class JointNodes(visualizer_class):
            def getViewerNodeName(self, geometry_object, geometry_type):  # noqa: N802 (Pinocchio's)
                return f"{_ROOT}/robot/joint{geometry_object.parentJoint}/{geometry_object.name}"

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # Pinocchio warns about geometry Meshcat cannot show
            visualizer = JointNodes(self.robot.model, None, geometry)
            visualizer.initViewer(viewer=self.meshcat)
            visualizer.loadViewerModel(rootNodeName=f"{_ROOT}/robot")
        for item in geometry.geometryObjects:
            node = self.meshcat[f"{_ROOT}/robot/joint{item.parentJoint}/{item.name}"]
            node.set_transform(_scaled(item.placement.homogeneous, item.meshScale))
        self._joints = sorted({item.parentJoint for item in geometry.geometryObjects} - {0})
        if not geometry.ngeoms:
            self._joints = list(range(1, self.robot.model.njoints))
            self._draw_skeleton()
        aim_camera(self.meshcat, self.robot)

    def _draw_skeleton(self) -> None:
        """Spheres at the joints, for a URDF with no visuals at all."""
        import meshcat.geometry as mg

        for joint in self._joints:
            self.meshcat[f"{_ROOT}/robot/joint{joint}/sphere"].set_object(
                mg.Sphere(0.03), mg.MeshPhongMaterial(color=0x3366CC)
            )

    def _draw_triads(self) -> None:
        import meshcat.geometry as mg

        size = TRIAD_SHARE * reach(self.robot)[1]
        self.meshcat[f"{_ROOT}/frames/tool"].set_object(mg.triad(size))
        self.meshcat[f"{_ROOT}/frames/desired"].set_object(mg.triad(0.5 * size))

    # ------------------------------------------------------------------ drawing

    def _full_positions(self, log: SimulationLog, rows: np.ndarray) -> np.ndarray:
        """The desired path of a log in 3-D [m]: task axes from x_d, the others from the tool."""
        points = np.array([self.robot.tool_position(q) for q in log.q[rows]])
        for column, axis in enumerate(self.robot.axes):
            points[:, "xyz".index(axis)] = log.xd[rows, column]
        return points

    def set_desired_path(self, points: np.ndarray) -> None:
        """Draw the desired tool path, points [m] of shape (N, 3), as a black line."""
        self._line("desired", points, 0x111111)

    def show_desired_path(self, trajectory, q0: np.ndarray, duration: float) -> None:
        """Draw a desired tool path over ``duration`` [s] (sampled at 100 Hz) from q0 [rad].

        The task's axes come from the trajectory; the other coordinates stay where the tool is at q0.
        """
        times = np.arange(0.0, duration + 1e-9, 0.01)
        desired = trajectory.sample(times).position
        self._pose_path = trajectory if self.pose else None
        start = self.robot.tool_position(q0)
        points = np.tile(start, (times.size, 1))
        for column, axis in enumerate(self.robot.axes):
            points[:, "xyz".index(axis)] = desired[:, column]
        self.set_desired_path(points)

    def show_obstacles(self, obstacles) -> None:
        """Draw fixed obstacles (:class:`~nnac.model.obstacles.Obstacle`) under
        ``/nnac/obstacles/<name>``, replacing any drawn before (none: erase them)."""
        draw_obstacles(self.meshcat[f"{_ROOT}/{NODE}"], obstacles)

    def clear_trace(self) -> None:
        """Forget and erase the tool's trace."""
        self._trace = []
        self.meshcat[f"{_ROOT}/trace"].delete()

    def _line(self, name: str, points: np.ndarray, colour: int) -> None:
        import meshcat.geometry as mg

        self.meshcat[f"{_ROOT}/{name}"].set_object(
            mg.Line(mg.PointsGeometry(np.asarray(points, dtype=float).T),
                    mg.LineBasicMaterial(color=colour, linewidth=2))
        )  # fmt: skip

    def show(
        self,
        q: np.ndarray,
        h: np.ndarray | None = None,
        omega: float | None = None,
        desired: np.ndarray | None = None,
    ) -> None:
        """Place the arm at q [rad], extend the tool's trace, and update the h and Ω bars.

        Args:
            desired: For a pose task, the desired tool pose as a (4, 4) homogeneous transform
                (world, [m]): its triad and the orientation error's bar are drawn.
        """
        model, data = self.robot.model, self._data
        pin.forwardKinematics(model, data, q)
        for joint in self._joints:
            self.meshcat[f"{_ROOT}/robot/joint{joint}"].set_transform(data.oMi[joint].homogeneous)
        tool = pin.updateFramePlacement(model, data, self.robot.tool_frame_id)
        self._trace.append(tool.translation.copy())
        if self.pose:
            self._show_frames(tool, desired)
        count = len(self._trace)
        if count > 1 and count % TRACE_EVERY == 0:
            chunk = (count - 2) // TRACE_CHUNK  # chunks overlap by one point, so the line is whole
            start = chunk * TRACE_CHUNK
            self._line(f"trace/{chunk}", np.array(self._trace[start:]), 0x1F77B4)
        if omega is not None:
            self._bar("omega", float(omega), 0xAAAAAA, offset=-0.25)
        if h is not None:
            self._bar("h", float(np.linalg.norm(h)) * 20.0, 0xFF7F0E, offset=-0.35)

    def _show_frames(self, tool: pin.SE3, desired: np.ndarray | None) -> None:
        self.meshcat[f"{_ROOT}/frames/tool"].set_transform(tool.homogeneous)
        if desired is None:
            return
        self.meshcat[f"{_ROOT}/frames/desired"].set_transform(desired)
        angle = np.degrees(np.linalg.norm(pin.log3(tool.rotation @ desired[:3, :3].T)))
        self._bar("orientation", ERROR_BAR_PER_DEGREE * angle, 0xD62728, offset=-0.45)

    def desired_pose(self, t: float) -> np.ndarray | None:
        """The desired tool pose at t [s] of the trajectory :meth:`show_desired_path` drew, as a
        (4, 4) transform; None for a position task or before a path is drawn."""
        if self._pose_path is None:
            return None
        target = self._pose_path.at(t).position
        return pin.SE3(pin.exp3(target[3:]), target[:3]).homogeneous

    def _bar(self, name: str, height: float, colour: int, offset: float) -> None:
        import meshcat.geometry as mg

        node = self.meshcat[f"{_ROOT}/indicators/{name}"]
        if name not in self._bars:
            node.set_object(mg.Box([0.05, 0.05, 1.0]), mg.MeshPhongMaterial(color=colour))
            self._bars.add(name)
        height = max(min(height, 2.0), 1e-3)
        transform = np.diag([1.0, 1.0, height, 1.0])
        transform[:3, 3] = [offset, 0.0, height / 2]
        node.set_transform(transform)

    # ------------------------------------------------------------------ time

    def observer(self, speed: float = 1.0, errors: str = "continue") -> Observer:
        """An :class:`~nnac.sim.observer.Observer` for :func:`nnac.sim.simulation.simulate` that shows the
        run as it is simulated, :data:`FRAME_RATE` times per simulated second.

        Args:
            speed: Simulated seconds per wall second (1 = real time); ``math.inf`` never waits.
            errors: If showing fails: ``"continue"`` (run on without the viewer) or ``"stop"``.
        """
        if not (speed > 0):
            raise ViewerError(f"speed must be > 0, got {speed}")
        self._pace_start = None

        def callback(t: float, q: np.ndarray, task_values: dict[str, np.ndarray | float]) -> None:
            self.show(q, task_values.get("h"), task_values.get("criterion"), self.desired_pose(t))
            self._pace(t, speed)

        return Observer(callback, FRAME_RATE, errors)

    def _pace(self, t: float, speed: float) -> None:
        now = time.perf_counter()
        if self._pace_start is None:
            self._pace_start = now - t / speed if math.isfinite(speed) else now
        if math.isfinite(speed):
            delay = self._pace_start + t / speed - now
            if delay > 0:
                time.sleep(delay)

    def _check_log(self, log: SimulationLog) -> None:
        names = log.metadata.get("joint_names")
        if log.q.shape[1] != self.robot.n or (
            names is not None and list(names) != list(self.robot.joint_names)
        ):
            raise ViewerError(
                f"the log is of robot {shown(log.metadata.get('robot', '?'))} with joints {names}, "
                f"not of {shown(self.robot.name)} ({list(self.robot.joint_names)}): replay it on its own robot"
            )

    def _frames(self, log: SimulationLog) -> np.ndarray:
        if log.t.size < 2:
            return np.arange(log.t.size)
        stride = max(1, round(1.0 / (FRAME_RATE * (log.t[1] - log.t[0]))))
        return np.arange(0, log.t.size, stride)

    def _start_replay(self, log: SimulationLog) -> np.ndarray:
        """Check the log is this robot's, draw its desired path and its obstacles (where it has
        some), clear the trace; the frame rows."""
        self._check_log(log)
        obstacles = logged_obstacles(log.metadata)
        if obstacles:
            self.show_obstacles(obstacles)
        rows = self._frames(log)
        self.set_desired_path(self._full_positions(log, rows))
        self.clear_trace()
        return rows

    def play(self, log: SimulationLog, speed: float = 1.0) -> None:
        """Replay a saved run without simulating again, ``speed`` times real time.

        Raises:
            ViewerError: if the log is of another robot, the speed is not > 0, or the server is gone.
        """
        if not (speed > 0):
            raise ViewerError(f"speed must be > 0, got {speed}")
        with server_errors():
            self._play(log, speed)

    def _play(self, log: SimulationLog, speed: float) -> None:
        rows = self._start_replay(log)
        self._pace_start = None
        h = log.h
        criterion = log.task_values.get("criterion")
        for k in rows:
            self.show(log.q[k], None if h is None else h[k],
                      None if criterion is None else criterion[k], self._logged_pose(log, k))  # fmt: skip
            self._pace(float(log.t[k]), speed)

    def _logged_pose(self, log: SimulationLog, k: int) -> np.ndarray | None:
        """Row k's desired tool pose, rebuilt from what the log keeps (x_d and e_o), or None."""
        error = log.e_orientation
        if error is None:
            return None
        rotation = desired_rotation(error[k], self.robot.tool_rotation(log.q[k]))
        return pin.SE3(rotation, log.xd[k, :3].copy()).homogeneous

    def export_html(self, log: SimulationLog, path: str | Path) -> Path:
        """Write the run as a self-contained HTML page with a Meshcat animation that plays offline.

        Raises:
            ViewerError: if the log is of another robot, or the server is gone.
            ConfigurationError: a path with a control character (before anything is drawn).
            OSError: a page that cannot be written there (a folder in the way, a full disk).
        """
        path = checked_path(path, "export path")  # before anything is drawn
        with server_errors():
            return self._export_html(log, path)

    def _export_html(self, log: SimulationLog, path: str | Path) -> Path:
        import meshcat.animation

        rows = self._start_replay(log)
        self._line("trace/0", [self.robot.tool_position(q) for q in log.q[rows]], 0x1F77B4)
        self.show(log.q[0])  # the still picture before the animation starts
        animation = meshcat.animation.Animation(default_framerate=FRAME_RATE)
        data = self.robot.model.createData()
        for frame, k in enumerate(rows):
            pin.forwardKinematics(self.robot.model, data, log.q[k])
            with animation.at_frame(self.meshcat, frame) as at:
                for joint in self._joints:
                    at[f"{_ROOT}/robot/joint{joint}"].set_transform(data.oMi[joint].homogeneous)
                if self.pose:
                    tool = pin.updateFramePlacement(
                        self.robot.model, data, self.robot.tool_frame_id
                    )
                    at[f"{_ROOT}/frames/tool"].set_transform(tool.homogeneous)
                    at[f"{_ROOT}/frames/desired"].set_transform(self._logged_pose(log, k))
        self.meshcat.set_animation(animation, play=True, repetitions=1000)
        html = self.meshcat.static_html()
        path.parent.mkdir(parents=True, exist_ok=True)
        with AtomicFile(path, "w", encoding="utf-8") as handle:
            handle.write(html)
        return path

    def close(self) -> None:
        """Stop the Meshcat server."""
        self.server.close()

    def __enter__(self) -> Viewer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
