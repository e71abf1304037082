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


_FOLD_STRAIN = 0.18903973392354664
"""e_f: the real root of (M-7)'s discriminant beyond impingement, where the stage-1 branch folds."""
_FOLD_MAP = (2.0 / (0.4347869983377454 - 0.06815541755400689),
             -(0.4347869983377454 + 0.06815541755400689) / (0.4347869983377454 - 0.06815541755400689))
"""x = a w + b maps w = sqrt(e_f - e) from [sqrt(e_f - e_1), sqrt(e_f)] onto [-1, 1]."""
_FOLD_GUESS = (0.0007184276823311442, -0.0023985787792819477, 0.006268049463551539,
               -0.020046770275497016, 0.06357422371774882, -0.18891803196320198,
               0.5217852882140213, -1.2950199115912153, 2.414037945547073)
"""Coefficients (highest degree first) of the degree-8 interpolant of y / e^2 in x at the
Chebyshev nodes, from a 50-digit solution of (M-7)."""


@numba.njit(**INLINE_OPTIONS)
def truncated_radius_guess(strain):
    """The initial guess e^2 g(sqrt(e_f - e)) of :func:`truncated_radius_excess` (rel. error < 4.3e-7)."""
    x = _FOLD_MAP[0] * math.sqrt(_FOLD_STRAIN - strain) + _FOLD_MAP[1]
    g = 0.0
    for coefficient in _FOLD_GUESS:
        g = g * x + coefficient
    return strain * strain * g


@numba.njit(**INLINE_OPTIONS)
def truncated_radius_excess(strain):
    """y = R_bar - 1 of the truncated sphere at r_bar = 1 - strain (stage 1, M-7).

    The root of (M-7) rewritten in y and the strain e = 1 - r_bar,

        F(y) = y^3 + (3/4 + 9e/4) y^2 - (3/2 - 9e/2) y + 9e^2/4 - 3e^3/4 = 0,

    on the branch y ~ 3e^2/2 (M-11) that starts at e = 0 and folds (F = F' = 0) at
    e_f = 0.1890397 just beyond impingement e_1 = 0.1843946. Near a fold y is smooth in
    w = sqrt(e_f - e), so the initial guess y0 = e^2 g(w), with g the degree-8 Chebyshev
    interpolant of y / e^2 on e in [0, e_1], has a relative error below 4.3e-7; one Halley step
    y = y0 - 2 F F' / (2 F'^2 - F F'') then leaves K (4.3e-7)^3 < 1e-19 relative (K < 1.2 on
    [0, e_1]), so the result is exact to round-off, with full relative precision as e -> 0 (where
    the closed form M-8 loses it). ``tests/test_dem_contact_geometry.py`` checks both figures
    against a 50-digit reference. No loop and no data-dependent branch.
    """
    e = strain
    b2 = 0.75 + 2.25 * e
    b1 = 4.5 * e - 1.5
    b0 = e * e * (2.25 - 0.75 * e)
    y = truncated_radius_guess(e)
    f = ((y + b2) * y + b1) * y + b0
    slope = (3.0 * y + 2.0 * b2) * y + b1
    curvature = 6.0 * y + 2.0 * b2
    return y - 2.0 * f * slope / (2.0 * slope * slope - f * curvature)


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
