"""The tuning law of eq. 11: its sign, checked against the Lyapunov derivative it must make negative,
and the compiled kernel held to the numpy reference."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from conftest import controller_task

from nnac.control import networks
from nnac.control.controllers import (
    NetworkShape,
    NeuralAdaptiveController,
    NeuralGains,
    TaskSignals,
)
from nnac.control.gain_schedule import FLOOR_SLACK

N, M = 3, 2
SHAPE = NetworkShape(hidden_m=5, hidden_c=4, hidden_h=3)
GAMMA = 5.0


def _random_weights(rng, scale=1.0, shape=SHAPE) -> networks.NetworkWeights:
    weights = networks.NetworkWeights(N, M, shape)
    weights.theta[:] = scale * rng.normal(size=weights.theta.size)
    return weights


def _taylor_remainder(ideal, estimate, xi, hidden_name, output_name, r):
    """D of ŷ − y = (σ̂ − σ̂'⊙â)ᵀW̃r + (Ŵr)ᵀ(σ̂'⊙Ṽᵀξ) + D, per row, written from the definitions.

    D = (W̃r)ᵀ(σ̂'⊙Vᵀξ) − (Wr)ᵀO with O = σ(Vᵀξ) − σ̂ + σ̂'⊙(Ṽᵀξ), the bounded disturbance the robust
    term handles (tilde = estimate − ideal, as in the paper).
    """
    v, v_hat = getattr(ideal, hidden_name), getattr(estimate, hidden_name)
    w, w_hat = getattr(ideal, output_name), getattr(estimate, output_name)
    a, a_hat = np.einsum("k,ikp->ip", xi, v), np.einsum("k,ikp->ip", xi, v_hat)
    sigma_hat = np.tanh(a_hat)
    slope_hat = 1 - sigma_hat**2
    remainder = np.tanh(a) - sigma_hat + slope_hat * (a_hat - a)
    if r is None:
        w_tilde_r, w_r = w_hat - w, w
    else:
        w_tilde_r, w_r = np.einsum("ipj,j->ip", w_hat - w, r), np.einsum("ipj,j->ip", w, r)
    return np.sum(w_tilde_r * slope_hat * a, axis=1) - np.sum(w_r * remainder, axis=1)


def _lyapunov_s_terms(sign: str, rng, input_bias=False) -> tuple[float, float]:
    """(residual, scale): the s-terms of V̇ left after the adaptation law, and their typical size."""
    shape = replace(SHAPE, input_bias=input_bias)
    ideal, estimate = _random_weights(rng, shape=shape), _random_weights(rng, shape=shape)
    q, qd = rng.normal(size=N), rng.normal(size=N)
    z = np.concatenate([q, [1.0]]) if input_bias else q  # written out, not network_inputs
    z_dot = np.concatenate([z[:N], qd, z[N:]])
    s, xr_dot, xr_ddot = rng.normal(size=M), rng.normal(size=M), rng.normal(size=M)
    signals = networks.TrackingSignals(np.zeros(M), np.zeros(M), s, xr_dot, xr_ddot)
    gains = NeuralGains(kappa=0.0, regressor_sign=sign).with_gamma(GAMMA)

    true_out = networks.evaluate(ideal, q, qd)
    est_out = networks.evaluate(estimate, q, qd)
    # sᵀ (M̂* − M*) ẍ_r + sᵀ (Ĉ* − C*) ẋ_r + sᵀ (Ĥ* − H*): from the networks themselves
    mismatch = (
        (est_out.inertia - true_out.inertia) @ xr_ddot
        + (est_out.coriolis - true_out.coriolis) @ xr_dot
        + (est_out.bias - true_out.bias)
    )
    disturbance = (
        _taylor_remainder(ideal, estimate, z, "m_hidden", "m_output", xr_ddot)
        + _taylor_remainder(ideal, estimate, z_dot, "c_hidden", "c_output", xr_dot)
        + _taylor_remainder(ideal, estimate, z_dot, "h_hidden", "h_output", None)
    )
    rates = networks.weight_rates(estimate, q, qd, est_out, signals, gains)
    tilde = estimate.theta - ideal.theta
    adaptation = float(tilde @ rates.theta) / GAMMA  # Σ tr(θ̃ᵀ Γ⁻¹ dθ̂/dt)
    s_terms = float(s @ (mismatch - disturbance))
    return s_terms + adaptation, abs(s_terms) + abs(adaptation)


@pytest.mark.parametrize("input_bias", [False, True])
def test_derived_sign_cancels_the_s_terms_of_the_lyapunov_derivative(input_bias, rng):
    for _ in range(20):
        residual, scale = _lyapunov_s_terms("derived", rng, input_bias)
        assert abs(residual) < 1e-12 * max(scale, 1.0)


@pytest.mark.parametrize("input_bias", [False, True])
def test_printed_sign_leaves_s_terms_uncancelled(input_bias, rng):
    residuals = [abs(_lyapunov_s_terms("paper", rng, input_bias)[0]) for _ in range(20)]
    assert min(residuals) > 1e-6
    assert np.median(residuals) > 1e-2


def test_with_zero_ideal_weights_the_decomposition_is_exact(rng):
    # With ideal weights zero, D vanishes identically: ŷ is exactly the two first-order terms, so the
    # adaptation must cancel sᵀ(M̂*ẍ_r + Ĉ*ẋ_r + Ĥ*) on its own.
    estimate = _random_weights(rng)
    q, qd = rng.normal(size=N), rng.normal(size=N)
    s, xr_dot, xr_ddot = rng.normal(size=M), rng.normal(size=M), rng.normal(size=M)
    signals = networks.TrackingSignals(np.zeros(M), np.zeros(M), s, xr_dot, xr_ddot)
    out = networks.evaluate(estimate, q, qd)
    predicted = s @ (out.inertia @ xr_ddot + out.coriolis @ xr_dot + out.bias)
    for sign, cancels in (("derived", True), ("paper", False)):
        gains = NeuralGains(kappa=0.0, regressor_sign=sign).with_gamma(GAMMA)
        rates = networks.weight_rates(estimate, q, qd, out, signals, gains)
        residual = predicted + (estimate.theta @ rates.theta) / GAMMA
        assert (abs(residual) < 1e-12 * abs(predicted)) == cancels


def test_e_modification_leaks_weights_in_proportion_to_s(rng):
    weights = _random_weights(rng)
    q, qd = rng.normal(size=N), rng.normal(size=N)
    s = rng.normal(size=M)
    zero = np.zeros(M)
    signals = networks.TrackingSignals(zero, zero, s, zero, zero)  # r = 0: only the leak and Ĥ* act
    kappa = 0.3
    gains = NeuralGains(kappa=kappa).with_gamma(GAMMA)
    out = networks.evaluate(weights, q, qd)
    rates = networks.weight_rates(weights, q, qd, out, signals, gains)
    leak = -kappa * GAMMA * np.linalg.norm(s)
    np.testing.assert_allclose(rates.m_output, leak * weights.m_output, rtol=1e-12)
    np.testing.assert_allclose(rates.c_output, leak * weights.c_output, rtol=1e-12)
    np.testing.assert_allclose(rates.m_hidden, leak * weights.m_hidden, rtol=1e-12)
    # one κ per row: row i leaks at κᵢΓ‖s‖, hidden and output layers alike
    kappas = 0.1 + 0.2 * np.arange(M)
    rates = networks.weight_rates(
        weights, q, qd, out, signals, NeuralGains(kappa=tuple(kappas)).with_gamma(GAMMA)
    )
    leaks = -kappas * GAMMA * np.linalg.norm(s)
    np.testing.assert_allclose(rates.m_output, leaks[:, None, None] * weights.m_output, rtol=1e-12)
    np.testing.assert_allclose(rates.c_hidden, leaks[:, None, None] * weights.c_hidden, rtol=1e-12)


def test_initial_weights_are_seeded_with_zero_second_layers():
    a = networks.NetworkWeights.initial(N, M, NetworkShape(seed=7))
    b = networks.NetworkWeights.initial(N, M, NetworkShape(seed=7))
    c = networks.NetworkWeights.initial(N, M, NetworkShape(seed=8))
    np.testing.assert_array_equal(a.theta, b.theta)
    assert not np.array_equal(a.theta, c.theta)
    for name in ("m_output", "c_output", "h_output"):
        assert not getattr(a, name).any()
    for name in ("m_hidden", "c_hidden", "h_hidden"):
        values = getattr(a, name)
        assert values.min() >= -1 and values.max() <= 1 and values.std() > 0.3
    out = networks.evaluate(a, np.ones(N), np.ones(N))
    assert not out.inertia.any() and not out.coriolis.any() and not out.bias.any()


def test_rows_are_independent_networks(rng):
    # Row i of M̂* depends only on row i's weights: perturbing row 1 leaves row 0 unchanged.
    weights = _random_weights(rng)
    q, qd = rng.normal(size=N), rng.normal(size=N)
    before = networks.evaluate(weights, q, qd)
    weights.m_hidden[1] += 0.5
    weights.m_output[1] += 0.5
    after = networks.evaluate(weights, q, qd)
    np.testing.assert_array_equal(before.inertia[0], after.inertia[0])
    assert not np.allclose(before.inertia[1], after.inertia[1])


def test_a_rows_gamma_factor_scales_that_rows_output_layers_only(rng):
    weights = _random_weights(rng)
    q, qd = rng.normal(size=N), rng.normal(size=N)
    s, xr_dot, xr_ddot = rng.normal(size=M), rng.normal(size=M), rng.normal(size=M)
    signals = networks.TrackingSignals(np.zeros(M), np.zeros(M), s, xr_dot, xr_ddot)
    out = networks.evaluate(weights, q, qd)
    base = NeuralGains(kappa=0.02).with_gamma(GAMMA)
    plain = networks.weight_rates(weights, q, qd, out, signals, base)
    scaled = networks.weight_rates(
        weights, q, qd, out, signals, replace(base, gamma_rows=(2.0, 1.0))
    )
    for name in ("m_output", "c_output", "h_output"):
        np.testing.assert_allclose(
            getattr(scaled, name)[0], 2 * getattr(plain, name)[0], rtol=1e-12
        )
        np.testing.assert_array_equal(getattr(scaled, name)[1], getattr(plain, name)[1])
    for name in ("m_hidden", "c_hidden", "h_hidden"):
        np.testing.assert_array_equal(getattr(scaled, name), getattr(plain, name))


@pytest.mark.parametrize("input_bias", [False, True])
@pytest.mark.parametrize("sign", ["derived", "paper"])
@pytest.mark.parametrize(
    ("n", "m", "tool", "schedule"),  # the h rows' schedule (its λ·dt limit) where there are h rows
    [(3, 2, 2, 0.0), (3, 3, 2, 0.0), (3, 3, 2, 0.1), (7, 3, 3, 0.0), (7, 7, 3, 0.0),
     (7, 7, 3, 0.5)],
)  # fmt: skip
def test_compiled_kernel_matches_numpy_reference(n, m, tool, sign, input_bias, schedule, rng):
    # Every gain differs from every other, so that a Γ, a K_v or a row read from the wrong place
    # changes the result: distinct Γ per layer, per-row κ, per-row K_v, Λ and Γ factors, distinct
    # h-row gains, distinct hidden sizes. With the h rows' schedule, a limit that some steps' rows
    # pass, alone or together, and others do not.
    h = m - tool
    gains = NeuralGains(
        kv=tuple(20.0 - 1.5 * i for i in range(tool)), lam=tuple(10.0 - 0.7 * i for i in range(tool)),
        h_kv=tuple(6.0 + 1.3 * i for i in range(h)) or 10.0, h_lam=4.2,
        kappa=tuple(0.03 + 0.011 * i for i in range(m)), k_theta=0.2, theta_max=7.0,
        regressor_sign=sign,
        gamma_m_hidden=0.3, gamma_m_output=1.1, gamma_c_hidden=0.7, gamma_c_output=2.3,
        gamma_h_hidden=1.9, gamma_h_output=4.1, gamma_rows=tuple(0.5 + 0.4 * i for i in range(m)),
    )  # fmt: skip
    if schedule:
        root = rng.normal(size=(n, n))
        gains = replace(
            gains, h_mobility=(root @ root.T + n * np.eye(n)) / n, h_rate_limit=schedule
        )
    shape = replace(SHAPE, input_bias=input_bias)
    controllers = [
        NeuralAdaptiveController(gains, shape, backend) for backend in ("compiled", "numpy")
    ]
    start = rng.normal(size=networks.NetworkWeights(n, m, shape).theta.size) * 0.5
    for controller in controllers:
        controller.reset(controller_task(n, m, tool), 1e-3)
        controller.weights.theta[:] = start
    shares, bounded = [], []
    for _ in range(50):
        signals = TaskSignals(
            rng.normal(size=n), rng.normal(size=n), rng.normal(size=m), rng.normal(size=(m, n)),
            rng.normal(size=m), rng.normal(size=m), rng.normal(size=m),
        )  # fmt: skip
        before = controllers[0].weights.theta.copy()
        tau_compiled, tau_numpy = (c.compute(signals) for c in controllers)
        np.testing.assert_allclose(
            tau_compiled, tau_numpy, rtol=0, atol=1e-12 * max(1, abs(tau_numpy).max())
        )
        np.testing.assert_allclose(
            controllers[0].diagnostic_vector, controllers[1].diagnostic_vector,
            rtol=1e-12, atol=1e-12,
        )  # fmt: skip
        np.testing.assert_allclose(
            controllers[0].weights.theta - before, controllers[1].weights.theta - before,
            rtol=0, atol=1e-12,
        )  # fmt: skip
        controllers[1].weights.theta[:] = controllers[0].weights.theta  # keep both on one path
        shares.extend(controllers[0].diagnostic_vector[3 * m + 1 :])
        if schedule:  # the h rows' block within its bound (numpy's eigvalsh), and at it where cut
            robust = gains.k_theta * (np.linalg.norm(before) + gains.theta_max)
            rows = signals.jacobian[tool:]
            block = rows @ np.array(gains.h_mobility) @ rows.T
            rate, floor = (
                np.linalg.eigvalsh(np.sqrt(d)[:, None] * block * np.sqrt(d)[None, :])[-1] * 1e-3
                for d in (controllers[0].kv[tool:] + robust, np.full(h, robust))
            )
            bound = max(schedule, (1 + FLOOR_SLACK) * floor)
            assert rate <= bound * (1 + 1e-9)
            bounded.append(rate >= bound * (1 - 1e-9))
    if schedule:  # both sides of the limit were met, and the rows' block was held at its bound
        assert min(shares) < 0.9 and max(shares) == 1.0 and any(bounded)


def test_the_h_rows_take_the_h_gains_and_the_tool_rows_their_own():
    # With the weights at zero (output layers zero) u = −(K_v + K_θ(‖θ̂‖ + θ_max)) s, s = ė + Λe,
    # row by row: computed here from the signals, for both backends.
    gains = NeuralGains(kv=(20.0, 15.0), lam=(10.0, 8.0), h_kv=3.0, h_lam=7.0).with_gamma(0.0)
    n, m, tool = 3, 3, 2
    signals = TaskSignals(
        np.zeros(n), np.array([0.1, -0.2, 0.3]), np.array([0.01, 0.02, 0.03]), np.eye(m, n),
        np.zeros(m), np.zeros(m), np.zeros(m),
    )  # fmt: skip
    for backend in ("compiled", "numpy"):
        controller = NeuralAdaptiveController(gains, NetworkShape(init_range=0.0), backend)
        controller.reset(controller_task(n, m, tool), 1e-3)
        controller.compute(signals)
        e, s, u = np.split(controller.diagnostic_vector[: 3 * m], 3)
        e_dot = signals.jacobian @ signals.qd
        np.testing.assert_allclose(s, e_dot + np.array([10.0, 8.0, 7.0]) * e, rtol=1e-14)
        robust = gains.k_theta * gains.theta_max  # ‖θ̂‖ = 0
        np.testing.assert_allclose(u, -(np.array([20.0, 15.0, 3.0]) + robust) * s, rtol=1e-14)
