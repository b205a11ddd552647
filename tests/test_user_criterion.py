"""A user's own criterion through every door: scenario files, sweeps, the command line and
Scenario.prepare; built with its parameters or for the arm, guarded and tuned for as a built-in one,
and refused before the run, in one line, where its figures or its code are wrong."""

from __future__ import annotations

import json
import re
import textwrap
from pathlib import Path

import numpy as np
import pytest

from nnac import RedundancyCriterion, RestPosture, scenario_for
from nnac.app.arguments import scenario_from_args
from nnac.app.cli import _parser, main
from nnac.exceptions import ConfigurationError, SingularConfigurationError
from nnac.setup.criterion_check import check_criterion
from nnac.setup.scenario import default_scenario
from nnac.setup.scenario_file import load_scenario
from nnac.setup.tuning import inertia_weights
from nnac.sweep.case import run_case
from nnac.sweep.spec import load_spec
from nnac.tasks.criteria import LimitGuard

ROOT = Path(__file__).resolve().parent.parent

#: A criterion file of the kind a user writes; each class is one case below.
CRITERIA = textwrap.dedent(
    '''
    import numpy as np

    from nnac import RedundancyCriterion


    class ElbowAt(RedundancyCriterion):
        def __init__(self, target=1.2, joint=1):
            self.target, self.joint = float(target), int(joint)

        def value(self, q):
            return 0.5 * (q[self.joint] - self.target) ** 2

        def gradient(self, q):
            g = np.zeros_like(q)
            g[self.joint] = q[self.joint] - self.target
            return g

        def hessian(self, q):
            h = np.zeros((q.size, q.size))
            h[self.joint, self.joint] = 1.0
            return h

        def to_dict(self):
            return {"kind": "elbow_at", "target": self.target}


    class Spread(RedundancyCriterion):
        """Built for the arm: Ω = share/2 · Σ (q - q_start)², and remembers what it was given."""

        def __init__(self, start, share, joints):
            self.start, self.share, self.joints = start, share, joints

        @classmethod
        def for_arm(cls, robot, q0, share=1.0):
            return cls(q0, share, robot.n)

        def value(self, q):
            return 0.5 * self.share * float(np.sum((q - self.start) ** 2))

        def gradient(self, q):
            return self.share * (q - self.start)


    class DoubledGradient(ElbowAt):
        def gradient(self, q):
            return 2.0 * super().gradient(q)


    class WrongHessian(ElbowAt):
        def hessian(self, q):
            return 3.0 * super().hessian(q)


    class ShortGradient(ElbowAt):
        def gradient(self, q):
            return super().gradient(q)[:-1]


    class NotFinite(ElbowAt):
        def value(self, q):
            return float("nan")


    class VectorValue(ElbowAt):
        def value(self, q):
            return np.array([super().value(q), 0.0])


    class LongComplaint(ElbowAt):
        def __init__(self):
            raise ValueError("no " * 500 + "\\nsecond line")


    class NotACriterion:
        def value(self, q):
            return 0.0


    class NoGradient(RedundancyCriterion):
        def value(self, q):
            return 0.0
    '''
)


def _elbow(target: float, joint: int = 1):
    """The file's ElbowAt, written again here: Ω's value, independent of the file's code."""
    return lambda q: 0.5 * (q[joint] - target) ** 2


@pytest.fixture
def folder(tmp_path: Path) -> Path:
    """A folder with the criteria file, ``crit.py``."""
    (tmp_path / "crit.py").write_text(CRITERIA, encoding="utf-8")
    return tmp_path


def _scenario_file(path: Path, criterion: str, **tables) -> Path:
    text = f'[strategy]\nkind = "augmented"\ncriterion = {criterion}\n'
    for name, entries in tables.items():
        text += f"[{name}]\n" + "".join(f"{k} = {json.dumps(v)}\n" for k, v in entries.items())
    path.write_text(text, encoding="utf-8")
    return path


# ------------------------------------------------------------------ scenario files


def test_a_file_criterion_with_parameters_from_a_scenario_file_next_to_it(
    folder, tmp_path_factory, monkeypatch
):
    monkeypatch.chdir(tmp_path_factory.mktemp("elsewhere"))  # the path is the file's, not the cwd's
    path = _scenario_file(
        folder / "s.toml", '{ name = "crit.py:ElbowAt", target = 0.7, joint = 2 }'
    )
    scenario = load_scenario(path)
    assert scenario.strategy["criterion"]["name"] == f"{(folder / 'crit.py').resolve()}:ElbowAt"
    criterion = scenario.prepare().task.criterion
    assert type(criterion).__name__ == "ElbowAt"  # planar3r, the paper's gains: no guard
    assert (criterion.target, criterion.joint) == (0.7, 2)
    json.dumps(scenario.to_dict())


def test_the_string_form_and_a_subfolder_path(folder):
    (folder / "lib").mkdir()
    (folder / "lib" / "more.py").write_text(CRITERIA, encoding="utf-8")
    path = _scenario_file(folder / "s.toml", '"lib/more.py:ElbowAt"')
    assert load_scenario(path).prepare().task.criterion.target == 1.2  # the class's default


def test_a_module_criterion(folder, monkeypatch):
    (folder / "my_criteria_pkg").mkdir()
    (folder / "my_criteria_pkg" / "__init__.py").write_text("")
    (folder / "my_criteria_pkg" / "elbow.py").write_text(CRITERIA, encoding="utf-8")
    monkeypatch.syspath_prepend(str(folder))
    path = _scenario_file(
        folder / "s.toml", '{ name = "my_criteria_pkg.elbow:ElbowAt", target = 0.4 }'
    )
    criterion = load_scenario(path).prepare().task.criterion
    assert type(criterion).__module__ == "my_criteria_pkg.elbow" and criterion.target == 0.4


def test_a_built_in_name_in_a_table(tmp_path):
    path = _scenario_file(tmp_path / "s.toml", '{ name = "rest_posture", weights = 0.5 }')
    criterion = load_scenario(path).prepare().task.criterion
    assert isinstance(criterion, RestPosture)
    np.testing.assert_array_equal(criterion.weights, [0.5, 0.5, 0.5])
    np.testing.assert_array_equal(criterion.rest, [0.3, 0.9, 0.9])  # the paper's q0, the default
    bad = _scenario_file(tmp_path / "b.toml", '{ name = "joint_displacement", weights = 2.0 }')
    with pytest.raises(
        ConfigurationError, match=r"joint_displacement takes no parameter 'weights'"
    ):
        load_scenario(bad)


def test_for_arm_gets_the_arm_the_start_and_the_parameters(folder):
    path = _scenario_file(folder / "s.toml", '{ name = "crit.py:Spread", share = 0.25 }')
    prepared = load_scenario(path).prepare()
    criterion = prepared.task.criterion
    assert criterion.joints == prepared.robot.n == 3 and criterion.share == 0.25
    np.testing.assert_array_equal(criterion.start, prepared.q0)


def test_the_run_log_is_of_the_users_criterion(folder):
    path = _scenario_file(folder / "s.toml", '{ name = "crit.py:ElbowAt", target = 0.5 }',
                          simulation={"duration": 0.3})  # fmt: skip
    log = load_scenario(path).run()
    np.testing.assert_allclose(log.omega, [_elbow(0.5)(q) for q in log.q], rtol=1e-12)
    assert log.metadata["scenario"]["strategy"]["criterion"]["target"] == 0.5
    json.dumps(log.metadata)


# ------------------------------------------------------------------ the command line


def test_the_command_line_takes_a_file_relative_to_the_working_directory(
    folder, monkeypatch, capsys
):
    monkeypatch.chdir(folder)
    out = folder / "out"
    argv = ["run", "--strategy", "augmented", "--criterion", "crit.py:ElbowAt",
            "--duration", "0.3", "--no-figures", "--quiet", "--out", str(out)]  # fmt: skip
    assert main(argv) == 0, capsys.readouterr().err
    saved = json.loads((out / "log.json").read_text())
    assert saved["metadata"]["scenario"]["strategy"]["criterion"] == f"{folder / 'crit.py'}:ElbowAt"
    logged = np.load(out / "log.npz")
    np.testing.assert_allclose(logged["omega"], [_elbow(1.2)(q) for q in logged["q"]], rtol=1e-12)


def test_the_command_line_takes_a_module(folder, monkeypatch):
    (folder / "cli_criteria.py").write_text(CRITERIA, encoding="utf-8")
    monkeypatch.syspath_prepend(str(folder))
    args = _parser().parse_args(
        ["run", "--strategy", "augmented", "--criterion", "cli_criteria:ElbowAt"]
    )
    criterion = scenario_from_args(args).prepare().task.criterion
    assert type(criterion).__module__ == "cli_criteria" and criterion.target == 1.2


def test_the_command_line_refuses_an_unknown_plain_name(capsys):
    with pytest.raises(SystemExit):
        _parser().parse_args(["run", "--criterion", "energy"])
    err = capsys.readouterr().err
    assert "argument --criterion: unknown criterion 'energy'" in err and "rest_posture" in err


def test_the_command_line_refuses_a_bad_criterion_in_one_line(folder, monkeypatch, capsys):
    monkeypatch.chdir(folder)
    status = main(["run", "--strategy", "augmented", "--criterion", "crit.py:DoubledGradient",
                   "--duration", "0.3", "--no-figures", "--quiet", "--out", str(folder / "o")])  # fmt: skip
    err = capsys.readouterr().err.strip()
    assert status == 2 and "\n" not in err and "Traceback" not in err
    assert err.startswith("nnac: error: strategy.criterion: ") and "gradient disagrees" in err
    assert not (folder / "o" / "log.npz").exists()


# ------------------------------------------------------------------ sweeps


def test_a_sweep_of_criteria_relative_to_its_spec(folder, tmp_path_factory, monkeypatch):
    monkeypatch.chdir(tmp_path_factory.mktemp("elsewhere"))
    spec = folder / "spec.toml"
    spec.write_text(
        '[strategy]\nkind = "augmented"\n[simulation]\nduration = 0.2\n[sweep]\n'
        '"strategy.criterion" = ["crit.py:ElbowAt", { name = "crit.py:ElbowAt", target = 0.5 },'
        ' "joint_displacement"]\n',
        encoding="utf-8",
    )
    cases = load_spec(spec).cases
    assert len({case.key for case in cases}) == 3
    for case, omega in zip(cases, (_elbow(1.2), _elbow(0.5), lambda q: 0.5 * q @ q)):
        logs = folder / f"case{case.index}"
        row = run_case(case.table, str(logs))
        assert row["status"] == "complete", row
        saved = np.load(logs / "log.npz")
        np.testing.assert_allclose(saved["omega"], [omega(q) for q in saved["q"]], rtol=1e-12)


def test_a_local_cluster_runs_file_criteria_in_its_worker_processes(folder):
    from nnac.sweep.run import run_sweep

    spec = folder / "spec.toml"
    spec.write_text(
        '[strategy]\nkind = "augmented"\n[simulation]\nduration = 0.2\n[sweep]\n'
        '"strategy.criterion" = [{ name = "crit.py:ElbowAt", target = 0.5 }, "crit.py:ElbowAt"]\n',
        encoding="utf-8",
    )
    loaded = load_spec(spec)
    result = run_sweep(loaded, folder / "out", workers=1, keep_logs=True, progress=False)
    assert result.statuses == {"complete": 2}
    for case, target in zip(loaded.cases, (0.5, 1.2)):
        (saved,) = (folder / "out").rglob(f"*{case.key}*/log.npz")
        logged = np.load(saved)
        np.testing.assert_allclose(logged["omega"], [_elbow(target)(q) for q in logged["q"]])


def test_a_sweep_refuses_a_criterion_before_any_case_runs(folder):
    spec = folder / "spec.toml"
    spec.write_text('[sweep]\n"strategy.criterion" = ["crit.py:ElbowAt", "crit.py:Elbow"]\n')
    with pytest.raises(
        ConfigurationError, match=r"^sweep case 1 .*crit\.py has no attribute 'Elbow'$"
    ):
        load_spec(spec)


# ------------------------------------------------------------------ the Python API


class Elbow(RedundancyCriterion):
    """Ω = ½ (q₂ − target)², with the default (difference) Hessian."""

    def __init__(self, target: float):
        self.target = target

    def value(self, q):
        return 0.5 * (q[1] - self.target) ** 2

    def gradient(self, q):
        g = np.zeros_like(q)
        g[1] = q[1] - self.target
        return g


class Spread(RedundancyCriterion):
    """Ω = ½ Σ_k (q_k − target)²: every joint held, with the default (difference) Hessian."""

    def __init__(self, target: float):
        self.target = target

    def value(self, q):
        return 0.5 * float(np.sum((q - self.target) ** 2))

    def gradient(self, q):
        return q - self.target


def test_an_instance_on_an_auto_gains_arm_is_guarded_and_tuned_for():
    panda = scenario_for("panda").with_strategy("augmented")
    mine = Spread(0.3)
    prepared = panda.prepare(criterion=mine)
    assert isinstance(prepared.task.criterion, LimitGuard) and prepared.task.criterion.base is mine
    assert prepared.tuning is not None and prepared.task.scale == prepared.tuning.h_scale
    again = panda.with_strategy("augmented", criterion=mine).prepare()
    assert again.task.criterion.base is mine
    metadata = json.loads(json.dumps(prepared.metadata()))
    assert metadata["scenario"]["strategy"]["criterion"] == {"kind": "Spread"}


def test_an_instance_that_leaves_a_self_motion_free_is_refused():
    """Ω of joint 2 alone holds one of the Panda's four self-motions: J_e = [J; J_h] is singular
    (its derived h scale was 2e14 and the run diverged in 14 ms before it was refused)."""
    panda = scenario_for("panda").with_strategy("augmented")
    with pytest.raises(SingularConfigurationError, match=r"LimitGuard\(Elbow\) does not change"):
        panda.prepare(criterion=Elbow(0.3))


def test_an_instance_gets_the_gains_and_guard_its_built_in_twin_gets():
    panda = scenario_for("panda").with_strategy("augmented", criterion="rest_posture")
    built_in = panda.prepare()
    robot, q0 = built_in.robot, built_in.q0
    mine = panda.prepare(criterion=RestPosture(q0, inertia_weights(robot, q0)))
    assert mine.controller.gains.to_dict() == built_in.controller.gains.to_dict()
    assert mine.task.scale == built_in.task.scale
    assert mine.task.criterion.to_dict() == built_in.task.criterion.to_dict()


def test_the_api_checks_an_instance_as_a_file_criterion_is_checked():
    class Steep(Elbow):
        def gradient(self, q):
            return 2.0 * super().gradient(q)

    scenario = default_scenario().with_strategy("augmented")
    scenario.prepare(criterion=Elbow(1.2))  # its twin with its own gradient passes
    message = (
        r"^strategy\.criterion: Steep: its gradient disagrees .* at joint 'joint2' it gives -0\.6"
    )
    with pytest.raises(ConfigurationError, match=message):
        scenario.prepare(criterion=Steep(1.2))


def test_the_api_refuses_what_is_not_a_criterion():
    with pytest.raises(ConfigurationError, match=r"^strategy\.criterion: .*object"):
        default_scenario().with_strategy("augmented").prepare(criterion=object())


# ------------------------------------------------------------------ refusals


@pytest.mark.parametrize(
    ("entry", "message"),
    [
        (
            '"crit.py:DoubledGradient"',
            r"DoubledGradient: its gradient disagrees with central "
            r"differences of its value at q0: at joint 'joint2' it gives -0\.6, the differences -0\.3",
        ),
        (
            '"crit.py:WrongHessian"',
            r"its Hessian disagrees with central differences of its "
            r"gradient at q0: at row joint 'joint2', column joint 'joint2' it gives 3, the differences 1",
        ),
        ('"crit.py:ShortGradient"', r"gradient\(q\) has shape \(2,\), expected \(3,\)$"),
        ('"crit.py:NotFinite"', r"value\(q\) is nan at q = \[0\.3, 0\.9, 0\.9\]$"),
        ('"crit.py:VectorValue"', r"value\(q\) must be a real scalar"),
        (
            '"crit.py:NotACriterion"',
            r"NotACriterion is a type, not a subclass of nnac\.RedundancyCriterion$",
        ),
        ('"crit.py:NoGradient"', r"NoGradient does not define gradient$"),
        ('"crit.py:Missing"', r"crit\.py has no attribute 'Missing'$"),
        ('"nowhere.py:ElbowAt"', r"nowhere\.py:ElbowAt: no such file$"),
        ('"syntax.py:ElbowAt"', r"executing syntax\.py raised SyntaxError: "),
        ('"raising.py:ElbowAt"', r"executing raising\.py raised ImportError: no numpy today$"),
        ('"no_such_module_xyz:ElbowAt"', r"no module named 'no_such_module_xyz' on Python's path"),
        (
            '{ name = "crit.py:ElbowAt", tagret = 1.0 }',
            r"wrong parameters for ElbowAt\(target=1\.2, "
            r"joint=1\): TypeError: got an unexpected keyword argument 'tagret'$",
        ),
        (
            '{ name = "crit.py:Spread", share = 1.0, extra = 2 }',
            r"wrong parameters for Spread\.for_arm",
        ),
        (
            '{ name = "crit.py:ElbowAt", target = "high" }',
            r"building it raised ValueError: could not "
            r"convert string to float: 'high'$",
        ),
        (
            '"crit.py:LongComplaint"',
            r"building it raised ValueError: (no ){50,}.*… \(\d+ characters\)$",
        ),
        (
            '"energy"',
            r"unknown 'energy'; valid: joint_displacement, rest_posture, joint_limits, "
            r"manipulability, clearance, self_collision, or your own class",
        ),
        ("3", r"must be a string or a table \{ name = \"module:Class\""),
        ("{ target = 1.0 }", r"must be a string or a table"),
    ],
)
def test_a_criterion_that_cannot_work_is_refused_in_one_line(folder, entry, message):
    (folder / "syntax.py").write_text("def broken(:\n    pass\n")
    (folder / "raising.py").write_text("raise ImportError('no numpy today')\n")
    path = _scenario_file(folder / "s.toml", entry)
    with pytest.raises(ConfigurationError) as caught:
        load_scenario(path)
    text = str(caught.value)
    assert "\n" not in text and len(text) < 600, text
    assert text.startswith("strategy.criterion: "), text
    assert re.search(message, text), text


def test_a_check_passes_real_smooth_criteria_off_zero_and_far_from_it():
    """Steep and flat, large and small values, large |q|: the tolerance is relative."""
    q0 = np.array([0.3, -2.0, 40.0])

    class Smooth(RedundancyCriterion):
        def __init__(self, scale):
            self.scale = scale

        def value(self, q):
            return self.scale * (np.cosh(q[0]) + np.sin(q[1]) ** 2 + 1e3 + 1e-2 * q[2] ** 3)

        def gradient(self, q):
            return self.scale * np.array([np.sinh(q[0]), np.sin(2 * q[1]), 3e-2 * q[2] ** 2])

    for scale in (1e-6, 1.0, 1e4):
        check_criterion(Smooth(scale), q0, ("a", "b", "c"))  # no exception

    class Barrier(RedundancyCriterion):  # exp((q₁ − 0.23)/0.01): steep past 0.23 rad
        def value(self, q):
            return float(np.exp((q[0] - 0.23) / 0.01))

        def gradient(self, q):
            return np.array([np.exp((q[0] - 0.23) / 0.01) / 0.01, 0.0, 0.0])

    check_criterion(Barrier(), q0, ("a", "b", "c"))  # Ω ≈ 1e3, ∇Ω ≈ 1e5: the differences are
    # off by ~2e-4 (their O(h²) error), within 1e-4·(1 + max|g|), not within an absolute 1e-4

    class Offset(RedundancyCriterion):  # ½qᵀq from a large reference: the quotient's rounding
        def value(self, q):
            return 1e7 + 0.5 * float(q @ q)

        def gradient(self, q):
            return q.copy()

    check_criterion(Offset(), np.array([0.3, -0.2, 0.5]), ("a", "b", "c"))  # rounding ~2e-3

    class Off(Smooth):  # 10 % too steep along the first joint: past 1e-4·(1 + max|g| = 48)
        def gradient(self, q):
            return Smooth.gradient(self, q) * np.array([1.1, 1.0, 1.0])

    with pytest.raises(
        ConfigurationError, match=r"at joint 'a' it gives 0\.3\d+, the differences 0\.3"
    ):
        check_criterion(Off(1.0), q0, ("a", "b", "c"))


def test_user_code_is_not_left_to_raise_its_own_error(folder):
    """A criterion whose gradient raises at q0 is one ConfigurationError, not a KeyError."""
    (folder / "keyerror.py").write_text(CRITERIA + "\n\nclass Broken(ElbowAt):\n"
                                        "    def gradient(self, q):\n        return {}['x']\n")  # fmt: skip
    path = _scenario_file(folder / "s.toml", '"keyerror.py:Broken"')
    with pytest.raises(ConfigurationError, match=r"Broken: gradient\(q\) raised KeyError: 'x'$"):
        load_scenario(path)


def test_the_example_file_runs_from_the_command_line(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(ROOT)
    for name in ("ElbowAt", "MidRange"):
        out = tmp_path / name
        argv = ["run", "--strategy", "augmented", "--criterion", f"examples/elbow_criterion.py:{name}",
                "--duration", "0.5", "--no-figures", "--quiet", "--out", str(out)]  # fmt: skip
        assert main(argv) == 0, capsys.readouterr().err
        assert (out / "log.npz").exists()


def test_the_criteria_pages_command_and_scenario_table_run_as_printed(
    tmp_path, monkeypatch, capsys
):
    page = (ROOT / "docs" / "criteria.md").read_text(encoding="utf-8")
    command = re.findall(r"^nnac run .*--criterion examples/.*$", page, flags=re.M)[0]
    monkeypatch.chdir(ROOT)
    out = tmp_path / "cli"
    argv = [*command.split()[1:], "--duration", "0.3", "--no-figures", "--quiet", "--out", str(out)]
    assert main(argv) == 0, capsys.readouterr().err
    (table,) = [
        b for b in re.findall(r"```toml\n(.*?)```", page, flags=re.S) if "criterion = {" in b
    ]
    (tmp_path / "soft_rest.py").write_text(
        (ROOT / "examples" / "soft_rest.py").read_text(encoding="utf-8"), encoding="utf-8"
    )
    path = tmp_path / "scenario.toml"
    path.write_text(table + "[simulation]\nduration = 0.3\n", encoding="utf-8")
    log = load_scenario(path).run()  # planar3r, the paper's gains: no guard on the criterion
    start = log.q[0]
    expected = [float(np.sum(1.0 - np.cos(q - start))) for q in log.q]  # the page's Ω, by hand
    np.testing.assert_allclose(log.omega, expected, rtol=1e-12, atol=1e-15)
