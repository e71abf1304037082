"""Scalar numba kernels of the rigid-plastic master curve f(r_bar) = F_bar / sigma_y (model.md §6).

Private twins of :func:`dem_contact.hydrostatic.contact_pressure` and
:func:`dem_contact.hydrostatic.scaled_force`. ``params`` is the array laid out in
:mod:`dem_contact._frenning_layout`.
"""

import math

import numba

from densecontact.numba_options import INLINE_OPTIONS

from ._frenning_layout import ALPHA, BETA, CAVITY, HARDENING_OFFSET, MODULUS_RATIO, PRESSURE_MODEL
from ._geometry_kernels import R_BAR_IMPINGEMENT, contact_area

FIRST_YIELD_PRESSURE = 1.1
"""Mean contact pressure / sigma_y at first yield of a Hertz contact (Johnson 1985, §6.2) [MEMORY]."""


@numba.njit(**INLINE_OPTIONS)
def cavity_pressure(alpha, contact_number):
    """Elastic-plastic mean pressure p/sigma_y and its slope d(p/sigma_y)/dx, x = E* a/(sigma_y R).

    p = min(alpha, max(cavity, min(hertz, 1.1))) with hertz = 4x/(3 pi) and
    cavity = (2/3)(1 + ln(x/3)) (Johnson, *Contact Mechanics*, 1985, §6.3, cavity model) [MEMORY].
    """
    x = contact_number
    hertz = 4.0 * x / (3.0 * math.pi)
    if hertz <= FIRST_YIELD_PRESSURE:
        return hertz, 4.0 / (3.0 * math.pi)
    cavity = (2.0 / 3.0) * (1.0 + math.log(x / 3.0))
    if cavity <= FIRST_YIELD_PRESSURE:
        return FIRST_YIELD_PRESSURE, 0.0
    if cavity >= alpha:
        return alpha, 0.0
    return cavity, 2.0 / (3.0 * x)


@numba.njit(**INLINE_OPTIONS)
def master_curve(params, r_bar, phi):
    """Scaled face force f = F_bar / sigma_y and df/dr_bar for r_d < r_bar < 1 (porosity phi).

    f = max(p A_bar, g) with p the contact pressure / sigma_y (alpha, or the cavity model of
    x = E*/sigma_y sqrt(A_bar/pi)) and, after impingement and for beta > 0, the hardening branch
    g = beta (8/3) r_bar^2 ln(1/phi) - offset (M-24, M-29).
    """
    area, area_slope = contact_area(r_bar, phi)
    if params[PRESSURE_MODEL] == CAVITY:
        root = math.sqrt(area / math.pi)
        pressure, dp_dx = cavity_pressure(params[ALPHA], params[MODULUS_RATIO] * root)
        dp_dr = dp_dx * params[MODULUS_RATIO] * area_slope / (2.0 * math.pi * root)
    else:
        pressure, dp_dr = params[ALPHA], 0.0
    force, slope = pressure * area, dp_dr * area + pressure * area_slope
    beta = params[BETA]
    if beta > 0.0 and r_bar < R_BAR_IMPINGEMENT:
        log_term = -math.log(phi)
        hardening = beta * (8.0 / 3.0) * r_bar * r_bar * log_term - params[HARDENING_OFFSET]
        if hardening > force:
            slope = beta * ((16.0 / 3.0) * r_bar * log_term - (4.0 * math.pi / 3.0) / (r_bar * r_bar * phi))
            force = hardening
    return force, slope
