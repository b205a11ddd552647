"""Choosing the plant: ``--plant`` and ``[plant]``, old scenario files unchanged, sweepable keys, and
a mismatch that changes the plant and never the controller."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

pytest.importorskip("mujoco")

from nnac.app.arguments import scenario_from_args
from nnac.app.cli import _parser
from nnac.exceptions import ConfigurationError
from nnac.setup.overrides import apply_overrides
from nnac.setup.scenario import default_scenario
from nnac.setup.scenario_file import scenario_from_table
from nnac.sim.plant_options import PlantOptions
from nnac.sweep.spec import load_spec


def test_a_file_without_plant_keeps_pinocchio_and_its_description():
    scenario = scenario_from_table({"simulation": {"duration": 1.0}})
    assert scenario.plant == PlantOptions()
    assert "plant" not in scenario.to_dict()  # the sweep's case keys of old files do not move


def test_plant_table_and_command_line_give_the_same_options():
    table = {"plant": {"engine": "mujoco", "armature": [5.0, 2.5, 1.6], "joint_damping": 0.1,
                       "mass_scale": 1.2}}  # fmt: skip
    from_file = scenario_from_table(table).plant
    args = _parser().parse_args(["run", "--plant", "mujoco", "--armature", "5,2.5,1.6",
                                 "--joint-damping", "0.1", "--mass-scale", "1.2"])  # fmt: skip
    assert scenario_from_args(args).plant == from_file
    assert from_file.armature == (5.0, 2.5, 1.6) and from_file.joint_damping == 0.1
    assert scenario_from_table(table).to_dict()["plant"]["engine"] == "mujoco"


@pytest.mark.parametrize(
    ("plant", "needle"),
    [
        ({"engine": "bullet"}, "plant.engine: unknown 'bullet'"),
        ({"armature": 0.1}, 'engine = "mujoco"'),  # a mismatch the Pinocchio plant does not model
        ({"engine": "mujoco", "joint_damping": -1.0}, "plant.joint_damping: must be >= 0"),
        ({"engine": "mujoco", "mass_scale": 0.0}, "plant.mass_scale"),
        ({"engine": "mujoco", "stiffness": 1.0}, "stiffness"),
        ({"engine": "mujoco", "armature": "5"}, "plant.armature: must be a number"),
    ],
)
def test_bad_plant_entries_are_refused_in_one_line(plant, needle):
    with pytest.raises(ConfigurationError, match=needle) as caught:
        apply_overrides(default_scenario(), {"plant": plant})
    assert "\n" not in str(caught.value)


def test_plant_options_from_python_are_checked_as_a_files_are():
    """From Python, contacts = "no" is not taken as true, and a MuJoCo plant is not given the
    Pinocchio plant's options."""
    with pytest.raises(ConfigurationError, match=r"plant\.contacts: must be true or false"):
        PlantOptions(engine="mujoco", contacts="no").check()
    pytest.importorskip("mujoco")
    from conftest import load_robot

    from nnac.sim.mujoco_plant import MujocoPlant

    with pytest.raises(ConfigurationError, match=r"plant\.engine: a MujocoPlant takes mujoco"):
        MujocoPlant(load_robot("planar3r"), 1e-3, options=PlantOptions("pinocchio"))


def test_the_plant_keys_are_sweepable(tmp_path):
    spec = tmp_path / "spec.toml"
    spec.write_text(
        '[simulation]\nduration = 0.5\n[plant]\nengine = "mujoco"\n[sweep]\n'
        '"plant.engine" = ["pinocchio", "mujoco"]\n"plant.armature" = [0.0, 0.1]\nmode = "zip"\n'
    )
    cases = load_spec(spec).cases
    plants = [scenario_from_table(case.table).plant for case in cases]
    assert [p.engine for p in plants] == ["pinocchio", "mujoco"]
    assert len({case.key for case in cases}) == 2


def test_a_mismatch_changes_the_plant_and_not_the_controller():
    base = apply_overrides(default_scenario(), {"controller": {"gains": "auto"},
                                                "simulation": {"duration": 1.0}})  # fmt: skip
    mismatch = {"engine": "mujoco", "armature": [0.5, 0.25, 0.1], "joint_damping": 0.1,
                "joint_friction": 0.1, "mass_scale": 1.5}  # fmt: skip
    nominal = apply_overrides(base, {"plant": {"engine": "mujoco"}}).prepare()
    changed = apply_overrides(base, {"plant": mismatch}).prepare()
    assert changed.controller.gains == nominal.controller.gains  # derived from the nominal URDF
    assert changed.tuning.report == nominal.tuning.report
    dof = changed.plant().arm.joints.dof
    np.testing.assert_array_equal(changed.plant().model.dof_armature[dof], [0.5, 0.25, 0.1])
    np.testing.assert_array_equal(nominal.plant().model.dof_armature[dof], 0.0)
    assert changed.plant().model.body_mass.sum() == pytest.approx(
        1.5 * nominal.plant().model.body_mass.sum()
    )
    assert changed.plant().dynamics is nominal.plant().dynamics  # the loop's check: nominal


def test_a_run_on_mujoco_is_logged_as_one():
    scenario = apply_overrides(default_scenario(), {"simulation": {"duration": 1.0}})
    pinocchio = scenario.run()
    mujoco_log = apply_overrides(scenario, {"plant": {"engine": "mujoco"}}).run()
    assert mujoco_log.status == pinocchio.status == "complete"
    assert (mujoco_log.metadata["plant"], pinocchio.metadata["plant"]) == ("mujoco", "pinocchio")
    assert mujoco_log.metadata["integrator"] == "implicitfast"
    # the same controller on two integrations of the same arm: the tracking differs by far less
    # than it is (implicitfast is first-order at 1 ms)
    difference = np.abs(mujoco_log.e - pinocchio.e).max()
    assert difference < 0.05 * np.abs(pinocchio.e).max()


def test_the_mujoco_example_drives_a_closed_loop_of_its_own():
    import re
    import subprocess
    import sys
    from pathlib import Path

    path = Path(__file__).resolve().parent.parent / "examples" / "mujoco_closed_loop.py"
    result = subprocess.run(
        [sys.executable, str(path), "--robot", "planar3r", "--duration", "2", "--no-viewer"],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    found = re.search(r"RMS tracking error over the last 2 s ([\d.]+) mm", result.stdout)
    assert found, result.stdout
    # the user's loop is nnac's MuJoCo plant stepped by hand: the same run as nnac's own
    scenario = apply_overrides(default_scenario(), {"simulation": {"duration": 2.0},
                                                    "plant": {"engine": "mujoco"}})  # fmt: skip
    log = scenario.run()
    assert float(found.group(1)) == pytest.approx(log.rms_error(2.0) * 1e3, rel=0.02)


def test_a_mujoco_run_prints_json_alone_on_stdout(tmp_path):
    # a process of its own: what MuJoCo's C code would print goes to the process's stdout, which
    # an in-process capture does not see
    pytest.importorskip("mujoco")
    done = subprocess.run([sys.executable, "-m", "nnac.app.cli", "run", "--plant", "mujoco",
                           "--duration", "0.2", "--no-figures", "--quiet", "--json", "--out",
                           str(tmp_path / "run")], capture_output=True, text=True, timeout=300)  # fmt: skip
    assert done.returncode == 0, done.stderr
    summary = json.loads(done.stdout)
    assert summary["status"] == "complete" and summary["results"] == str(tmp_path / "run")
