"""The contact laws judged against the FEM: the Frenning models (the default one first), and the baselines.

A :class:`Candidate` builds, for one :class:`~validation.cases.Case`, an object with the
``wall_force(wall_distance)`` method of the ``dem_contact`` laws (the face force [N] of one
particle between six walls at ``wall_distance`` from its centre). Its ``free`` parameters are
calibrated on the training cases (:mod:`validation.calibration`); the others keep their
``defaults``. The default law (:data:`DEFAULT_LAW`, ``FrenningLaw(E, nu, yield_stress, radius)``) is
not refitted here: its parameters are the shipped calibration of :mod:`validation.default_law`,
fitted on the same training cases. Baselines get the same chance: their pressure ratio α is
calibrated too, and each is also listed with its textbook value.
"""

from dataclasses import dataclass, field

import numpy as np

from dem_contact import FrenningLaw, StorakersLaw, ThorntonNingLaw, TruncatedGeometryLaw
from dem_contact.frenning import calibrated_parameters

DEFAULT_LAW = "Frenning (P-1, default)"
"""Row label of ``FrenningLaw(E, nu, yield_stress, radius)``: the state-dependent pressure (P-1)."""


@dataclass(frozen=True)
class Candidate:
    """A law with named parameters, some of them free for calibration.

    Attributes
    ----------
    name : str
        Row label in the error tables.
    kind : {"frenning", "baseline"}
        Family (baselines are what the law must beat above D = 0.9).
    build : callable
        ``build(case, **parameters)`` → law object with ``wall_force``.
    defaults : dict
        Parameter values (the starting point of a calibration).
    free : tuple of str
        Parameters calibrated on the training cases.
    bounds : dict
        ``name -> (low, high)`` for every free parameter.
    """

    name: str
    kind: str
    build: object
    defaults: dict
    free: tuple = ()
    bounds: dict = field(default_factory=dict)

    def law(self, case, parameters=None):
        """The law object of ``case`` with ``parameters`` (defaults where not given)."""
        return self.build(case, **{**self.defaults, **(parameters or {})})

    def wall_force(self, case, rho, parameters=None):
        """Face force [N] at wall positions ``rho`` = w/R_p0 (array)."""
        rho = np.asarray(rho, dtype=np.float64)
        return np.asarray(self.law(case, parameters).wall_force(rho * case.radius), dtype=np.float64)


def _frenning(hardening, pressure="hardness"):
    def build(case, alpha, beta=0.0):
        return FrenningLaw(case.E, case.nu, case.yield_stress, case.radius, alpha=alpha,
                           beta=beta, hardening=hardening, pressure=pressure)
    return build


def _default(case, **parameters):
    return FrenningLaw(case.E, case.nu, case.yield_stress, case.radius, pressure="state", **parameters)


def _storakers(case, alpha):
    return StorakersLaw(case.yield_stress, case.radius, alpha=alpha)


def _thornton_ning(case, alpha):
    return ThorntonNingLaw(case.E, case.nu, case.yield_stress, case.radius, alpha=alpha)


def _truncated(case, alpha):
    return TruncatedGeometryLaw(case.yield_stress, case.radius, alpha=alpha)


ALPHA_BOUNDS = (0.5, 12.0)

CANDIDATES = (
    Candidate(DEFAULT_LAW, "frenning", _default, calibrated_parameters()),
    Candidate("Model A+G (α=3, β=1)", "frenning", _frenning(True), {"alpha": 3.0, "beta": 1.0}),
    Candidate("Model A", "frenning", _frenning(False), {"alpha": 3.0}, ("alpha",),
              {"alpha": ALPHA_BOUNDS}),
    Candidate("Model A+G", "frenning", _frenning(True), {"alpha": 3.0, "beta": 1.0},
              ("alpha", "beta"), {"alpha": ALPHA_BOUNDS, "beta": (0.0, 3.0)}),
    Candidate("Model A+G, cavity pressure", "frenning", _frenning(True, "cavity"),
              {"alpha": 3.0, "beta": 1.0}, ("alpha", "beta"),
              {"alpha": ALPHA_BOUNDS, "beta": (0.0, 3.0)}),
    Candidate("Storåkers (α=3)", "baseline", _storakers, {"alpha": 3.0}),
    Candidate("Storåkers", "baseline", _storakers, {"alpha": 3.0}, ("alpha",), {"alpha": ALPHA_BOUNDS}),
    Candidate("Thornton–Ning (p_y=3σy)", "baseline", _thornton_ning, {"alpha": 3.0}),
    Candidate("Thornton–Ning", "baseline", _thornton_ning, {"alpha": 3.0}, ("alpha",),
              {"alpha": (0.5, 30.0)}),
    Candidate("Truncated geometry (α=3)", "baseline", _truncated, {"alpha": 3.0}),
    Candidate("Truncated geometry", "baseline", _truncated, {"alpha": 3.0}, ("alpha",),
              {"alpha": ALPHA_BOUNDS}),
)
"""Every law of the comparison, in table order."""


def candidate(name):
    """The candidate called ``name``."""
    for entry in CANDIDATES:
        if entry.name == name:
            return entry
    raise ValueError(f"name must be one of {[c.name for c in CANDIDATES]}, got {name!r}")
