"""Runs in a notebook: examples/quickstart.ipynb executed as CI would, nnac.show and a log's own HTML,
the embedded scene rendered in headless Chromium, and the live viewer's cell."""

from __future__ import annotations

import html
import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from conftest import load_robot
from test_page import HIDE_ARM, changed, needs_chromium

import nnac
from nnac.exceptions import ConfigurationError, ViewerError
from nnac.setup.scenario import default_scenario
from nnac.sim.log import SimulationLog
from nnac.viewer.page import page_commands
from nnac.viewer.screenshot import read_png, screenshot

ROOT = Path(__file__).resolve().parent.parent
NOTEBOOK = ROOT / "examples" / "quickstart.ipynb"
SRCDOC = re.compile(r'<iframe srcdoc="([^"]*)"')


@pytest.fixture(scope="module")
def executed():
    """The quickstart notebook executed by nbclient in its own folder, as a reader's Jupyter would."""
    nbclient = pytest.importorskip("nbclient")
    nbformat = pytest.importorskip("nbformat")
    notebook = nbformat.read(NOTEBOOK, as_version=4)
    client = nbclient.NotebookClient(notebook, timeout=120, kernel_name="python3",
                                     resources={"metadata": {"path": str(NOTEBOOK.parent)}})  # fmt: skip
    client.execute()
    return notebook


def html_outputs(notebook) -> list[str]:
    return [output["data"]["text/html"] for cell in notebook.cells if cell.cell_type == "code"
            for output in cell.outputs if "text/html" in output.get("data", {})]  # fmt: skip


def test_the_stored_notebook_has_no_outputs():
    nbformat = pytest.importorskip("nbformat")
    notebook = nbformat.read(NOTEBOOK, as_version=4)
    code = [cell for cell in notebook.cells if cell.cell_type == "code"]
    assert code and all(not cell.outputs and cell.execution_count is None for cell in code)


def test_the_quickstart_notebook_shows_each_run_with_no_server(executed):
    errors = [output for cell in executed.cells for output in cell.get("outputs", [])
              if output["output_type"] == "error"]  # fmt: skip
    assert not errors
    views = html_outputs(executed)
    assert len(views) == 3  # the planar arm, the Panda with strategy 2, the user's criterion
    for view in views:
        assert "127.0.0.1" not in view and "localhost" not in view
        (srcdoc,) = SRCDOC.findall(view)
        commands = page_commands(html.unescape(srcdoc))
        robot_nodes = {c["path"] for c in commands if c["type"] == "set_object"
                       and c["path"].startswith("/meshcat/nnac/robot/")}  # fmt: skip
        assert robot_nodes, "no arm in the scene"
        assert commands[-1]["type"] == "set_animation"
    assert '<img src="data:image/png;base64,' in views[0]  # the figures, inline
    assert "omega_mean" in views[1] and "omega_mean" in views[2]  # strategy 2's Ω in the table


def arm_in(page: Path, tmp_path: Path, meshes: int) -> np.ndarray:
    """The pixels of the arm in ``page``: with it, against the same page with the arm hidden."""
    shot = read_png(screenshot(page.as_uri(), tmp_path / "arm.png", min_meshes=meshes))
    bare = read_png(screenshot(page.as_uri(), tmp_path / "bare.png", min_meshes=meshes,
                               then=HIDE_ARM))  # fmt: skip
    return changed(shot, bare)


@needs_chromium
def test_the_notebooks_embedded_scene_draws_the_arm_in_chromium(executed, tmp_path):
    (srcdoc,) = SRCDOC.findall(html_outputs(executed)[0])
    page = tmp_path / "planar.html"  # the iframe's document, as the notebook's browser gets it
    page.write_text(html.unescape(srcdoc), encoding="utf-8")
    meshes = load_robot("planar3r").visual_geometry().ngeoms
    assert arm_in(page, tmp_path, meshes).sum() > 500, "the arm is not drawn"


@pytest.fixture(scope="module")
def short_log():
    return replace(default_scenario(), duration=0.5).run()


def test_a_log_from_disk_shows_itself_with_its_own_robot(short_log, tmp_path):
    short_log.save(tmp_path / "log")
    loaded = SimulationLog.load(tmp_path / "log.npz")
    view = loaded._repr_html_()
    (srcdoc,) = SRCDOC.findall(view)
    commands = page_commands(html.unescape(srcdoc))
    moved = {a["path"] for a in commands[-1]["animations"]}
    planar = load_robot("planar3r")  # its moving joints, from the log's metadata alone
    assert moved == {f"/meshcat/nnac/robot/joint{k}" for k in range(1, planar.model.njoints)}
    for key, value in loaded.summary().items():  # the summary's every row, in the table
        if isinstance(value, float) and not key.startswith("theta_norm_growth"):
            assert f"<td style='text-align: left'>{key}</td>" in view
            assert f"{value:.6g}" in view


def test_show_refuses_what_it_cannot_draw_in_one_line(short_log):
    with pytest.raises(ConfigurationError, match=r"run: must be a run's log \(SimulationLog\)"):
        nnac.show("results/log.npz")
    with pytest.raises(ConfigurationError, match=r"height: must be a whole number of pixels"):
        nnac.show(short_log, height=10)
    with pytest.raises(ViewerError, match=r"the log is of robot 'planar3r'.* not of 'panda'"):
        nnac.show(short_log, robot=load_robot("panda"))
    nameless = replace(short_log, metadata={k: v for k, v in short_log.metadata.items()
                                            if k not in ("scenario", "urdf")})  # fmt: skip
    view = nameless._repr_html_()  # a notebook gets a line and the summary, not a traceback
    assert "nnac: the arm is not drawn: robot=: the log does not say its robot" in view
    assert "<iframe" not in view and "peak_error_m" in view


def test_the_live_viewers_cell_is_an_iframe_of_its_server():
    from nnac.viewer.meshcat_viewer import Viewer

    with Viewer(load_robot("planar3r")) as viewer:
        cell = viewer.jupyter_cell(height=300)._repr_html_()
        assert f'src="{viewer.url}"' in cell and "height: 300px" in cell


def test_the_readmes_notebook_example_runs_as_printed():
    from test_readme import python_blocks

    (block,) = [b for b in python_blocks() if "nnac.show(log)" in b]
    *lines, last = block.strip().splitlines()
    namespace: dict = {}
    exec("\n".join(lines), namespace)
    view = eval(last.split("#")[0], namespace)  # the cell's last expression, as a notebook shows it
    (srcdoc,) = SRCDOC.findall(view._repr_html_())
    assert page_commands(html.unescape(srcdoc))[-1]["type"] == "set_animation"
    assert namespace["log"].h is not None  # strategy 2, as the README says


def test_a_pose_run_from_disk_is_drawn_with_its_frames(tmp_path):
    from nnac.setup.presets import scenario_for

    log = replace(scenario_for("ur5"), task_kind="pose", duration=0.1).run()
    log.save(tmp_path / "log")
    view = SimulationLog.load(tmp_path / "log.npz")._repr_html_()
    (srcdoc,) = SRCDOC.findall(view)
    moved = {a["path"] for a in page_commands(html.unescape(srcdoc))[-1]["animations"]}
    assert {"/meshcat/nnac/frames/tool", "/meshcat/nnac/frames/desired"} <= moved


def test_an_approach_axis_run_from_disk_is_drawn_without_frames(tmp_path):
    """A pose5 log (the approach axis: two orientation rows, which fix no frame) is drawn, the
    arm animated and no desired frame made up."""
    from nnac.setup.presets import scenario_for

    log = replace(scenario_for("ur5"), task_kind="pose5", duration=0.1).run()
    log.save(tmp_path / "log")
    view = SimulationLog.load(tmp_path / "log.npz")._repr_html_()
    (srcdoc,) = SRCDOC.findall(view)
    moved = {a["path"] for a in page_commands(html.unescape(srcdoc))[-1]["animations"]}
    assert any("/meshcat/nnac/" in path for path in moved)
    assert not any("/frames/" in path for path in moved)
