"""Contact-law objects: validated parameters, vectorised numpy API, and the engine identity.

Every law is a small immutable object. Its numpy methods evaluate the law for arrays of overlaps;
``law_id``, ``params`` and ``table`` let a numba engine call the same law through
:mod:`dem_contact.engine` without losing numba's cache.
"""

import numpy as np

from densecontact import checks

from . import engine


class ContactLaw:
    """Base of all normal contact laws.

    Attributes
    ----------
    law_id : int
        Identity used by :mod:`dem_contact.engine` dispatchers.
    params : ndarray
        float64 parameter array, read-only, in the layout documented at the law id.
    table : ndarray
        float64 table for tabulated fast paths, read-only; empty for exact laws.
    has_history : bool
        Whether the law needs one per-contact state scalar (unloading laws).
    uses_equivalent_radius : bool
        Whether the law needs a per-particle equivalent radius R_eq.
    """

    law_id = -1
    has_history = False
    uses_equivalent_radius = False

    def __init__(self, params, table=None):
        self.params = _frozen(params)
        self.table = _frozen(np.zeros(0) if table is None else table)

    def __setattr__(self, name, value):
        if name in self.__dict__:
            raise AttributeError(f"{type(self).__name__} is immutable; build a new law instead")
        super().__setattr__(name, value)

    @property
    def name(self):
        """Short name of the law, as used on command lines (``"hertz"``, ``"frenning"`` ...)."""
        return engine.LAW_NAMES[self.law_id]


def _frozen(values):
    array = np.array(values, dtype=np.float64, order="C")
    array.setflags(write=False)
    return array


def _overlaps(name, values):
    array = np.asarray(values, dtype=np.float64)
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name} must contain only finite values")
    return array


class HertzLaw(ContactLaw):
    """Hertz's elastic contact between equal spheres of one material (Eq. B-1).

    .. math:: F = \\tfrac{4}{3} E^* \\sqrt{R^*}\\, \\delta^{3/2}

    with E* = E/(2(1 - nu^2)) and R* = R/2 for two particles of radius R, E* = E/(1 - nu^2) and
    R* = R against a rigid wall (Johnson, *Contact Mechanics*, 1985, Sec. 4.2).

    Parameters
    ----------
    E : float
        Young's modulus [Pa], > 0.
    nu : float
        Poisson's ratio, in (-1, 0.5).
    radius : float
        Particle radius R [m], > 0, used by :meth:`force` and :meth:`wall_force`.
    """

    law_id = engine.HERTZ

    def __init__(self, E, nu, radius):
        self.E = checks.positive("E", E)
        self.nu = checks.in_range("nu", nu, -1.0, 0.5)
        self.radius = checks.positive("radius", radius)
        super().__init__([self.E / (1.0 - self.nu**2)])

    def force(self, overlap):
        """Pair force [N] for overlaps ``overlap`` = 2R - d [m] of two equal spheres."""
        delta = np.clip(_overlaps("overlap", overlap), 0.0, None)
        e_star, r_star = 0.5 * self.params[0], 0.5 * self.radius
        return (4.0 / 3.0) * e_star * np.sqrt(r_star) * delta**1.5

    def stiffness(self, overlap):
        """Pair tangent stiffness dF/d(delta) [N/m] at ``overlap`` [m]."""
        delta = np.clip(_overlaps("overlap", overlap), 0.0, None)
        e_star, r_star = 0.5 * self.params[0], 0.5 * self.radius
        return 2.0 * e_star * np.sqrt(r_star * delta)

    def wall_force(self, wall_distance):
        """Force [N] of a rigid wall at ``wall_distance`` [m] from the particle centre."""
        delta = np.clip(self.radius - _overlaps("wall_distance", wall_distance), 0.0, None)
        return (4.0 / 3.0) * self.params[0] * np.sqrt(self.radius) * delta**1.5
