"""Cost of one closed-loop control step of the default scenario, against a bare loop of the same plant.

The bare loop is what any simulated controller pays: the tool's kinematics, a Cartesian PD
(τ = Jᵀ(−K_p e − K_d ė)), and the same plant step (ABA, RK4, torque held). The closed loop is a
prepared scenario's run (``nnac.sim.simulation.simulate`` with the neural adaptive controller, logging,
the log's Ω and verdict); the preparation before it (start posture, gains, path check, once per
run) is timed apart. Both loops are timed in this process, alternately, several times; the script
prints medians and their ratio.

It also times what the input checks cost (strategy 1, one state, calls in a row): the compiled
kernel called bare, ``controller.compute`` (the signals' shape, dtype and finiteness checked, then
the same kernel) and ``ClosedLoop.step`` (the state checked, the task measured, the desired point
read, the controller, the effort clip).

Then, per catalog arm (planar3r, Panda, UR5, xArm7, each on its preset scenario) and strategy: the
closed loop per step against the bare loop of the same arm, and the control step alone, what a real
arm pays each period (``ClosedLoop.step``: state checks, the task's kinematics, for strategy 2 the
null space, h and J_h, the controller, the clip), timed call by call along a simulated run: p50, p99;
next to it, a compiled busy loop calibrated to the same p50, whose p99 is what the machine's own
interruptions do to a step of that length (the same work every call).

    python benchmarks/bench_step.py [--repeats 7] [--duration 20] [--arm-duration 5]
"""

from __future__ import annotations

import argparse
import statistics
import time
import warnings
from dataclasses import replace

import numpy as np
from environment import environment_line
from numba import njit

from nnac.setup.scenario import default_scenario


def bare_loop(scenario, duration: float) -> float:
    """Wall time [s] of a kinematics + Cartesian PD + plant loop over ``duration`` simulated seconds."""
    prepared = scenario.prepare()
    task, robot, period = prepared.task, prepared.robot, scenario.period
    plant = prepared.plant()
    steps = round(duration / period)
    xd, xd_dot, _ = task.desired(np.arange(steps + 1) * period)
    kp, kd = 200.0, 20.0
    q, qd = prepared.q0, np.zeros(robot.n)
    log_q = np.empty((steps + 1, robot.n))
    start = time.perf_counter()
    for k in range(steps):
        x, jacobian = task.measure(q)
        tau = jacobian.T @ (-kp * (x - xd[k]) - kd * (jacobian @ qd - xd_dot[k]))
        q, qd = plant.step(q, qd, tau, period)
        log_q[k + 1] = q
    return time.perf_counter() - start


def closed_loop(scenario, duration: float) -> tuple[float, float]:
    """Wall times [s] of preparing ``scenario`` (start posture, tuning, path check: once per run)
    and of running it for ``duration`` simulated seconds (the loop, logging, the log's Ω and
    verdict)."""
    start = time.perf_counter()
    prepared = replace(scenario, duration=duration).prepare()
    ready = time.perf_counter()
    prepared.run()
    return ready - start, time.perf_counter() - ready


def call_costs(scenario, calls: int) -> dict[str, float]:
    """Wall time [s] of ``calls`` calls each of the bare kernel, ``compute`` and ``ClosedLoop.step``."""
    from nnac.control.controllers.base import TaskSignals

    prepared = scenario.prepare()
    controller, q = prepared.controller, prepared.q0
    loop = prepared.loop()
    loop.reset(q)
    qd = np.zeros(prepared.robot.n)
    x, jacobian = prepared.task.measure(q)
    desired = [a[0] for a in prepared.task.desired(np.zeros(1))]
    signals = TaskSignals(q, qd, x, jacobian, *desired)
    g, c = controller.gains, controller
    arguments = (c.weights.theta, c.weights.offsets, c._hidden, c._bias, c.n, c.m, *signals, c.lam, c.kv,
                 c._gamma_hidden, c._gamma_output, g.k_theta, g.theta_max, c._kappa, c._sign,
                 c.period, c._tau, c._diag)  # fmt: skip
    kernel = controller._kernel
    times = {}
    start = time.perf_counter()
    for _ in range(calls):
        kernel(*arguments)
    times["kernel"] = time.perf_counter() - start
    start = time.perf_counter()
    for _ in range(calls):
        controller.compute(signals)
    times["compute"] = time.perf_counter() - start
    start = time.perf_counter()
    for _ in range(calls):
        loop.step(q, qd)
    times["step"] = time.perf_counter() - start
    return times


def control_steps(prepared, log) -> np.ndarray:
    """Wall time [s] of each ``ClosedLoop.step`` call along the states of ``log``."""
    loop = prepared.loop()
    loop.reset(prepared.q0)
    times = np.empty(log.t.size)
    clock = time.perf_counter
    for k in range(log.t.size):
        q, qd = log.q[k], log.qd[k]
        start = clock()
        loop.step(q, qd)
        times[k] = clock() - start
    return times


@njit(cache=True)
def _busy(iterations: int) -> float:
    total = 0.0
    for i in range(iterations):
        total += (i % 7) * 1e-9
    return total


def jitter_reference(p50_us: float, calls: int = 5000) -> tuple[float, float]:
    """p50 and p99 [us] of a compiled busy loop calibrated to last ``p50_us``: the same work every
    call, so its p99 is what this machine's interruptions alone do to a step of that length."""
    _busy(10)
    iterations = 10000
    for _ in range(3):  # calibrate on medians
        times = []
        for _ in range(200):
            start = time.perf_counter()
            _busy(iterations)
            times.append(time.perf_counter() - start)
        iterations = max(1, round(iterations * p50_us * 1e-6 / statistics.median(times)))
    times = np.empty(calls)
    for k in range(calls):
        start = time.perf_counter()
        _busy(iterations)
        times[k] = time.perf_counter() - start
    return float(np.percentile(times, 50) * 1e6), float(np.percentile(times, 99) * 1e6)


def per_arm(duration: float, repeats: int) -> list[str]:
    """The per-arm markdown table (rows as strings)."""
    from nnac.model.catalog import preset_names
    from nnac.setup.presets import scenario_for

    rows = [
        "| arm | strategy | closed loop [us/step] | / bare | / strategy 1 | control step p50 [us] "
        "| p99 [us] | busy loop p50 [us] | p99 [us] |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    print("\n".join(rows), flush=True)
    for name in preset_names():
        base = replace(scenario_for(name), duration=duration)
        steps = round(duration / base.period)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            bare = [bare_loop(base, duration) for _ in range(repeats)]
            for kind in ("cartesian", "augmented"):
                prepared = base.with_strategy(kind).prepare()  # not timed: done once per run
                closed = []
                for _ in range(repeats):
                    start = time.perf_counter()
                    log = prepared.run()
                    closed.append(time.perf_counter() - start)
                step = control_steps(prepared, log) * 1e6
                ratio = statistics.median(c / b for b, c in zip(bare, closed))
                if kind == "cartesian":
                    first, versus = closed, "1"
                else:
                    versus = f"{statistics.median(c / f for f, c in zip(first, closed)):.2f}x"
                busy = jitter_reference(float(np.percentile(step, 50)))
                reference = f"{busy[0]:.1f} | {busy[1]:.1f}"
                rows.append(
                    f"| {name} | {kind} | {statistics.median(closed) / steps * 1e6:.1f} | "
                    f"{ratio:.2f}x | {versus} | {np.percentile(step, 50):.1f} | "
                    f"{np.percentile(step, 99):.1f} | {reference} |"
                )
                print(rows[-1], flush=True)
    return rows


def main() -> None:
    print(environment_line(), flush=True)
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--duration", type=float, default=20.0, help="simulated seconds per run")
    parser.add_argument("--arm-duration", type=float, default=5.0,
                        help="simulated seconds per run of the per-arm table (0: no table)")  # fmt: skip
    args = parser.parse_args()
    scenario = default_scenario()
    steps = round(args.duration / scenario.period)
    augmented = scenario.with_strategy("augmented")
    closed_loop(scenario, 0.05)  # load the compiled kernel before timing
    bare, closed, closed_2, calls, preparing = [], [], [], [], []
    for _ in range(args.repeats):
        bare.append(bare_loop(scenario, args.duration))
        prepare, run = closed_loop(scenario, args.duration)
        closed.append(run)
        prepare_2, run = closed_loop(augmented, args.duration)
        closed_2.append(run)
        preparing.append(prepare + prepare_2)
        calls.append(call_costs(scenario, steps))
    per_step = {name: statistics.median(times) / steps * 1e6 for name, times in
                (("bare", bare), ("1", closed), ("2", closed_2))}  # fmt: skip
    ratio_1 = statistics.median(c / b for b, c in zip(bare, closed))
    ratio_2 = statistics.median(c / b for b, c in zip(bare, closed_2))
    print(f"default scenario, {steps} steps per run, {args.repeats} runs each, medians:")
    print(f"  bare loop (kinematics + Cartesian PD + ABA/RK4):   {per_step['bare']:6.2f} us/step")
    print(f"  strategy 1 closed loop (neural controller):        {per_step['1']:6.2f} us/step")
    print(f"  strategy 2 closed loop (augmented task, ½qᵀq):      {per_step['2']:6.2f} us/step")
    ratio_21 = statistics.median(c2 / c1 for c1, c2 in zip(closed, closed_2))
    print(f"  ratio strategy 1 / bare: {ratio_1:.2f}x, strategy 2 / bare: {ratio_2:.2f}x, "
          f"strategy 2 / strategy 1: {ratio_21:.2f}x (medians of per-run ratios)")  # fmt: skip
    print(f"  {args.duration:g} s default run: strategy 1 {statistics.median(closed):.3f} s wall, "
          f"strategy 2 {statistics.median(closed_2):.3f} s wall, after preparing both in "
          f"{statistics.median(preparing) * 1e3:.0f} ms")  # fmt: skip
    call = {name: statistics.median(c[name] for c in calls) / steps * 1e6 for name in calls[0]}
    checks = statistics.median((c["compute"] - c["kernel"]) / steps * 1e6 for c in calls)
    print(f"strategy 1, one state, {steps} calls in a row, medians:")
    print(f"  compiled kernel, bare:                             {call['kernel']:6.2f} us/call")
    print(f"  controller.compute (signals checked, then kernel): {call['compute']:6.2f} us/call")
    print(f"  ClosedLoop.step (state checked, kinematics, ...):  {call['step']:6.2f} us/call")
    print(
        f"  the checks: {checks:.2f} us/call, "
        f"{statistics.median(c['compute'] / c['kernel'] for c in calls):.2f}x the bare kernel"
    )
    if args.arm_duration > 0:
        print(f"per arm, preset scenarios, {args.arm_duration:g} s runs, medians of "
              f"{min(args.repeats, 3)}:")  # fmt: skip
        per_arm(args.arm_duration, min(args.repeats, 3))


if __name__ == "__main__":
    main()
