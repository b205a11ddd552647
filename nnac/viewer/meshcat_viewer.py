"""Meshcat views of a run: live in the browser, replayed from a log, or exported as an offline page.

The viewer is the last stage of the data flow (robot → task signals → controller → τ → plant → log →
viewer): it only reads joint positions and logged values. What it draws is
:class:`~nnac.viewer.scene.ArmScene`'s; :class:`Viewer` adds the Meshcat server (a child process,
:mod:`nnac.viewer.meshcat_process`), the pace of a live run or a replay, and a notebook cell.

A live viewer needs a Meshcat server; without one (meshcat missing, the port taken, no network
socket) :class:`Viewer` raises :class:`ViewerError` and the simulation itself never depends on it.
An exported page (:meth:`Viewer.export_html`, :func:`nnac.viewer.page.export_page`) needs none.
"""

from __future__ import annotations

import contextlib
import io
import math
import time
from pathlib import Path

import numpy as np

from nnac.exceptions import ViewerError
from nnac.model.robot import Robot
from nnac.sim.log import SimulationLog
from nnac.sim.observer import Observer
from nnac.viewer.meshcat_process import LOOPBACK, MeshcatServer, server_errors
from nnac.viewer.page import export_page
from nnac.viewer.scene import FRAME_RATE, ArmScene

#: Seconds a Meshcat request may take before the server counts as gone.
REQUEST_TIMEOUT = 5.0


class Viewer(ArmScene):
    """The arm in Meshcat, live, with its desired path, the tool's trace and, for strategy 2, h and Ω.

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
            import zmq
        except ImportError as error:
            raise ViewerError(f"the viewer needs meshcat: {error}") from None
        self.server = MeshcatServer(port, host=host)
        try:
            with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints the URL; nnac does
                visualizer = meshcat.Visualizer(zmq_url=self.server.zmq_url)
            # a request to a dead server must fail, not hang the simulation
            visualizer.window.zmq_socket.setsockopt(zmq.RCVTIMEO, int(REQUEST_TIMEOUT * 1000))
            visualizer.window.zmq_socket.setsockopt(zmq.LINGER, 0)
            super().__init__(robot, visualizer)
        except ViewerError:
            self.server.close()
            raise
        except Exception as error:  # zmq and meshcat raise assorted errors
            self.server.close()
            raise ViewerError(f"cannot load {robot.name} into Meshcat: {error}") from None
        self._pace_start: float | None = None

    @property
    def url(self) -> str:
        """Where to point a browser."""
        return self.server.web_url

    def jupyter_cell(self, height: int = 400):
        """The live viewer in a notebook cell (an ``IPython.display.HTML`` iframe of :attr:`url`),
        ``height`` pixels tall; make it the cell's last expression.

        The iframe points at this machine's server (127.0.0.1): it shows only where the browser
        runs on the kernel's machine. With a remote kernel (JupyterHub, Colab, a container) show a
        run with :func:`nnac.show` instead, which embeds the scene in the notebook.
        """
        return self.meshcat.jupyter_cell(height=height)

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
        rows = self.start_replay(log)
        self._pace_start = None
        h = log.h
        criterion = log.task_values.get("criterion")
        for k in rows:
            self.show(log.q[k], None if h is None else h[k],
                      None if criterion is None else criterion[k], self.logged_pose(log, k))  # fmt: skip
            self._pace(float(log.t[k]), speed)

    def export_html(self, log: SimulationLog, path: str | Path) -> Path:
        """Write the run as a self-contained HTML page with a Meshcat animation that plays offline
        (built with no server: :func:`nnac.viewer.page.export_page`; the live scene is untouched).

        Raises:
            ViewerError: if the log is of another robot.
            ConfigurationError: a path with a control character (before anything is drawn).
            OSError: a page that cannot be written there (a folder in the way, a full disk).
        """
        self.check_log(log)
        return export_page(self.robot, log, path)

    def close(self) -> None:
        """Stop the Meshcat server."""
        self.server.close()

    def __enter__(self) -> Viewer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
