"""Independent reference computations for the physics tests.

Everything here is written from the report's tables (cbh-report.txt, Tables 2.2-2.5, 4.1) and
textbook mechanics, not from the package's own helpers, so that a test comparing the package
against these numbers can fail. Only :mod:`cbh_exu.contact` is called (by the point-mass
integrator, which is the object under test there).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import fsolve

from cbh_exu import contact as cl
from cbh_exu.params import Contact

G = 9.81

# ------------------------------------------------------------------ report tables (literal)
# Table 4.1 as the report's code builds it: current_param.m (appendix D.5.1) has semi-axes
# .3032/2 = 0.1516 m (Table 4.1 prints 0.15 and 0.3, rounded): a semicircle; aluminium (2.1.4)
E_ALU, RHO_ALU = 69e9, 2700.0
WIDTH, THICKNESS = 0.03, 1.1e-3
RADIUS = 0.3032 / 2
N_ELEM = 16
# Table 2.2 foot (current_param.m: L.B = 0.275, B.B = 0.248, M.B = 0.058 + 0.015)
FOOT_L, FOOT_W, FOOT_M = 0.275, 0.248, 0.058 + 0.015
# foot pitch inertia of the report's y-up SimMechanics model: the lateral-axis entry of
# I.B = 1/12*M.B*diag(B.B^2, L.B^2, B.B^2 + L.B^2), which is z there
FOOT_PITCH_INERTIA = FOOT_M * (FOOT_W**2 + FOOT_L**2) / 12.0
# Table 2.4 top
M_TOP, M_ROT, M_LINK, R_ROT, K_CTRL = 0.088, 0.0334, 0.008, 0.035, 0.1
# Table 2.5 contact (per corner)
K_Z, D_Z, K_XY, D_XY = 140.0, 15.0, 20.0, 8.0


def chord_length(radius: float = RADIUS, n: int = N_ELEM) -> float:
    """Equal chords of a semicircle: 2R·sin(π/(2N))."""
    return 2.0 * radius * math.sin(math.pi / (2 * n))


def element_mass_ref(l: float | None = None) -> float:
    l = chord_length() if l is None else l
    return RHO_ALU * l * WIDTH * THICKNESS


def element_stiffness_ref(l: float | None = None) -> float:
    l = chord_length() if l is None else l
    return E_ALU * WIDTH * THICKNESS**3 / 12.0 / l


def rotor_com_radius() -> float:
    """Rotor point mass at r plus a uniform link rod from the axis to r."""
    return (M_ROT * R_ROT + M_LINK * R_ROT / 2.0) / (M_ROT + M_LINK)


def rotor_inertia_axis() -> float:
    """Inertia of point mass + rod about the rotor axis: m·r² + m_link·r²/3."""
    return M_ROT * R_ROT**2 + M_LINK * R_ROT**2 / 3.0


def total_mass_ref() -> float:
    """Foot + beam (ρ·w·t·N·l) + head + rotor + link."""
    return FOOT_M + RHO_ALU * WIDTH * THICKNESS * N_ELEM * chord_length() + M_TOP + M_ROT + M_LINK


def rest_angles_ref(n: int = N_ELEM, offset: float = 0.0) -> np.ndarray:
    """Semicircle from the foot, tangent -x at the start, turning clockwise by π.

    The first chord is at π − π/(2N) (+ the design's offset angle) to the foot's +x axis; every
    later chord turns by −π/N.
    """
    return np.r_[math.pi - math.pi / (2 * n) + offset, np.full(n - 1, -math.pi / n)]


# ------------------------------------------------------------------ independent kinematics
@dataclass
class Bodies:
    """Masses (B,), positions (T, B, 2), velocities (T, B, 2) of all point-like mass centres."""

    masses: np.ndarray
    pos: np.ndarray
    vel: np.ndarray
    nodes: np.ndarray  # (T, N+1, 2) beam joint positions

    @property
    def total(self) -> float:
        return float(self.masses.sum())

    def com(self) -> tuple[np.ndarray, np.ndarray]:
        m = self.masses[None, :, None]
        return (m * self.pos).sum(1) / self.total, (m * self.vel).sum(1) / self.total


def bodies(q: np.ndarray, qt: np.ndarray, initial_angle: float = 0.0,
           offset: float = 0.0) -> Bodies:
    """Forward kinematics of q = [x, z, pitch, β_0..β_{N-1}, φ_rotor], written independently."""
    q, qt = np.atleast_2d(q), np.atleast_2d(qt)
    n = N_ELEM
    l = chord_length()
    beta, beta_t = q[:, 3:3 + n], qt[:, 3:3 + n]
    ang = q[:, 2:3] + np.cumsum(rest_angles_ref(offset=offset)[None] + beta, axis=1)
    om = qt[:, 2:3] + np.cumsum(beta_t, axis=1)
    e = np.stack([np.cos(ang), np.sin(ang)], -1)
    ep = np.stack([-np.sin(ang), np.cos(ang)], -1)
    nodes = np.concatenate([q[:, None, :2], q[:, None, :2] + np.cumsum(l * e, 1)], 1)
    nodes_v = np.concatenate([qt[:, None, :2],
                              qt[:, None, :2] + np.cumsum(l * om[..., None] * ep, 1)], 1)
    com = nodes[:, :-1] + 0.5 * l * e
    com_v = nodes_v[:, :-1] + 0.5 * l * om[..., None] * ep
    phi = ang[:, -1] + initial_angle + q[:, 3 + n]
    phi_t = om[:, -1] + qt[:, 3 + n]
    c = rotor_com_radius()
    er = np.stack([np.cos(phi), np.sin(phi)], -1)
    erp = np.stack([-np.sin(phi), np.cos(phi)], -1)
    rc = com[:, -1] + c * er
    rc_v = com_v[:, -1] + c * phi_t[:, None] * erp
    seg_m = np.full(n, element_mass_ref())
    seg_m[-1] += M_TOP
    masses = np.r_[FOOT_M, seg_m, M_ROT + M_LINK]
    pos = np.concatenate([q[:, None, :2], com, rc[:, None]], 1)
    vel = np.concatenate([qt[:, None, :2], com_v, rc_v[:, None]], 1)
    return Bodies(masses, pos, vel, nodes)


# ------------------------------------------------------------------ independent statics
@dataclass
class Statics:
    z0: float  # foot middle height [m]
    pitch: float  # foot pitch [rad]
    beta: np.ndarray  # joint deviations [rad]
    top_angle: float  # absolute angle of the top element [rad]


def static_equilibrium(offset: float = 0.0) -> Statics:
    """Equilibrium on the ground with the rotor hanging straight down (no gravity torque on it).

    Vertical: 4 corners × k_z carry the weight, mean sink W/(4 k_z). Pitch: the contact springs'
    moment k_z·L²·sinθ·cosθ balances −W·(x_com − x_foot). Joint i: k·β_i equals the gravity
    moment of everything above joint i about it.
    """
    n, l, k = N_ELEM, chord_length(), element_stiffness_ref()
    m_all = total_mass_ref()
    w = m_all * G
    z0 = -w / (4 * K_Z)
    seg_m = np.full(n, element_mass_ref())
    seg_m[-1] += M_TOP
    m_rot = M_ROT + M_LINK
    c = rotor_com_radius()
    rest = rest_angles_ref(offset=offset)

    def geometry(theta, beta):
        ang = theta + np.cumsum(rest + beta)
        e = np.stack([np.cos(ang), np.sin(ang)], -1)
        nodes = np.vstack([[0.0, z0], [0.0, z0] + np.cumsum(l * e, 0)])
        com = nodes[:-1] + 0.5 * l * e
        rotor = com[-1] + np.array([0.0, -c])  # hanging down
        return ang, nodes, com, rotor

    def residual(u):
        theta, beta = u[0], u[1:]
        _, nodes, com, rotor = geometry(theta, beta)
        xc = (seg_m @ com[:, 0] + m_rot * rotor[0]) / m_all  # foot's own mass sits at x = 0
        r0 = K_Z * FOOT_L**2 * math.sin(theta) * math.cos(theta) + w * xc
        r = [r0 / w]
        for i in range(n):
            arm = com[i:, 0] - nodes[i, 0]
            moment = -G * (seg_m[i:] @ arm + m_rot * (rotor[0] - nodes[i, 0]))
            r.append(k * beta[i] - moment)
        return np.array(r)

    sol, _, ier, msg = fsolve(residual, np.zeros(n + 1), xtol=1e-13, full_output=True)
    assert ier == 1, msg
    ang, _, _, _ = geometry(sol[0], sol[1:])
    return Statics(z0, float(sol[0]), sol[1:].copy(), float(ang[-1]))


# ------------------------------------------------------------------ point mass on the contact law
@dataclass
class PointRun:
    t: np.ndarray
    x: np.ndarray  # state at step ends (index 0 = initial)
    z: np.ndarray
    vx: np.ndarray
    vz: np.ndarray
    fx: np.ndarray  # contact force used during step k (length n_steps)
    fz: np.ndarray
    state_before: list  # state in force during step k
    states: list  # state after step k's update (index 0 = initial)


def integrate_point(p: Contact, *, m: float, x0: float = 0.0, z0: float = 0.0, vx0: float = 0.0,
                    vz0: float = 0.0, state: cl.ContactState | None = None, f_applied=(0.0, 0.0),
                    dt: float = 1e-3, t_end: float = 1.0, g: float = G) -> PointRun:
    """Symplectic Euler for a point mass on one contact corner; the state updates once per step.

    Each step: F = contact.force(x_n, v_n, state); v_{n+1} = v_n + dt·(F + F_applied)/m − g·dt;
    x_{n+1} = x_n + dt·v_{n+1}; state = update_state(x_{n+1}, v_{n+1}, state).
    """
    state = state if state is not None else cl.ContactState(False, False, x0)
    n = int(round(t_end / dt))
    x, z, vx, vz = (np.zeros(n + 1) for _ in range(4))
    fx, fz = np.zeros(n), np.zeros(n)
    x[0], z[0], vx[0], vz[0] = x0, z0, vx0, vz0
    before, states = [], [state]
    fax, faz = f_applied
    for k in range(n):
        f_x, f_z = cl.force(x[k], z[k], vx[k], vz[k], state, p)
        fx[k], fz[k] = f_x, f_z
        before.append(state)
        vx[k + 1] = vx[k] + dt * (f_x + fax) / m
        vz[k + 1] = vz[k] + dt * ((f_z + faz) / m - g)
        x[k + 1] = x[k] + dt * vx[k + 1]
        z[k + 1] = z[k] + dt * vz[k + 1]
        state = cl.update_state(x[k + 1], z[k + 1], vx[k + 1], vz[k + 1], state, p)
        states.append(state)
    return PointRun(np.arange(n + 1) * dt, x, z, vx, vz, fx, fz, before, states)
