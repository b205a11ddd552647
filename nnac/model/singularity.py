"""When J counts as singular: the one test that the start check, the augmented task's reset and
its null space each make (the compiled path of :mod:`nnac.tasks.null_space_kernel` is given the same
tolerance)."""

from __future__ import annotations

import numpy as np

from nnac.exceptions import ConfigurationError

#: Smallest singular value of J, relative to the largest, below which J counts as singular.
SINGULAR_TOLERANCE = 1e-6


def is_singular(singular_values: np.ndarray) -> bool:
    """Whether σ_min < :data:`SINGULAR_TOLERANCE` · σ_max (or a σ is not a number).

    Args:
        singular_values: Of J, (k,), in descending order (as ``numpy.linalg.svd`` gives them).
    """
    return not singular_values[-1] >= SINGULAR_TOLERANCE * max(singular_values[0], 1e-300)


def refuse_singular(singular_values: np.ndarray, name: str, state: str, consequence: str) -> None:
    """Raise where J is singular (:func:`is_singular`), with its singular values in the message:
    ``"{name}: J {state} (singular values [...]): {consequence}"``.

    Raises:
        ConfigurationError: for a singular J.
    """
    if is_singular(singular_values):
        raise ConfigurationError(
            name,
            f"J {state} (singular values {np.round(singular_values, 6).tolist()}): {consequence}",
        )
