"""Classic independent-contact normal laws, as baselines with the interface of the Frenning law.

Each class validates its parameters, evaluates its closed form with numpy (the independent twin of
the scalar kernel in ``_baseline_kernels``) and carries the engine identity. Notation (docs/model.md §10):
1/E* = (1 - nu1^2)/E1 + (1 - nu2^2)/E2, so E* = E/(2(1 - nu^2)) for two particles of one material
and E/(1 - nu^2) against a rigid wall; R* = R1 R2/(R1 + R2) = R/2 for equal particles, R at a wall.
"""

import numpy as np

from densecontact import checks

from . import engine
from .laws import ContactLaw, _clipped


class HertzLaw(ContactLaw):
    """Hertz's elastic contact (Eq. B-1).

    .. math:: F = \\tfrac{4}{3} E^* \\sqrt{R^*}\\, \\delta^{3/2}, \\qquad k = 2 E^* \\sqrt{R^* \\delta}

    Johnson, *Contact Mechanics* (1985), Sec. 4.2.

    Parameters
    ----------
    E : float
        Young's modulus [Pa], > 0.
    nu : float
        Poisson's ratio, in (-1, 0.5).
    radius : float
        Particle radius R [m], > 0, used by the numpy methods.
    """

    law_id = engine.HERTZ

    def __init__(self, E, nu, radius):
        self.E = checks.positive("E", E)
        self.nu = checks.in_range("nu", nu, -1.0, 0.5)
        self.radius = checks.positive("radius", radius)
        super().__init__([self.E / (1.0 - self.nu**2)])

    def _pair(self, overlap):
        return _hertz(0.5 * self.params[0], 0.5 * self.radius, overlap)

    def _wall(self, overlap):
        return _hertz(self.params[0], self.radius, overlap)


def _hertz(e_star, r_star, overlap):
    return (4.0 / 3.0) * e_star * np.sqrt(r_star) * overlap**1.5, 2.0 * e_star * np.sqrt(r_star * overlap)


class ThorntonNingLaw(ContactLaw):
    """Thornton & Ning's truncated-Hertz elastic-perfectly-plastic law with unloading (Eq. B-2).

    .. math::
        F = \\tfrac43 E^*\\sqrt{R^*}\\delta^{3/2}\\ (\\delta \\le \\delta_y), \\qquad
        F = F_y + \\pi p_y R^*(\\delta - \\delta_y)\\ (\\delta > \\delta_y), \\qquad
        \\delta_y = (\\pi p_y / 2E^*)^2 R^*

    and, from (delta*, F*) with delta* > delta_y, elastic unloading
    F = (4/3) E* sqrt(R_p) (delta - delta_p)^(3/2) with
    R_p = (4E*/(3F*)) [(2F* + F_y)/(2 pi p_y)]^(3/2), delta_p = delta* - (3F*/(4E* sqrt(R_p)))^(2/3).
    Thornton & Ning, Powder Technol. 99 (1998) 154-162; Thornton, J. Appl. Mech. 64 (1997) 383-386.

    The plastic branch uses the Hertzian area a^2 = R* delta, so with p_y = 3 sigma_y it carries about
    a third of Storakers' fully plastic force (docs/model.md §10).

    Parameters
    ----------
    E, nu : float
        Young's modulus [Pa] (> 0) and Poisson's ratio in (-1, 0.5).
    yield_stress : float
        sigma_y [Pa], > 0.
    radius : float
        R [m], > 0.
    alpha : float
        Limiting contact pressure p_y = alpha sigma_y (> 0), default 3.
    """

    law_id = engine.THORNTON_NING
    has_history = True

    def __init__(self, E, nu, yield_stress, radius, alpha=3.0):
        self.E = checks.positive("E", E)
        self.nu = checks.in_range("nu", nu, -1.0, 0.5)
        self.yield_stress = checks.positive("yield_stress", yield_stress)
        self.radius = checks.positive("radius", radius)
        self.alpha = checks.positive("alpha", alpha)
        super().__init__([self.E / (1.0 - self.nu**2), self.alpha * self.yield_stress])

    def force(self, overlap, max_overlap=None):
        """Pair force [N]; ``max_overlap`` (the contact's history, default: ``overlap``) selects unloading."""
        return self._response(0.5 * self.params[0], 0.5 * self.radius, overlap, max_overlap)[0]

    def stiffness(self, overlap, max_overlap=None):
        """Pair tangent stiffness [N/m] on the loading or unloading branch."""
        return self._response(0.5 * self.params[0], 0.5 * self.radius, overlap, max_overlap)[1]

    def wall_force(self, wall_distance, max_overlap=None):
        """Wall force [N] at ``wall_distance`` [m]; ``max_overlap`` = largest wall overlap so far."""
        return self._response(self.params[0], self.radius, self._wall_overlap(wall_distance), max_overlap)[0]

    def wall_stiffness(self, wall_distance, max_overlap=None):
        """Wall tangent stiffness [N/m]."""
        return self._response(self.params[0], self.radius, self._wall_overlap(wall_distance), max_overlap)[1]

    def yield_overlap(self, e_star, r_star):
        """delta_y = (pi p_y / (2 E*))^2 R* [m]."""
        return (np.pi * self.params[1] / (2.0 * e_star)) ** 2 * r_star

    def _loading(self, e_star, r_star, overlap):
        p_y, overlap_y = self.params[1], self.yield_overlap(e_star, r_star)
        hertz_force, hertz_stiffness = _hertz(e_star, r_star, overlap)
        force_y = _hertz(e_star, r_star, overlap_y)[0]
        plastic = overlap > overlap_y
        force = np.where(plastic, force_y + np.pi * p_y * r_star * (overlap - overlap_y), hertz_force)
        return force, np.where(plastic, np.pi * p_y * r_star, hertz_stiffness), force_y

    def _response(self, e_star, r_star, overlap, max_overlap):
        overlap = _clipped("overlap", overlap)
        peak_overlap = (
            overlap if max_overlap is None else np.maximum(_clipped("max_overlap", max_overlap), overlap)
        )
        force, stiffness, force_y = self._loading(e_star, r_star, overlap)
        unloading = (overlap < peak_overlap) & (peak_overlap > self.yield_overlap(e_star, r_star))
        if not np.any(unloading):
            return force, stiffness
        force, stiffness = np.array(force, dtype=np.float64), np.array(stiffness, dtype=np.float64)
        peak_overlap = np.broadcast_to(peak_overlap, force.shape)[unloading]
        peak = self._loading(e_star, r_star, peak_overlap)[0]
        radius_p = (4.0 * e_star / (3.0 * peak)) * (
            (2.0 * peak + force_y) / (2.0 * np.pi * self.params[1])
        ) ** 1.5
        plastic_overlap = peak_overlap - (3.0 * peak / (4.0 * e_star * np.sqrt(radius_p))) ** (2.0 / 3.0)
        elastic = np.clip(np.broadcast_to(overlap, force.shape)[unloading] - plastic_overlap, 0.0, None)
        force[unloading], stiffness[unloading] = _hertz(e_star, radius_p, elastic)
        return force, stiffness


class StorakersLaw(ContactLaw):
    """Storakers' rigid-ideally plastic contact at small strain (Eq. B-3), loading only.

    .. math:: a^2 = 2 c^2 R^* \\delta, \\qquad
              F = \\alpha\\sigma_y \\pi a^2 = 2\\pi\\alpha c^2 \\sigma_y R^* \\delta

    with alpha = 3, c^2 = 1.43 (F = 26.96 sigma_y R* delta). Storakers, Biwa & Larsson, Int. J.
    Solids Struct. 34 (1997) 3061-3083; Storakers, Fleck & McMeeking, J. Mech. Phys. Solids 47 (1999)
    785-815.

    Parameters
    ----------
    yield_stress : float
        sigma_y [Pa], > 0.
    radius : float
        R [m], > 0.
    alpha, c_squared : float
        Mean pressure ratio (> 0, default 3) and pile-up factor c^2 (> 0, default 1.43).
    """

    law_id = engine.STORAKERS

    def __init__(self, yield_stress, radius, alpha=3.0, c_squared=1.43):
        self.yield_stress = checks.positive("yield_stress", yield_stress)
        self.radius = checks.positive("radius", radius)
        self.alpha = checks.positive("alpha", alpha)
        self.c_squared = checks.positive("c_squared", c_squared)
        super().__init__([2.0 * np.pi * self.alpha * self.c_squared * self.yield_stress])

    def _pair(self, overlap):
        return self.params[0] * 0.5 * self.radius * overlap, np.full_like(
            overlap, self.params[0] * 0.5 * self.radius
        )

    def _wall(self, overlap):
        return self.params[0] * self.radius * overlap, np.full_like(overlap, self.params[0] * self.radius)


class TruncatedGeometryLaw(ContactLaw):
    """Rigid-plastic contact on the geometric cap, without volume conservation (Eq. B-7).

    .. math:: F = \\alpha\\sigma_y \\pi a^2, \\qquad a^2 = R^2 - r^2

    with r the distance from the centre to the contact plane: a^2 = 2R delta - delta^2 at a wall,
    R delta - delta^2/4 between equal particles (radical plane, M-38/M-39, for unequal ones).

    Parameters
    ----------
    yield_stress, radius : float
        sigma_y [Pa] and the particle radius R [m], both > 0.
    alpha : float
        Contact pressure p = alpha sigma_y (> 0, default 3).
    """

    law_id = engine.TRUNCATED_GEOMETRY

    def __init__(self, yield_stress, radius, alpha=3.0):
        self.yield_stress = checks.positive("yield_stress", yield_stress)
        self.radius = checks.positive("radius", radius)
        self.alpha = checks.positive("alpha", alpha)
        super().__init__([self.alpha * self.yield_stress])

    def _pair(self, overlap):
        plane = np.clip(self.radius - 0.5 * overlap, 0.0, None)
        pressure = self.params[0]
        return pressure * np.pi * (self.radius**2 - plane**2), pressure * np.pi * plane

    def _wall(self, overlap):
        plane = np.clip(self.radius - overlap, 0.0, None)
        pressure = self.params[0]
        return pressure * np.pi * (self.radius**2 - plane**2), 2.0 * pressure * np.pi * plane
