"""The README's and docs/ pages' library examples run as printed, and their links and paths lead
somewhere."""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import numpy as np
import pytest

from nnac import AugmentedTask, simulate
from nnac.exceptions import NnacWarning

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
PAGES = [README, *sorted((ROOT / "docs").glob("*.md"))]
MAX_README_LINES = 300  # issue #27: a README that teaches; the rest lives in docs/


def python_blocks(pages=(README,)) -> list[str]:
    """The ```python blocks of the given pages, in order."""
    blocks = []
    for page in pages:
        blocks += re.findall(r"```python\n(.*?)```", page.read_text(encoding="utf-8"), flags=re.S)
    return blocks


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
    (block,) = [b for b in python_blocks() if "print(log.rms_error(5.0))" in b]
    exec(block, {})
    rms = float(capsys.readouterr().out.strip())
    assert 0 < rms < 6e-3


def test_the_robot_example_prints_what_its_comment_says(capsys):
    (block,) = [b for b in python_blocks() if "model = robot.model" in b]
    exec(block, {})
    printed = capsys.readouterr().out.strip()
    claimed = block.strip().splitlines()[-1].partition("#")[2].strip()
    assert printed == claimed


def test_the_criterion_example_brings_the_elbow_to_its_target():
    criteria = ROOT / "docs" / "criteria.md"
    (block,) = [b for b in python_blocks([criteria]) if "class ElbowAt(RedundancyCriterion)" in b]
    assert block.count("duration=20.0") == 1
    namespace = {}
    # 1 s, not 20: the page's criterion has no Hessian of its own, slow in Python
    exec(block.replace("duration=20.0", "duration=1.0"), namespace)
    log, criterion = namespace["log"], namespace["ElbowAt"](1.2)
    # the log's Ω is the README's criterion, and the self-motion lowered it
    np.testing.assert_allclose(log.omega, [criterion.value(q) for q in log.q], rtol=1e-12)
    assert log.omega[-1] < 0.5 * log.omega[0]


def test_the_readme_is_short():
    assert len(README.read_text(encoding="utf-8").splitlines()) <= MAX_README_LINES


def _anchor(heading: str) -> str:
    """GitHub's anchor of a markdown heading."""
    text = re.sub(r"[^\w\- ]", "", heading.strip().lower())
    return text.replace(" ", "-")


@pytest.mark.parametrize("page", PAGES, ids=lambda page: page.name)
def test_every_link_leads_to_a_file_and_heading_that_exist(page):
    text = page.read_text(encoding="utf-8")
    links = re.findall(r"\]\(([^)\s]+)\)", text)
    for link in links:
        if link.startswith(("http://", "https://")):
            continue
        target, _, anchor = link.partition("#")
        path = (page.parent / target).resolve() if target else page
        assert path.exists(), f"{page.name}: {link} leads nowhere"
        if anchor:
            headings = re.findall(r"^#+ (.*)$", path.read_text(encoding="utf-8"), flags=re.M)
            assert anchor in {_anchor(h) for h in headings}, f"{page.name}: no heading #{anchor}"


@pytest.mark.parametrize("page", PAGES, ids=lambda page: page.name)
def test_every_path_a_page_names_exists(page):
    text = page.read_text(encoding="utf-8")
    named = re.findall(r"\b((?:nnac|examples|benchmarks|docs|tests|robots)/[\w./]*\w)", text)
    for path in set(named):
        if path.startswith("docs/api"):
            continue  # built by pdoc, not kept in git (tests/test_api_docs.py builds it)
        assert (ROOT / path).exists(), f"{page.name} names {path}, which does not exist"
