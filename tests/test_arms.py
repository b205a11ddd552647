"""Every arm nnac names, and a user's own URDF, through the same code.

The 20 s figures are those of ``python benchmarks/arms_table.py`` (the table of docs/any_arm.md).
"""

from __future__ import annotations

import re
import warnings
from dataclasses import replace

import numpy as np
import pytest

from nnac import ConfigurationError, UrdfError
from nnac.app.cli import main
from nnac.exceptions import NnacWarning
from nnac.model.catalog import preset_names, robot_names
from nnac.setup.presets import scenario_for
from nnac.sim.simulation import SimulationLog

STRATEGIES = ("cartesian", "augmented")


@pytest.mark.parametrize("name", preset_names())  # the others: tests/test_zero_tuning.py
@pytest.mark.parametrize("strategy", STRATEGIES)
@pytest.mark.parametrize("trajectory", ["circle", "line"])
def test_every_named_robot_runs_a_short_closed_loop(name, strategy, trajectory):
    scenario = replace(scenario_for(name), duration=0.2).with_strategy(strategy)
    if trajectory == "line":
        scenario = replace(scenario, trajectory={"kind": "line", "duration": 0.5})
    robot = scenario.robot()
    log = scenario.run()
    assert log.status == "complete"
    assert log.q.shape == (201, robot.n) and log.x.shape == (201, robot.m)
    assert log.tau.shape == (201, robot.n)
    for array in (log.q, log.qd, log.x, log.tau, log.theta_norm):
        assert np.all(np.isfinite(array))
    if strategy == "augmented":
        assert log.h.shape == (201, robot.n - robot.m)


@pytest.fixture(scope="module")
def twenty_second_runs():
    runs = {}
    for name in ("panda", "ur5", "xarm7"):
        scenario = scenario_for(name)
        runs[name] = {kind: scenario.with_strategy(kind).run() for kind in STRATEGIES}
    return runs


@pytest.mark.parametrize("name", ["panda", "ur5", "xarm7"])
def test_strategy_2_tracks_within_10_mm_inside_the_effort_limits(twenty_second_runs, name):
    log = twenty_second_runs[name]["augmented"]
    robot = scenario_for(name).robot()
    assert log.status == "complete" and log.t[-1] == pytest.approx(20.0)
    assert log.rms_error(5.0) <= 10e-3
    assert not log.saturated.any()
    assert np.all(np.abs(log.tau) <= robot.effort_limits)


@pytest.mark.parametrize("name", ["panda", "ur5", "xarm7"])
def test_strategy_2_keeps_the_criterion_bounded_where_strategy_1_lets_it_grow(
    twenty_second_runs, name
):
    scenario = scenario_for(name)
    criterion = scenario.criterion(scenario.robot())
    omega = {
        k: np.array([criterion.value(q) for q in log.q])
        for k, log in twenty_second_runs[name].items()
    }
    assert omega["augmented"].max() < 1.0
    assert omega["cartesian"].max() > 5 * omega["augmented"].max()
    # and strategy 1 does not come back: at the end too its Ω is far above strategy 2's (on the
    # Panda it ends held by its joint limits)
    late = twenty_second_runs[name]["cartesian"].t >= 15
    assert omega["cartesian"][late].mean() > 5 * omega["augmented"][late].mean()


FOUR_JOINT_ARM = """<?xml version="1.0"?>
<robot name="fourbar">
  <link name="base"><visual><geometry><mesh filename="meshes/base.stl"/></geometry></visual></link>
  {links}
  <link name="tip"/>
  {joints}
  <joint name="tip_joint" type="fixed"><parent link="l4"/><child link="tip"/><origin xyz="0.25 0 0"/></joint>
</robot>
"""


def write_four_joint_arm(folder):
    inertial = (
        '<inertial><origin xyz="0.12 0 0"/><mass value="{m}"/>'
        '<inertia ixx="0.001" iyy="{i}" izz="{i}" ixy="0" ixz="0" iyz="0"/></inertial>'
    )
    links, joints = [], []
    axes = ["0 0 1", "0 -1 0", "0 -1 0", "0 -1 0"]
    origins = ["0 0 0.1", "0 0 0", "0.25 0 0", "0.25 0 0"]
    # limits chosen so that the mid-range start posture is bent, away from the stretched singularity
    limits = [(-2.0, 2.0), (0.2, 1.4), (0.4, 1.6), (0.2, 1.2)]
    for k in range(4):
        mass = 1.5 - 0.3 * k
        links.append(
            f'<link name="l{k + 1}">' + inertial.format(m=mass, i=mass * 0.25**2 / 12) + "</link>"
        )
        parent = "base" if k == 0 else f"l{k}"
        low, high = limits[k]
        joints.append(
            f'<joint name="j{k + 1}" type="revolute"><parent link="{parent}"/><child link="l{k + 1}"/>'
            f'<origin xyz="{origins[k]}"/><axis xyz="{axes[k]}"/>'
            f'<limit lower="{low}" upper="{high}" effort="50" velocity="5"/></joint>'
        )
    (folder / "meshes").mkdir()
    (folder / "meshes" / "base.stl").write_text(
        "solid b\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\n"
        "endloop\nendfacet\nendsolid b\n"
    )
    path = folder / "fourbar.urdf"
    path.write_text(FOUR_JOINT_ARM.format(links="\n  ".join(links), joints="\n  ".join(joints)))
    return path


def test_a_users_urdf_runs_through_the_cli(tmp_path, capsys):
    urdf = write_four_joint_arm(tmp_path)
    out = tmp_path / "out"
    # strategy 1 leaves this arm's self-motion free, and its narrow joint ranges stop it: the run
    # ends, degraded (status 3), and says why; strategy 2 holds the self-motion
    for strategy, expected in (("cartesian", 3), ("augmented", 0)):
        args = [
            "run",
            "--urdf",
            str(urdf),
            "--tool",
            "tip",
            "--axes",
            "xyz",
            "--strategy",
            strategy,
        ]
        code = main([*args, "--duration", "1.0", "--out", str(out / strategy), "--quiet"])
        err = capsys.readouterr().err
        assert code == expected, err
        log = SimulationLog.load(out / strategy / "log")
        assert log.q.shape == (1001, 4) and np.all(np.isfinite(log.q))
        assert log.metadata["robot"] == "fourbar"
        assert (out / strategy / "tool_path.png").is_file()
        stopped = int(log.stopped.sum())
        if expected:
            assert log.status == "degraded"
            assert f"{stopped / 1001:.1%} of the steps with a joint held at a position limit" in err
        else:
            assert log.status == "complete" and stopped <= 0.01 * 1001


def test_mesh_paths_resolve_relative_to_the_urdf(tmp_path):
    from nnac import Robot

    robot = Robot(write_four_joint_arm(tmp_path), tool_frame="tip", axes="xyz")
    assert robot.visual_meshes() == {"base": [tmp_path / "meshes" / "base.stl"]}


def test_package_uris_resolve_through_package_dirs_and_ancestors(tmp_path):
    from nnac.model.meshes import resolve_mesh_uri

    package = tmp_path / "my_arm_description"
    (package / "meshes").mkdir(parents=True)
    (package / "urdf").mkdir()
    (package / "meshes" / "a.stl").write_text("solid a\nendsolid a\n")
    urdf = package / "urdf" / "arm.urdf"
    assert (
        resolve_mesh_uri("package://my_arm_description/meshes/a.stl", urdf)
        == package / "meshes" / "a.stl"
    )
    assert (
        resolve_mesh_uri("package://my_arm_description/meshes/a.stl", None, (tmp_path,))
        == package / "meshes" / "a.stl"
    )
    with pytest.raises(
        UrdfError, match=r"mesh 'package://other/meshes/a.stl' not found \(looked in: "
    ):
        resolve_mesh_uri("package://other/meshes/a.stl", urdf)


def test_every_catalog_mesh_resolves():
    from nnac import Robot

    for name in robot_names():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # three files of example-robot-data warn on inertias
            robot = Robot.load(name)
        for files in robot.visual_meshes().values():
            assert all(path.is_file() for path in files)


def test_cli_names_a_branching_urdf_without_a_tool_frame(tmp_path, capsys):
    body = (
        '<robot name="y"><link name="b"/><link name="l"/><link name="r"/>'
        '<joint name="jl" type="revolute"><parent link="b"/><child link="l"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'
        '<joint name="jr" type="revolute"><parent link="b"/><child link="r"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'
        "</robot>"
    )
    urdf = tmp_path / "y.urdf"
    urdf.write_text(body)
    assert (
        main(["run", "--urdf", str(urdf), "--duration", "0.1", "--out", str(tmp_path / "o")]) == 2
    )
    assert (
        "the kinematic tree branches, so there is no single tool frame" in capsys.readouterr().err
    )
    # naming the tool locks the joint off its chain (jr) at its neutral value, and says so
    inertial = (
        '<inertial><origin xyz="0.15 0 0"/><mass value="1"/>'
        '<inertia ixx="0.001" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>'
    )
    urdf.write_text(
        body.replace('<link name="l"/>', f'<link name="l">{inertial}</link><link name="tip"/>')
        .replace('<link name="r"/>', f'<link name="r">{inertial}</link>')
        .replace("<limit", '<axis xyz="0 0 1"/><limit')
        .replace(
            "</robot>",
            '<joint name="tj" type="fixed"><parent link="l"/><child link="tip"/>'
            '<origin xyz="0.3 0 0"/></joint></robot>',
        )
    )
    out = tmp_path / "o"
    code = main(["run", "--urdf", str(urdf), "--tool", "tip", "--axes", "x", "--duration", "0.1",
                 "--no-figures", "--out", str(out), "--quiet"])  # fmt: skip
    assert code == 0
    assert "locked 1 joint(s) off the chain to 'tip' at their neutral values: jr" in (
        capsys.readouterr().out
    )


def test_cli_names_a_task_with_more_axes_than_joints(tmp_path, capsys):
    code = main(["run", "--robot", "planar3r", "--axes", "xyzx", "--out", str(tmp_path / "o")])
    assert code == 2
    assert "task axes 'xyzx': an axis is repeated" in capsys.readouterr().err
    urdf = write_four_joint_arm(tmp_path)
    from nnac import Robot, TaskAxesError

    with pytest.raises(TaskAxesError, match=r"3 task axes but only 2 joints"):
        Robot(urdf, tool_frame="tip", axes="xyz", locked_joints={"j1": 0.0, "j2": 0.5})


def test_the_pandas_h_rows_at_the_papers_gain_are_flagged():
    scenario = replace(scenario_for("panda"), duration=0.05, gain_mode="paper")
    scenario = scenario.with_strategy("augmented", kv=10.0)
    with pytest.warns(
        NnacWarning, match=r"gains close to what the control period can hold"
    ) as caught:
        prepared = scenario.prepare()
    message = str(caught[0].message)
    assert "the h rows are the stiffest: lower their K_v (--h-kv)" in message
    # the figure, against an independent symmetric computation of λ_max(M⁻¹J_eᵀDJ_e)
    task, q0 = prepared.task, prepared.q0
    task.reset(q0)
    _, stacked = task.measure(q0)
    damping = prepared.controller.feedback_damping()
    lower = np.linalg.cholesky(prepared.robot.mass_matrix(q0))
    joint = stacked.T @ (damping[:, None] * stacked)
    rate = np.linalg.eigvalsh(np.linalg.solve(lower, np.linalg.solve(lower, joint).T)).max()
    stated = float(re.search(r"λ·dt = ([\d.]+)", message).group(1))
    assert stated == pytest.approx(rate * 1e-3, rel=1e-3) and 1.0 < stated < 2.0


def test_xarm7_friction_is_refused_by_an_explicit_integrator():
    scenario = replace(scenario_for("xarm7"), duration=0.05, integrator="rk4")
    with pytest.raises(
        ConfigurationError,
        match=r"the URDF's joint friction makes xarm7's plant stiff: its fastest rate is .* 1/s"
        r".*use integrator = 'implicit', or substeps >= \d+",
    ) as refusal:
        scenario.run()
    message = str(refusal.value)
    # the rate, from the URDF's damping d and Coulomb friction f (slope d + f/ε at q̇ = 0) against
    # the mass matrix at the start, through the symmetric form L⁻¹DL⁻ᵀ
    robot = scenario.robot()
    q0 = scenario.initial_configuration(robot)
    slope = np.diag(robot.damping + robot.coulomb_friction / robot.coulomb_smoothing)
    lower = np.linalg.cholesky(robot.mass_matrix(q0))
    rate = np.linalg.eigvalsh(np.linalg.solve(lower, np.linalg.solve(lower, slope).T)).max()
    stated = float(re.search(r"its fastest rate is ([\d.e+]+) 1/s", message).group(1))
    assert stated == pytest.approx(rate, rel=5e-3)
    substeps = int(re.search(r"substeps >= (\d+)", message).group(1))
    assert (substeps - 1) * 2.5 < rate * scenario.period <= substeps * 2.5  # RK4's limit, 2.5


def test_implicit_plant_matches_rk4_where_both_are_stable():
    base = replace(scenario_for("planar3r"), duration=2.0)
    rk4 = base.run()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        implicit = replace(base, integrator="implicit", substeps=10).run()
    assert np.abs(implicit.q - rk4.q).max() < 2e-3


def test_semi_implicit_euler_has_its_own_stability_limit():
    # Euler's friction mode is q̇ ← (1 − λh) q̇: unstable past λh = 2, where RK4 still holds (2.78)
    from nnac.sim.plant import Plant

    robot = scenario_for("xarm7").robot()
    q0 = robot.start_posture
    rate = Plant(robot, 1e-3).friction_rate(q0)
    period = 2.2 / rate  # λh = 2.2
    Plant(robot, period, integrator="rk4").check_integrator(q0)
    with pytest.raises(ConfigurationError, match=r"euler at h = .* has λ·h = 2\.2 > 1\.8"):
        Plant(robot, period, integrator="euler").check_integrator(q0)
