"""nnac's ClosedLoop at 1 kHz of wall-clock time, against a stand-in for a real arm's driver.

    python examples/hardware_loop.py [--robot planar3r] [--duration 5] [--rate 1000]

A real driver offers two calls, read the joint state and send a torque; ``StandInArm`` is nnac's
simulated plant behind exactly those two calls, advancing one period per torque sent. The loop is
what runs on hardware: read, ``loop.step``, send, then wait for the next deadline (spinning). It prints the
control latency (read → torque ready) as p50/p99, the deadline misses, and the tracking error.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import replace

import numpy as np

from nnac import NnacError
from nnac.setup.presets import scenario_for


class StandInArm:
    """The simulated arm behind a driver's interface: ``read_state()`` and ``send_torque(tau)``.

    Args:
        plant: The :class:`nnac.sim.plant.Plant` that plays the arm.  q0: its initial posture [rad].
    """

    def __init__(self, plant, q0: np.ndarray):
        self.plant, self.time = plant, 0.0
        self.q, self.qd = np.array(q0, dtype=float), np.zeros(len(q0))

    def read_state(self) -> tuple[np.ndarray, np.ndarray]:
        """The measured joint positions [rad] and velocities [rad/s], (n,) each."""
        return self.q.copy(), self.qd.copy()

    def send_torque(self, tau: np.ndarray) -> None:
        """Apply τ [N·m], (n,), held for one period (here: the plant advances by it)."""
        self.q, self.qd = self.plant.step(self.q, self.qd, tau, self.time)
        self.time += self.plant.period


def wait_until(deadline: float) -> None:
    """Busy-wait until ``deadline`` (perf_counter seconds): on a kernel without real-time
    scheduling, sleep's wake-up is late by a good part of a 1 ms period (and a sleeping core wakes
    up cold). It costs one core while the loop runs."""
    while time.perf_counter() < deadline:
        pass


def run(robot: str, duration: float, rate: float) -> int:
    prepared = replace(scenario_for(robot), period=1.0 / rate).prepare()
    loop = prepared.loop()
    loop.reset(prepared.q0)
    arm = StandInArm(prepared.plant(), prepared.q0)
    steps = round(duration * rate)
    latency, errors, misses = np.empty(steps), np.empty(steps), 0
    deadline = time.perf_counter()
    done = 0
    try:
        for k in range(steps):
            q, qd = arm.read_state()
            start = time.perf_counter()
            tau = loop.step(q, qd)
            latency[k] = time.perf_counter() - start
            arm.send_torque(tau)
            errors[k] = np.linalg.norm(loop.signals.x[: loop.task.tool_dimension]
                                       - loop.signals.xd[: loop.task.tool_dimension])  # fmt: skip
            done = k + 1
            deadline += loop.period
            if time.perf_counter() > deadline:
                misses += 1  # late: the next period starts now, the schedule stays fixed
            else:
                wait_until(deadline)
    except KeyboardInterrupt:
        print("interrupted: a real loop would now command the arm's brakes", file=sys.stderr)
    except NnacError as error:  # the loop refused: stop sending torques
        print(f"hardware_loop: stopped at step {done}: {error}", file=sys.stderr)
        return 1
    if done == 0:
        return 1
    micro = latency[:done] * 1e6
    last = errors[max(0, done - round(rate)) : done]
    print(
        f"{prepared.robot.name} at {rate:g} Hz for {done / rate:g} s ({done} steps): control "
        f"latency p50 {np.percentile(micro, 50):.0f} us, p99 {np.percentile(micro, 99):.0f} us, "
        f"max {micro.max():.0f} us; deadline misses {misses} ({100 * misses / done:.2f} %); "
        f"tracking error over the last second: RMS {np.sqrt(np.mean(last**2)) * 1e3:.2f} mm"
    )
    return 0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--robot", default="planar3r", help="a catalog name or a URDF path")
    parser.add_argument("--duration", type=float, default=5.0, help="wall-clock seconds to run")
    parser.add_argument("--rate", type=float, default=1000.0, help="control rate [Hz]")
    args = parser.parse_args()
    if not (args.duration > 0 and args.rate > 0):
        parser.error("--duration and --rate must be positive")
    try:
        return run(args.robot, args.duration, args.rate)
    except NnacError as error:
        print(f"hardware_loop: {error}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
