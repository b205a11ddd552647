"""The compiled control step: eqs. 9, 10, 11 and 17 and τ = Jᵀu in one numba kernel.

At the paper's sizes (m = 2, n = 3, p = 5) every numpy call costs more than its arithmetic, so the
readable reference in :mod:`nnac.control.networks` spends most of a control period in call overhead. This
kernel computes exactly the same equations with plain loops; a test holds it to the reference to 1e-12.

Nothing about the layout is decided here: where each weight array lives in θ̂ comes from
:attr:`nnac.control.networks.NetworkWeights.offsets`, and every gain arrives as its own argument (the three
networks in :data:`nnac.control.networks.NETWORKS` order: M̂*, Ĉ*, Ĥ*). It first checks every input's size
and finiteness and returns a code for the first that is wrong (0 when all are), before touching θ̂.
Diagnostics written to ``diag``: e (m), s (m), u (m), ‖θ̂‖_F before the update.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def _norm(values):
    total = 0.0
    for value in values:
        total += value * value
    return math.sqrt(total)


@njit(cache=True)
def _row_network(theta, hidden_at, output_at, xi, d, p, row, m, r, has_r, s_i, s_norm,
                 gamma_hidden, gamma_output, kappa, sign, dt, activation, wr):  # fmt: skip
    """Output of one row network, with its weights updated in place by one Euler step of eq. 11.

    hidden_at/output_at: offsets of this network's V (m, d, p) and W (m, p, m) or (m, p) in θ̂.
    Returns the row's contribution σᵀ W r (r = 1 for the Ĥ* network).
    """
    v0 = hidden_at + row * d * p
    for j in range(p):
        a = 0.0
        for k in range(d):
            a += xi[k] * theta[v0 + k * p + j]
        activation[j] = a
    result = 0.0
    leak_out = kappa * gamma_output * s_norm
    leak_hid = kappa * gamma_hidden * s_norm
    for j in range(p):
        a = activation[j]
        sigma = math.tanh(a)
        slope = 1.0 - sigma * sigma
        regressor = sigma + sign * slope * a
        if has_r:
            w0 = output_at + (row * p + j) * m
            w_r = 0.0
            for c in range(m):
                w_r += theta[w0 + c] * r[c]
            result += sigma * w_r
            for c in range(m):
                w = theta[w0 + c]
                theta[w0 + c] = w + dt * (-leak_out * w - gamma_output * regressor * s_i * r[c])
        else:
            w0 = output_at + row * p + j
            w_r = theta[w0]
            result += sigma * w_r
            theta[w0] = w_r + dt * (-leak_out * w_r - gamma_output * regressor * s_i)
        wr[j] = w_r * slope * s_i  # uses W before its update, as the law does
    for k in range(d):
        for j in range(p):
            index = v0 + k * p + j
            v = theta[index]
            theta[index] = v + dt * (-leak_hid * v - gamma_hidden * xi[k] * wr[j])
    return result


@njit(cache=True)
def _first_non_finite(inputs):
    """1 + the index of the first input array with a non-finite entry, or 0."""
    for index, values in enumerate(inputs):
        for value in values.ravel():
            if not math.isfinite(value):
                return index + 1
    return 0


_V, _M, _I = "float64[::1]", "float64[:, ::1]", "int64[::1]"
#: The kernel's one signature: any other argument type, dtype or layout is a TypeError at the call
#: (the caller converts and calls again) instead of a new compilation in the middle of a run.
SIGNATURE = (
    f"int64({_V}, {_I}, {_I}, int64, int64, int64, {_V}, {_V}, {_V}, {_M}, {_V}, {_V}, {_V}, "
    f"{_V}, {_V}, {_V}, {_M}, float64, float64, {_V}, float64, float64, {_V}, {_V})"
)


@njit(SIGNATURE, cache=True)
def neural_step(theta, offsets, hidden, bias, n, m, q, qd, x, jacobian, xd, xd_dot, xd_ddot,
                lam, kv, gamma_hidden, gamma_output, k_theta, theta_max, kappa, sign, dt,
                tau, diag):  # fmt: skip
    """One control period: signals, u, τ = Jᵀu into ``tau``; θ̂ advanced by dt in place.

    Args:
        offsets: Start of each weight array in θ̂, (6,): hidden then output layer of each network.
        hidden: Hidden sizes (p_M, p_C, p_H).
        bias: 1 to end the inputs z and ż with a constant 1 (the first layers' thresholds), 0 not.
        lam, kv: Λ and K_v per task row, (m,).  gamma_hidden: Γ of the hidden layers, (3,).
        gamma_output: Γ of the output layers per row, (3, m).  kappa: κ per row, (m,).
        sign: −1 derived, +1 paper.
        dt: The Euler step of the weights [s] (0 freezes them).

    Returns:
        0; −1 if a signal or buffer does not have the shape n and m say (or bias is not 0 or 1);
        or 1 + the position of the first non-finite input among (q, qd, x, jacobian, xd, xd_dot,
        xd_ddot). Nothing is written unless it returns 0.
    """
    if not (
        (bias == 0 or bias == 1) and q.size == n and qd.size == n and tau.size == n
        and jacobian.shape[1] == n and x.size == m and jacobian.shape[0] == m and xd.size == m
        and xd_dot.size == m
        and xd_ddot.size == m and lam.size == m and kv.size == m and kappa.size == m
        and gamma_output.shape[0] == 3 and gamma_output.shape[1] == m and diag.size == 3 * m + 1
    ):  # fmt: skip
        return -1
    bad = _first_non_finite((q, qd, x, jacobian.ravel(), xd, xd_dot, xd_ddot))
    if bad:
        return bad
    s = np.empty(m)
    xr_dot = np.empty(m)
    xr_ddot = np.empty(m)
    for i in range(m):
        x_dot = 0.0
        for k in range(n):
            x_dot += jacobian[i, k] * qd[k]
        e = x[i] - xd[i]
        e_dot = x_dot - xd_dot[i]
        s[i] = e_dot + lam[i] * e
        xr_dot[i] = xd_dot[i] - lam[i] * e
        xr_ddot[i] = xd_ddot[i] - lam[i] * e_dot
        diag[i] = e
        diag[m + i] = s[i]
    s_norm = _norm(s)
    theta_norm = _norm(theta)
    diag[3 * m] = theta_norm

    z = np.empty(n + bias)
    z_dot = np.empty(2 * n + bias)
    for k in range(n):
        z[k] = q[k]
        z_dot[k] = q[k]
        z_dot[n + k] = qd[k]
    if bias:
        z[n] = 1.0
        z_dot[2 * n] = 1.0
    p_max = max(hidden[0], max(hidden[1], hidden[2]))
    activation = np.empty(p_max)
    wr = np.empty(p_max)
    robust = k_theta * (theta_norm + theta_max)
    u = np.empty(m)
    d_z, d_zd = n + bias, 2 * n + bias
    for i in range(m):
        value = _row_network(theta, offsets[0], offsets[1], z, d_z, hidden[0], i, m, xr_ddot, True,
                             s[i], s_norm, gamma_hidden[0], gamma_output[0, i], kappa[i], sign, dt,
                             activation, wr)  # fmt: skip
        value += _row_network(theta, offsets[2], offsets[3], z_dot, d_zd, hidden[1], i, m, xr_dot,
                              True, s[i], s_norm, gamma_hidden[1], gamma_output[1, i], kappa[i], sign,
                              dt, activation, wr)  # fmt: skip
        value += _row_network(theta, offsets[4], offsets[5], z_dot, d_zd, hidden[2], i, m, xr_dot,
                              False, s[i], s_norm, gamma_hidden[2], gamma_output[2, i], kappa[i], sign,
                              dt, activation, wr)  # fmt: skip
        u[i] = value - kv[i] * s[i] - robust * s[i]
        diag[2 * m + i] = u[i]
    for k in range(n):
        total = 0.0
        for i in range(m):
            total += jacobian[i, k] * u[i]
        tau[k] = total
    return 0
