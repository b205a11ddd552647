"""Controllers (one class per file) behind one interface: :class:`TaskSignals` in, τ out."""

from nnac.controllers.base import Controller, TaskSignals
from nnac.controllers.gains import NetworkShape, NeuralGains
from nnac.controllers.neural_adaptive import NeuralAdaptiveController

__all__ = ["Controller", "NetworkShape", "NeuralAdaptiveController", "NeuralGains", "TaskSignals"]
