"""Scalar numba kernels of the hydrostatic cell geometry (model.md §3-§5), in scaled variables.

Private twins of :mod:`dem_contact.hydrostatic` (which states the formulas). Lengths are scaled by
R_eq (r_bar = r / R_eq), areas by R_eq^2. The porosity phi = 1 - D = 1 - pi/(6 r_bar^3) of the
simple-cubic cell is the coordinate in which the full-density end is resolved: callers pass it
alongside r_bar so that no digits are lost to 1 - D when D -> 1.
"""

import math

import numba
import numpy as np

from densecontact.numba_options import INLINE_OPTIONS

R_BAR_IMPINGEMENT = (7.5 - 4.0 * math.sqrt(2.0)) ** (-1.0 / 3.0)
R_BAR_FULL_DENSITY = (math.pi / 6.0) ** (1.0 / 3.0)
CORNER_COEFFICIENT = 1.0 - (math.pi / 6.0) * (7.5 - 4.0 * math.sqrt(2.0))
_FOUR_MINUS_PI = 4.0 - math.pi


@numba.njit(**INLINE_OPTIONS)
def porosity(r_bar):
    """phi = 1 - pi/(6 r_bar^3), written as (r_bar - r_d)(r_bar^2 + r_bar r_d + r_d^2)/r_bar^3 (M-20)."""
    rd = R_BAR_FULL_DENSITY
    return (r_bar - rd) * (r_bar * r_bar + r_bar * rd + rd * rd) / (r_bar * r_bar * r_bar)


@numba.njit(**INLINE_OPTIONS)
def radius_from_porosity(phi):
    """r_bar = r_d (1 - phi)^(-1/3), the inverse of :func:`porosity`."""
    return R_BAR_FULL_DENSITY / np.cbrt(1.0 - phi)


@numba.njit(**INLINE_OPTIONS)
def truncated_radius_excess(strain):
    """y = R_bar - 1 of the truncated sphere at r_bar = 1 - strain (stage 1, M-7).

    Newton's method on (M-7) rewritten in y and the strain e = 1 - r_bar,

        y^3 + (3/4 + 9e/4) y^2 - (3/2 - 9e/2) y + 9e^2/4 - 3e^3/4 = 0,

    from the series y = 3e^2/2 + 4e^3 + 105e^4/8. Keeps full relative precision as e -> 0
    (y ~ 3e^2/2, M-11), where the closed form (M-8) loses it; <= 6 iterations up to impingement.
    """
    e = strain
    b2 = 0.75 + 2.25 * e
    b1 = 4.5 * e - 1.5
    b0 = e * e * (2.25 - 0.75 * e)
    y = e * e * (1.5 + e * (4.0 + 13.125 * e))
    for _ in range(8):
        step = (((y + b2) * y + b1) * y + b0) / ((3.0 * y + 2.0 * b2) * y + b1)
        y -= step
        if abs(step) <= 1e-15 * y:
            break
    return y


@numba.njit(**INLINE_OPTIONS)
def contact_area(r_bar, phi):
    """Scaled contact area of one face A_bar and its slope dA_bar/dr_bar, for r_d < r_bar < 1.

    Stage 1 (r_bar >= r_1): A_bar = pi (R_bar^2 - r_bar^2) (M-10), with
    dR_bar/dr_bar = (3/4)(R_bar^2 - r_bar^2) / (R_bar (R_bar - 3 r_bar/2)) from (M-7).
    Stage 2: A_bar = 4 r_bar^2 - (4 - pi) L^2 with L = r_bar - s_bar = (r_bar^3 phi / c)^(1/3)
    (M-14, M-16), so dA_bar/dr_bar = 8 r_bar - 2 (4 - pi) r_bar^2 / (c L).
    """
    if r_bar >= R_BAR_IMPINGEMENT:
        strain = 1.0 - r_bar
        y = truncated_radius_excess(strain)
        big = 1.0 + y
        chord = (y + strain) * (2.0 + y - strain)  # R_bar^2 - r_bar^2 without cancellation
        radius_slope = 0.75 * chord / (big * (big - 1.5 * r_bar))
        return math.pi * chord, 2.0 * math.pi * (big * radius_slope - r_bar)
    corner = np.cbrt(r_bar * r_bar * r_bar * phi / CORNER_COEFFICIENT)
    area = 4.0 * r_bar * r_bar - _FOUR_MINUS_PI * corner * corner
    slope = 8.0 * r_bar - 2.0 * _FOUR_MINUS_PI * r_bar * r_bar / (CORNER_COEFFICIENT * corner)
    return area, slope
