"""Scalar numba kernels of the rigid-plastic master curve f(r_bar) = F_bar / sigma_y (model.md §6).

Private twins of :func:`dem_contact.hydrostatic.contact_pressure` and
:func:`dem_contact.hydrostatic.scaled_force`. ``params`` is the array laid out in
:mod:`dem_contact._frenning_layout`.
"""

import math

import numba

from densecontact.numba_options import INLINE_OPTIONS

from ._frenning_layout import (
    ALPHA,
    BETA,
    CAVITY,
    EXPONENT,
    HARDENING_OFFSET,
    HARDNESS,
    LOG_REFERENCE,
    MODULUS_RATIO,
    ONSET_POROSITY,
    PRESSURE_MODEL,
    SOFTENING,
    STATE,
)
from ._geometry_kernels import contact_area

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
def softened_hardness(hardness, softening, exponent, contact_radius):
    """Softened hardness p_s / sigma_y of a flattened contact and its slope d(p_s/sigma_y)/d(a_bar).

    p_s = h [1 - exp(-k a_bar^-m)] with a_bar = a / R_eq (Jackson & Green's form, (P-1));
    dp_s/da_bar = -h k m a_bar^(-m-1) exp(-k a_bar^-m). At a_bar = 0 it is h with zero slope.
    """
    if contact_radius <= 0.0:
        return hardness, 0.0
    power = contact_radius ** (-exponent)
    decay = math.exp(-softening * power)
    return hardness * -math.expm1(-softening * power), -hardness * softening * exponent * power * decay / contact_radius


@numba.njit(**INLINE_OPTIONS)
def _pressure(params, area, area_slope):
    """Mean contact pressure p / sigma_y of the pressure branch and its slope d(p/sigma_y)/dr_bar.

    ``hardness``: alpha (M-23). ``cavity``: :func:`cavity_pressure` capped at alpha. ``state`` (P-1):
    min(p_c(x), p_s(a_bar)), the uncapped cavity pressure of x = (E*/sigma_y) a_bar against the
    softened hardness, a_bar = sqrt(A_bar / pi).
    """
    model = params[PRESSURE_MODEL]
    if model != CAVITY and model != STATE:
        return params[ALPHA], 0.0
    root = math.sqrt(area / math.pi)
    ratio = params[MODULUS_RATIO]
    if model == CAVITY:
        pressure, dp_dx = cavity_pressure(params[ALPHA], ratio * root)
        return pressure, dp_dx * ratio * area_slope / (2.0 * math.pi * root)
    pressure, dp_dx = cavity_pressure(math.inf, ratio * root)
    softened, dp_da = softened_hardness(params[HARDNESS], params[SOFTENING], params[EXPONENT], root)
    if softened < pressure:
        return softened, dp_da * area_slope / (2.0 * math.pi * root)
    return pressure, dp_dx * ratio * area_slope / (2.0 * math.pi * root)


@numba.njit(**INLINE_OPTIONS)
def master_curve(params, r_bar, phi):
    """Scaled face force f = F_bar / sigma_y and df/dr_bar for r_d < r_bar < 1 (porosity phi).

    f = max(p A_bar, g) with p the contact pressure / sigma_y of :func:`_pressure` and, where the
    porosity is below the confinement onset phi_on and beta > 0, the confinement branch
    g = beta (8/3) r_bar^2 ln(phi_ref / phi) - offset (M-24, M-29, P-1; the slots are described in
    :mod:`dem_contact._frenning_layout`).
    """
    area, area_slope = contact_area(r_bar, phi)
    pressure, dp_dr = _pressure(params, area, area_slope)
    force, slope = pressure * area, dp_dr * area + pressure * area_slope
    beta = params[BETA]
    if beta > 0.0 and phi < params[ONSET_POROSITY]:
        log_term = params[LOG_REFERENCE] - math.log(phi)
        hardening = beta * (8.0 / 3.0) * r_bar * r_bar * log_term - params[HARDENING_OFFSET]
        if hardening > force:
            slope = beta * ((16.0 / 3.0) * r_bar * log_term - (4.0 * math.pi / 3.0) / (r_bar * r_bar * phi))
            force = hardening
    return force, slope
