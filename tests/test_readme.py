"""The README's library examples run as printed."""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import numpy as np

from nnac import AugmentedTask, simulate
from nnac.exceptions import NnacWarning

README = Path(__file__).resolve().parent.parent / "README.md"


def python_blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", README.read_text(encoding="utf-8"), flags=re.S)


class StandInArm:
    """A driver for the README's loop: the simulated plant behind read_state/send_torque."""

    def __init__(self, periods: int):
        self.periods, self.sent, self.plant = periods, 0, None

    def attach(self, prepared):
        self.plant = prepared.plant()
        self.q, self.qd = prepared.q0.copy(), np.zeros(prepared.robot.n)

    def running(self) -> bool:
        return self.sent < self.periods

    def read_state(self):
        return self.q, self.qd

    def send_torque(self, tau):
        self.q, self.qd = self.plant.step(self.q, self.qd, tau, self.sent * self.plant.period)
        self.sent += 1


def test_the_closed_loop_example_drives_the_panda_and_saves_its_weights(tmp_path, monkeypatch):
    (block,) = [b for b in python_blocks() if "loop.step(q, qd)" in b]
    assert len(block.strip().splitlines()) <= 15
    monkeypatch.chdir(tmp_path)
    arm = StandInArm(periods=300)
    setup, _, rest = block.partition("loop = prepared.loop()")
    namespace = {"arm": arm}
    with warnings.catch_warnings():
        warnings.simplefilter("error", NnacWarning)  # the default strategy warns of nothing
        exec(setup, namespace)  # the README's own code
    assert isinstance(namespace["prepared"].task, AugmentedTask)  # auto: the Panda is redundant
    arm.attach(namespace["prepared"])
    exec("loop = prepared.loop()" + rest, namespace)
    loop = namespace["loop"]
    assert arm.sent == 300 and loop.steps == 300
    # the last step saw what simulate's log holds at the same time (same loop, same plant)
    prepared = namespace["prepared"]
    log = simulate(prepared.task, prepared.controller, prepared.q0, duration=0.299,
                   plant=prepared.plant())  # fmt: skip
    tool_rows = (loop.signals.x - loop.signals.xd)[: log.e.shape[1]]  # then the h rows
    np.testing.assert_allclose(tool_rows, log.e[-1], rtol=1e-9, atol=1e-12)
    assert (tmp_path / "panda.npz").exists()


def test_the_simulation_example_prints_the_error(capsys):
    (block,) = [b for b in python_blocks() if "log = simulate(" in b]
    exec(block, {})
    rms = float(capsys.readouterr().out.strip())
    assert 0 < rms < 6e-3
