"""Normal contact laws for elastoplastic spheres at high relative density, for DEM engines.

The heart is the R_eq-reduced mechanistic law of Frenning (2015), reconstructed in
``docs/model.md``: :class:`FrenningLaw`, its hydrostatic geometry and master curve in
:mod:`dem_contact.hydrostatic`, the volumetric energies in :mod:`dem_contact.bulk`, and a tabulated
fast path (:func:`tabulate`; :func:`tabulate_master_curve` for the per-particle variant). The classic independent-contact laws (:class:`HertzLaw`,
:class:`ThorntonNingLaw`, :class:`StorakersLaw`, :class:`TruncatedGeometryLaw`) are baselines with
the same interface. Numba engines use :mod:`dem_contact.engine`.
"""

from . import bulk, engine, hydrostatic
from .baselines import HertzLaw, StorakersLaw, ThorntonNingLaw, TruncatedGeometryLaw
from .cell import simple_cubic_updates
from .frenning import FrenningLaw, HydrostaticState, equivalent_radius_from_virial
from .laws import ContactLaw
from .particle_state import ParticleStateLaw
from .tabulated import TabulatedLaw, TabulatedParticleLaw, tabulate, tabulate_master_curve

__all__ = [
    "ContactLaw",
    "FrenningLaw",
    "HertzLaw",
    "HydrostaticState",
    "ParticleStateLaw",
    "StorakersLaw",
    "TabulatedLaw",
    "TabulatedParticleLaw",
    "ThorntonNingLaw",
    "TruncatedGeometryLaw",
    "bulk",
    "engine",
    "equivalent_radius_from_virial",
    "hydrostatic",
    "simple_cubic_updates",
    "tabulate",
    "tabulate_master_curve",
]
