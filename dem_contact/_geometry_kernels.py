"""Scalar numba kernels of the hydrostatic cell geometry (docs/model.md §3-§5), in scaled variables.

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
_INTERVALS, _DEGREE = 16, 7
_W_IMPINGEMENT = math.sqrt(_FOLD_STRAIN - (1.0 - R_BAR_IMPINGEMENT))
_INVERSE_WIDTH = _INTERVALS / (math.sqrt(_FOLD_STRAIN) - _W_IMPINGEMENT)


def _stage_one_reference(w):
    """A_bar / e and w dA_bar/dr_bar at w = sqrt(e_f - e), in extended precision (np.longdouble).

    y = R_bar - 1 from Newton's method on (M-7) in the strain form of :func:`stage_one_area`,
    started on the branch y = 3 e^2 / 2 (M-11); then A_bar = pi (y + e)(2 + y - e) (M-10) and
    dA_bar/dr_bar = 2 pi (R_bar dR_bar/dr_bar - r_bar), dR_bar/dr_bar = (3/4)(R_bar^2 - r_bar^2) /
    (R_bar (R_bar - 3 r_bar / 2)).
    """
    w = np.asarray(w, dtype=np.longdouble)
    e = np.longdouble(_FOLD_STRAIN) - w * w
    b2, b1, b0 = 0.75 + 2.25 * e, 4.5 * e - 1.5, e * e * (2.25 - 0.75 * e)
    y = 1.5 * e * e
    for _ in range(60):
        y = y - (((y + b2) * y + b1) * y + b0) / ((3.0 * y + 2.0 * b2) * y + b1)
    pi = np.arccos(np.longdouble(-1.0))
    big, r_bar = 1.0 + y, 1.0 - e
    chord = (y + e) * (2.0 + y - e)
    radius_slope = 0.75 * chord / (big * (big - 1.5 * r_bar))
    return pi * (y / e + 1.0) * (2.0 + y - e), w * 2.0 * pi * (big * radius_slope - r_bar)


def _stage_one_coefficients():
    """Per interval of w, the monomial coefficients in t in [-1, 1] of the two interpolants.

    Chebyshev interpolation of degree 7 at the Chebyshev points of each of 16 equal intervals of
    w in [w_1, sqrt(e_f)], converted to monomials and interleaved highest degree first,
    (g_7, q_7, g_6, q_6, ..., g_0, q_0) per interval, for two Horner chains that run side by side.
    """
    nodes = np.cos(np.pi * (np.arange(_DEGREE + 1) + 0.5) / (_DEGREE + 1))
    width = 1.0 / _INVERSE_WIDTH
    out = np.empty((_INTERVALS, _DEGREE + 1, 2))
    for k in range(_INTERVALS):
        g, q = _stage_one_reference(_W_IMPINGEMENT + width * (k + 0.5 * (nodes + 1.0)))
        for column, values in enumerate((g, q)):
            series = np.polynomial.chebyshev.chebfit(nodes, values.astype(float), _DEGREE)
            out[k, :, column] = np.polynomial.chebyshev.cheb2poly(series)[::-1]
    return out.ravel()


_STAGE_ONE = _stage_one_coefficients()


@numba.njit(**INLINE_OPTIONS)
def stage_one_area(strain):
    """A_bar and dA_bar/dr_bar of stage 1 (M-10) at the strain e = 1 - r_bar in [0, e_1].

    The stage-1 branch of (M-7) is smooth in w = sqrt(e_f - e), which resolves its fold at
    e_f = 0.1890397 just beyond impingement e_1 = 0.1843946; so are g = A_bar / e and
    q = w dA_bar/dr_bar (dA_bar/dr_bar grows like 1/w towards the fold). Both are evaluated from
    piecewise polynomials in w (16 intervals, degree 7, interpolated at Chebyshev points from an
    extended-precision solution of (M-7), see :func:`_stage_one_reference`), so that
    A_bar = e g(w) keeps its full relative precision as e -> 0 and dA_bar/dr_bar = q(w) / w.
    Exact to round-off: ``tests/test_dem_contact_geometry.py`` holds both to a few ulp of a
    50-digit reference. One square root, one division, two interleaved Horner chains; no loop
    that depends on the data and no branch.
    """
    w = math.sqrt(_FOLD_STRAIN - strain)
    s = (w - _W_IMPINGEMENT) * _INVERSE_WIDTH
    k = min(max(int(s), 0), _INTERVALS - 1)  # proven in range: no negative-index wrap-around code
    t = 2.0 * (s - k) - 1.0
    base = 2 * (_DEGREE + 1) * k
    g = _STAGE_ONE[base]
    q = _STAGE_ONE[base + 1]
    for j in range(2, 2 * _DEGREE + 2, 2):
        g = g * t + _STAGE_ONE[base + j]
        q = q * t + _STAGE_ONE[base + j + 1]
    return strain * g, q / w


@numba.njit(**INLINE_OPTIONS)
def contact_area(r_bar, phi):
    """Scaled contact area of one face A_bar and its slope dA_bar/dr_bar, for r_d < r_bar < 1.

    Stage 1 (r_bar >= r_1): A_bar = pi (R_bar^2 - r_bar^2) (M-10), with
    dR_bar/dr_bar = (3/4)(R_bar^2 - r_bar^2) / (R_bar (R_bar - 3 r_bar/2)) from (M-7), by
    :func:`stage_one_area`.
    Stage 2: A_bar = 4 r_bar^2 - (4 - pi) L^2 with L = r_bar - s_bar = (r_bar^3 phi / c)^(1/3)
    (M-14, M-16), so dA_bar/dr_bar = 8 r_bar - 2 (4 - pi) r_bar^2 / (c L).
    """
    if r_bar >= R_BAR_IMPINGEMENT:
        return stage_one_area(1.0 - r_bar)
    corner = np.cbrt(r_bar * r_bar * r_bar * phi / CORNER_COEFFICIENT)
    area = 4.0 * r_bar * r_bar - _FOUR_MINUS_PI * corner * corner
    slope = 8.0 * r_bar - 2.0 * _FOUR_MINUS_PI * r_bar * r_bar / (CORNER_COEFFICIENT * corner)
    return area, slope
