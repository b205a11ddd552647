"""The plant a run simulates, whichever engine: what :func:`nnac.sim.simulation.simulate` needs of
it (:class:`SimulatedPlant`) and the one place that builds it from the scenario's options."""

from __future__ import annotations

import importlib
import importlib.util
import math
from typing import Protocol, runtime_checkable

import numpy as np

from nnac.exceptions import ConfigurationError
from nnac.model.ground_truth import GroundTruth
from nnac.model.robot import Robot
from nnac.sim.plant import Plant
from nnac.sim.plant_options import PlantOptions

#: Where the MuJoCo plant lives. It is imported when a MuJoCo plant is first asked for, never with
#: nnac: mujoco is an optional dependency (pip install "nnac[mujoco]"), and importing it loads
#: its renderer's GLFW (a subprocess), which ``import nnac`` must not cost.
MUJOCO_PLANT = "nnac.sim.mujoco_plant"

#: The integrator ``"auto"`` picks on MuJoCo (mjctrl's operational-space example uses it).
MUJOCO_DEFAULT_INTEGRATOR = "implicitfast"


@runtime_checkable
class SimulatedPlant(Protocol):
    """What the simulated loop reads of a plant (:class:`~nnac.sim.plant.Plant`,
    :class:`~nnac.sim.mujoco_plant.MujocoPlant`).

    Attributes:
        engine: ``"pinocchio"`` or ``"mujoco"``.  period: the control period [s].
        integrator, substeps, joint_stops: how it integrates, for the log.
        dynamics: The nominal ground truth (the loop's stiffness check at a reset).
        stopped: Whether a joint limit acted during the last :meth:`step`.
    """

    engine: str
    period: float
    integrator: str
    substeps: int
    joint_stops: bool
    dynamics: GroundTruth
    stopped: bool

    def step(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray, time: float = 0.0):
        """(q [rad], q̇ [rad/s]), each (n,), after one period with τ [N·m] held from ``time`` [s]."""

    def check_integrator(self, q: np.ndarray) -> None:
        """Refuse an integrator the arm is too stiff for near q [rad] (ConfigurationError)."""


def make_plant(robot: Robot, period: float, options: PlantOptions | None = None, *,
               integrator: str | None = None, substeps: int = 1, joint_stops: bool = True,
               payload_mass: float = 0.0, payload_time: float = math.inf) -> SimulatedPlant:  # fmt: skip
    """The plant of ``options.engine`` (Pinocchio by default) for ``robot``.

    Args:
        integrator: The engine's integrator; None: rk4 on Pinocchio, implicitfast on MuJoCo
            (``"auto"`` too on MuJoCo; on Pinocchio :func:`nnac.setup.preparation.resolve_integrator`
            resolves it, at the start posture).
        Others: see :class:`~nnac.sim.plant.Plant` and :class:`~nnac.sim.mujoco_plant.MujocoPlant`.

    Raises:
        ConfigurationError, PlantMismatchError, UrdfError: see the two plants.
    """
    options = (options or PlantOptions()).check()
    if options.engine == "mujoco":
        if importlib.util.find_spec("mujoco") is None:
            raise ConfigurationError(
                "plant.engine", 'mujoco needs the mujoco package: pip install "nnac[mujoco]"'
            )
        plant_class = importlib.import_module(MUJOCO_PLANT).MujocoPlant
        return plant_class(robot, period, substeps=substeps, joint_stops=joint_stops,
                           integrator=resolve_engine_integrator(options, integrator),
                           payload_mass=payload_mass, payload_time=payload_time,
                           options=options)  # fmt: skip
    return Plant(robot, period, integrator=integrator or "rk4", substeps=substeps,
                 joint_stops=joint_stops, payload_mass=payload_mass,
                 payload_time=payload_time)  # fmt: skip


def resolve_engine_integrator(options: PlantOptions, integrator: str | None) -> str | None:
    """The MuJoCo plant's integrator for a scenario's ``integrator`` (``"auto"``: implicitfast)."""
    if options.engine == "mujoco" and integrator in (None, "auto"):
        return MUJOCO_DEFAULT_INTEGRATOR
    return integrator
