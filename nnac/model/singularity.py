"""When J counts as singular: the one test that the start check, the augmented task's reset and
its null space each make (the compiled path of :mod:`nnac.tasks.null_space_kernel` is given the same
tolerance)."""

from __future__ import annotations

import numpy as np

from nnac.exceptions import SingularConfigurationError

#: Smallest singular value of J, relative to the largest, below which J counts as singular.
SINGULAR_TOLERANCE = 1e-6


def is_singular(singular_values: np.ndarray) -> bool:
    """Whether σ_min < :data:`SINGULAR_TOLERANCE` · σ_max (or a σ is not a number).

    Args:
        singular_values: Of J, (k,), in descending order (as ``numpy.linalg.svd`` gives them).
    """
    return not singular_values[-1] >= threshold_of(singular_values)


def threshold_of(singular_values: np.ndarray) -> float:
    """The σ_min below which J counts as singular: :data:`SINGULAR_TOLERANCE` · σ_max."""
    return SINGULAR_TOLERANCE * max(singular_values[0], 1e-300)


def refuse_singular(
    singular_values: np.ndarray, name: str, state: str, consequence: str, q: np.ndarray
) -> None:
    """Raise where J is singular (:func:`is_singular`), with its singular values in the message:
    ``"{name}: J {state} (singular values [...]): {consequence}"``.

    Args:
        singular_values: Of J at ``q``, (m,), descending.
        name: What is being checked (``"q0"``, ``"AugmentedTask"``).
        q: The posture [rad], (n,) (NaN where the caller does not know it).

    Raises:
        SingularConfigurationError: for a singular J, with q, the singular values and the threshold.
    """
    if is_singular(singular_values):
        raise SingularConfigurationError(
            name,
            f"J {state} (singular values {np.round(singular_values, 6).tolist()}): {consequence}",
            q,
            singular_values,
            threshold_of(singular_values),
        )
