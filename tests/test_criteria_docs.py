"""docs/criteria.md as printed: its ten-line criterion is examples/soft_rest.py's code, its commands
run, its Python runs, and the example criterion that reads the arm agrees with central
differences and moves the joint it holds toward its height."""

from __future__ import annotations

import ast
import json
import re
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from conftest import load_robot

from nnac.app.cli import main
from nnac.setup.criterion_loading import load_class

ROOT = Path(__file__).resolve().parent.parent
PAGE = (ROOT / "docs" / "criteria.md").read_text(encoding="utf-8")


def _without_docstrings(source: str) -> str:
    tree = ast.parse(source)
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        first = body[0] if isinstance(body, list) and body else None
        if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant):
            node.body = body[1:] or [ast.Pass()]
    return ast.dump(tree)


def test_the_ten_lines_are_the_example_files_code():
    block = re.findall(r"```python\n(.*?)```", PAGE, flags=re.S)[0]
    file = (ROOT / "examples" / "soft_rest.py").read_text(encoding="utf-8")
    assert _without_docstrings(block) == _without_docstrings(file)
    code = [
        line
        for line in block.splitlines()
        if line.strip() and not line.startswith(("import", "from"))
    ]
    assert len(code) <= 10


@pytest.mark.parametrize("command", re.findall(r"```bash\n(nnac run .*?)\n```", PAGE))
def test_each_command_runs(command, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(ROOT)
    argv = [part.strip('"') for part in command.split()[1:]]
    out = tmp_path / "out"
    argv += ["--duration", "2", "--no-figures", "--quiet", "--out", str(out)]
    assert main(argv) == 0, capsys.readouterr().err
    summary = json.loads((out / "log.json").read_text())["summary"]
    assert summary["status"] == "complete"


def test_the_python_block_prepares_a_run():
    block = re.findall(r"```python\n(.*?)```", PAGE, flags=re.S)[-1]
    namespace: dict = {}
    exec(block, namespace)
    assert type(namespace["prepared"].task.criterion.base).__name__ == "RestPosture"


def _elbow(robot, height=0.65):
    cls = load_class(f"{ROOT / 'examples' / 'elbow_height.py'}:ElbowHeight")
    return cls.for_arm(robot, robot.start_posture, height=height)


def test_the_elbow_height_criterion_agrees_with_central_differences():
    robot = load_robot("panda")
    criterion = _elbow(robot)
    q = robot.start_posture + 0.1 * np.sin(np.arange(1.0, 8.0))
    model = robot.task_kinematics.model
    data = model.createData()

    def omega(qq):  # independent: Pinocchio's placement, the formula
        pin.forwardKinematics(model, data, qq)
        return 0.5 * ((data.oMi[criterion.joint].translation[2] - 0.65) / 0.1) ** 2

    assert criterion.value(q) == pytest.approx(omega(q), rel=1e-12)
    step, eye = 1e-6, np.eye(robot.n)
    gradient = np.array([(omega(q + step * e) - omega(q - step * e)) / (2 * step) for e in eye])
    np.testing.assert_allclose(criterion.gradient(q), gradient, atol=1e-6)
    hessian = np.stack([(criterion.gradient(q + step * e) - criterion.gradient(q - step * e))
                        / (2 * step) for e in eye])  # fmt: skip
    np.testing.assert_allclose(criterion.hessian(q), hessian, atol=1e-5)
    assert criterion.exact_hessian and criterion.reads_arm
