"""Geometry and rigid-plastic master curve of the hydrostatic model (model.md §3-§6), numpy API.

One incompressible particle of volume 4 pi R_eq^3 / 3 between six rigid walls at distance r from
its centre. Everything here is scaled by the equivalent radius: r_bar = r / R_eq, areas by R_eq^2,
forces per face by R_eq^2 (F_bar, units of stress), so F_bar / sigma_y is a pure number.

Stage 1 (R_BAR_IMPINGEMENT <= r_bar <= 1): a sphere of radius R_bar truncated by six planes. At
impingement r_bar_1 adjacent contact circles touch. Stage 2 (R_BAR_FULL_DENSITY <= r_bar < r_bar_1):
the cube [-r, r]^3 minus eight corner pieces bounded by spheres of radius sqrt(2) L, L = r - s.
Full density is reached at r_bar_d = (pi/6)^(1/3). States with r_bar < r_bar_d do not exist for the
rigid-plastic particle; these functions raise ``ValueError`` for them (the elastic law,
:class:`dem_contact.FrenningLaw`, continues through full density on its bulk branch).

These closed forms are also the independent twins of the private numba kernels.
"""

import numpy as np

from densecontact import checks

from ._arrays import finite
from ._frenning_layout import PRESSURE_MODELS
from ._geometry_kernels import CORNER_COEFFICIENT, R_BAR_FULL_DENSITY, R_BAR_IMPINGEMENT
from ._master_curve_kernels import FIRST_YIELD_PRESSURE

__all__ = [
    "R_BAR_IMPINGEMENT",
    "R_BAR_FULL_DENSITY",
    "CORNER_COEFFICIENT",
    "FREE_SURFACE_COEFFICIENT",
    "truncated_radius",
    "corner_half_segment",
    "contact_area",
    "relative_density",
    "free_surface_fraction",
    "contact_pressure",
    "hardening_offset",
    "scaled_force",
]

FREE_SURFACE_COEFFICIENT = np.pi * (1.5 * np.sqrt(2.0) - 2.0)
"""K = pi (3 sqrt(2)/2 - 2) = 0.381139 of the free surface 8 K L^2 after impingement (M-19)."""


def _r_bar(r_bar):
    r_bar = finite("r_bar", r_bar)
    if np.any(r_bar < R_BAR_FULL_DENSITY):
        raise ValueError(
            f"r_bar must be in [{R_BAR_FULL_DENSITY:.6f}, inf) (full density of the rigid-plastic "
            f"particle), got min {r_bar.min():g}"
        )
    return r_bar


def _cubic_root(r_bar):
    """Middle root of (M-7) by the trigonometric formula (M-8) (corrected reading, model.md §3)."""
    a = 0.75 * r_bar
    b = 0.375 * r_bar**3 + 0.25
    return a * (2.0 * np.cos((np.arccos(np.clip(b / a**3 - 1.0, -1.0, 1.0)) + np.pi) / 3.0) + 1.0)


def truncated_radius(r_bar):
    """Scaled radius R_bar = R / R_eq of the truncated sphere (stage 1), Eq. (S-8)/(M-8).

    .. math:: \\bar R = A\\{2\\cos[(\\arccos(B/A^3 - 1) + \\pi)/3] + 1\\},\\quad
              A = 3\\bar r/4,\\quad B = 3\\bar r^3/8 + 1/4

    the root of :math:`\\bar R^3 - (9\\bar r/4)\\bar R^2 + 3\\bar r^3/4 + 1/2 = 0` (S-7) with
    R_bar(1) = 1. Defined for r_bar >= R_BAR_IMPINGEMENT; 1 for r_bar >= 1 (no contact).
    """
    r_bar = _r_bar(r_bar)
    if np.any(r_bar < R_BAR_IMPINGEMENT):
        raise ValueError(f"r_bar must be in [{R_BAR_IMPINGEMENT:.6f}, inf) for the truncated sphere")
    return np.where(r_bar >= 1.0, 1.0, _cubic_root(np.minimum(r_bar, 1.0)))


def _corner_length(r_bar):
    """L_bar = r_bar - s_bar = [(r_bar^3 - pi/6)/c]^(1/3) (M-14), for r_d <= r_bar <= r_1."""
    return np.cbrt(np.maximum(r_bar**3 - np.pi / 6.0, 0.0) / CORNER_COEFFICIENT)


def corner_half_segment(r_bar):
    """Scaled half length s_bar of the straight contact-boundary segment (M-14); 0 before impingement.

    .. math:: \\bar s = \\bar r - [(\\bar r^3 - \\pi/6)/c]^{1/3}
    """
    r_bar = _r_bar(r_bar)
    return np.where(r_bar >= R_BAR_IMPINGEMENT, 0.0, r_bar - _corner_length(r_bar))


def contact_area(r_bar):
    """Scaled contact area of one face A_bar = A / R_eq^2: (M-10) in stage 1, (M-16) in stage 2.

    .. math:: \\bar A = \\pi(\\bar R^2 - \\bar r^2)\\ (\\bar r \\ge \\bar r_1), \\qquad
              \\bar A = 4\\bar r^2 - (4 - \\pi)(\\bar r - \\bar s)^2\\ (\\bar r_d \\le \\bar r < \\bar r_1)

    and 0 for r_bar >= 1.
    """
    r_bar = _r_bar(r_bar)
    stage1 = np.maximum(r_bar, R_BAR_IMPINGEMENT)
    first = np.pi * (_cubic_root(np.minimum(stage1, 1.0)) ** 2 - np.minimum(stage1, 1.0) ** 2)
    second = 4.0 * r_bar**2 - (4.0 - np.pi) * _corner_length(np.minimum(r_bar, R_BAR_IMPINGEMENT)) ** 2
    return np.where(r_bar >= 1.0, 0.0, np.where(r_bar >= R_BAR_IMPINGEMENT, first, second))


def relative_density(r_bar):
    """Relative density of the simple-cubic cell with the current particle volume (M-20).

    .. math:: D = V_p / (2r)^3 = \\pi / (6 \\bar r^3)
    """
    return np.pi / (6.0 * _r_bar(r_bar) ** 3)


def free_surface_fraction(r_bar):
    """Fraction psi = A_free / (A_free + 6 A) of the particle surface that is free (M-18, M-19, M-21).

    Stage 1: A_free = 4 pi R^2 - 12 pi R (R - r); stage 2: A_free = 8 K L^2. 1 for r_bar >= 1.
    """
    r_bar = _r_bar(r_bar)
    stage1 = np.clip(r_bar, R_BAR_IMPINGEMENT, 1.0)
    big = _cubic_root(stage1)
    free = np.where(
        r_bar >= R_BAR_IMPINGEMENT,
        4.0 * np.pi * big**2 - 12.0 * np.pi * big * (big - stage1),
        8.0 * FREE_SURFACE_COEFFICIENT * _corner_length(np.minimum(r_bar, R_BAR_IMPINGEMENT)) ** 2,
    )
    return free / (free + 6.0 * contact_area(r_bar))


def _pressure_options(alpha, pressure, modulus_ratio):
    alpha = checks.positive("alpha", alpha)
    checks.choice("pressure", pressure, PRESSURE_MODELS)
    if pressure == "cavity":
        modulus_ratio = checks.positive("modulus_ratio", modulus_ratio)
    return alpha, modulus_ratio


def _pressure_of_area(area, alpha, pressure, modulus_ratio):
    if pressure == "hardness":
        return np.full_like(area, alpha)
    x = modulus_ratio * np.sqrt(area / np.pi)
    with np.errstate(divide="ignore"):
        cavity = (2.0 / 3.0) * (1.0 + np.log(x / 3.0))
    hertz = 4.0 * x / (3.0 * np.pi)
    return np.minimum(alpha, np.maximum(cavity, np.minimum(hertz, FIRST_YIELD_PRESSURE)))


def contact_pressure(r_bar, alpha=3.0, pressure="hardness", modulus_ratio=None):
    """Mean contact pressure of the pressure branch, p / sigma_y, before geometrical hardening.

    ``"hardness"``: p = alpha sigma_y (M-23). ``"cavity"`` [PROPOSED, model.md §6.1 EVIDENCE]: an
    elastic-plastic transition in the contact number x = (E*/sigma_y) a/R_eq with a = sqrt(A/pi),
    p/sigma_y = min(alpha, max((2/3)(1 + ln(x/3)), min(4x/(3 pi), 1.1))): Hertz's mean pressure up
    to first yield, Johnson's cavity model (*Contact Mechanics*, 1985, §6.3) [MEMORY], saturating at
    alpha. ``modulus_ratio`` = E*/sigma_y with E* = E/(1 - nu^2); required for ``"cavity"``.
    """
    alpha, modulus_ratio = _pressure_options(alpha, pressure, modulus_ratio)
    return _pressure_of_area(contact_area(r_bar), alpha, pressure, modulus_ratio)


def _hardening_branch(r_bar, beta):
    """beta (8/3) r_bar^2 ln(1/(1 - D)), i.e. 4 r_bar^2 times (M-27); inf at full density."""
    density = np.pi / (6.0 * r_bar**3)
    with np.errstate(divide="ignore"):
        return beta * (8.0 / 3.0) * r_bar**2 * -np.log1p(-np.minimum(density, 1.0))


def hardening_offset(alpha=3.0, beta=1.0, pressure="hardness", modulus_ratio=None):
    """Shift g that keeps Model A+G continuous at impingement [PROPOSED].

    (M-29) is continuous at r_bar_1 only if the hardening branch starts below the pressure branch,
    beta (8/3) ln(1/c) <= pi p(r_bar_1) (alpha >= 2.847 beta for constant hardness: the defaults
    qualify, g = 0). Otherwise the hardening branch is lowered by the constant gap
    g = beta (8/3) r_1^2 ln(1/c) - p(r_1) pi r_1^2 (scaled force / sigma_y), so it still diverges
    like ln(1/(1 - D)) but joins the pressure branch continuously.
    """
    alpha, modulus_ratio = _pressure_options(alpha, pressure, modulus_ratio)
    beta = checks.non_negative("beta", beta)
    area = np.array([np.pi * R_BAR_IMPINGEMENT**2])
    pressure_force = _pressure_of_area(area, alpha, pressure, modulus_ratio)[0] * area[0]
    hardening = beta * (8.0 / 3.0) * R_BAR_IMPINGEMENT**2 * np.log(1.0 / CORNER_COEFFICIENT)
    return max(0.0, hardening - pressure_force)


def scaled_force(r_bar, alpha=3.0, beta=1.0, hardening=True, pressure="hardness", modulus_ratio=None):
    """Rigid-plastic master curve F_bar / sigma_y = F / (sigma_y R_eq^2) of one face.

    Model A (``hardening=False``, M-24): F_bar = p A_bar. Model A+G (M-29): after impingement
    F_bar = max(p A_bar, beta (8/3) r_bar^2 ln[1/(1 - pi/(6 r_bar^3))] - g), with g from
    :func:`hardening_offset` (0 for the defaults). p from :func:`contact_pressure`. Model A+G is
    infinite at r_bar = r_bar_d (the rigid particle cannot fill the cube); 0 for r_bar >= 1.

    Parameters
    ----------
    r_bar : array_like
        r / R_eq, >= R_BAR_FULL_DENSITY.
    alpha : float
        Hardness ratio p / sigma_y (> 0), default 3 (M-23).
    beta : float
        Geometrical-hardening factor (>= 0), default 1 (M-29).
    hardening : bool
        Model A+G (True) or Model A (False).
    pressure, modulus_ratio
        Pressure model, see :func:`contact_pressure`.
    """
    area = contact_area(r_bar)
    force = contact_pressure(r_bar, alpha, pressure, modulus_ratio) * area
    if not hardening:
        return force
    r_bar = np.asarray(r_bar, dtype=np.float64)
    offset = hardening_offset(alpha, beta, pressure, modulus_ratio)
    confined = _hardening_branch(np.maximum(r_bar, R_BAR_FULL_DENSITY), beta) - offset
    return np.where(r_bar < R_BAR_IMPINGEMENT, np.maximum(force, confined), force)
