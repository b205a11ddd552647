"""Gains of the neural adaptive controller, validated once, with units."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass, replace

import numpy as np

from nnac.checks import REAL_KINDS, non_negative, positive, shown
from nnac.exceptions import ConfigurationError

#: The fields of the h rows' K_v schedule (:mod:`nnac.control.gain_schedule`), derived with the gains.
SCHEDULE_KEYS = ("h_mobility", "h_rate_limit")
#: The h rows' largest λ·dt alone under the schedule: where nnac warns that a loop nears its limit.
_DEFAULT_RATE_LIMIT = 1.0
#: The sign in the hidden→output law's regressor σ ∓ σ'⊙a: derived (−) or as printed (+).
REGRESSOR_SIGNS = {"derived": -1.0, "paper": 1.0}


def _row_gain(value, name: str, unit: str) -> float | tuple[float, ...]:
    array = np.atleast_1d(np.asarray(value, dtype=float))
    if array.ndim != 1 or array.size == 0:
        raise ConfigurationError(name, f"must be a number or a list of numbers, got {shown(value)}")
    if not np.all(np.isfinite(array)) or np.any(array <= 0):
        raise ConfigurationError(name, f"must be > 0 {unit} on every row, got {shown(value)}")
    return float(array[0]) if np.ndim(value) == 0 else tuple(float(v) for v in array)


def _non_negative_rows(value, name: str) -> float | tuple[float, ...]:
    """One value ≥ 0, or a list of them (kept as a tuple)."""
    try:
        array = np.atleast_1d(np.asarray(value, dtype=float))
    except (TypeError, ValueError):
        array = None
    if (
        array is None
        or array.ndim != 1
        or array.size == 0
        or not (np.all(np.isfinite(array)) and np.all(array >= 0))
    ):
        raise ConfigurationError(name, f"must be >= 0 on every row, got {shown(value)}")
    return float(array[0]) if np.ndim(value) == 0 else tuple(array.tolist())


def _broadcast(value, name: str, rows: int, what: str) -> np.ndarray:
    """One gain or one per row, as an array of ``rows`` values."""
    array = np.atleast_1d(np.asarray(value, dtype=float))
    if array.size == 1:
        return np.full(rows, array[0])
    if array.size != rows:
        raise ConfigurationError(name, f"has {array.size} rows but there are {rows} {what}")
    return array


def _inverse_inertia(value) -> tuple[tuple[float, ...], ...]:
    """A symmetric positive definite (n, n) matrix, as nested tuples."""
    try:
        matrix = np.asarray(value)
        matrix = matrix.astype(float) if matrix.dtype.kind in REAL_KINDS else None
    except (TypeError, ValueError, OverflowError):  # ragged rows, text, ints beyond a float
        matrix = None
    square = matrix is not None and matrix.ndim == 2 and matrix.shape[0] == matrix.shape[1] > 0
    if not (square and np.all(np.isfinite(matrix))):
        raise ConfigurationError(
            "h_mobility", f"must be a square (n, n) matrix of finite numbers, got {shown(value)}"
        )
    scale = float(np.abs(matrix).max())
    if not np.allclose(matrix, matrix.T, rtol=0.0, atol=1e-9 * scale) or not (
        np.linalg.eigvalsh(0.5 * (matrix + matrix.T)).min() > 0
    ):
        raise ConfigurationError(
            "h_mobility", "must be symmetric positive definite (an inverse inertia M₀⁻¹)"
        )
    return tuple(tuple(float(v) for v in row) for row in matrix)


@dataclass(frozen=True)
class NeuralGains:
    """All gains of the controller of eqs. 10, 11 and 17. The defaults are the paper's (section 4).

    Attributes:
        kv: K_v, the feedback gain on s, per task row or one for all [N·s/m]. Paper: 20.
        lam: Λ, the sliding-surface slope s = ė + Λe, per task row or one for all [1/s]. Paper: 10.
        kappa: κ, the e-modification gain (adaptation leakage ∝ ‖s‖) [s/m], one for all or one per
            row of the whole task (tool rows, then h rows): row i's weights leak at κᵢΓ‖s‖. Paper:
            0.01.
        k_theta: K_θ, gain of the robust term w = −K_θ (‖θ̂‖_F + θ_max) s [N·s/m]. Paper: 0.1
            (printed "K_w").
        theta_max: θ_max, the assumed bound on the ideal weights' norm [-]. Paper: 10.
        gamma_m_hidden, gamma_m_output: Γ_M of the M̂* network's input→hidden and hidden→output
            layers. Paper: 5 ("η").
        gamma_c_hidden, gamma_c_output: Γ_C of the Ĉ* network's layers. Paper: 5.
        gamma_h_hidden, gamma_h_output: Γ_H of the Ĥ* network's layers. Paper: 5.
        regressor_sign: The sign in the hidden→output law's regressor (σ ∓ σ'⊙a): ``"derived"``
            (σ − σ'⊙a, which the Lyapunov derivation gives; default) or ``"paper"`` (σ + σ'⊙a, as
            printed in eq. 11).
        gamma_rows: A factor on each task row's output-layer Γ, one for all or one per row of the
            whole task (tool rows, then h rows) [-]: the adaptation gain as a diagonal matrix over
            the rows, under which the Lyapunov argument holds row by row. Paper: 1.
        h_kv: K_v of the rows a task adds after the tool's (strategy 2's h rows), one for all or
            one per h row [N·s/m]. Paper: 10.
        h_lam: Λ of those rows [1/s]. Paper: 5.
        h_mobility: M₀⁻¹, the arm's nominal inverse joint inertia at the start, (n, n) nested
            tuples, symmetric positive definite [1/(kg·m²) on revolute joints], or None (the paper:
            no schedule). With it the h rows' K_v is lowered along the run wherever a row alone, or
            the h rows together, would damp faster than ``h_rate_limit``/dt
            (:mod:`nnac.control.gain_schedule`).
        h_rate_limit: The largest λ·dt the h rows may have, alone and together, under that schedule
            [-], in (0, 2).
        h_torque_share: Where τ would pass the effort limits the loop clips it to, send the tool
            rows' torque and only the share α ∈ [0, 1] of the h rows' that fits, α rising back
            at a bounded rate after (:mod:`nnac.control.torque_share`). Paper: False (no limits;
            τ is clipped joint by joint). Strategy 2's derived gains turn it on.

    A per-row ``kv`` or ``lam`` lists the tool rows only; the h rows take ``h_kv`` and ``h_lam``.

    Raises:
        ConfigurationError: a non-positive K_v or Λ, a negative κ, K_θ, θ_max or Γ, an unknown sign.
    """

    kv: float | tuple[float, ...] = 20.0
    lam: float | tuple[float, ...] = 10.0
    kappa: float | tuple[float, ...] = 0.01
    k_theta: float = 0.1
    theta_max: float = 10.0
    gamma_m_hidden: float = 5.0
    gamma_m_output: float = 5.0
    gamma_c_hidden: float = 5.0
    gamma_c_output: float = 5.0
    gamma_h_hidden: float = 5.0
    gamma_h_output: float = 5.0
    regressor_sign: str = "derived"
    gamma_rows: float | tuple[float, ...] = 1.0
    h_kv: float | tuple[float, ...] = 10.0
    h_lam: float | tuple[float, ...] = 5.0
    h_mobility: tuple[tuple[float, ...], ...] | None = None
    h_rate_limit: float = _DEFAULT_RATE_LIMIT
    h_torque_share: bool = False

    def __post_init__(self):
        for name, unit in (("kv", "N·s/m"), ("lam", "1/s"), ("h_kv", "N·s/m"), ("h_lam", "1/s")):
            object.__setattr__(self, name, _row_gain(getattr(self, name), name, unit))
        for name in ("k_theta", "theta_max", *self.gamma_names()):
            object.__setattr__(self, name, non_negative(getattr(self, name), name))
        for name in ("kappa", "gamma_rows"):
            object.__setattr__(self, name, _non_negative_rows(getattr(self, name), name))
        if self.regressor_sign not in REGRESSOR_SIGNS:
            raise ConfigurationError(
                "regressor_sign",
                f"unknown value {shown(self.regressor_sign)}; valid: {', '.join(REGRESSOR_SIGNS)}",
            )
        limit = positive(self.h_rate_limit, "h_rate_limit", "")
        if not limit < 2.0:
            raise ConfigurationError("h_rate_limit", f"must be a λ·dt in (0, 2), got {limit:g}")
        object.__setattr__(self, "h_rate_limit", limit)
        if self.h_mobility is not None:
            object.__setattr__(self, "h_mobility", _inverse_inertia(self.h_mobility))
        if not isinstance(self.h_torque_share, (bool, np.bool_)):
            raise ConfigurationError(
                "h_torque_share", f"must be true or false, got {shown(self.h_torque_share)}"
            )
        object.__setattr__(self, "h_torque_share", bool(self.h_torque_share))

    @property
    def regressor_sign_value(self) -> float:
        """The sign as a number: −1 for σ − σ'⊙a (derived), +1 for σ + σ'⊙a (paper)."""
        return REGRESSOR_SIGNS[self.regressor_sign]

    @staticmethod
    def gamma_names() -> tuple[str, ...]:
        """The six adaptation-gain field names: hidden then output layer of M̂*, Ĉ*, Ĥ*."""
        return (
            "gamma_m_hidden",
            "gamma_m_output",
            "gamma_c_hidden",
            "gamma_c_output",
            "gamma_h_hidden",
            "gamma_h_output",
        )

    def gammas(self) -> np.ndarray:
        """The six adaptation gains as an array, shape (6,), in :meth:`gamma_names` order."""
        return np.array([getattr(self, name) for name in self.gamma_names()])

    def hidden_gammas(self) -> np.ndarray:
        """Γ of the hidden layers of M̂*, Ĉ*, Ĥ*, shape (3,)."""
        return self.gammas()[0::2]

    def output_gammas(self, dimension: int) -> np.ndarray:
        """Γ of the output layers of M̂*, Ĉ*, Ĥ* on each task row, shape (3, dimension)."""
        return self.gammas()[1::2, None] * self.row_factors(dimension)[None, :]

    def with_gamma(self, gamma: float) -> NeuralGains:
        """The same gains with every Γ set to ``gamma`` (0 freezes the weights: adaptation off)."""
        return replace(self, **{name: gamma for name in self.gamma_names()})

    def rows(self, tool_rows: int, h_rows: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """K_v and Λ on each row of a task with ``tool_rows`` tool rows then ``h_rows`` h rows.

        Returns:
            K_v [N·s/m] and Λ [1/s], shape (tool_rows + h_rows,) each.

        Raises:
            ConfigurationError: if a per-row gain has another length than its rows.
        """
        kv = _broadcast(self.kv, "kv", tool_rows, "tool rows")
        lam = _broadcast(self.lam, "lam", tool_rows, "tool rows")
        if h_rows:
            kv = np.concatenate([kv, _broadcast(self.h_kv, "h_kv", h_rows, "h rows")])
            lam = np.concatenate([lam, _broadcast(self.h_lam, "h_lam", h_rows, "h rows")])
        return kv, lam

    def row_factors(self, dimension: int) -> np.ndarray:
        """:attr:`gamma_rows` broadcast to ``dimension`` task rows, shape (dimension,).

        Raises:
            ConfigurationError: if a per-row factor has another length.
        """
        return _broadcast(self.gamma_rows, "gamma_rows", dimension, "rows in the task")

    def kappa_rows(self, dimension: int) -> np.ndarray:
        """:attr:`kappa` broadcast to ``dimension`` task rows, shape (dimension,) [s/m].

        Raises:
            ConfigurationError: if a per-row κ has another length.
        """
        return _broadcast(self.kappa, "kappa", dimension, "rows in the task")

    def to_dict(self) -> dict:
        """The gains as a JSON-serialisable dict; without the h rows' schedule where there is none,
        nor their torque share where it is off, as logs and weights files written before they
        existed describe the paper's gains."""
        gains = asdict(self)
        if self.h_mobility is None and self.h_rate_limit == _DEFAULT_RATE_LIMIT:
            for key in SCHEDULE_KEYS:
                del gains[key]
        if not self.h_torque_share:
            del gains["h_torque_share"]
        return gains


#: The most hidden neurons a row network may have: the weights and the per-step cost grow with it.
MAX_HIDDEN = 1000


@dataclass(frozen=True)
class NetworkShape:
    """Sizes and initialisation of the approximators of eq. 5.

    Attributes:
        hidden_m, hidden_c, hidden_h: Hidden neurons p_M, p_C, p_H per row network. Paper: 5.
        seed: Seed of the first layers' uniform initialisation; the same seed gives the same run bit
            for bit.
        init_range: First-layer weights start uniform in ±init_range; second layers start at zero.
        input_bias: Append a constant 1 to every network's input: z = (q, 1), ż = (q, q̇, 1), so
            that the first layer has thresholds (Lewis, Jagannathan and Yesildirek's form). The
            paper's networks have none (False, the default): at z = 0 they output zero whatever
            their weights, so they cannot hold the gravity or the inertia of an arm whose joints
            sit near zero. Derived scenarios turn it on (:attr:`nnac.Scenario.input_bias`).
    """

    hidden_m: int = 5
    hidden_c: int = 5
    hidden_h: int = 5
    seed: int = 0
    init_range: float = 1.0
    input_bias: bool = False

    def __post_init__(self):
        for name in ("hidden_m", "hidden_c", "hidden_h"):
            value = getattr(self, name)
            if not isinstance(value, (int, np.integer)) or isinstance(value, bool) or value < 1:
                raise ConfigurationError(name, f"must be a whole number >= 1, got {shown(value)}")
            if value > MAX_HIDDEN:
                raise ConfigurationError(
                    name, f"{value} hidden neurons: at most {MAX_HIDDEN} (the paper uses 5)"
                )
        seed = self.seed
        if not isinstance(seed, (int, np.integer)) or isinstance(seed, bool) or seed < 0:
            raise ConfigurationError("seed", f"must be a whole number >= 0, got {shown(seed)}")
        if not (np.isfinite(self.init_range) and self.init_range >= 0):
            raise ConfigurationError("init_range", f"must be >= 0, got {shown(self.init_range)}")
        if not isinstance(self.input_bias, (bool, np.bool_)):
            raise ConfigurationError(
                "input_bias", f"must be true or false, got {shown(self.input_bias)}"
            )

    def hidden_sizes(self) -> Sequence[int]:
        """(p_M, p_C, p_H)."""
        return (self.hidden_m, self.hidden_c, self.hidden_h)

    def input_sizes(self, n: int) -> tuple[int, int]:
        """Sizes of the inputs z (M̂*'s) and ż (Ĉ*'s and Ĥ*'s) for n joints."""
        bias = int(self.input_bias)
        return n + bias, 2 * n + bias

    def to_dict(self) -> dict:
        """The shape as a JSON-serialisable dict; without ``input_bias`` where it is off, as
        weights files and logs written before it existed describe the paper's networks."""
        shape = asdict(self)
        if not self.input_bias:
            del shape["input_bias"]
        else:
            shape["input_bias"] = True  # a plain bool for JSON, a NumPy one given or not
        return shape
