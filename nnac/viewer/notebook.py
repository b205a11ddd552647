"""A run in a Jupyter notebook: the animated arm, the run's figures and its summary, with no server.

:func:`show` (``nnac.show``) turns a run's log (what ``Scenario.run()`` returns, or
``SimulationLog.load`` reads) into a :class:`RunView`, whose HTML a notebook displays: the page of
:mod:`nnac.viewer.page` in an ``<iframe srcdoc=…>`` (the scene travels inside the notebook, so it
shows from a remote kernel, JupyterHub or Colab, and in a saved notebook), the run's figures as
inline PNG images and its summary as a table. A log is shown that way by itself too
(``SimulationLog._repr_html_``, registered here: the log is a layer below the viewer and cannot
import it).

The live viewer in a notebook is :meth:`nnac.viewer.meshcat_viewer.Viewer.jupyter_cell`, an iframe
of the local server, which a remote kernel's browser cannot reach.
"""

from __future__ import annotations

import base64
import html
import tempfile
from pathlib import Path

import numpy as np

from nnac.checks import shown
from nnac.exceptions import ConfigurationError, NnacError
from nnac.model.robot import Robot
from nnac.sim import log as log_module
from nnac.sim.log import SimulationLog
from nnac.viewer.logged_robot import robot_of_log
from nnac.viewer.page import run_page

#: The iframe's height [px] unless asked otherwise.
HEIGHT = 420


class RunView:
    """A run as a notebook shows it (``_repr_html_``); :attr:`html` is the same text.

    Attributes:
        html: The whole view: the scene's iframe (where a robot was found), the figures, the table.
        page: The scene's own page (what ``--export-html`` writes), or None.
    """

    def __init__(self, html_text: str, page: str | None):
        self.html = html_text
        self.page = page

    def _repr_html_(self) -> str:
        return self.html

    def __repr__(self) -> str:
        return f"<nnac RunView: {len(self.html)} characters of HTML; display it in a notebook>"


def show(
    run: SimulationLog,
    robot: Robot | None = None,
    height: int = HEIGHT,
    figures: bool = True,
) -> RunView:
    """The run ``run`` in a notebook: its Meshcat animation (no server), figures and summary.

    Args:
        run: A run's log: what ``Scenario.run()`` or ``PreparedRun.run()`` returns, or
            ``SimulationLog.load("results/…/log.npz")``.
        robot: The arm to draw it on; None loads the one the log names (its metadata).
        height: The scene's height in the notebook [px], 100–4000.
        figures: Include the run's figures (tool path, configurations, tracking error, and h
            for strategy 2), as ``nnac run`` draws them.

    Returns:
        A :class:`RunView`: the last expression of a cell, or ``IPython.display.display(view)``.

    Raises:
        ConfigurationError: ``run`` is not a log, a height out of range, or a log that does not
            say its robot (pass ``robot=``).
        ViewerError: a log of another robot than ``robot``.
    """
    if not isinstance(run, SimulationLog):
        raise ConfigurationError(
            "run", f"must be a run's log (SimulationLog), got {type(run).__name__}"
        )
    if isinstance(height, bool) or not isinstance(height, int) or not 100 <= height <= 4000:
        raise ConfigurationError(
            "height", f"must be a whole number of pixels, 100–4000, got {shown(height)}"
        )
    robot = robot_of_log(run) if robot is None else robot
    page = run_page(robot, run)
    parts = [_scene(page, height)]
    if figures:
        parts.append(_figures(run, robot))
    parts.append(_table(run))
    return RunView("\n".join(parts), page)


def _scene(page: str, height: int) -> str:
    """The page in an iframe of its own (its script and styles kept apart from the notebook's)."""
    return (
        f'<div style="height: {height}px; width: 100%; resize: vertical; overflow: hidden">'
        f'<iframe srcdoc="{html.escape(page, quote=True)}" '
        'style="width: 100%; height: 100%; border: none"></iframe></div>'
    )


def _figures(log: SimulationLog, robot: Robot) -> str:
    """The run's figures as inline PNG images (drawn by the functions ``nnac run`` uses)."""
    # matplotlib is imported here, not at the top: `import nnac` stays free of it
    from nnac.output import plots

    drawn = [lambda p: plots.plot_tool_path(log, p),
             lambda p: plots.plot_configurations(log, robot, p),
             lambda p: plots.plot_tracking_error(log, p)]  # fmt: skip
    if log.h is not None:
        drawn.append(lambda p: plots.plot_h(log, p))
    images = []
    with tempfile.TemporaryDirectory(prefix="nnac-figures-") as folder:
        for k, draw in enumerate(drawn):
            data = Path(draw(Path(folder) / f"figure{k}.png")).read_bytes()
            encoded = base64.b64encode(data).decode("ascii")
            images.append(f'<img src="data:image/png;base64,{encoded}" '
                          'style="max-width: 48%; margin: 0.5%">')  # fmt: skip
    return f'<div class="nnac-figures">{"".join(images)}</div>'


def _cell(value) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, (list, tuple)):
        return "; ".join(str(item) for item in value)
    return str(value)


def _table(log: SimulationLog) -> str:
    """The run's summary (:meth:`SimulationLog.summary`) as a two-column table."""
    summary = log.summary()
    rows = "".join(
        f"<tr><td style='text-align: left'>{html.escape(key)}</td>"
        f"<td style='text-align: right'>{html.escape(_cell(value))}</td></tr>"
        for key, value in summary.items()
        if not key.startswith("theta_norm_growth")
    )
    robot = html.escape(str(log.metadata.get("robot", "")))
    return (f"<table class='nnac-summary'><caption>{robot}, {log.t[-1]:.2f} s</caption>"
            f"{rows}</table>")  # fmt: skip


def log_html(log: SimulationLog) -> str:
    """What a notebook shows for a log by itself: :func:`show`'s view, or, where the log's robot
    cannot be drawn, the figures-free summary and one line saying why (never a traceback)."""
    try:
        return show(log).html
    except NnacError as error:
        note = html.escape(f"nnac: the arm is not drawn: {error}")
        return f"<p>{note}</p>{_table(log)}"
    except (OSError, ValueError, np.linalg.LinAlgError) as error:  # a URDF gone, a figure failed
        note = html.escape(f"nnac: the run cannot be drawn: {type(error).__name__}: {error}")
        return f"<p>{note}</p>{_table(log)}"


log_module.HTML_VIEWS[:] = [log_html]
