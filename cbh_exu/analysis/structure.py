"""Statics and modes of the beam structure between foot and head, for every beam model.

The structure is the robot of :func:`cbh_exu.robots.build_robot` with the foot clamped to the
ground (its x, z, pitch fixed), gravity off and the rotor locked to the head, so the same Exudyn
items are analysed that the hopping simulation integrates:

- :func:`static_response` — the nonlinear static deflection of the beam's end (node N) or of the
  head centre (rotor axis) under a force there (Exudyn's static solver with load steps);
- :func:`linear_response`, :func:`stiffness_matrix` — the linearized deflection and the 2×2
  stiffness [N/m] of that point (K·u = f at the stress-free shape);
- :func:`modes` — eigenfrequencies [Hz] and mode shapes of the clamped structure (foot fixed,
  head and rotor as rigid masses, or without them), from the mass matrix, the stiffness matrix
  (Jacobian of Exudyn's static solver) and a null-space projection of the constraints (the ANCF
  clamps are joints), like ``mbs.ComputeODE2Eigenvalues`` but with mode shapes for
  constrained systems.

Relate the rotor speed to the modes: ``modes(p).frequencies_hz * 2π`` vs ``design.omega``.
``without_head(p)`` gives the bare beam (closed-form checks: cantilevers, semicircle).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import exudyn as exu
import exudyn.itemInterface as eii
import numpy as np
from scipy.linalg import eigh, null_space

from ..params import HopperParams
from ..robots.registry import structure_class

if TYPE_CHECKING:
    from ..robots.protocol import ClampedModel

HEAD_FREE_MASS = 1e-12  # [kg] stand-in for "no head" in the chain models (M_top must be > 0)
ROTOR_FREE_MASS = 1e-12  # [kg] (a massless tree link gives NaN in Exudyn's tree mass matrix)


def without_head(p: HopperParams) -> HopperParams:
    """The bare beam: negligible head mass, no rotor (for closed-form checks)."""
    return p.replace(head={"mass_top_M": HEAD_FREE_MASS, "rotor_mass_m": ROTOR_FREE_MASS,
                           "link_mass_m": 0.0})


@dataclass
class Structure:
    """A robot clamped at the foot (gravity off, rotor locked); the beam-specific answers (where
    the beam ends, where a load goes, how to clamp) come from the robot
    (:class:`~cbh_exu.robots.protocol.ClampedModel`)."""

    p: HopperParams
    robot: ClampedModel

    @property
    def mbs(self):
        return self.robot.mbs

    def point(self, q: np.ndarray, at: str) -> np.ndarray:
        """(x, z) of the beam end (``at='beam_end'``) or the head centre (``'head'``)."""
        kin = self.robot.kinematics(q[None, :], np.zeros((1, len(q))))
        if at == "head":
            return kin["head"][0]
        return kin["nodes"][0, self.end_node]

    @property
    def end_node(self) -> int:
        """Index of the beam's end in the robot's kinematics ``nodes``."""
        return self.robot.beam_end_node


def clamped(p: HopperParams, *, head: bool = True) -> Structure:
    """Build the robot of ``p`` (any beam.kind) with the foot clamped, no gravity, rotor locked."""
    # the clamped foot never touches the ground: contact law switched off (zero coefficients)
    q = p.replace(sim={"gravity_g": 0.0},
                  contact={"k_z": 0.0, "d_z": 0.0, "k_xy": 0.0, "d_xy": 0.0, "mu_slide": 0.0,
                           "mu_stick": 0.0})
    if not head:
        q = without_head(q)
    robot = structure_class(q.beam.kind).clamped_model(q, head=head)
    mbs = robot.mbs
    ng = mbs.AddNode(eii.NodePointGround(visualization=eii.VNodePointGround(show=False)))
    robot.clamp(mbs.AddMarker(eii.MarkerNodeCoordinate(nodeNumber=ng, coordinate=0)))
    return Structure(robot.p, robot)


def _static_settings(load_steps: int, force_scale: float) -> exu.SimulationSettings:
    """Static Newton settings; the absolute residual tolerance scales with the load (the stiff
    axial ANCF terms leave round-off residuals far above a fixed tiny tolerance)."""
    ss = exu.SimulationSettings()
    st = ss.staticSolver
    st.numberOfLoadSteps = int(load_steps)
    st.newton.relativeTolerance = 1e-9
    st.newton.absoluteTolerance = 1e-4 * force_scale + 1e-15
    st.newton.maxIterations = 50
    st.verboseMode = 0
    st.adaptiveStep = True
    ss.solution.file.write = False
    ss.solution.sensors.active = False
    return ss


@dataclass
class StaticResult:
    ok: bool
    force: np.ndarray  # applied (Fx, Fz) [N]
    displacement: np.ndarray  # (dx, dz) of the load point [m]
    point0: np.ndarray  # its undeformed position
    q: np.ndarray  # static coordinates


def static_response(p: HopperParams, force: tuple[float, float], *, at: str = "beam_end",
                    head: bool = False, load_steps: int = 1) -> StaticResult:
    """Static deflection of the beam end or head centre under ``force`` (Fx, Fz) [N] there."""
    st = clamped(p, head=head or at == "head")
    m = st.robot.load_marker(at)
    st.mbs.AddLoad(eii.LoadForceVector(markerNumber=m, loadVector=[force[0], force[1], 0.0]))
    st.mbs.Assemble()
    q0 = np.array(st.mbs.systemData.GetODE2Coordinates())
    x0 = st.point(q0, at)
    try:
        ok = bool(st.mbs.SolveStatic(_static_settings(load_steps, float(np.hypot(*force)))))
    except Exception:  # noqa: BLE001 -- a failed static solve is reported, not raised
        ok = False
    q = np.array(st.mbs.systemData.GetODE2Coordinates())
    return StaticResult(ok, np.asarray(force, float), st.point(q, at) - x0, x0, q)


def linear_response(p: HopperParams, force: tuple[float, float], *, at: str = "beam_end",
                    head: bool = False) -> np.ndarray:
    """Small-deflection (linearized at the stress-free shape) displacement (dx, dz) [m] of the
    load point under ``force``: K·u = f on the constraint null space, no load-size effects."""
    st = clamped(p, head=head or at == "head")
    m = st.robot.load_marker(at)
    st.mbs.AddLoad(eii.LoadForceVector(markerNumber=m, loadVector=[force[0], force[1], 0.0]))
    st.mbs.Assemble()
    _, stiff, cq, rhs = system_matrices(st.mbs, with_rhs=True)
    t = null_space(cq) if cq.shape[0] else np.eye(stiff.shape[0])
    u = t @ np.linalg.solve(t.T @ stiff @ t, t.T @ rhs)
    q0 = np.array(st.mbs.systemData.GetODE2Coordinates())
    h = 1e-7 / max(np.max(np.abs(u)), 1e-300)
    return (st.point(q0 + h * u, at) - st.point(q0 - h * u, at)) / (2 * h)


def stiffness_matrix(p: HopperParams, *, at: str = "head", head: bool = True) -> np.ndarray:
    """Linear stiffness K (2×2, [N/m]) of the load point (x, z) with the foot clamped."""
    comp = np.column_stack([linear_response(p, (1.0, 0.0), at=at, head=head),
                            linear_response(p, (0.0, 1.0), at=at, head=head)])
    return np.linalg.inv(comp)


@dataclass
class Modes:
    frequencies_hz: np.ndarray  # (k,)
    omegas: np.ndarray  # (k,) [rad/s]
    shapes: np.ndarray  # (k, n) ODE2 coordinate vectors (mass-normalized)
    structure: Structure

    def node_shapes(self, scale: float = 1.0) -> np.ndarray:
        """(k, nodes, 2) node positions of each mode shape, amplitude ``scale`` (for plots)."""
        r = self.structure.robot
        n = self.shapes.shape[1]
        out = []
        for v in self.shapes:
            a = scale / max(np.max(np.abs(v)), 1e-300)
            out.append(r.kinematics((a * v)[None, :], np.zeros((1, n)))["nodes"][0])
        return np.array(out)


def system_matrices(mbs, with_rhs: bool = False) -> tuple[np.ndarray, ...]:
    """Mass matrix M, stiffness K = −∂f/∂q and constraint Jacobian C_q at the initial state
    (and the ODE2 right-hand side f, i.e. the applied loads, with ``with_rhs``)."""
    if not mbs.systemIsConsistent:
        mbs.Assemble()
    ss = exu.SimulationSettings()
    ss.solution.file.write = False
    ss.solution.sensors.active = False
    ss.staticSolver.verboseMode = 0
    solver = exu.MainSolverStatic()
    solver.InitializeSolver(mbs, ss)
    n2, nae = solver.GetODE2size(), solver.GetAEsize()
    solver.ComputeMassMatrix(mbs)
    mass = np.array(solver.GetSystemMassMatrix())
    solver.ComputeJacobianODE2RHS(mbs, scalarFactor_ODE2=-1, scalarFactor_ODE2_t=0,
                                  scalarFactor_ODE1=0)
    if nae:
        solver.ComputeJacobianAE(mbs, scalarFactor_ODE2=1.0, scalarFactor_ODE2_t=0.0,
                                 scalarFactor_ODE1=0.0, velocityLevel=False)
    jac = np.array(solver.GetSystemJacobian())
    rhs = None
    if with_rhs:
        solver.ComputeODE2RHS(mbs)
        rhs = np.array(solver.GetSystemResidual())[:n2]
    solver.FinalizeSolver(mbs, ss)
    stiff = jac[:n2, :n2]
    cq = jac[n2:n2 + nae, :n2] if nae else np.zeros((0, n2))
    if with_rhs:
        return mass, stiff, cq, rhs
    return mass, stiff, cq


def modes(p: HopperParams, n_modes: int = 4, *, head: bool = True) -> Modes:
    """The first ``n_modes`` eigenfrequencies and mode shapes of the clamped structure."""
    st = clamped(p, head=head)
    st.mbs.Assemble()
    mass, stiff, cq = system_matrices(st.mbs)
    t = null_space(cq) if cq.shape[0] else np.eye(mass.shape[0])
    mr = t.T @ mass @ t
    kr = t.T @ (0.5 * (stiff + stiff.T)) @ t
    mr = 0.5 * (mr + mr.T)
    # coordinates without mass (e.g. a massless rotor of the bare chain) are locked already;
    # drop any remaining null directions of M_r
    w, v = eigh(mr)
    keep = w > 1e-12 * w.max()
    red = v[:, keep] / np.sqrt(w[keep])
    lam, vec = eigh(red.T @ kr @ red)
    order = np.argsort(lam)[:n_modes]
    lam = np.clip(lam[order], 0.0, None)
    shapes = (t @ red @ vec[:, order]).T
    om = np.sqrt(lam)
    return Modes(om / (2 * np.pi), om, shapes, st)
