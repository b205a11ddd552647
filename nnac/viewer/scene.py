"""The arm and what is drawn around it, in a Meshcat scene tree: a live server's or a page's.

:class:`ArmScene` draws the arm from its URDF visuals (meshes where the URDF has them, the URDF's
boxes, cylinders and spheres otherwise), the desired path, the tool's actual trace, the scenario's
obstacles (semi-transparent purple: :mod:`nnac.viewer.obstacles`), and for strategy 2 two bars
beside the base: Ω (grey, its height) and |h| (orange, its height), so that the optimisation can be
watched. For a pose task it also draws the tool's frame and the desired frame as triads (x red,
y green, z blue; the desired one half as long) and a red bar of the orientation error's angle
(5 cm per degree).

The geometry of each link hangs under one Meshcat node per joint, so one update sends one transform
per joint rather than one per visual. The scene only draws: it sends its commands to whatever
``meshcat.Visualizer`` it is given, the live viewer's (:class:`~nnac.viewer.meshcat_viewer.Viewer`,
through a server) or a page's (:mod:`nnac.viewer.page`, recorded with no server); for a page the
meshes are compacted (:mod:`nnac.viewer.compact_mesh`).
"""

from __future__ import annotations

import warnings

import coal
import numpy as np
import pinocchio as pin

from nnac.checks import shown
from nnac.exceptions import ViewerError
from nnac.model.orientation import desired_rotation
from nnac.model.reach import reach
from nnac.model.robot import Robot
from nnac.sim.log import SimulationLog
from nnac.viewer.camera import aim_camera
from nnac.viewer.compact_mesh import CELL_SHARE, bvh_arrays, compact_mesh
from nnac.viewer.obstacles import NODE, draw_obstacles, logged_obstacles

#: Frames per second of simulated time sent to the viewer (live) or to an exported animation.
FRAME_RATE = 30.0
#: Points per Meshcat object of the tool's trace: an update resends only the newest chunk.
TRACE_CHUNK = 100
#: The trace is redrawn every this many frames (packing its points costs more than moving the arm).
TRACE_EVERY = 3
#: Length of the tool frame's triad as a share of the arm's reach, and the error bar's scale.
TRIAD_SHARE = 0.15
ERROR_BAR_PER_DEGREE = 0.05  # [m/°]
#: The node everything nnac draws hangs under.
ROOT = "nnac"
_ROOT = ROOT


#: The bars beside the base: colour (0xRRGGBB) and x offset [m] of each (a unit box scaled in z).
BARS = {"omega": (0xAAAAAA, -0.25), "h": (0xFF7F0E, -0.35), "orientation": (0xD62728, -0.45)}


def bar_heights(h: np.ndarray | None, omega: float | None) -> dict[str, float]:
    """The heights [m] of the Ω bar (Ω itself) and the h bar (20·|h|), for those given."""
    heights = {}
    if omega is not None:
        heights["omega"] = float(omega)
    if h is not None:
        heights["h"] = float(np.linalg.norm(h)) * 20.0
    return heights


def orientation_bar(rotation: np.ndarray, desired: np.ndarray) -> float:
    """The orientation error bar's height [m]: 5 cm per degree between the tool's ``rotation``
    (3, 3) and the desired pose ``desired`` (4, 4)."""
    angle = np.degrees(np.linalg.norm(pin.log3(rotation @ desired[:3, :3].T)))
    return ERROR_BAR_PER_DEGREE * float(angle)


def bar_transform(name: str, height: float) -> np.ndarray:
    """The (4, 4) transform of bar ``name`` at ``height`` [m] (kept within 1 mm – 2 m): the unit
    box scaled to that height, standing on the floor at its offset."""
    height = max(min(height, 2.0), 1e-3)
    transform = np.diag([1.0, 1.0, height, 1.0])
    transform[:3, 3] = [BARS[name][1], 0.0, height / 2]
    return transform


def _scaled(transform: np.ndarray, scale: np.ndarray) -> np.ndarray:
    out = transform.copy()
    out[:3, :3] = out[:3, :3] * np.asarray(scale)[None, :]
    return out


def _colour(rgba) -> int:
    """An RGBA in [0, 1] as meshcat's 0xRRGGBB."""
    red, green, blue = (round(255 * min(max(float(c), 0.0), 1.0)) for c in rgba[:3])
    return (red << 16) | (green << 8) | blue


class ArmScene:
    """The arm of ``robot`` drawn into ``meshcat`` (a :class:`meshcat.Visualizer`), with its desired
    path, the tool's trace and, for strategy 2, h and Ω.

    Args:
        robot: The arm to draw.
        meshcat: Where the commands go: a server's visualizer, or a page's recorded one.
        compact: Draw each URDF mesh compacted to a grid of 1/200 of the arm's reach
            (:func:`~nnac.viewer.compact_mesh.compact_mesh`) in the URDF's colour, rather than
            from its file (a page's choice: a COLLADA file's own colours are lost).

    Raises:
        ViewerError: if the URDF's visuals cannot be loaded (or, live, sent), in one line.
    """

    def __init__(self, robot: Robot, meshcat, compact: bool = False):
        from pinocchio.visualize import MeshcatVisualizer  # meshcat, the viewer's own dependency

        self.robot = robot
        self.meshcat = meshcat
        try:
            self._load(MeshcatVisualizer, compact)
        except ViewerError:
            raise
        except Exception as error:  # a URDF's visuals refused; Pinocchio, coal, meshcat, zmq
            raise ViewerError(f"cannot load {robot.name} into Meshcat: {error}") from None
        self._data = robot.model.createData()
        self._trace: list[np.ndarray] = []
        self._bars: set[str] = set()
        self._pose_path = None  # a pose task's desired trajectory, for the desired frame live
        self.pose = robot.orientation == "full"
        if self.pose:
            self._draw_triads()

    def _load(self, visualizer_class, compact: bool) -> None:
        import meshcat.geometry as mg

        geometry = self.robot.visual_geometry()
        cell = CELL_SHARE * reach(self.robot)[1]
        compacted = set()

        class JointNodes(visualizer_class):
            def getViewerNodeName(self, geometry_object, geometry_type):  # noqa: N802 (Pinocchio's)
                return f"{_ROOT}/robot/joint{geometry_object.parentJoint}/{geometry_object.name}"

            def loadViewerGeometryObject(self, geometry_object, geometry_type, color=None):  # noqa: N802
                mesh = geometry_object.geometry
                if not (compact and isinstance(mesh, coal.BVHModelBase) and mesh.num_tris):
                    return super().loadViewerGeometryObject(geometry_object, geometry_type, color)
                vertices, faces = compact_mesh(*bvh_arrays(mesh), cell)
                rgba = geometry_object.meshColor
                material = mg.MeshPhongMaterial(color=_colour(rgba))
                if float(rgba[3]) < 1.0:
                    material.transparent, material.opacity = True, float(rgba[3])
                node = self.viewer[self.getViewerNodeName(geometry_object, geometry_type)]
                node.set_object(mg.TriangularMeshGeometry(vertices, faces), material)
                compacted.add(geometry_object.name)

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # Pinocchio warns about geometry Meshcat cannot show
            visualizer = JointNodes(self.robot.model, None, geometry)
            visualizer.initViewer(viewer=self.meshcat)
            visualizer.loadViewerModel(rootNodeName=f"{_ROOT}/robot")
        for item in geometry.geometryObjects:
            node = self.meshcat[f"{_ROOT}/robot/joint{item.parentJoint}/{item.name}"]
            # coal's vertices carry the URDF's scale already; a mesh file's need it here
            scale = np.ones(3) if item.name in compacted else item.meshScale
            node.set_transform(_scaled(item.placement.homogeneous, scale))
        self.joints = sorted({item.parentJoint for item in geometry.geometryObjects} - {0})
        if not geometry.ngeoms:
            self.joints = list(range(1, self.robot.model.njoints))
            self._draw_skeleton()
        aim_camera(self.meshcat, self.robot, _ROOT)

    def _draw_skeleton(self) -> None:
        """Spheres at the joints, for a URDF with no visuals at all."""
        import meshcat.geometry as mg

        for joint in self.joints:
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
        self.draw_line("desired", points, 0x111111)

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

    def draw_line(self, name: str, points: np.ndarray, colour: int) -> None:
        """A line through ``points`` [m] (N, 3) under ``/nnac/<name>``, in ``colour`` (0xRRGGBB)."""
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
        for joint in self.joints:
            self.meshcat[f"{_ROOT}/robot/joint{joint}"].set_transform(data.oMi[joint].homogeneous)
        tool = pin.updateFramePlacement(model, data, self.robot.tool_frame_id)
        self._trace.append(tool.translation.copy())
        if self.pose:
            self._show_frames(tool, desired)
        count = len(self._trace)
        if count > 1 and count % TRACE_EVERY == 0:
            chunk = (count - 2) // TRACE_CHUNK  # chunks overlap by one point, so the line is whole
            start = chunk * TRACE_CHUNK
            self.draw_line(f"trace/{chunk}", np.array(self._trace[start:]), 0x1F77B4)
        for name, height in bar_heights(h, omega).items():
            self._bar(name, height)

    def _show_frames(self, tool: pin.SE3, desired: np.ndarray | None) -> None:
        self.meshcat[f"{_ROOT}/frames/tool"].set_transform(tool.homogeneous)
        if desired is None:
            return
        self.meshcat[f"{_ROOT}/frames/desired"].set_transform(desired)
        self._bar("orientation", orientation_bar(tool.rotation, desired))

    def desired_pose(self, t: float) -> np.ndarray | None:
        """The desired tool pose at t [s] of the trajectory :meth:`show_desired_path` drew, as a
        (4, 4) transform; None for a position task or before a path is drawn."""
        if self._pose_path is None:
            return None
        target = self._pose_path.at(t).position
        return pin.SE3(pin.exp3(target[3:]), target[:3]).homogeneous

    def _bar(self, name: str, height: float) -> None:
        import meshcat.geometry as mg

        node = self.meshcat[f"{_ROOT}/indicators/{name}"]
        if name not in self._bars:
            colour = BARS[name][0]
            node.set_object(mg.Box([0.05, 0.05, 1.0]), mg.MeshPhongMaterial(color=colour))
            self._bars.add(name)
        node.set_transform(bar_transform(name, height))

    def check_log(self, log: SimulationLog) -> None:
        """Refuse a log of another robot (other joints).

        Raises:
            ViewerError: naming both robots and their joints.
        """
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
        rows = np.arange(0, log.t.size, stride)
        return rows if rows[-1] == log.t.size - 1 else np.append(rows, log.t.size - 1)  # the end

    def start_replay(self, log: SimulationLog) -> np.ndarray:
        """Check the log is this robot's, draw its desired path and its obstacles (where it has
        some), clear the trace; the frame rows."""
        self.check_log(log)
        obstacles = logged_obstacles(log.metadata)
        if obstacles:
            self.show_obstacles(obstacles)
        rows = self._frames(log)
        self.set_desired_path(self._full_positions(log, rows))
        self.clear_trace()
        return rows

    def logged_pose(self, log: SimulationLog, k: int) -> np.ndarray | None:
        """Row k's desired tool pose, rebuilt from what the log keeps (x_d and e_o), or None (a
        task without a full orientation: an approach axis's two rows do not fix a frame)."""
        error = log.e_orientation
        if error is None or not self.pose:
            return None
        rotation = desired_rotation(error[k], self.robot.tool_rotation(log.q[k]))
        return pin.SE3(rotation, log.xd[k, :3].copy()).homogeneous
