"""Strategy 2 with derived gains keeps a joint that starts near its limit off its stop (issue #25).

The arm is random arm 285 with 5 joints (``nnac.model.collection.random_arm_urdf(285, 5)``), from the
start the posture search chose for it (given here, so that a change to that search does not
change the test): its light last joint, weighed 0.11 by the rest posture, starts 0.115 rad (2 % of
its range) from its upper limit, and the circle takes it there within a second. With the guard's
zone narrowed to stay short of that start, the guard's push at the limit (κ w a / 2) was 0.034
against the 0.045 the rest posture pulled with along the self-motion: the joint sat on its stop
for 24 % of a 20 s run, with 19 % of the steps clipped (52 % of these 2.5 s). With the zone its
share of the range, it stays off.
"""

from __future__ import annotations

import warnings
from dataclasses import replace

import numpy as np

from nnac.exceptions import NnacWarning
from nnac.model.collection import random_arm_urdf
from nnac.setup.overrides import apply_overrides
from nnac.setup.presets import scenario_for

#: The posture search's start for random arm 285 (5 joints) [rad].
START = [0.25702668992283834, 0.9060072640484772, -1.1537938006471697, 0.07858101883745819,
         2.6847242333336494]  # fmt: skip


def test_strategy_2_keeps_a_joint_that_starts_near_its_limit_off_its_stop(tmp_path):
    urdf = tmp_path / "random285.urdf"
    urdf.write_text(random_arm_urdf(285, 5))
    table = {"robot": {"tool": "tool", "axes": "xyz"}, "strategy": {"kind": "augmented"}}
    scenario = replace(apply_overrides(scenario_for(str(urdf)), table), q0=np.array(START))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NnacWarning)
        prepared = replace(scenario, duration=2.5).prepare()
    low, high = prepared.robot.lower_limits, prepared.robot.upper_limits
    assert high[4] - START[4] < 0.025 * (high[4] - low[4])  # the case: a start near a limit
    log = prepared.run()
    assert log.stopped.mean() < 0.01, f"a joint at a stop for {100 * log.stopped.mean():.1f} %"
    assert log.saturated.mean() < 0.01, f"{100 * log.saturated.mean():.1f} % of steps clipped"
    assert log.status == "complete"
    assert np.min(np.minimum(log.q - low, high - log.q)) > 0.0
