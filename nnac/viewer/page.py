"""A run as one self-contained HTML page: the Meshcat scene and its animation, built with no server.

:class:`RecordedWindow` stands where meshcat's ZMQ connection stands (``meshcat.Visualizer(window=
RecordedWindow())``) and keeps the scene tree the server would keep, so the arm is drawn by the same
:class:`~nnac.viewer.scene.ArmScene` code as the live viewer, with no process, socket or port.
:func:`run_page` draws the arm with compacted meshes, the desired path, the whole tool trace and the
obstacles, and animates the joints, the bars and a pose task's frames at about
:data:`~nnac.viewer.scene.FRAME_RATE` frames per simulated second, rather than at every control step
or by replaying in real time.

The page holds meshcat's viewer script (about 0.85 MB, the fixed part) and the scene's commands,
msgpack-encoded with single-precision floats, gzipped and base64-encoded: the browser inflates
them (``DecompressionStream``, in every browser since 2023) and applies them in order, the
animation last, once every node it moves exists. ``document.body.dataset.nnacScene`` becomes
``"ready"`` then, which a screenshot can wait for.
"""

from __future__ import annotations

import base64
import gzip
import html
import os
import re
import struct
from pathlib import Path

import meshcat.animation
import numpy as np
import pinocchio as pin

from nnac.atomic import AtomicFile
from nnac.checks import checked_path
from nnac.model.robot import Robot
from nnac.sim.log import SimulationLog
from nnac.viewer.scene import ROOT, ArmScene, bar_heights, bar_transform, orientation_bar

_PAGE = """<!DOCTYPE html>
<html>
<head><meta charset="utf-8"><title>{title}</title>
<style>body {{ margin: 0; }} #meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}</style>
</head>
<body>
<div id="meshcat-pane"></div>
<script>{viewer_script}</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
(async () => {{
  const packed = Uint8Array.from(atob("{commands}"), c => c.charCodeAt(0));
  const stream = new Blob([packed]).stream().pipeThrough(new DecompressionStream("gzip"));
  const bytes = new Uint8Array(await new Response(stream).arrayBuffer());
  const sizes = new DataView(bytes.buffer);
  // each command: its length (4 bytes, little-endian), then its msgpack bytes
  for (let at = 0; at < bytes.length; ) {{
    const size = sizes.getUint32(at, true);
    viewer.handle_command_bytearray(bytes.slice(at + 4, at + 4 + size));
    at += 4 + size;
  }}
  document.body.dataset.nnacScene = "ready";
}})();
</script>
</body>
</html>
"""


def _pack(command: dict) -> bytes:
    import umsgpack  # meshcat's own encoder

    # single precision: 4 bytes a float instead of 8, finer than a pixel at any zoom a page allows
    return umsgpack.packb(command, force_float_precision="single")


class _Node(dict):
    """One node of the recorded tree: its object, properties and transform, and its children."""

    def __init__(self):
        super().__init__()
        self.object: bytes | None = None
        self.properties: list[bytes] = []
        self.transform: bytes | None = None

    def find(self, parts: list[str]) -> _Node:
        node = self
        for part in parts:
            node = node.setdefault(part, _Node())
        return node

    def walk(self):
        yield self
        for child in self.values():
            yield from child.walk()


class RecordedWindow:
    """A meshcat window that keeps the scene instead of sending it (meshcat's server's rules: a
    new object forgets the node's properties; a delete drops the node and its children)."""

    def __init__(self):
        self.tree = _Node()
        self.animation: bytes | None = None

    def send(self, command) -> None:
        """Record one meshcat command (anything with ``lower()``: ``SetObject``, ``SetTransform``,
        ``SetProperty``, ``Delete``, ``SetAnimation``, Pinocchio's COLLADA meshes)."""
        data = command.lower()
        kind = data["type"]
        parts = [p for p in data.get("path", "").split("/") if p]
        if kind == "set_animation":
            self.animation = _pack(data)
        elif kind == "delete":
            if parts:
                self.tree.find(parts[:-1]).pop(parts[-1], None)
            else:
                self.tree = _Node()
        elif kind == "set_object":
            node = self.tree.find(parts)
            node.object, node.properties = _pack(data), []
        elif kind == "set_transform":
            self.tree.find(parts).transform = _pack(data)
        elif kind == "set_property":
            self.tree.find(parts).properties.append(_pack(data))

    def commands(self) -> list[bytes]:
        """Every command that rebuilds the scene, in order: each node's object, properties and
        transform, parents first, then the animation."""
        out = []
        for node in self.tree.walk():
            if node.object is not None:
                out.append(node.object)
            out.extend(node.properties)
            if node.transform is not None:
                out.append(node.transform)
        if self.animation is not None:
            out.append(self.animation)
        return out

    def page(self, title: str) -> str:
        """The scene as one HTML page that needs no server."""
        import meshcat

        script = Path(os.path.dirname(meshcat.__file__), "viewer", "dist", "main.min.js")
        stream = b"".join(struct.pack("<I", len(c)) + c for c in self.commands())
        packed = base64.b64encode(gzip.compress(stream, compresslevel=6, mtime=0)).decode("ascii")
        return _PAGE.format(title=html.escape(title), commands=packed,
                            viewer_script=script.read_text(encoding="utf-8"))  # fmt: skip


def page_commands(text: str) -> list[dict]:
    """The meshcat commands a page written by :meth:`RecordedWindow.page` applies, decoded, in
    order (for tests and for reading a page back).

    Raises:
        ValueError: a page that holds no nnac scene.
    """
    import umsgpack

    found = re.search(r'atob\("([A-Za-z0-9+/=]*)"\)', text)
    if found is None:
        raise ValueError("not an nnac page: no packed scene in it")
    stream = gzip.decompress(base64.b64decode(found.group(1)))
    commands, at = [], 0
    while at < len(stream):
        (size,) = struct.unpack_from("<I", stream, at)
        commands.append(umsgpack.unpackb(stream[at + 4 : at + 4 + size]))
        at += 4 + size
    return commands


def recorded_scene(robot: Robot) -> tuple[ArmScene, RecordedWindow]:
    """An :class:`ArmScene` of ``robot`` with compacted meshes, drawn into a recorder, and it."""
    import meshcat

    window = RecordedWindow()
    return ArmScene(robot, meshcat.Visualizer(window=window), compact=True), window


def _key(at, placement: pin.SE3) -> None:
    """One animation key of a node at ``placement`` (meshcat's ``set_transform`` of a frame, with
    Pinocchio's quaternion, x y z w as three.js orders it, at a tenth of the cost)."""
    at.set_property("position", "vector3", placement.translation.tolist())
    at.set_property(
        "quaternion", "quaternion", pin.Quaternion(placement.rotation).coeffs().tolist()
    )


def animate(scene: ArmScene, log: SimulationLog) -> None:
    """Draw ``log`` into ``scene`` as a page shows it: the desired path, the obstacles, the whole
    tool trace, the arm at the first row, and an animation that loops, at about
    :data:`~nnac.viewer.scene.FRAME_RATE` frames per simulated second, of the joints, the Ω and h
    bars (strategy 2), and a pose task's frames and orientation error bar.

    Raises:
        ViewerError: a log of another robot, or with unusable obstacles.
    """
    rows = scene.start_replay(log)
    robot = scene.robot
    h, criterion = log.h, log.task_values.get("criterion")
    scene.draw_line("trace/0", [robot.tool_position(q) for q in log.q[rows]], 0x1F77B4)
    # the still picture until the animation runs; it draws the bars the animation moves
    scene.show(log.q[0], None if h is None else h[0],
               None if criterion is None else criterion[0], scene.logged_pose(log, 0))  # fmt: skip
    seconds_per_frame = float(log.t[rows[1]] - log.t[rows[0]]) if rows.size > 1 else 1.0
    animation = meshcat.animation.Animation(default_framerate=1.0 / seconds_per_frame)
    data = robot.model.createData()
    for k in rows:  # the last row, after a shorter interval, at its own fraction of a frame
        pin.forwardKinematics(robot.model, data, log.q[k])
        frame = float(log.t[k] - log.t[rows[0]]) / seconds_per_frame
        with animation.at_frame(scene.meshcat, frame) as at:
            for joint in scene.joints:
                _key(at[f"{ROOT}/robot/joint{joint}"], data.oMi[joint])
            heights = bar_heights(None if h is None else h[k],
                                  None if criterion is None else criterion[k])  # fmt: skip
            if scene.pose:
                tool = pin.updateFramePlacement(robot.model, data, robot.tool_frame_id)
                desired = scene.logged_pose(log, k)
                _key(at[f"{ROOT}/frames/tool"], tool)
                _key(at[f"{ROOT}/frames/desired"], pin.SE3(desired))
                heights["orientation"] = orientation_bar(tool.rotation, desired)
            for name, height in heights.items():
                bar, node = bar_transform(name, height), at[f"{ROOT}/indicators/{name}"]
                node.set_property("position", "vector3", bar[:3, 3].tolist())
                node.set_property("scale", "vector3", np.diag(bar)[:3].tolist())
    scene.meshcat.set_animation(animation, play=True, repetitions=1000)


def run_page(robot: Robot, log: SimulationLog) -> str:
    """The run ``log`` of ``robot`` as one self-contained HTML page (no server, nothing fetched).

    Raises:
        ViewerError: a log of another robot, or with unusable obstacles.
    """
    scene, window = recorded_scene(robot)
    animate(scene, log)
    return window.page(f"nnac: {robot.name}, {log.t[-1]:.2f} s")


def export_page(robot: Robot, log: SimulationLog, path: str | Path) -> Path:
    """Write :func:`run_page` to ``path`` (atomically, its folder made); the path written.

    Raises:
        ViewerError: a log of another robot, or with unusable obstacles.
        ConfigurationError: a path with a control character (before anything is drawn).
        OSError: a page that cannot be written there (a folder in the way, a full disk).
    """
    path = checked_path(path, "export path")
    text = run_page(robot, log)
    path.parent.mkdir(parents=True, exist_ok=True)
    with AtomicFile(path, "w", encoding="utf-8") as handle:
        handle.write(text)
    return path
