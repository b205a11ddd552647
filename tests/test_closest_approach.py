"""The closest approach of a run with obstacles: its leverage and the barrier's push against the
other terms' pull, each against central differences of coal's distances and of the criterion's
values along the self-motion; a run that went into an obstacle is degraded; a run that came near
one says why, on the command line too."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
from conftest import load_robot

from nnac import scenario_for
from nnac.app.cli import main
from nnac.app.run_summary import summary_table
from nnac.exceptions import StartCollisionError
from nnac.model.collision import clearances, posture_data
from nnac.model.obstacles import Obstacle
from nnac.model.self_motion import null_basis
from nnac.sim.closest_approach import (
    ClosestApproach,
    attach_clearance,
    barrier_terms,
    closest_approach,
    contact_reason,
)
from nnac.tasks.criteria import LimitGuard, RestPosture, WeightedSum

#: examples/obstacle_panda.toml's sphere: 38 mm from 'panda_link3' at the start, inside the
#: barrier's 0.1 m; the default strategy-2 run goes into it at t ≈ 1.4 s.
SPHERE = Obstacle("sphere", (-0.282, 0.0, 0.42), radius=0.05, name="obstacle 1")
STEP = 1e-6


def _panda(criterion: str):
    scenario = replace(scenario_for("panda"), obstacles=(SPHERE,))
    strategy = {**scenario.strategy, "kind": "augmented", "criterion": criterion}
    return replace(scenario, strategy=strategy).prepare()


def _along_null_space(function, q: np.ndarray, basis: np.ndarray) -> np.ndarray:
    """Central differences of a scalar function of q along each column of N, (r,)."""
    return np.array(
        [(function(q + STEP * u) - function(q - STEP * u)) / (2 * STEP) for u in basis.T]
    )


def _distance(robot, q: np.ndarray) -> float:
    return float(clearances(robot, (SPHERE,), q[None])[0])


#: The criteria the push and pull are checked under: the sum's clearance weighs 1, then 2.
CRITERIA = {"rest_posture+clearance": 1.0,
            '[{"name": "rest_posture"}, {"name": "clearance", "weight": 2.0}]': 2.0}  # fmt: skip


@pytest.fixture(scope="module", params=list(CRITERIA))
def guarded(request):
    """The closest approach of two postures moved from the start (the rest posture) along the
    self-motion away from the sphere: there the rest posture pulls back against the barrier."""
    prepared = _panda(json.loads(request.param) if "[" in request.param else request.param)
    robot, q0 = prepared.robot, prepared.q0
    basis = null_basis(robot.jacobian(q0))
    away = basis @ _along_null_space(lambda p: _distance(robot, p), q0, basis)
    away /= np.linalg.norm(away)
    q = np.array([q0 + 0.3 * away, q0 + 0.1 * away])
    approach = closest_approach(robot, (SPHERE,), q, clearances(robot, (SPHERE,), q),
                                np.array([0.0, 0.5]), prepared.task.criterion)  # fmt: skip
    return prepared, q[1], approach, CRITERIA[request.param]


def test_the_leverage_is_the_null_space_rate_of_coals_distance(guarded):
    prepared, q, approach, _ = guarded
    robot = prepared.robot
    basis = null_basis(robot.jacobian(q))
    rates = _along_null_space(lambda p: _distance(robot, p), q, basis)
    assert approach.link == "panda_link3" and approach.obstacle == "obstacle 1"
    assert approach.row == 1 and approach.t == 0.5 and approach.redundancy == 4
    assert 0.04 < approach.clearance < 0.1  # inside the barrier's zone, so it pushes
    assert approach.leverage == pytest.approx(np.linalg.norm(rates), rel=1e-4)


def test_the_push_and_the_pull_are_the_criterions_own_rates(guarded):
    prepared, q, approach, weight = guarded
    criterion = prepared.task.criterion
    basis = null_basis(prepared.robot.jacobian(q))
    terms = barrier_terms(criterion)
    assert [term_weight for term_weight, _ in terms] == [weight]

    def barrier(p):
        return sum(weight * term.values(p[None])[0] for weight, term in terms)

    push = _along_null_space(barrier, q, basis)
    others = _along_null_space(lambda p: criterion.values(p[None])[0], q, basis) - push
    assert approach.push == pytest.approx(np.linalg.norm(push), rel=1e-4)
    expected = max(0.0, -others @ push / np.linalg.norm(push))
    assert approach.pull == pytest.approx(expected, rel=1e-4, abs=1e-9)
    assert approach.push > 0 and approach.pull > 0  # the rest posture pulls back toward the sphere


def test_a_criterion_that_does_not_see_the_obstacles_has_no_push():
    prepared = _panda("rest_posture")
    q = prepared.q0[None, :]
    approach = closest_approach(prepared.robot, (SPHERE,), q, clearances(prepared.robot,
                                (SPHERE,), q), np.zeros(1), prepared.task.criterion)  # fmt: skip
    assert barrier_terms(prepared.task.criterion) == []
    assert approach.push is None and approach.pull is None and approach.strategy2


def _approach(clearance: float, **changes) -> ClosestApproach:
    figures = dict(t=1.25, row=1250, clearance=clearance, link="link4", obstacle="obstacle 1",
                   leverage=0.012, push=0.39, pull=0.33, at_limit=(), safety=0.1,
                   strategy2=True, redundancy=4)  # fmt: skip
    return ClosestApproach(**{**figures, **changes})


def test_the_lever_lightens_the_rest_posture_from_the_weights_the_run_had(guarded):
    """The rest posture weighs 1 against a clearance of 1, then 2: the lever is a fifth of that
    share, 0.2 then 0.1, not a fixed weight the run may already have."""
    prepared, q, approach, weight = guarded
    assert approach.rest == pytest.approx(1.0 / weight)
    met = replace(approach, clearance=0.01, row=1, pull=approach.push).note()
    assert f'{{ name = "rest_posture", weight = {0.2 / weight:.3g} }}' in met
    # a rest posture of its own weight, inside a guard: the share follows it too
    robot = prepared.robot
    barrier = barrier_terms(prepared.task.criterion)[0][1]
    light = WeightedSum([RestPosture(prepared.q0), barrier], [0.3, weight])
    guarded_light = LimitGuard(light, robot.lower_limits, robot.upper_limits, prepared.q0, 0.1)
    lighter = closest_approach(robot, (SPHERE,), q[None], clearances(robot, (SPHERE,), q[None]),
                               np.ones(1), guarded_light)  # fmt: skip
    assert lighter.rest == pytest.approx(0.3 / weight) and not lighter.others


def test_beside_other_terms_the_lever_names_the_weights_not_a_criterion_that_drops_them():
    """manipulability carries a rest posture of its own: a criterion line of rest_posture and
    clearance alone would drop −log w."""
    prepared = _panda("manipulability+clearance")
    robot, q0 = prepared.robot, prepared.q0
    approach = closest_approach(robot, (SPHERE,), q0[None], clearances(robot, (SPHERE,), q0[None]),
                                np.ones(1), prepared.task.criterion)  # fmt: skip
    assert approach.others and approach.rest == pytest.approx(1.0)
    met = replace(approach, clearance=0.01, row=1, pull=approach.push).note()
    assert "the rest posture's weight at 0.2 of the clearance terms' (it is 1)" in met
    assert "criterion = [" not in met


def test_a_short_approach_says_why_and_names_the_lever():
    assert _approach(0.021).note() is None  # beyond a fifth of the safety distance
    note = _approach(0.019).note()
    assert "came within 19.0 mm of 'obstacle 1' at t = 1.25 s" in note
    assert "|Nᵀ∇d| = 0.012 m/rad" in note and "(0.39)" in note and "(0.33)" in note
    assert '{ name = "rest_posture", weight = 0.2 }' in note
    held = _approach(0.019, at_limit=("joint4",)).note()
    assert "held at a limit there: 'joint4'" in held
    assert "add a clearance term" in _approach(-0.005, push=None, pull=None).note()
    assert "went 5.0 mm into" in _approach(-0.005).note()
    assert "strategy 1" in _approach(0.0, strategy2=False, push=None, pull=None).note()
    square = _approach(0.0, strategy2=False, push=None, pull=None, redundancy=0).note()
    assert "no self-motion" in square and "strategy" not in square
    assert _approach(0.019, safety=0.05).note() is None  # 2 cm is clear of a 5 cm barrier


def test_the_note_reads_the_figures_before_it_names_a_lever():
    """Each case its own reading: the start, a link the self-motion does not move, a push not yet
    met, a criterion without a rest posture, a criterion whose gradient failed."""
    start = _approach(0.01, row=0, t=0.0).note()
    assert "at the start" in start and "--q0" in start and "weight = 0.2" not in start
    still = _approach(0.01, leverage=0.0004, push=0.0, pull=0.0).note()
    assert "does not move it away there (|Nᵀ∇d| = 0.0004 m/rad)" in still and "met" not in still
    lagging = _approach(0.01, push=0.39, pull=0.1).note()
    assert "pulling back only 0.1" in lagging and "not caught up" in lagging
    assert "weight = 0.2" not in lagging
    own = _approach(0.01, rest=None).note()
    assert '{ name = "clearance", weight = 5 }' in own and "rest_posture" not in own
    failed = _approach(0.01, push=None, pull=None, failure="RuntimeError: boom").note()
    assert "could not be read there: RuntimeError: boom" in failed and "add" not in failed


def test_only_a_run_inside_an_obstacle_is_degraded_for_it():
    assert contact_reason(_approach(0.0)) is None
    reason = contact_reason(_approach(-0.0125))
    assert "'link4' went 12.5 mm into 'obstacle 1' at t = 1.25 s" in reason


def test_a_run_into_an_obstacle_is_degraded_and_says_why(tmp_path, capsys):
    out = tmp_path / "out"
    argv = ["run", "--robot", "panda", "--obstacle", "sphere:-0.282,0,0.42,0.05", "--duration",
            "2", "--no-figures", "--quiet", "--out", str(out)]  # fmt: skip
    assert main(argv) == 3
    err = capsys.readouterr().err
    assert "nnac: degraded run: 'panda_link3' went" in err and "into 'obstacle 1'" in err
    assert "nnac: clearance: " in err and "--criterion rest_posture+clearance" in err
    summary = json.loads((out / "log.json").read_text())["summary"]
    approach = summary["closest_approach"]
    assert summary["status"] == "degraded"
    assert approach["clearance_m"] == summary["min_clearance_m"] < 0
    with np.load(out / "log.npz") as arrays:
        row = int(np.argmin(arrays["clearance"]))
        assert approach["t_s"] == pytest.approx(float(arrays["t"][row]))


@pytest.mark.parametrize(("kind", "criterion"), [("cartesian", None), ("augmented", "rest_posture"),
                                                  ("augmented", "rest_posture+clearance")])  # fmt: skip
def test_a_start_inside_an_obstacle_is_refused_whatever_the_criterion(kind, criterion, capsys):
    """Not only where a clearance term would refuse it: a run from inside an obstacle is no
    motion the arm could make, and the plant would run it as if the obstacle were not there."""
    base = scenario_for("panda")
    elbow = posture_data(load_robot("panda"), base.prepare().q0).oMi[4].translation
    inside = Obstacle("sphere", tuple(float(c) for c in elbow), radius=0.05, name="ball")
    strategy = {"kind": kind} if criterion is None else {"kind": kind, "criterion": criterion}
    with pytest.raises(StartCollisionError, match=r"panda_link.* inside 'ball'"):
        replace(base, strategy=strategy, obstacles=(inside,)).prepare()
    text = "sphere:" + ",".join(f"{c:.4f}" for c in elbow) + ",0.05"
    argv = ["run", "--robot", "panda", "--strategy", kind, "--obstacle", text, "--no-figures",
            "--quiet", "--duration", "0.1"]  # fmt: skip
    assert main(argv + ([] if criterion is None else ["--criterion", criterion])) == 2
    err = capsys.readouterr().err.strip()
    assert "inside 'obstacle 1'" in err and "Traceback" not in err and "\n" not in err


class _Raising(RestPosture):
    """A user's criterion whose gradient raises after the run (the diagnostic must survive it)."""

    def gradient(self, q):
        raise RuntimeError("boom")


def test_a_criterion_that_raises_leaves_the_approach_and_says_so(guarded):
    prepared, q, _, _ = guarded
    robot = prepared.robot
    barrier = barrier_terms(prepared.task.criterion)[0][1]
    criterion = WeightedSum([_Raising(prepared.q0), barrier])
    approach = closest_approach(robot, (SPHERE,), q[None], clearances(robot, (SPHERE,), q[None]),
                                np.ones(1), criterion)  # fmt: skip
    assert approach.push is None and approach.failure == "RuntimeError: boom"
    assert approach.leverage > 0 and approach.rest  # the geometry is read all the same


def test_a_stopped_run_keeps_its_status_and_gets_no_note():
    """A run into the sphere, then the same log as if it had been interrupted: the contact degrades
    only a run that went to its end, and the note reads only such a run."""
    scenario = replace(scenario_for("panda"), duration=2.0, obstacles=(SPHERE,))
    prepared = scenario.prepare()
    log = prepared.run()
    assert log.status == "degraded" and log.metadata["closest_approach"]["note"]
    table = summary_table(log)
    assert "min clearance" in table and "at t = 1.3" in table and "'panda_link3'" in table
    log.status, log.metadata["verdict"] = "interrupted", []
    attach_clearance(log, prepared.robot, (SPHERE,), prepared.task.criterion)
    assert log.status == "interrupted" and log.metadata["verdict"] == []
    assert log.metadata["closest_approach"]["note"] is None
    assert log.metadata["closest_approach"]["clearance_m"] < 0
