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
    "softened_hardness",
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


def _pressure_options(alpha, pressure, modulus_ratio, state):
    checks.choice("pressure", pressure, PRESSURE_MODELS)
    if pressure != "state":
        alpha = checks.positive("alpha", alpha)
    if pressure != "hardness":
        modulus_ratio = checks.positive("modulus_ratio", modulus_ratio)
    if pressure == "state":
        state = {name: checks.positive(name, state[name]) for name in ("hardness", "softening", "exponent")}
    return alpha, modulus_ratio, state


def _uncapped_cavity_pressure(x):
    """max{(2/3)[1 + ln(x/3)], min(4x/(3 pi), 1.1)}: Hertz to first yield, then Johnson's cavity model."""
    with np.errstate(divide="ignore"):
        cavity = (2.0 / 3.0) * (1.0 + np.log(x / 3.0))
    return np.maximum(cavity, np.minimum(4.0 * x / (3.0 * np.pi), FIRST_YIELD_PRESSURE))


def softened_hardness(contact_radius, hardness, softening, exponent):
    r"""Softened hardness p_s / sigma_y of a contact of scaled radius a_bar = a / R_eq, Eq. (P-1).

    .. math:: p_s = h\,[1 - \exp(-k\,\bar a^{-m})]

    Jackson & Green's (2005) form of the hardness of a sphere flattened by a rigid flat: h for a
    small contact, falling as the contact grows [FOUND secondary, docs/model.md].
    """
    a = np.asarray(contact_radius, dtype=np.float64)
    with np.errstate(divide="ignore"):
        return np.where(a > 0.0, hardness * -np.expm1(-softening * a ** (-exponent)), hardness)


def _pressure_of_area(area, alpha, pressure, modulus_ratio, state):
    if pressure == "hardness":
        return np.full_like(area, alpha)
    root = np.sqrt(area / np.pi)
    local = _uncapped_cavity_pressure(modulus_ratio * root)
    if pressure == "cavity":
        return np.minimum(alpha, local)
    return np.minimum(local, softened_hardness(root, state["hardness"], state["softening"], state["exponent"]))


def contact_pressure(r_bar, alpha=3.0, pressure="hardness", modulus_ratio=None, *, hardness=None,
                     softening=None, exponent=None):
    """Mean contact pressure of the pressure branch, p / sigma_y, before the confinement branch.

    ``"hardness"``: p = alpha sigma_y (M-23). ``"cavity"`` [PROPOSED]: an elastic-plastic transition
    in the contact number x = (E*/sigma_y) a_bar with a_bar = a / R_eq = sqrt(A_bar/pi),
    p/sigma_y = min(alpha, p_c(x)), p_c(x) = max((2/3)(1 + ln(x/3)), min(4x/(3 pi), 1.1)): Hertz's
    mean pressure up to first yield, Johnson's cavity model (*Contact Mechanics*, 1985, §6.3)
    [MEMORY], saturating at alpha. ``"state"`` (P-1): p/sigma_y = min(p_c(x), p_s(a_bar)) with the
    softened hardness :func:`softened_hardness` (``hardness`` h, ``softening`` k, ``exponent`` m).
    ``modulus_ratio`` = E*/sigma_y with E* = E/(1 - nu^2); required for ``"cavity"`` and ``"state"``.
    """
    state = {"hardness": hardness, "softening": softening, "exponent": exponent}
    alpha, modulus_ratio, state = _pressure_options(alpha, pressure, modulus_ratio, state)
    return _pressure_of_area(contact_area(r_bar), alpha, pressure, modulus_ratio, state)


def _hardening_branch(r_bar, beta, onset_density=None):
    """The confinement branch before its offset: 4 r_bar^2 times (M-27), inf at full density.

    beta (8/3) r_bar^2 ln(1/(1 - D)) (M-29) or, from an onset density D_0,
    beta (8/3) r_bar^2 ln[(1 - D_0)/(1 - D)] (P-1), with D = pi/(6 r_bar^3).
    """
    density = np.pi / (6.0 * r_bar**3)
    reference = 0.0 if onset_density is None else np.log1p(-onset_density)
    with np.errstate(divide="ignore"):
        return beta * (8.0 / 3.0) * r_bar**2 * (reference - np.log1p(-np.minimum(density, 1.0)))


def _onset(onset_density):
    if onset_density is None:
        return None
    return checks.in_range("onset_density", onset_density, np.pi / 6.0, 1.0, low_open=False)


def hardening_offset(alpha=3.0, beta=1.0, pressure="hardness", modulus_ratio=None, *, hardness=None,
                     softening=None, exponent=None, onset_density=None):
    """Shift g that keeps the confinement branch continuous where it starts [PROPOSED].

    With an ``onset_density`` D_0 (P-1) the branch starts at zero and g = 0. Without one it starts
    at impingement (M-29), which is continuous only if the branch starts below the pressure branch,
    beta (8/3) ln(1/c) <= pi p(r_bar_1) (alpha >= 2.847 beta for constant hardness: the paper's
    alpha = 3, beta = 1 qualify, g = 0). Otherwise it is lowered by the constant gap
    g = beta (8/3) r_1^2 ln(1/c) - p(r_1) pi r_1^2 (scaled force / sigma_y), so it still diverges
    like ln(1/(1 - D)) but joins the pressure branch continuously.
    """
    state = {"hardness": hardness, "softening": softening, "exponent": exponent}
    alpha, modulus_ratio, state = _pressure_options(alpha, pressure, modulus_ratio, state)
    beta = checks.non_negative("beta", beta)
    if _onset(onset_density) is not None:
        return 0.0
    area = np.array([np.pi * R_BAR_IMPINGEMENT**2])
    pressure_force = _pressure_of_area(area, alpha, pressure, modulus_ratio, state)[0] * area[0]
    hardening = beta * (8.0 / 3.0) * R_BAR_IMPINGEMENT**2 * np.log(1.0 / CORNER_COEFFICIENT)
    return max(0.0, hardening - pressure_force)


def scaled_force(r_bar, alpha=3.0, beta=1.0, hardening=True, pressure="hardness", modulus_ratio=None, *,
                 hardness=None, softening=None, exponent=None, onset_density=None):
    """Rigid-plastic master curve F_bar / sigma_y = F / (sigma_y R_eq^2) of one face.

    Model A (``hardening=False``, M-24): F_bar = p A_bar. With the confinement branch (M-29, P-1):
    F_bar = max(p A_bar, G), where G = beta (8/3) r_bar^2 ln[1/(1 - pi/(6 r_bar^3))] - g after
    impingement (Model A+G, ``onset_density=None``; g from :func:`hardening_offset`, 0 for the
    paper's constants), or G = beta (8/3) r_bar^2 ln[(1 - D_0)/(1 - D)] wherever D > D_0 (P-1).
    p from :func:`contact_pressure`. The confinement branch is infinite at r_bar = r_bar_d (the
    rigid particle cannot fill the cube); 0 for r_bar >= 1.

    Parameters
    ----------
    r_bar : array_like
        r / R_eq, >= R_BAR_FULL_DENSITY.
    alpha : float
        Hardness ratio p / sigma_y (> 0) of ``"hardness"`` and ``"cavity"``, default 3 (M-23).
    beta : float
        Confinement factor (>= 0), default 1 (M-29).
    hardening : bool
        With the confinement branch (True) or Model A (False).
    pressure, modulus_ratio, hardness, softening, exponent
        Pressure model, see :func:`contact_pressure`.
    onset_density : float, optional
        D_0 in [pi/6, 1): where the confinement branch starts (P-1); None: at impingement (M-29).
    """
    state = {"hardness": hardness, "softening": softening, "exponent": exponent}
    area = contact_area(r_bar)
    force = contact_pressure(r_bar, alpha, pressure, modulus_ratio, **state) * area
    if not hardening:
        return force
    r_bar = np.asarray(r_bar, dtype=np.float64)
    onset = _onset(onset_density)
    offset = hardening_offset(alpha, beta, pressure, modulus_ratio, **state, onset_density=onset)
    confined = _hardening_branch(np.maximum(r_bar, R_BAR_FULL_DENSITY), beta, onset) - offset
    starts = R_BAR_IMPINGEMENT if onset is None else np.cbrt(np.pi / (6.0 * onset))
    return np.where(r_bar < starts, np.maximum(force, confined), force)
