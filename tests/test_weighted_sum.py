"""Sums of criteria: ``"a+b"``, a TOML list with weights, the command line; the sum's figures are
the weighted sums of its terms', and a bad term or weight is refused in one line."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import load_robot

from nnac import scenario_for
from nnac.app.cli import main
from nnac.exceptions import ConfigurationError
from nnac.setup.criterion_choice import check_spec, terms_of
from nnac.setup.scenario_file import load_scenario
from nnac.tasks.criteria import (
    JointLimits,
    LimitGuard,
    RedundancyCriterion,
    RestPosture,
    WeightedSum,
    from_dict,
)


class Quartic(RedundancyCriterion):
    """Ω = Σ q⁴/4, no Hessian of its own."""

    def value(self, q):
        return float(np.sum(np.asarray(q) ** 4) / 4)

    def gradient(self, q):
        return np.asarray(q, dtype=float) ** 3


def _terms(robot):
    rest = RestPosture(np.linspace(-0.3, 0.4, robot.n), np.linspace(0.5, 1.5, robot.n))
    return rest, JointLimits(robot.lower_limits, robot.upper_limits), Quartic()


def test_a_sums_figures_are_the_weighted_sums_of_its_terms():
    robot = load_robot("panda")
    rest, limits, quartic = _terms(robot)
    total = WeightedSum([rest, limits, quartic], [2.0, 0.5, 3.0])
    q = robot.start_posture + 0.1
    assert total.value(q) == pytest.approx(
        2.0 * rest.value(q) + 0.5 * limits.value(q) + 3.0 * float(np.sum(q**4) / 4), rel=1e-12
    )
    np.testing.assert_allclose(total.gradient(q), 2.0 * rest.weights * (q - rest.rest)
                               + 0.5 * limits.gradient(q) + 3.0 * q**3, rtol=1e-12)  # fmt: skip
    expected = 2.0 * np.diag(rest.weights) + 0.5 * limits.hessian(q) + 3.0 * np.diag(3 * q**2)
    np.testing.assert_allclose(total.hessian(q), expected, rtol=1e-6, atol=1e-6)
    assert not total.exact_hessian  # Quartic has none of its own
    directions = np.linalg.qr(np.cos(np.arange(robot.n * 3.0)).reshape(robot.n, 3))[0]
    np.testing.assert_allclose(total.hessian_along(q, directions), expected @ directions,
                               rtol=1e-6, atol=1e-6)  # fmt: skip
    assert WeightedSum([rest, limits]).exact_hessian
    values = total.values(np.stack([q, q + 0.01]))
    assert values[0] == pytest.approx(total.value(q), rel=1e-12)


def test_a_sum_is_rebuilt_from_its_description():
    robot = load_robot("panda")
    rest, limits, _ = _terms(robot)
    total = WeightedSum([rest, limits], [2.0, 0.5])
    again = from_dict(json.loads(json.dumps(total.to_dict())))
    q = robot.start_posture - 0.05
    assert again.value(q) == pytest.approx(total.value(q), rel=1e-14)
    assert again.term_weights == (2.0, 0.5)


@pytest.mark.parametrize(
    ("terms", "weights", "message"),
    [([], None, "at least one term"), ([RestPosture([0.0, 0.0])], [0.0], "one weight > 0"),
     ([RestPosture([0.0, 0.0])], [1.0, 2.0], "one weight > 0"),
     ([RestPosture([0.0, 0.0]), RestPosture([0.0, 0.0, 0.0])], None, "different joints")],
)  # fmt: skip
def test_a_sum_that_cannot_be_is_refused(terms, weights, message):
    with pytest.raises(ConfigurationError, match=message):
        WeightedSum(terms, weights)


def test_the_forms_of_a_sum():
    assert terms_of("rest_posture+joint_limits") == ["rest_posture", "joint_limits"]
    assert terms_of(["rest_posture", {"name": "joint_limits", "weight": 2.0}])[1]["weight"] == 2.0
    assert terms_of("rest_posture") == ["rest_posture"]
    for bad, message in [("rest_posture+", "empty term"), ([], "empty list"),
                         ("rest_posture+energy", "unknown 'rest_posture\\+energy'"),
                         ([{"name": "rest_posture", "weight": -1}], "weight must be a number > 0"),
                         ([{"name": "rest_posture", "weight": True}], "weight must be a number > 0"),
                         ([{"name": "joint_limits", "rest": [0.0]}], "takes no parameter 'rest'")]:  # fmt: skip
        with pytest.raises(ConfigurationError, match=message):
            check_spec(bad)


def test_a_sum_from_a_scenario_file_with_weights_runs_guarded(tmp_path):
    path = tmp_path / "sum.toml"
    path.write_text(
        '[robot]\nname = "panda"\n[strategy]\nkind = "augmented"\n'
        'criterion = ["rest_posture", { name = "joint_limits", weight = 0.25 }]\n'
        "[simulation]\nduration = 0.2\n",
        encoding="utf-8",
    )
    scenario = load_scenario(path)
    prepared = scenario.prepare()
    guard = prepared.task.criterion
    assert isinstance(guard, LimitGuard) and isinstance(guard.base, WeightedSum)
    total = guard.base
    assert [type(t) for t in total.terms] == [RestPosture, JointLimits]
    assert total.term_weights == (1.0, 0.25)
    log = scenario.run()
    np.testing.assert_allclose(log.omega, guard.values(log.q), rtol=1e-12)
    json.dumps(log.metadata)


def test_a_sum_the_file_cannot_take_is_refused_in_one_line(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text('[strategy]\nkind = "augmented"\ncriterion = [1, 2]\n', encoding="utf-8")
    with pytest.raises(ConfigurationError, match=r"strategy.criterion: must be .*a list of such"):
        load_scenario(path)


def test_the_command_line_takes_a_sum(tmp_path, capsys):
    out = tmp_path / "out"
    argv = ["run", "--robot", "panda", "--strategy", "augmented", "--criterion",
            "rest_posture+joint_limits", "--duration", "0.2", "--no-figures", "--quiet",
            "--out", str(out)]  # fmt: skip
    assert main(argv) == 0, capsys.readouterr().err
    saved = json.loads((out / "log.json").read_text())
    assert saved["metadata"]["scenario"]["strategy"]["criterion"] == "rest_posture+joint_limits"
    capsys.readouterr()
    with pytest.raises(SystemExit) as stopped:
        main(["run", "--criterion", "rest_posture+energy", "--out", str(tmp_path / "o")])
    assert stopped.value.code == 2
    assert "unknown criterion 'energy'" in capsys.readouterr().err.splitlines()[-1]


def test_a_sum_of_one_weighted_term_keeps_the_weight():
    scenario = scenario_for("panda").with_strategy(
        "augmented", criterion=[{"name": "rest_posture", "weight": 3.0}]
    )
    base = scenario.prepare().task.criterion.base
    assert isinstance(base, WeightedSum) and base.term_weights == (3.0,)
