"""Every ∂J/∂q_k of a frame Jacobian in one pass of the kinematics (Pinocchio's kinematic Hessian).

``pin.computeJointKinematicHessians`` and ``pin.getFrameKinematicHessian`` give the whole tensor
∂J/∂q in one pass, where asking for J̇ along each unit velocity costs n passes. The tensor comes from
Eigen, column-major; whether the Python binding hands it over with strides that say so has varied
(Pinocchio 4.1 gives a C-ordered view of the column-major buffer), so the layout is not assumed:
:class:`HessianLayout` finds it once per model by comparing with the n-pass derivative, and falls
back to that where neither layout agrees.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from nnac._fast import hessian_rows
from nnac.model.row_selection import RowSelection

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
#: Agreement asked of the one-pass tensor against the n-pass one when the layout is found.
LAYOUT_TOLERANCE = 1e-9


def derivatives_by_velocity(model, data, frame: int, q: np.ndarray) -> np.ndarray:
    """∂J/∂q_k for every k, (n, 6, n), as n evaluations of J̇ along the unit velocities."""
    n = model.nv
    out = np.empty((n, 6, n))
    unit = np.zeros(n)
    for k in range(n):
        unit[:] = 0.0
        unit[k] = 1.0
        pin.computeJointJacobiansTimeVariation(model, data, q, unit)
        pin.updateFramePlacements(model, data)
        out[k] = pin.getFrameJacobianTimeVariation(model, data, frame, _LWA)
    return out


def _hessian_buffer(model, data, frame: int, q: np.ndarray) -> np.ndarray:
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    pin.computeJointKinematicHessians(model, data, q)
    return np.asarray(pin.getFrameKinematicHessian(model, data, frame, _LWA))


def _arranged(buffer: np.ndarray, layout: str, n: int) -> np.ndarray:
    """The binding's array as (n, 6, n), entry k = ∂J/∂q_k, read with ``layout``."""
    if layout == "column-major":  # a C-ordered view of Eigen's column-major buffer
        tensor = buffer.ravel(order="C").reshape((6, n, n), order="F")
    else:  # the binding's strides are right
        tensor = buffer
    return np.ascontiguousarray(tensor.transpose(2, 0, 1))


class HessianLayout:
    """How to read Pinocchio's kinematic Hessian for one model and frame; found on first use.

    Args:
        model, data: The Pinocchio model and a data of it (the data is used for scratch).
        frame: The frame id.
    """

    def __init__(self, model, data, frame: int):
        self.model, self.data, self.frame = model, data, frame
        self.layout: str | None = None  # "column-major", "strided" or "n-pass"

    def _find(self, q: np.ndarray) -> None:
        n = self.model.nv
        # a generic configuration (not q0, whose symmetries could hide a transposition)
        probe = np.asarray(q, dtype=float) + 0.1 * np.cos(np.arange(1.0, n + 1.0))
        reference = derivatives_by_velocity(self.model, self.data, self.frame, probe)
        buffer = _hessian_buffer(self.model, self.data, self.frame, probe)
        scale = max(1.0, float(np.abs(reference).max()))
        self.layout = "n-pass"
        for layout in ("column-major", "strided"):
            if np.abs(_arranged(buffer, layout, n) - reference).max() <= LAYOUT_TOLERANCE * scale:
                self.layout = layout
                return

    def on(self, data) -> HessianLayout:
        """The same model, frame and layout (found already, or on first use) with another data."""
        other = HessianLayout(self.model, data, self.frame)
        other.layout = self.layout
        return other

    def derivatives(self, q: np.ndarray, rows: RowSelection | None = None) -> np.ndarray:
        """∂J/∂q_k of the frame's ``LOCAL_WORLD_ALIGNED`` Jacobian for every k, (n, 6, n), or only
        its ``rows``, (n, len(rows), n)."""
        if self.layout is None:
            self._find(q)
        if self.layout == "n-pass":
            tensor = derivatives_by_velocity(self.model, self.data, self.frame, q)
            return tensor if rows is None else rows.take(tensor, axis=1)
        buffer = _hessian_buffer(self.model, self.data, self.frame, q)
        if self.layout == "column-major" and rows is not None:  # the usual case, one compiled copy
            return hessian_rows(buffer.ravel(order="C"), self.model.nv, rows.indices)
        tensor = _arranged(buffer, self.layout, self.model.nv)
        return tensor if rows is None else rows.take(tensor, axis=1)
