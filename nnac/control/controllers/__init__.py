"""Controllers (one class per file) behind one interface: :class:`TaskSignals` in, τ out.

The paper's :class:`NeuralAdaptiveController`, and the baselines a user would pick instead:
:class:`CartesianPD` (no model), :class:`PDGravity` (exact gravity), :class:`OperationalSpaceController`
(Khatib, exact model) and :class:`SlotineLi` (adaptive, exact structure, wrong parameters).
"""

from nnac.control.controllers.base import (
    Adaptive,
    Controller,
    Diagnosed,
    EffortAware,
    JointDamped,
    TaskDamped,
    TaskSignals,
)
from nnac.control.controllers.gains import NetworkShape, NeuralGains
from nnac.control.controllers.neural_adaptive import NeuralAdaptiveController
from nnac.control.controllers.osc import OperationalSpaceController
from nnac.control.controllers.pd import CartesianPD
from nnac.control.controllers.pd_gravity import PDGravity
from nnac.control.controllers.slotine_li import SlotineLi

__all__ = [
    "Adaptive",
    "CartesianPD",
    "Controller",
    "Diagnosed",
    "EffortAware",
    "JointDamped",
    "NetworkShape",
    "NeuralAdaptiveController",
    "NeuralGains",
    "OperationalSpaceController",
    "PDGravity",
    "SlotineLi",
    "TaskDamped",
    "TaskSignals",
]
