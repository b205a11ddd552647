"""ClosedLoop as a user drives it: their own integrator, checked signals, weights, new targets."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import ElbowAt

from nnac import (
    ClosedLoop,
    ConfigurationError,
    NnacError,
    NotResetError,
    SignalError,
    TrajectoryError,
)
from nnac.control.controllers import (
    NetworkShape,
    NeuralAdaptiveController,
    NeuralGains,
    TaskSignals,
)
from nnac.setup.scenario import default_scenario
from nnac.tasks.augmented import AugmentedTask
from nnac.tasks.cartesian import CartesianTask
from nnac.tasks.criteria import JointDisplacement
from nnac.trajectories import Circle, Transition


def own_rk4(robot, period):
    """The user's plant: RK4 on Pinocchio's ABA with τ held over the period (not nnac's Plant)."""
    model = robot.model
    data = model.createData()

    def step(q, qd, tau):
        def f(q, v):
            return v, pin.aba(model, data, q, v, tau)

        k1 = f(q, qd)
        k2 = f(q + 0.5 * period * k1[0], qd + 0.5 * period * k1[1])
        k3 = f(q + 0.5 * period * k2[0], qd + 0.5 * period * k2[1])
        k4 = f(q + period * k3[0], qd + period * k3[1])
        q = q + period / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        qd = qd + period / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
        return q, qd

    return step


def drive(loop, q, qd, steps, plant):
    """``steps`` periods of the user's loop; returns the tracking errors (steps, m) and the last state."""
    errors = np.empty((steps, loop.task.tool_dimension))
    for k in range(steps):
        tau = loop.step(q, qd)
        errors[k] = loop.signals.x - loop.signals.xd
        q, qd = plant(q, qd, tau)
    return errors, q, qd


def test_a_users_loop_around_their_own_aba_integrator_tracks_as_simulate_does():
    prepared = default_scenario().prepare()
    simulated = prepared.run().rms_error(5.0)
    loop = prepared.loop()
    loop.reset(prepared.q0)
    steps = round(prepared.scenario.duration / loop.period) + 1
    plant = own_rk4(prepared.robot, loop.period)
    errors, _, _ = drive(loop, prepared.q0, np.zeros(prepared.robot.n), steps, plant)
    last = errors[-5001:]
    mine = float(np.sqrt(np.mean(np.sum(last**2, axis=1))))
    assert mine == pytest.approx(simulated, rel=0.02)
    assert mine < 6e-3 and loop.time == pytest.approx(steps * loop.period)


def _neural(robot, backend, circle=None):
    circle = circle or Circle.starting_at(robot.position(robot.start_posture), 0.1, 5.0)
    task = CartesianTask(robot, circle)
    controller = NeuralAdaptiveController(backend=backend)
    controller.reset(task, 1e-3)
    return task, controller


def _signals(task, q, qd):
    x, jacobian = task.measure(q)
    xd, xd_dot, xd_ddot = (a[0] for a in task.desired(np.zeros(1)))
    return TaskSignals(q, qd, x, jacobian, xd, xd_dot, xd_ddot)


@pytest.mark.parametrize("backend", ["compiled", "numpy"])
def test_both_backends_refuse_a_bad_signal_and_keep_their_weights(planar3r, backend):
    task, controller = _neural(planar3r, backend)
    q = planar3r.start_posture
    good = _signals(task, q, np.zeros(3))
    controller.compute(good)
    before = controller.state().copy()
    nan = np.array([0.0, np.nan, 0.0])
    bad = {
        "a 2-joint state for a 3-joint arm": good._replace(q=q[:2], qd=np.zeros(2)),
        "a NaN velocity": good._replace(qd=nan),
        "an infinite position": good._replace(q=np.array([np.inf, 0.9, 0.9])),
        "a Jacobian of the wrong shape": good._replace(jacobian=good.jacobian[:, :2]),
        "a NaN desired acceleration": good._replace(xd_ddot=np.array([np.nan, 0.0])),
        "integers for q": good._replace(q=np.array([0, 1, 1])),
    }
    for what, signals in bad.items():
        if what == "integers for q":
            controller.compute(signals)  # converted, not refused: a real number is a number
            before = controller.state().copy()
            continue
        with pytest.raises(SignalError):
            controller.compute(signals)
        np.testing.assert_array_equal(controller.state(), before, err_msg=what)


@pytest.mark.parametrize("backend", ["compiled", "numpy"])
def test_each_signal_of_the_wrong_size_is_named_and_nothing_learns(planar3r, backend):
    task, controller = _neural(planar3r, backend)
    good = _signals(task, planar3r.start_posture, np.zeros(3))
    controller.compute(good)
    before = controller.state().copy()
    for name, value in good._asdict().items():
        short = value[:, :-1] if value.ndim == 2 else value[:-1]
        with pytest.raises(SignalError) as error:
            controller.compute(good._replace(**{name: np.ascontiguousarray(short)}))
        assert error.value.signal == name
        np.testing.assert_array_equal(controller.state(), before, err_msg=name)


def test_signals_of_other_types_give_the_torque_arrays_give(planar3r, rng):
    """Lists, float32 and strided views are converted (the compiled kernel takes only C-contiguous
    float64): τ and the learning equal those of the same values as arrays."""
    task, reference = _neural(planar3r, "compiled")
    _, other = _neural(planar3r, "compiled")
    qd = rng.normal(size=3).astype(np.float32)  # values that float32 holds exactly
    good = _signals(task, planar3r.start_posture, qd.astype(np.float64))
    strided = np.repeat(good.xd, 2)[::2]
    converted = good._replace(q=list(good.q), qd=qd, jacobian=np.asfortranarray(good.jacobian),
                              xd=strided)  # fmt: skip
    for _ in range(3):
        np.testing.assert_array_equal(other.compute(converted), reference.compute(good))
    np.testing.assert_array_equal(other.state(), reference.state())


@pytest.mark.parametrize("backend", ["compiled", "numpy"])
def test_read_only_signals_give_the_torque_writable_ones_give(planar3r, rng, backend):
    """A driver's buffers are often read-only (``np.frombuffer``): the controller and the loop take
    them as they take any array, and leave them as they were."""
    task, reference = _neural(planar3r, backend)
    _, other = _neural(planar3r, backend)
    good = _signals(task, planar3r.start_posture, rng.normal(size=3))
    frozen = TaskSignals(*(value.copy() for value in good))
    for value in frozen:
        value.flags.writeable = False
    for _ in range(3):
        np.testing.assert_array_equal(other.compute(frozen), reference.compute(good))
    np.testing.assert_array_equal(other.state(), reference.state())
    loop = _loop(planar3r)
    q, qd = planar3r.start_posture.copy(), np.zeros(3)
    q.flags.writeable = qd.flags.writeable = False
    tau = loop.step(q, qd)
    assert tau.shape == (3,) and np.all(np.isfinite(tau))


def test_both_backends_name_the_same_signal(planar3r):
    messages = []
    for backend in ("compiled", "numpy"):
        task, controller = _neural(planar3r, backend)
        good = _signals(task, planar3r.start_posture, np.zeros(3))
        with pytest.raises(SignalError) as error:
            controller.compute(good._replace(qd=np.array([0.0, np.nan, 0.0])))
        messages.append((error.value.signal, str(error.value).split(":")[0]))
    assert messages[0] == messages[1] and messages[0][0] == "qd"


def _loop(robot, **gains):
    task = CartesianTask(robot, Circle.starting_at(robot.position(robot.start_posture), 0.1, 5.0))
    loop = ClosedLoop(task, NeuralAdaptiveController(NeuralGains(**gains)), 1e-3)
    loop.reset(robot.start_posture)
    return loop


def test_step_checks_the_state_before_anything_is_computed(planar3r):
    loop = _loop(planar3r)
    with pytest.raises(NotResetError, match="reset"):
        ClosedLoop(loop.task, loop.controller, 1e-3).step(np.zeros(3), np.zeros(3))
    with pytest.raises(SignalError, match=r"qd: expected shape \(3,\), got \(2,\)"):
        loop.step(planar3r.start_posture, np.zeros(2))
    with pytest.raises(SignalError, match="q: has a non-finite entry"):
        loop.step(np.array([0.3, np.nan, 0.9]), np.zeros(3))
    with pytest.raises(SignalError, match="q: is not an array of numbers"):
        loop.step(["a", "b", "c"], np.zeros(3))
    assert loop.steps == 0  # nothing counted as a step
    tau = loop.step(list(planar3r.start_posture), (0, 0, 0))  # any sequence of numbers is fine
    assert tau.shape == (3,) and np.all(np.isfinite(tau)) and loop.steps == 1


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize("form", ["array", "list"])  # the compiled check's case, and the other
def test_a_non_finite_velocity_alone_is_refused_as_itself_before_the_task_is_measured(
    planar3r, bad, form, monkeypatch
):
    loop = _loop(planar3r)
    measured = []
    measure = loop.task.measure
    monkeypatch.setattr(loop.task, "measure", lambda q: measured.append(q) or measure(q))
    q = planar3r.start_posture
    qd = np.array([0.1, bad, -0.2])
    with pytest.raises(SignalError) as error:
        loop.step(q, qd if form == "array" else qd.tolist())
    assert error.value.signal == "qd" and "non-finite" in error.value.reason
    assert measured == [] and loop.steps == 0  # refused before anything was computed
    loop.step(q, np.zeros(3))  # and the loop goes on with a good one
    assert len(measured) == 1 and loop.steps == 1


def test_torques_are_clipped_to_the_effort_limits_and_say_so(planar3r):
    loop = _loop(planar3r, kv=200.0)
    q = planar3r.start_posture + 0.3  # far from the path: a large correction
    tau = loop.step(q, np.zeros(3))
    assert loop.saturated and np.all(np.abs(tau) <= planar3r.effort_limits)
    raw = ClosedLoop(loop.task, loop.controller, 1e-3, limit_effort=False)
    raw.reset(planar3r.start_posture)
    assert np.any(np.abs(raw.step(q, np.zeros(3))) > planar3r.effort_limits)


def test_saved_weights_continue_the_run_exactly(planar3r, tmp_path):
    plant = own_rk4(planar3r, 1e-3)
    loop = _loop(planar3r)
    _, q, qd = drive(loop, planar3r.start_posture, np.zeros(3), 300, plant)
    path = loop.save_weights(tmp_path / "w")
    assert path.suffix == ".npz" and path.exists()
    saved = loop.controller.state().copy()
    other = _loop(planar3r)
    assert not np.array_equal(other.controller.state(), saved)  # a reset starts afresh
    other.load_weights(path)
    np.testing.assert_array_equal(other.controller.state(), saved)
    # from the same signals, both controllers now compute and learn the same thing
    signals = _signals(loop.task, q, qd)
    for _ in range(3):
        np.testing.assert_array_equal(
            loop.controller.compute(signals), other.controller.compute(signals)
        )
    np.testing.assert_array_equal(loop.controller.state(), other.controller.state())


def test_weights_of_another_controller_or_a_bad_file_are_refused(planar3r, tmp_path):
    path = _loop(planar3r).save_weights(tmp_path / "w.npz")
    wider = ClosedLoop(
        _loop(planar3r).task, NeuralAdaptiveController(shape=NetworkShape(hidden_h=7)), 1e-3
    )
    wider.reset(planar3r.start_posture)
    with pytest.raises(ConfigurationError, match="holds controller"):
        wider.load_weights(path)
    augmented = ClosedLoop(AugmentedTask(_loop(planar3r).task, JointDisplacement()),
                           NeuralAdaptiveController(), 1e-3)  # fmt: skip
    augmented.reset(planar3r.start_posture)
    with pytest.raises(ConfigurationError, match="holds task_rows"):
        augmented.load_weights(path)
    (tmp_path / "junk.npz").write_bytes(b"not a zip file")
    with pytest.raises(NnacError, match=r"junk\.npz: not an nnac weights file"):
        _loop(planar3r).load_weights(tmp_path / "junk.npz")
    with pytest.raises(NnacError, match="no such weights file"):
        _loop(planar3r).load_weights(tmp_path / "absent.npz")
    from nnac.control.controllers import PDGravity

    pd = ClosedLoop(_loop(planar3r).task, PDGravity(planar3r), 1e-3)
    pd.reset(planar3r.start_posture)
    with pytest.raises(ConfigurationError, match="PDGravity: it does not learn"):
        pd.save_weights(tmp_path / "pd")
    assert pd.adapting is False


def test_frozen_adaptation_keeps_the_weights_and_still_controls(planar3r):
    plant = own_rk4(planar3r, 1e-3)
    loop = _loop(planar3r)
    learning, q, qd = drive(loop, planar3r.start_posture, np.zeros(3), 4000, plant)
    assert loop.adapting
    loop.adapting = False
    frozen = loop.controller.state().copy()
    errors, q, qd = drive(loop, q, qd, 500, plant)
    np.testing.assert_array_equal(loop.controller.state(), frozen)
    # still tracking with what it had learnt (the first 0.5 s, unlearnt, is far worse)
    worst = np.linalg.norm(errors, axis=1).max()
    assert worst < 0.2 * np.linalg.norm(learning[:500], axis=1).max()
    loop.adapting = True
    drive(loop, q, qd, 5, plant)
    assert not np.array_equal(loop.controller.state(), frozen)


def test_a_transition_meets_both_ends_in_position_velocity_and_acceleration(rng):
    start, goal = rng.normal(size=3), rng.normal(size=3)
    v0, a0 = rng.normal(size=3), rng.normal(size=3)
    duration = 1.7
    transition = Transition(start, goal, duration, v0, a0)
    p, v, a = transition.sample(np.array([0.0, duration, duration + 1.0]))
    np.testing.assert_allclose([p[0], v[0], a[0]], [start, v0, a0], atol=1e-12)
    np.testing.assert_allclose([p[1], v[1], a[1]], [goal, np.zeros(3), np.zeros(3)], atol=1e-10)
    np.testing.assert_allclose([p[2], v[2], a[2]], [goal, np.zeros(3), np.zeros(3)], atol=1e-10)
    # velocity and acceleration are the derivatives of position and velocity (central differences)
    times = np.linspace(0.05, duration - 0.05, 13)
    step = 1e-6
    p_plus, v_plus, _ = transition.sample(times + step)
    p_minus, v_minus, _ = transition.sample(times - step)
    _, v_mid, a_mid = transition.sample(times)
    np.testing.assert_allclose((p_plus - p_minus) / (2 * step), v_mid, atol=1e-6)
    np.testing.assert_allclose((v_plus - v_minus) / (2 * step), a_mid, atol=1e-5)
    with pytest.raises(ConfigurationError, match="duration"):
        Transition(start, goal, 0.0)


def test_move_to_switches_the_desired_motion_without_a_jump(planar3r):
    plant = own_rk4(planar3r, 1e-3)
    loop = _loop(planar3r)
    _, q, qd = drive(loop, planar3r.start_posture, np.zeros(3), 4700, plant)
    before = loop.signals
    goal = planar3r.position(planar3r.start_posture) + np.array([0.05, -0.05])
    loop.move_to(goal, 1.0)
    loop.step(q, qd)
    after = loop.signals
    # one period on from where the old motion was: the jump is what one period of motion makes
    np.testing.assert_allclose(after.xd, before.xd + before.xd_dot * 1e-3, atol=1e-6)
    np.testing.assert_allclose(after.xd_dot, before.xd_dot + before.xd_ddot * 1e-3, atol=1e-4)
    errors, q, qd = drive(loop, q, qd, 2000, plant)
    np.testing.assert_allclose(loop.signals.xd, goal, atol=1e-12)
    distance = np.linalg.norm(errors, axis=1)
    assert distance[-1] < 0.01 and distance[-1] < distance[1000]  # settling on the goal


def test_a_trajectory_out_of_reach_is_refused_and_the_old_one_kept(planar3r):
    loop = _loop(planar3r)
    loop.step(planar3r.start_posture, np.zeros(3))
    kept = loop.task.trajectory
    with pytest.raises(TrajectoryError):
        loop.move_to(np.array([5.0, 0.0]), 1.0)
    assert loop.task.trajectory is kept
    with pytest.raises(ConfigurationError, match="has 3 coordinates but the task"):
        loop.set_trajectory(Circle(np.zeros(3), 0.1, 5.0))
    loop.step(planar3r.start_posture, np.zeros(3))
    assert loop.steps == 2


def test_peek_leaves_the_augmented_task_as_it_was(planar3r, rng):
    def path(peeking):
        task = AugmentedTask(CartesianTask(planar3r, Circle(np.array([1.0, 0.5]), 0.1, 5.0)),
                             ElbowAt())  # fmt: skip
        q = planar3r.start_posture.copy()
        task.reset(q)
        out = []
        for dq in steps:
            q = q + dq
            if peeking:
                task.peek(q + rng.normal(scale=0.3, size=3))
            out.append(np.concatenate([a.ravel() for a in task.measure(q)]))
        return np.array(out)

    steps = rng.normal(scale=0.01, size=(40, 3))
    np.testing.assert_array_equal(path(False), path(True))


def _grows(robot, kv: float, steps: int = 400) -> bool:
    """Whether a tiny velocity grows under the frozen neural controller holding x(q0), in a loop
    with τ held over each 1 ms period and the user's RK4 plant (no model of the loop's stiffness)."""
    q0 = robot.start_posture
    task = CartesianTask(robot, Transition(robot.position(q0), robot.position(q0), 1.0))
    controller = NeuralAdaptiveController(NeuralGains(kv=kv))
    controller.reset(task, 1e-3)
    controller.adapting = False
    plant = own_rk4(robot, 1e-3)
    xd, xd_dot, xd_ddot = (a[0] for a in task.desired(np.zeros(1)))
    q, qd = q0.copy(), np.full(robot.n, 1e-7)
    gravity = robot.gravity(q0)  # held at the start, so that only the velocity mode is seen
    for _ in range(steps):
        x, jacobian = task.measure(q)
        tau = controller.compute(TaskSignals(q, qd, x, jacobian, xd, xd_dot, xd_ddot)) + gravity
        q, qd = plant(q, qd, tau)
        if not np.all(np.isfinite(qd)) or np.abs(qd).max() > 1e-4:
            return True
    return False


def test_the_loop_check_puts_the_limit_where_the_simulated_loop_goes_unstable(planar3r):
    low, high = 100.0, 1e4  # stable, unstable
    assert not _grows(planar3r, low) and _grows(planar3r, high)
    while high / low > 1.005:
        middle = np.sqrt(low * high)
        low, high = (low, middle) if _grows(planar3r, middle) else (middle, high)
    from nnac.control.stability import loop_stiffness

    q0 = planar3r.start_posture
    task = CartesianTask(planar3r, Transition(planar3r.position(q0), planar3r.position(q0), 1.0))
    controller = NeuralAdaptiveController(NeuralGains(kv=high))
    controller.reset(task, 1e-3)
    stiffness = loop_stiffness(planar3r, planar3r.jacobian(q0), controller.feedback_damping(), q0,
                               1e-3)  # fmt: skip
    # the check's λ·dt at the gain where the simulated loop starts to grow: 2, give or take what
    # the position feedback (Λ) moves the boundary by
    assert stiffness.product == pytest.approx(2.0, rel=0.03)
    with pytest.raises(ConfigurationError, match="too stiff for the control period"):
        ClosedLoop(task, NeuralAdaptiveController(NeuralGains(kv=high * 1.03)), 1e-3).reset(q0)


class _Returning:
    """A controller that returns whatever it was given, from its own buffer."""

    def __init__(self, tau):
        self.tau = tau

    def reset(self, task, period):
        pass

    def compute(self, signals):
        return self.tau

    def to_dict(self):
        return {"kind": "returning"}


def test_the_loop_clips_its_own_copy_and_refuses_a_torque_that_is_not_one(planar3r):
    from nnac import ControlLoopError

    buffer = np.array([1e4, -1e4, 1.0])
    task = CartesianTask(planar3r, Circle.starting_at(planar3r.position(planar3r.start_posture),
                                                      0.1, 5.0))  # fmt: skip
    loop = ClosedLoop(task, _Returning(buffer), 1e-3)
    loop.reset(planar3r.start_posture)
    tau = loop.step(planar3r.start_posture, np.zeros(3))
    np.testing.assert_array_equal(tau, np.clip(buffer, -planar3r.effort_limits,
                                               planar3r.effort_limits))  # fmt: skip
    assert loop.saturated and buffer[0] == 1e4  # the controller's own array is left alone
    for bad, message in (([1.0, 2.0], r"a torque of shape \(2,\), not \(3,\)"),
                         ("abc", "a torque of not numbers"),
                         ([np.nan, 0.0, 0.0], "non-finite torque")):  # fmt: skip
        loop = ClosedLoop(task, _Returning(bad), 1e-3)
        loop.reset(planar3r.start_posture)
        with pytest.raises(ControlLoopError, match=message):
            loop.step(planar3r.start_posture, np.zeros(3))


def test_the_compiled_stop_clip_and_health_checks_match_numpy(rng):
    from nnac._fast import clip_in_place, state_health, stop_in_place

    for _ in range(200):
        n = int(rng.integers(1, 9))
        lower, upper = -rng.uniform(0.1, 2.0, n), rng.uniform(0.1, 2.0, n)
        q, qd, tau = rng.normal(scale=1.5, size=(3, n))
        clipped = tau.copy()
        assert clip_in_place(clipped, lower, upper) == bool(np.any((tau < lower) | (tau > upper)))
        np.testing.assert_array_equal(clipped, np.minimum(np.maximum(tau, lower), upper))
        q2, qd2 = q.copy(), qd.copy()
        below, above = q < lower, q > upper
        assert stop_in_place(q2, qd2, lower, upper) == bool(np.any(below | above))
        np.testing.assert_array_equal(q2, np.minimum(np.maximum(q, lower), upper))
        np.testing.assert_array_equal(qd2, np.where((below & (qd < 0)) | (above & (qd > 0)), 0, qd))
    assert state_health(np.zeros(3), np.array([0.0, 2e3, 0.0]), 1e3) == 2
    assert state_health(np.array([0.0, np.nan, 0.0]), np.zeros(3), 1e3) == 1
    assert state_health(np.zeros(3), np.array([0.0, np.inf, 0.0]), 1e3) == 1
    assert state_health(np.zeros(3), np.full(3, 999.0), 1e3) == 0


WARM_CHECK = """
import numpy as np, warnings
warnings.simplefilter("ignore")
from nnac import _fast
from nnac.control import neural_kernel as _kernel
from nnac.tasks import null_space_kernel as _null_space
from nnac.setup.presets import scenario_for
hot = [_fast.settle_torque, _fast.state_health, _fast.hessian_rows, _kernel.neural_step,
       _null_space.augmented_signals]
prepared = scenario_for("panda").with_strategy("augmented").prepare()
loop = prepared.loop()
loop.reset(prepared.q0)
after_reset = [len(f.signatures) for f in hot]
q, qd = prepared.q0.copy(), np.zeros(prepared.robot.n)
for _ in range(3):
    loop.step(q, qd)
print(after_reset, [len(f.signatures) for f in hot])
"""


def test_no_compiled_function_is_first_compiled_or_loaded_mid_run():
    """In a fresh process, every compiled function of the control step is ready after reset (a
    compile there takes seconds on a fresh install, a cache load milliseconds): the first steps add
    no signature."""
    import subprocess
    import sys

    output = subprocess.run([sys.executable, "-c", WARM_CHECK], capture_output=True, text=True,
                            check=True).stdout.strip().splitlines()[-1]  # fmt: skip
    after_reset, after_steps = (s.strip("[] ").split(",") for s in output.split("] ["))
    assert [int(v) for v in after_reset] == [int(v) for v in after_steps]
    assert all(int(v) >= 1 for v in after_reset)
