"""A run's control steps keep the GIL: another thread of the process is not woken at every step.

NumPy lets go of the GIL around fancy indexing, ``take``, ``dot``, ``norm``, ``argmax``, ``svd`` and
random draws, whatever the size. A thread that waits for the GIL meanwhile (a Dask worker's event
loop, a thread of the caller's own) is then woken at each release and loses the GIL again at once;
the step's thread pays for every one of those wake-ups (:mod:`nnac.model.row_selection`).

The count here is of releases, not of time: the waiter asks for the GIL and lets go of it at once,
forever, and the switch interval is made longer than any run, so nothing but a release by the
run's thread ever wakes it (no timer, no forced switch). Its wake-ups (Linux's per-thread context
switches) then number a handful per run's step loop when the steps keep the GIL, whatever the
machine's load or the run's wall time; load can only merge wake-ups, never add one. They are read
as the step loop starts and as it ends: a run's setup and its verdict let go of the GIL a few
dozen times whatever its length (file reads, SVDs), which is not a cost per step. What the waiter
costs in time is measured by ``benchmarks/bench_gil.py``.
"""

from __future__ import annotations

import os
import sys
import threading

import numpy as np
import pytest

from nnac.setup.scenario_file import scenario_from_table
from nnac.sim import simulation
from nnac.sim.sensors import VelocityNoise

pytestmark = pytest.mark.skipif(
    not sys.platform.startswith("linux") or len(os.sched_getaffinity(0)) < 2,
    reason="counts a thread's wake-ups in /proc; the waiter needs a core to be woken on",
)

#: Wake-ups of the waiter per control step above which a step lets go of the GIL. Steps that keep
#: it give a few per run's loop (1–8 in 4000 steps here, ~0.002 a step, at a load of 8 on 2 cores
#: as at none); one release a step, 0.05–1 (the waiter misses releases while it waits for a core).
LIMIT = 0.01
#: Longer than any run [s]: a thread waiting for the GIL is never granted it by a timeout.
NO_FORCED_SWITCH = 1000.0

SCENARIOS = {
    "default": {},
    "strategy 2": {"strategy": {"kind": "augmented"}},
    "strategy 2, rest posture": {"strategy": {"kind": "augmented", "criterion": "rest_posture"}},
    "strategy 2, joint limits, guard": {
        "strategy": {"kind": "augmented", "criterion": "joint_limits", "limit_guard": "auto"}
    },
    "numpy backend, strategy 2": {
        "controller": {"backend": "numpy"},
        "strategy": {"kind": "augmented"},
    },
    "velocity noise, payload": {
        "disturbance": {"velocity_noise": 0.01, "payload_kg": 0.5, "payload_time": 0.5}
    },
    "panda, strategy 2": {"robot": {"name": "panda"}, "strategy": {"kind": "augmented"}},
    "panda, pose": {"robot": {"name": "panda", "task": "pose"}, "strategy": {"kind": "augmented"}},
    "panda, approach axis": {
        "robot": {"name": "panda", "task": "pose5"},
        "strategy": {"kind": "augmented"},
    },
    "planar3r, axes zx": {"robot": {"axes": "zx"}},
}


def _voluntary_switches(thread_id: int) -> int:
    with open(f"/proc/self/task/{thread_id}/status") as status:
        for line in status:
            if line.startswith("voluntary_ctxt_switches"):
                return int(line.split()[1])
    raise RuntimeError("no voluntary_ctxt_switches in /proc")


def _waiter_wakeups_per_step(prepared, monkeypatch) -> float:
    """Wake-ups per control step, while the step loop of ``prepared.run()`` runs, of a thread
    that only ever waits for the GIL: it lets go of it as soon as it has it, and no switch
    interval ends its wait."""
    stop, started, counts = threading.Event(), [], []
    step_loop = simulation._run

    def counted_step_loop(*args):
        counts.append(_voluntary_switches(started[0]))
        try:
            return step_loop(*args)
        finally:
            counts.append(_voluntary_switches(started[0]))

    def waiter():
        started.append(threading.get_native_id())
        while not stop.is_set():
            os.sched_yield()  # lets go of the GIL at once, then waits for it again

    monkeypatch.setattr(simulation, "_run", counted_step_loop)
    interval = sys.getswitchinterval()
    sys.setswitchinterval(NO_FORCED_SWITCH)
    thread = threading.Thread(target=waiter, daemon=True)
    thread.start()
    try:
        while not started:
            stop.wait(0.001)  # lets the waiter start (a condition, not a duration)
        log = prepared.run()
    finally:
        stop.set()
        thread.join()
        sys.setswitchinterval(interval)
    before, after = counts
    return (after - before) / len(log.t)


@pytest.mark.parametrize("table", SCENARIOS.values(), ids=SCENARIOS.keys())
def test_a_runs_steps_do_not_let_go_of_the_gil(table, monkeypatch):
    table = {**table, "simulation": {"duration": 4.0}}
    prepared = scenario_from_table(table).prepare()
    prepared.run()  # compiled code loaded, caches warm: the run measured is the steady one
    prepared = scenario_from_table(table).prepare()
    assert _waiter_wakeups_per_step(prepared, monkeypatch) < LIMIT


def test_the_waiter_sees_a_step_that_lets_go_of_the_gil(monkeypatch):
    """The measure can fail: one fancy index per step (as the task rows were taken before)."""
    from nnac.model.row_selection import RowSelection

    take = RowSelection.take

    def fancy(self, array, axis=0):
        rows = take(self, array, axis)
        return rows[np.arange(rows.shape[0])]  # the same array, through a fancy index

    monkeypatch.setattr(RowSelection, "take", fancy)
    prepared = scenario_from_table({"simulation": {"duration": 4.0}}).prepare()
    assert _waiter_wakeups_per_step(prepared, monkeypatch) > LIMIT


def test_velocity_noise_drawn_in_blocks_is_the_per_step_stream():
    """Value for value the draws of one ``normal`` call per step, from the same seed."""
    sensor = VelocityNoise(0.02, seed=7)
    sensor.reset(3)
    qd = np.zeros(3)
    drawn = np.array([sensor.read(qd, qd)[1] for _ in range(2500)])
    reference = np.random.default_rng(7)
    np.testing.assert_array_equal(drawn, [reference.normal(0.0, 0.02, 3) for _ in range(2500)])
    sensor.reset(3)  # a new run starts the stream again
    np.testing.assert_array_equal(sensor.read(qd, qd)[1], drawn[0])
