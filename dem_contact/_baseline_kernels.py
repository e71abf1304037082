"""Scalar numba kernels of the classic (independent-contact) normal laws.

Private: engines reach them through :mod:`dem_contact.engine`; users through the law objects.
Every function takes and returns float64 scalars; forces in N, lengths in m, moduli in Pa.
"""

import math

import numba

from densecontact.numba_options import INLINE_OPTIONS


@numba.njit(**INLINE_OPTIONS)
def hertz(plane_strain_modulus, effective_radius, overlap):
    """Hertz normal force and tangent stiffness.

    .. math:: F = \\tfrac{4}{3} E^* \\sqrt{R^*}\\, \\delta^{3/2}, \\qquad
              k = \\frac{dF}{d\\delta} = 2 E^* \\sqrt{R^* \\delta}

    Eq. (B-1) of ``docs/model.md``; Johnson, *Contact Mechanics* (1985), Sec. 4.2.

    Parameters
    ----------
    plane_strain_modulus : float
        Effective modulus E* [Pa]: E/(1 - nu^2) against a rigid wall, E/(2(1 - nu^2)) between two
        particles of the same material.
    effective_radius : float
        R* = R_i R_j / (R_i + R_j) [m], or R against a wall.
    overlap : float
        Normal overlap delta [m]; zero force for delta <= 0.

    Returns
    -------
    force, stiffness : float
        F [N] and dF/d(delta) [N/m].
    """
    if overlap <= 0.0:
        return 0.0, 0.0
    root = math.sqrt(effective_radius * overlap)
    return (4.0 / 3.0) * plane_strain_modulus * root * overlap, 2.0 * plane_strain_modulus * root


@numba.njit(**INLINE_OPTIONS)
def thornton_ning(plane_strain_modulus, effective_radius, yield_pressure, overlap, max_overlap):
    """Thornton-Ning normal force with loading, plastic flow and elastic unloading (Eq. B-2).

    Loading: Hertz up to delta_y = (pi p_y / (2 E*))^2 R*, then F = F_y + pi p_y R* (delta - delta_y).
    Unloading from (delta*, F*) = (max_overlap, F(max_overlap)) past yield: Hertz with the radius
    R_p = (4 E* / (3 F*)) [(2 F* + F_y) / (2 pi p_y)]^(3/2) from the plastic overlap
    delta_p = delta* - (3 F* / (4 E* sqrt(R_p)))^(2/3). Thornton & Ning, Powder Technol. 99 (1998)
    154-162; Thornton, J. Appl. Mech. 64 (1997) 383-386.

    Returns
    -------
    force, stiffness, max_overlap : float
        F [N], dF/d(delta) [N/m] and the updated largest overlap (the contact's history).
    """
    if overlap <= 0.0:
        return 0.0, 0.0, max_overlap
    e_star, r_star, p_y = plane_strain_modulus, effective_radius, yield_pressure
    yield_overlap = (math.pi * p_y / (2.0 * e_star)) ** 2 * r_star
    if overlap >= max_overlap:
        if overlap <= yield_overlap:
            force, stiffness = hertz(e_star, r_star, overlap)
            return force, stiffness, overlap
        yield_force = hertz(e_star, r_star, yield_overlap)[0]
        return (
            yield_force + math.pi * p_y * r_star * (overlap - yield_overlap),
            math.pi * p_y * r_star,
            overlap,
        )
    if max_overlap <= yield_overlap:
        force, stiffness = hertz(e_star, r_star, overlap)
        return force, stiffness, max_overlap
    yield_force = hertz(e_star, r_star, yield_overlap)[0]
    peak = yield_force + math.pi * p_y * r_star * (max_overlap - yield_overlap)
    unloading_radius = (4.0 * e_star / (3.0 * peak)) * (
        (2.0 * peak + yield_force) / (2.0 * math.pi * p_y)
    ) ** 1.5
    plastic_overlap = max_overlap - (3.0 * peak / (4.0 * e_star * math.sqrt(unloading_radius))) ** (2.0 / 3.0)
    force, stiffness = hertz(e_star, unloading_radius, overlap - plastic_overlap)
    return force, stiffness, max_overlap


@numba.njit(**INLINE_OPTIONS)
def contact_circle_force(pressure, plane_distance_i, plane_distance_j, radius_i, distance):
    """F = p pi a^2 with a^2 = R_i^2 - r_ij^2 on the radical plane (M-39), and dF/d(delta).

    dF/d(delta) = 2 pi p r_ij r_ji / d since d r_ij / d d = r_ji / d. Used by the truncated-geometry
    law (B-7); planes beyond the particle centre (r_ij < 0) count as r_ij = 0.
    """
    r_i = max(plane_distance_i, 0.0)
    chord = radius_i * radius_i - r_i * r_i
    if chord <= 0.0:
        return 0.0, 0.0
    return pressure * math.pi * chord, 2.0 * pressure * math.pi * r_i * max(plane_distance_j, 0.0) / distance
