"""The approximators of the paper's eq. 5 and their tuning law, eq. 11: the readable numpy reference.

For each task row i = 1..m there are three one-hidden-layer networks with tanh hidden units and a linear
output; the hidden layer of row i is shared by the m outputs of that row (the paper's block-diagonal φ):

    row i of M̂* = A1ᵢᵀ tanh(A2ᵢᵀ z),   z = q,            A2ᵢ: (n, p_M),  A1ᵢ: (p_M, m)
    row i of Ĉ* = B1ᵢᵀ tanh(B2ᵢᵀ ż),   ż = (q, q̇),       B2ᵢ: (2n, p_C), B1ᵢ: (p_C, m)
    Ĥ*ᵢ         = G1ᵢᵀ tanh(G2ᵢᵀ ż),                      G2ᵢ: (2n, p_H), G1ᵢ: (p_H,)

With ``input_bias`` (:class:`~nnac.control.controllers.gains.NetworkShape`) a constant 1 ends each
input, z = (q, 1) and ż = (q, q̇, 1), and each first layer has one more row (its thresholds).

The rows are stacked into 3-D arrays and evaluated together. All weights live in one flat vector θ̂
(so ‖θ̂‖_F is one norm, and the compiled kernel gets one array); the named arrays are views into it.

Tuning law for one row i of one network, with input ξ (z or ż), first layer V, second layer W, the
signal r that multiplies the output (ẍ_r for M̂*, ẋ_r for Ĉ*, 1 for Ĥ*), a = Vᵀξ, σ = tanh a,
σ' = 1 − σ²:

    Ẇ = −κ Γ_out ‖s‖ W − Γ_out (σ − σ'⊙a) (sᵢ rᵀ)
    V̇ = −κ Γ_hid ‖s‖ V − Γ_hid ξ ((W r) ⊙ σ' sᵢ)ᵀ

The sign in (σ − σ'⊙a) is the one the Lyapunov derivation gives (docs/mathematics.md, "The sign in
eq. 11"); the paper prints σ + σ'⊙a, available as ``regressor_sign="paper"``.

:class:`NetworkWeights` is the one place that says where each weight array lives in θ̂ (its
:attr:`~NetworkWeights.offsets` are what the compiled kernel reads).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

if TYPE_CHECKING:  # annotations only: the gains module needs nothing from here
    from nnac.control.controllers.gains import NetworkShape, NeuralGains

#: The three networks (M̂*, Ĉ*, Ĥ*) in their order inside θ̂; each has a hidden and an output layer.
NETWORKS = ("m", "c", "h")


def weight_shapes(n: int, m: int, shape: NetworkShape) -> dict[str, tuple[int, ...]]:
    """Shapes of the six weight arrays for n joints and m task rows, in their order inside θ̂.

    For network k of :data:`NETWORKS` the hidden layer is entry 2k and the output layer 2k + 1.
    """
    p_m, p_c, p_h = shape.hidden_sizes()
    d_z, d_zd = shape.input_sizes(n)
    return {
        "m_hidden": (m, d_z, p_m),
        "m_output": (m, p_m, m),
        "c_hidden": (m, d_zd, p_c),
        "c_output": (m, p_c, m),
        "h_hidden": (m, d_zd, p_h),
        "h_output": (m, p_h),
    }


_ONE, _NOTHING = np.ones(1), np.zeros(0)


def network_inputs(
    q: np.ndarray, qd: np.ndarray, input_bias: bool
) -> tuple[np.ndarray, np.ndarray]:
    """The inputs z = q and ż = (q, q̇) [rad, rad/s], each followed by a 1 with ``input_bias``:
    shapes (n,) and (2n,), or (n + 1,) and (2n + 1,)."""
    end = _ONE if input_bias else _NOTHING
    return np.concatenate([q, end]), np.concatenate([q, qd, end])


class NetworkWeights:
    """All network weights θ̂ of one controller: one flat vector and named views into it.

    Attributes:
        theta: The flat weight vector, shape (N,).
        m_hidden, m_output, c_hidden, c_output, h_hidden, h_output: Views of ``theta`` with the
            shapes of :func:`weight_shapes` (A2, A1, B2, B1, G2, G1 in the paper's notation).
        offsets: Where each of the six arrays starts in ``theta``, in :func:`weight_shapes` order,
            shape (6,), int64 (the compiled kernel's layout).
    """

    def __init__(self, n: int, m: int, shape: NetworkShape, theta: np.ndarray | None = None):
        self.n, self.m, self.shape = n, m, shape
        shapes = weight_shapes(n, m, shape)
        counts = [int(np.prod(s)) for s in shapes.values()]
        self.offsets = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64)
        self.theta = np.zeros(sum(counts)) if theta is None else theta
        for (name, array_shape), start, count in zip(shapes.items(), self.offsets, counts):
            setattr(self, name, self.theta[start : start + count].reshape(array_shape))

    @classmethod
    def initial(cls, n: int, m: int, shape: NetworkShape) -> NetworkWeights:
        """The paper's start: first layers uniform in ±init_range (seeded), second layers zero."""
        weights = cls(n, m, shape)
        generator = np.random.default_rng(shape.seed)
        for name in ("m_hidden", "c_hidden", "h_hidden"):
            array = getattr(weights, name)
            array[...] = generator.uniform(-shape.init_range, shape.init_range, array.shape)
        return weights

    def norm(self) -> float:
        """‖θ̂‖_F, the Frobenius norm of all weights together."""
        return math.sqrt(self.theta @ self.theta)  # np.linalg.norm's value; it lets go of the GIL


class TrackingSignals(NamedTuple):
    """The paper's eq. 9 signals, each shape (m,).

    Attributes:
        e: x − x_d [m].
        e_dot: ẋ − ẋ_d [m/s].
        s: ė + Λe [m/s].
        xr_dot: ẋ_r = ẋ_d − Λe [m/s].
        xr_ddot: ẍ_r = ẍ_d − Λė [m/s²].
    """

    e: np.ndarray
    e_dot: np.ndarray
    s: np.ndarray
    xr_dot: np.ndarray
    xr_ddot: np.ndarray


def tracking_signals(x, x_dot, xd, xd_dot, xd_ddot, lam) -> TrackingSignals:
    """Eq. 9 from the measured x, ẋ and the desired x_d, ẋ_d, ẍ_d (all (m,)); Λ diagonal, (m,)."""
    e = x - xd
    e_dot = x_dot - xd_dot
    return TrackingSignals(e, e_dot, e_dot + lam * e, xd_dot - lam * e, xd_ddot - lam * e_dot)


class NetworkOutputs(NamedTuple):
    """The estimates of eq. 5 and the hidden activations that produced them.

    Attributes:
        inertia: M̂*, shape (m, m).
        coriolis: Ĉ*, shape (m, m).
        bias: Ĥ*, shape (m,).
        pre_activations: (a_M, a_C, a_H), shapes (m, p_M), (m, p_C), (m, p_H).
    """

    inertia: np.ndarray
    coriolis: np.ndarray
    bias: np.ndarray
    pre_activations: tuple[np.ndarray, np.ndarray, np.ndarray]


def evaluate(weights: NetworkWeights, q: np.ndarray, qd: np.ndarray) -> NetworkOutputs:
    """M̂*(z), Ĉ*(ż), Ĥ*(ż) for joint position q [rad] and velocity q̇ [rad/s], each (n,)."""
    z, z_dot = network_inputs(q, qd, weights.shape.input_bias)
    a_m = np.einsum("k,ikp->ip", z, weights.m_hidden)
    a_c = np.einsum("k,ikp->ip", z_dot, weights.c_hidden)
    a_h = np.einsum("k,ikp->ip", z_dot, weights.h_hidden)
    inertia = np.einsum("ip,ipj->ij", np.tanh(a_m), weights.m_output)
    coriolis = np.einsum("ip,ipj->ij", np.tanh(a_c), weights.c_output)
    bias = np.einsum("ip,ip->i", np.tanh(a_h), weights.h_output)
    return NetworkOutputs(inertia, coriolis, bias, (a_m, a_c, a_h))


def control_force(
    outputs: NetworkOutputs,
    signals: TrackingSignals,
    kv: np.ndarray,
    gains: NeuralGains,
    theta_norm: float,
) -> np.ndarray:
    """Eq. 10 with the robust term of eq. 17: u = M̂*ẍ_r + Ĉ*ẋ_r + Ĥ* − K_v s + w [N], shape (m,)."""
    robust = -gains.k_theta * (theta_norm + gains.theta_max) * signals.s
    return (
        outputs.inertia @ signals.xr_ddot
        + outputs.coriolis @ signals.xr_dot
        + outputs.bias
        - kv * signals.s
        + robust
    )


def _layer_rates(xi, hidden, output, pre, r, s, gamma_hidden, gamma_output, kappa, sign):
    """Eq. 11 for one network, all rows at once.

    Args:
        xi: Input (d,). hidden: V, (m, d, p). output: W, (m, p, m) or (m, p) for Ĥ*.
        pre: a = Vᵀξ, (m, p). r: (m,) signal multiplying the output, or None for Ĥ* (r = 1).
        s: (m,). gamma_output: the output layer's Γ on each row, (m,). kappa: κ on each row, (m,).
        sign: −1 for σ − σ'⊙a (derived), +1 for σ + σ'⊙a (paper).
    """
    sigma = np.tanh(pre)
    slope = 1.0 - sigma**2
    s_norm = math.sqrt(s @ s)  # np.linalg.norm's value; it lets go of the GIL
    regressor = sigma + sign * slope * pre  # (m, p)
    if r is None:  # Ĥ*: W is (m, p), the output multiplies 1
        w_r = output
        gamma = gamma_output[:, None]
        output_rate = -kappa[:, None] * gamma * s_norm * output - gamma * regressor * s[:, None]
    else:
        w_r = np.einsum("ipj,j->ip", output, r)
        gamma = gamma_output[:, None, None]
        output_rate = -kappa[:, None, None] * gamma * s_norm * output - gamma * np.einsum(
            "ip,i,j->ipj", regressor, s, r
        )
    hidden_rate = -kappa[:, None, None] * gamma_hidden * s_norm * hidden - gamma_hidden * np.einsum(
        "k,ip->ikp", xi, w_r * slope * s[:, None]
    )
    return hidden_rate, output_rate


def weight_rates(
    weights: NetworkWeights,
    q: np.ndarray,
    qd: np.ndarray,
    outputs: NetworkOutputs,
    signals: TrackingSignals,
    gains: NeuralGains,
) -> NetworkWeights:
    """dθ̂/dt of eq. 11 (with e-modification), as a :class:`NetworkWeights` of rates."""
    sign = gains.regressor_sign_value
    rows = gains.row_factors(weights.m)
    kappa = gains.kappa_rows(weights.m)
    z, z_dot = network_inputs(q, qd, weights.shape.input_bias)
    a_m, a_c, a_h = outputs.pre_activations
    # every block is written below; np.zeros of a large θ would let go of the GIL every step
    rates = NetworkWeights(weights.n, weights.m, weights.shape, np.empty_like(weights.theta))
    rates.m_hidden[...], rates.m_output[...] = _layer_rates(
        z, weights.m_hidden, weights.m_output, a_m, signals.xr_ddot, signals.s,
        gains.gamma_m_hidden, rows * gains.gamma_m_output, kappa, sign,
    )  # fmt: skip
    rates.c_hidden[...], rates.c_output[...] = _layer_rates(
        z_dot, weights.c_hidden, weights.c_output, a_c, signals.xr_dot, signals.s,
        gains.gamma_c_hidden, rows * gains.gamma_c_output, kappa, sign,
    )  # fmt: skip
    rates.h_hidden[...], rates.h_output[...] = _layer_rates(
        z_dot, weights.h_hidden, weights.h_output, a_h, None, signals.s,
        gains.gamma_h_hidden, rows * gains.gamma_h_output, kappa, sign,
    )  # fmt: skip
    return rates
