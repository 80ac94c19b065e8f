"""Parts every robot shares: the rotor (with its link) and the energy of a chain robot.

:func:`rotor_properties` (mass [kg], centre-of-mass radius [m], inertia [kg·m²] of rotor + link),
:func:`rotor_outputs` (rotor positions and velocity from the head and the rotor angle) and
:func:`chain_energy` (kinetic, gravitational and elastic energy [J] of any chain formulation from
its kinematics).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from ..beams.chain import ChainBeam
    from ..params import HopperParams


def rotor_properties(p: HopperParams) -> tuple[float, float, float]:
    """Mass [kg], centre-of-mass radius [m], inertia about that centre [kg·m²]: rotor + link."""
    h = p.head
    m = h.rotor_mass_m + h.link_mass_m
    r = h.rotor_radius_r
    c = (h.rotor_mass_m * r + h.link_mass_m * r / 2.0) / m if m > 0 else 0.0
    inertia_axis = h.rotor_mass_m * r**2 + h.link_mass_m * r**2 / 3.0
    return m, c, inertia_axis - m * c**2

def rotor_outputs(p: HopperParams, head: np.ndarray, head_v: np.ndarray, r_ang: np.ndarray,
                  r_om: np.ndarray) -> dict[str, np.ndarray]:
    """Rotor mass position, rotor centre of mass and its velocity from the head and rotor angle."""
    _, c_rot, _ = rotor_properties(p)
    er = np.stack([np.cos(r_ang), np.sin(r_ang)], axis=-1)
    erp = np.stack([-np.sin(r_ang), np.cos(r_ang)], axis=-1)
    return {"rotor": head + p.head.rotor_radius_r * er, "rotor_com": head + c_rot * er,
            "rotor_com_v": head_v + c_rot * r_om[:, None] * erp}


def chain_energy(p: HopperParams, beam: ChainBeam, kin: dict[str, np.ndarray]
                 ) -> dict[str, np.ndarray]:
    """Kinetic, gravitational and elastic energy [J] of a chain robot from its kinematics.

    Uses only :meth:`Robot.kinematics` keys (foot pose and rates, segment centres, absolute
    segment angles and rates, rotor centre of mass and absolute rate), so every chain formulation
    shares it; the joint deviations are the differences of the absolute angles minus the rest
    angles.
    """
    g = p.sim.gravity_g
    foot, foot_v = kin["foot"], kin["foot_v"]
    m_seg = beam.masses.copy()
    i_seg = beam.inertias.copy()
    m_seg[-1] += p.head.mass_top_M
    i_seg[-1] += p.head.mass_top_M * beam.lengths[-1] ** 2 / 12.0
    m_rot, _, i_rot = rotor_properties(p)
    ke = 0.5 * p.foot.mass_M * (foot_v[:, 0] ** 2 + foot_v[:, 1] ** 2)
    ke += 0.5 * p.foot.pitch_inertia * foot_v[:, 2] ** 2
    ke += 0.5 * np.sum(m_seg * np.sum(kin["com_v"] ** 2, axis=-1) + i_seg * kin["omegas"] ** 2,
                       axis=1)
    ke += 0.5 * m_rot * np.sum(kin["rotor_com_v"] ** 2, axis=-1)
    ke += 0.5 * i_rot * kin["rotor_abs_omega"] ** 2
    pe = g * (p.foot.mass_M * foot[:, 1] + np.sum(m_seg * kin["com"][..., 1], axis=1)
              + m_rot * kin["rotor_com"][:, 1])
    dev = np.diff(np.concatenate([foot[:, 2:3], kin["angles"]], axis=1), axis=1)
    dev -= beam.rest_angles[None, :]
    el = 0.5 * np.sum(beam.stiffness * dev**2, axis=1)
    return {"kinetic": ke, "potential": pe, "elastic": el, "total": ke + pe + el}
