"""What every robot of :mod:`cbh_exu.robots` offers (the simulation, metrics, FMU and tools use
nothing else).

A robot is one hopper assembled into one Exudyn system, whatever its beam model and formulation.
Its coordinates ``q`` (length :attr:`HopperModel.n`) start with the foot's x [m], z [m] and pitch
[rad] (``q[0:3]``, reference 0); the rest is the formulation's own business, read through
:meth:`HopperModel.kinematics`. The spatial robot (``robot.kind = spatial``,
:class:`cbh_exu.robots.spatial.SpatialChainRobot`) starts with the foot's x, z as well, but its
``q[2]`` is the lateral coordinate (−y) and its rotations are rotation vectors: read its pitch,
yaw and roll through ``kinematics``. Its ``points`` are the four foot corners and its contact
law is :class:`cbh_exu.contact.SpatialLaw` (``contact_law``, what the event update calls).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol, runtime_checkable

if TYPE_CHECKING:
    import exudyn as exu
    import numpy as np

    from ..beams.stress import BeamStress
    from ..contact import ContactPoint
    from ..params import HopperParams


@runtime_checkable
class HopperModel(Protocol):
    """The interface of every robot (:func:`cbh_exu.robots.registry.build_robot` returns one)."""

    p: HopperParams  # the parameters it was built from
    mbs: exu.MainSystem  # the Exudyn system (assembled by the simulation)
    n: int  # number of ODE2 coordinates of q
    points: list[ContactPoint]  # foot contact points with their discrete states

    def kinematics(self, q: np.ndarray, qt: np.ndarray) -> dict[str, np.ndarray]:
        """Positions [m], angles [rad] and their rates of the robot's parts for samples (T, n):
        the keys of :meth:`cbh_exu.robots.chain_tree.Robot.kinematics`."""
        ...

    def energy(self, q: np.ndarray, qt: np.ndarray) -> dict[str, np.ndarray]:
        """Kinetic, potential, elastic and total energy [J] of samples (T, n)."""
        ...

    def total_mass(self) -> float:
        """Mass of the whole robot [kg]."""
        ...

    def bending_stress(self, q: np.ndarray, kin: dict[str, np.ndarray] | None = None
                       ) -> BeamStress:
        """Bending stress σ [Pa] along the elastic beam for samples ``q`` (T, n)
        (:class:`cbh_exu.analysis.stress.BeamStress`; ``kin``: this robot's ``kinematics`` of
        ``q``, reused when given)."""
        ...

    def foot_marker(self, local_x: float) -> int:
        """A position marker at ``local_x`` [m] on the foot plate's underside (symbolic contact)."""
        ...

    def contact_forces(self, q: np.ndarray, qt: np.ndarray) -> list[tuple[float, float]]:
        """(F_x, F_z) [N] of every contact point for the current frozen states."""
        ...

    def update_contact_states(self, q: np.ndarray, qt: np.ndarray) -> None:
        """Advance every contact point's state machine (once per accepted step)."""
        ...

    def reset_contact_states(self, q: np.ndarray) -> None:
        """Initial contact states: airborne, anchored where each point is."""
        ...

    def foot_outputs(self, q: np.ndarray, qt: np.ndarray) -> dict[str, float]:
        """The foot's signals of one state: ``foot_x``, ``foot_z`` [m], ``foot_pitch`` [rad],
        ``forward_speed`` [m/s] and, for the spatial robot, ``foot_y`` [m], ``foot_yaw`` and
        ``foot_roll`` [rad] (:data:`cbh_exu.simulation.recording.SIGNALS`)."""
        ...

    def head_rotor(self, q: np.ndarray, qt: np.ndarray) -> tuple[float, float, float, float]:
        """Head centre x, z [m], rotor angle [rad] and speed [rad/s] relative to the head."""
        ...

    def hold_rotor(self) -> int:
        """Add a constraint that holds the rotor at its initial angle relative to the head (a
        static solve with the rotor at rest); returns its object number."""
        ...

    def static_placement(self, q: np.ndarray, states: list, target: HopperModel
                         ) -> tuple[np.ndarray, list]:
        """A static solution ``q`` and contact ``states`` of this robot (the static twin of
        :func:`cbh_exu.robots.registry.build_robot` with ``static=True``) as the coordinates and
        states of ``target``, the robot the simulation builds from the same parameters (the
        planar robots: unchanged; the spatial robot's twin has its own parametrization)."""
        ...

    def set_omega_command(self, omega: float) -> None:
        """Commanded rotor speed ω_des [rad/s] (magnitude; ``head.direction`` gives the sense)."""
        ...

    def adjust_settings(self, ss: exu.SimulationSettings) -> None:
        """Solver settings this formulation needs on top of the common ones (may do nothing)."""
        ...


@runtime_checkable
class ClampedModel(HopperModel, Protocol):
    """What :mod:`cbh_exu.analysis.structure` asks of the robot class of a beam kind
    (:func:`cbh_exu.robots.registry.structure_class`): its statics and modes with the foot
    clamped, whatever the beam model."""

    @classmethod
    def clamped_model(cls, p: HopperParams, *, head: bool = True) -> ClampedModel:
        """The robot of ``p`` for the structure analyses (``head`` false: the bare beam)."""
        ...

    def clamp(self, ground: int) -> None:
        """Fix the foot (x, z, pitch) to the ground coordinate marker ``ground`` and lock the
        rotor to the head."""
        ...

    @property
    def beam_end_node(self) -> int:
        """Index in ``kinematics(...)["nodes"]`` of the elastic beam's end (the head base)."""
        ...

    def load_marker(self, at: str) -> int:
        """A position marker at the beam's end (``at="beam_end"``) or the head centre
        (``"head"``), where :func:`cbh_exu.analysis.structure.static_response` applies its force."""
        ...
