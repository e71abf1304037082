"""The state-dependent contact pressure (P-1) in plain numpy: the independent twin of the default law.

``dem_contact.FrenningLaw(pressure="state")``, the default law, computes (P-1) in numba kernels
and solves (M-31) by safeguarded Newton in ln φ; this module computes the same law from its own
closed forms and solves by plain bisection, so the tests can check one against the other
(``tests/test_validation_pressure_model.py``). It was the prototype the FEM data led to.

model.md §6.1 (EVIDENCE) expects p/σy to be a function of the contact state, not a constant α.
The FEM octants show three regimes of the mean pressure on the volume-conserving contact area
(validation/REPORT.md, figure ``pressure``):

1. **elastic–plastic onset**: a small contact is partly elastic; Johnson's cavity model in the
   contact number x = (E*/σy) ā, ā = a/R_eq = √(Ā/π), gives the rise
   p_c(x) = max{(2/3)[1 + ln(x/3)], min(4x/(3π), 1.1)} (Johnson 1985, §6.3, [MEMORY]);
2. **geometric softening** of a sphere flattened by a rigid flat: the mean pressure falls as the
   contact grows, as in Jackson & Green's (J. Tribol. 127, 2005) fit of FE hardness,
   p_s(ā) = h [1 − exp(−k ā^(−m))] (h = 2.84, k = 0.82, m = 0.7 in their paper; [FOUND secondary,
   model.md §6.1]);
3. **confinement** as the pores close: the hollow-sphere pore-closure stress of (M-27), started at
   an onset density D₀ instead of at impingement,
   Σ_G = β (2/3) σy ln[(1 − D₀)/(1 − D)]  for D > D₀.

The scaled face force (the master curve, F̄ = F/R_eq², model.md §6) is then

    f(r̄) = F̄/σy = max{ min[p_c(x), p_s(ā)] Ā(r̄),  4 r̄² Σ_G/σy }                (P-1)

with Ā(r̄) the contact area of the hydrostatic cell ((M-10), (M-16)). Model A is the special case
p_c = p_s = α, β = 0; Model A+G with α and β is the case D₀ = D(r̄₁) with p constant. The elastic
correction is the same self-consistent R_eq of (M-31): :func:`solve_hydrostatic` solves it for
any master curve, bracketed in the porosity φ = 1 − D, and switches to the fully dense bulk
branch (M-33) where no porosity ≥ ``min_porosity`` balances the bulk pressure (continued
linearly below J = 1/2, as in ``dem_contact``).

Every function here is plain numpy; :class:`ProposedLaw` has the ``wall_force`` interface of the
``dem_contact`` laws, so the validation evaluates it exactly like them.
"""

import numpy as np

from dem_contact import bulk, hydrostatic

from densecontact import checks

R_BAR_FULL = hydrostatic.R_BAR_FULL_DENSITY
MAX_POROSITY = 1.0 - np.pi / 6.0
"""Porosity of the cell when the particle just touches the walls (r̄ = 1)."""

JACKSON_GREEN = {"hardness": 2.84, "softening": 0.82, "exponent": 0.7}
"""Jackson & Green's (2005) constants of p_s."""


def cavity_pressure(contact_number):
    """Elastic–plastic mean pressure p_c/σy of a contact of number x = (E*/σy) a/R (regime 1).

    .. math:: p_c = \\max\\{\\tfrac23[1 + \\ln(x/3)],\\ \\min(4x/(3\\pi), 1.1)\\}

    Hertz's mean pressure up to first yield (1.1σy), Johnson's cavity model beyond; not capped.
    """
    x = np.asarray(contact_number, dtype=np.float64)
    with np.errstate(divide="ignore"):
        cavity = (2.0 / 3.0) * (1.0 + np.log(np.maximum(x, 1e-300) / 3.0))
    return np.maximum(cavity, np.minimum(4.0 * x / (3.0 * np.pi), 1.1))


def softened_hardness(contact_radius, hardness, softening, exponent):
    """Mean pressure p_s/σy of a sphere flattened to contact radius ā = a/R_eq (regime 2).

    .. math:: p_s = h\\,[1 - \\exp(-k\\,\\bar a^{-m})]

    Jackson & Green (2005) form; tends to h for small ā and falls as the contact grows.
    """
    a = np.maximum(np.asarray(contact_radius, dtype=np.float64), 1e-300)
    return hardness * -np.expm1(-softening * a ** (-exponent))


def confinement_stress(porosity, beta, onset_density):
    """Pore-closure cell stress Σ_G/σy = β (2/3) ln[(1 − D₀)/φ] for φ = 1 − D < 1 − D₀, else 0 (regime 3)."""
    phi = np.asarray(porosity, dtype=np.float64)
    with np.errstate(divide="ignore"):
        return beta * (2.0 / 3.0) * np.maximum(np.log((1.0 - onset_density) / phi), 0.0)


def r_bar_from_porosity(porosity):
    """r̄ = r̄_d (1 − φ)^(−1/3) of the simple-cubic cell (M-20)."""
    return R_BAR_FULL / np.cbrt(1.0 - np.asarray(porosity, dtype=np.float64))


def proposed_master_curve(r_bar, porosity, modulus_ratio, hardness=2.84, softening=0.82,
                          exponent=0.7, beta=1.0, onset_density=0.9):
    """Scaled face force f = F̄/σy of the state-dependent pressure model, Eq. (P-1).

    Parameters
    ----------
    r_bar, porosity : ndarray
        r̄ = r/R_eq and φ = 1 − π/(6r̄³) of the same states (φ passed to keep digits near D = 1).
    modulus_ratio : float
        E*/σy, E* = E/(1 − ν²).
    hardness, softening, exponent : float
        h, k, m of p_s.
    beta, onset_density : float
        β and D₀ of Σ_G.

    Returns
    -------
    (f, p) : the scaled force and the mean contact pressure p/σy = f/Ā of (P-1).
    """
    r_bar = np.asarray(r_bar, dtype=np.float64)
    area = hydrostatic.contact_area(np.maximum(r_bar, R_BAR_FULL))
    contact = np.sqrt(area / np.pi)
    local = np.minimum(cavity_pressure(modulus_ratio * contact),
                       softened_hardness(contact, hardness, softening, exponent))
    confined = 4.0 * r_bar**2 * confinement_stress(porosity, beta, onset_density)
    force = np.maximum(local * area, confined)
    with np.errstate(invalid="ignore", divide="ignore"):
        pressure = np.where(area > 0.0, force / area, local)
    return force, pressure


def solve_hydrostatic(master_curve, rho, bulk_ratio, volumetric="quadratic", min_porosity=1e-12,
                      iterations=80):
    """Self-consistent hydrostatic state (M-31) at wall positions ρ = r/R_p0 for a master curve.

    Finds the porosity φ ∈ [min_porosity, 1 − π/6] with

        h(φ) = p(J)/σy − (3/(2π)) r̄ f(r̄, φ) = 0,   r̄ = r̄_d (1 − φ)^(−1/3),   J = (ρ/r̄)³,

    by bisection in ln φ (h increases with φ when r̄ f(r̄) decreases with r̄, as for every curve
    here; bisection needs only the sign change, which h(1 − π/6) = p(ρ³) > 0 provides). Where
    h(min_porosity) ≥ 0 the particle is fully dense (M-33): F = 4r² p(J), J = (ρ/r̄_d)³.

    Parameters
    ----------
    master_curve : callable
        ``master_curve(r_bar, porosity) -> f`` (F̄/σy), vectorised.
    rho : array_like
        Wall positions over R_p0.
    bulk_ratio : float
        κ/σy.
    volumetric : str
        Volumetric energy of :mod:`dem_contact.bulk`.

    Returns
    -------
    dict with ``scaled_force`` Φ = F/(σy R_p0²), ``radius_ratio`` R_eq/R_p0, ``r_bar`` and
    ``porosity`` (0 on the bulk branch), arrays shaped like ``rho``.
    """
    rho = np.atleast_1d(np.asarray(rho, dtype=np.float64))
    bulk_ratio = checks.positive("bulk_ratio", bulk_ratio)
    contact = rho < 1.0
    r = rho[contact]

    def residual(phi):
        r_bar = r_bar_from_porosity(phi)
        J = (r / r_bar) ** 3
        return bulk.cauchy_pressure(J, bulk_ratio, volumetric) - 1.5 / np.pi * r_bar * master_curve(r_bar, phi)

    low = np.full(r.shape, np.log(min_porosity))
    high = np.full(r.shape, np.log(MAX_POROSITY))
    dense = residual(np.exp(low)) >= 0.0
    for _ in range(iterations):
        mid = 0.5 * (low + high)
        positive = residual(np.exp(mid)) >= 0.0
        high = np.where(positive, mid, high)
        low = np.where(positive, low, mid)
    phi = np.exp(0.5 * (low + high))
    r_bar = r_bar_from_porosity(phi)
    scaled = (r / r_bar) ** 2 * master_curve(r_bar, phi)
    bulk_force = dense_force(r, bulk_ratio, volumetric)
    J_dense = (r / R_BAR_FULL) ** 3
    out = {"scaled_force": np.zeros_like(rho), "radius_ratio": np.ones_like(rho),
           "r_bar": rho.copy(), "porosity": np.full_like(rho, MAX_POROSITY)}
    out["scaled_force"][contact] = np.where(dense, bulk_force, scaled)
    out["radius_ratio"][contact] = np.where(dense, np.cbrt(J_dense), r / r_bar)
    out["r_bar"][contact] = np.where(dense, R_BAR_FULL, r_bar)
    out["porosity"][contact] = np.where(dense, 0.0, phi)
    return out


FLOOR_VOLUME_RATIO = 0.5
"""J below which the fully dense force continues linearly (as in dem_contact: the quadratic energy's
Kirchhoff pressure peaks at J = 1/2, and 4r²κ(1 − J) would stop growing with overlap)."""


def dense_force(rho, bulk_ratio, volumetric="quadratic"):
    """Scaled force Φ = F/(σy R_p0²) = 4ρ² p(J)/σy of the filled cell, J = (ρ/r̄_d)³ (M-33).

    Below J = 1/2 (:data:`FLOOR_VOLUME_RATIO`) it continues linearly in ρ with the slope there,
    so that the force stays finite and strictly growing with overlap.
    """
    floor = R_BAR_FULL * np.cbrt(FLOOR_VOLUME_RATIO)
    r = np.maximum(rho, floor)
    J = (r / R_BAR_FULL) ** 3
    force = 4.0 * r**2 * bulk.cauchy_pressure(J, bulk_ratio, volumetric)
    J_floor = np.array([FLOOR_VOLUME_RATIO])
    slope = (8.0 * floor * bulk.cauchy_pressure(J_floor, bulk_ratio, volumetric)
             + 4.0 * floor**2 * bulk.cauchy_pressure_slope(J_floor, bulk_ratio, volumetric)
             * 3.0 * floor**2 / R_BAR_FULL**3)[0]
    return np.where(rho < floor, force + slope * (rho - floor), force)


class ProposedLaw:
    """The hydrostatic law with the state-dependent pressure (P-1), with a ``wall_force`` method.

    Parameters
    ----------
    E, nu, yield_stress, radius : float
        Material and initial radius R_p0 (SI), as for :class:`dem_contact.FrenningLaw`.
    hardness, softening, exponent, beta, onset_density : float
        Parameters of (P-1) (see :func:`proposed_master_curve`).
    volumetric : str
        Volumetric energy (:mod:`dem_contact.bulk`).
    """

    def __init__(self, E, nu, yield_stress, radius, hardness=2.84, softening=0.82, exponent=0.7,
                 beta=1.0, onset_density=0.9, volumetric="quadratic"):
        self.E = checks.positive("E", E)
        self.nu = checks.in_range("nu", nu, -1.0, 0.5)
        self.yield_stress = checks.positive("yield_stress", yield_stress)
        self.radius = checks.positive("radius", radius)
        self.hardness = checks.positive("hardness", hardness)
        self.softening = checks.positive("softening", softening)
        self.exponent = checks.positive("exponent", exponent)
        self.beta = checks.non_negative("beta", beta)
        self.onset_density = checks.in_range("onset_density", onset_density, np.pi / 6.0, 1.0, low_open=False)
        self.volumetric = checks.choice("volumetric", volumetric, bulk.VOLUMETRIC_FUNCTIONS)
        self.modulus_ratio = E / (1.0 - nu**2) / yield_stress
        self.bulk_ratio = bulk.bulk_modulus(E, nu) / yield_stress

    def master_curve(self, r_bar, porosity):
        """f = F̄/σy of (P-1) at (r̄, φ)."""
        return proposed_master_curve(r_bar, porosity, self.modulus_ratio, self.hardness,
                                     self.softening, self.exponent, self.beta, self.onset_density)[0]

    def state(self, wall_distance):
        """The self-consistent hydrostatic state at ``wall_distance`` [m] (see :func:`solve_hydrostatic`)."""
        rho = checks.finite_array("wall_distance", wall_distance) / self.radius
        return solve_hydrostatic(self.master_curve, rho, self.bulk_ratio, self.volumetric)

    def wall_force(self, wall_distance):
        """Face force [N] of the hydrostatic cell at ``wall_distance`` [m] from the centre."""
        shape = np.shape(wall_distance)
        scaled = self.state(wall_distance)["scaled_force"]
        return (self.yield_stress * self.radius**2 * scaled).reshape(shape)

    def equivalent_radius(self, wall_distance):
        """R_eq [m] of the hydrostatic cell at ``wall_distance``."""
        shape = np.shape(wall_distance)
        return (self.radius * self.state(wall_distance)["radius_ratio"]).reshape(shape)
