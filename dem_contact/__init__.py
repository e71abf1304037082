"""Normal contact laws for elastoplastic spheres at high relative density, for DEM engines.

The heart is the R_eq-reduced mechanistic law of Frenning (2015), reconstructed in
``shared/design/model.md``; the classic independent-contact laws are baselines with the same
interface. Numba engines use :mod:`dem_contact.engine`.
"""

from .laws import ContactLaw, HertzLaw

__all__ = ["ContactLaw", "HertzLaw"]
