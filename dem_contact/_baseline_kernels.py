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

    Eq. (B-1) of ``model.md``; Johnson, *Contact Mechanics* (1985), Sec. 4.2.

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
