"""Contact-law objects: validated parameters, vectorised numpy API, and the engine identity.

Every law is a small immutable object. Its numpy methods evaluate the law for arrays of overlaps;
``law_id``, ``params`` and ``table`` let a numba engine call the same law through
:mod:`dem_contact.engine` without losing numba's cache.

All laws share one numpy interface, for two equal particles of radius ``law.radius`` or one such
particle against a rigid wall: ``force(overlap)`` and ``stiffness(overlap)`` of the pair
(overlap = 2R - d), ``wall_force(wall_distance)`` and ``wall_stiffness(wall_distance)``, and
``equivalent_radius(wall_distance)`` (R itself for laws without an equivalent radius).
"""

import numpy as np

from . import engine
from ._arrays import finite as _finite


class ContactLaw:
    """Base of all normal contact laws.

    Subclasses set ``radius`` and implement ``_pair(overlap)`` and ``_wall(overlap)``, which
    return (force, stiffness) arrays for non-negative overlaps.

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

    def force(self, overlap):
        """Pair force [N] of two equal particles at ``overlap`` = 2R - d [m] (0 for overlap <= 0)."""
        return self._pair(_clipped("overlap", overlap))[0]

    def stiffness(self, overlap):
        """Pair tangent stiffness dF/d(overlap) [N/m] at ``overlap`` [m] (0 without contact)."""
        delta = _clipped("overlap", overlap)
        return np.where(delta > 0.0, self._pair(delta)[1], 0.0)

    def wall_force(self, wall_distance):
        """Force [N] of a rigid frictionless wall at ``wall_distance`` [m] from the particle centre."""
        return self._wall(self._wall_overlap(wall_distance))[0]

    def wall_stiffness(self, wall_distance):
        """Wall tangent stiffness dF/d(overlap) = -dF/d(wall_distance) [N/m] (0 without contact)."""
        delta = self._wall_overlap(wall_distance)
        return np.where(delta > 0.0, self._wall(delta)[1], 0.0)

    def _wall_overlap(self, wall_distance):
        return np.clip(self.radius - _finite("wall_distance", wall_distance), 0.0, None)

    def equivalent_radius(self, wall_distance):
        """Equivalent radius R_eq [m] against a wall; laws without one return the radius."""
        return np.full_like(_finite("wall_distance", wall_distance), self.radius)


def _frozen(values):
    array = np.array(values, dtype=np.float64, order="C")
    array.setflags(write=False)
    return array


def _clipped(name, overlap):
    """Overlaps as a float array, negative ones (no contact) set to zero."""
    return np.clip(_finite(name, overlap), 0.0, None)


class ScaledForceLaw(ContactLaw):
    """Base of laws whose side force is F = sigma_y R^2 Phi(rho) with rho = r / R (Frenning laws).

    Subclasses set ``radius`` and ``yield_stress`` and implement ``_scaled(rho)`` returning the
    arrays Phi and dPhi/drho. A wall at overlap delta has rho = 1 - delta/R; two equal particles
    at overlap delta have rho = 1 - delta/(2R) on each side (docs/model.md (M-37)), hence half the stiffness.
    """

    def _pair(self, overlap):
        scaled, slope = self._scaled(1.0 - overlap / (2.0 * self.radius))
        return self.yield_stress * self.radius**2 * scaled, -0.5 * self.yield_stress * self.radius * slope

    def _wall(self, overlap):
        scaled, slope = self._scaled(1.0 - overlap / self.radius)
        return self.yield_stress * self.radius**2 * scaled, -self.yield_stress * self.radius * slope
