"""Shared infrastructure of the ``densecontact`` distribution.

The distribution ships four packages that know as little about each other as possible:

- :mod:`fem_reference` -- explicit FEM of one elastoplastic particle octant (reference data);
- :mod:`dem_contact` -- the R_eq-reduced mechanistic contact law and classic baselines;
- :mod:`dem_mini` -- a numba DEM engine for periodic compaction;
- :mod:`validation` -- the main job: the law against the FEM, costs, stability, report.

This small package holds what all of them share and nothing else: the one set of numba options
(:data:`densecontact.numba_options.NUMBA_OPTIONS`), parameter checks that raise a ``ValueError``
naming the parameter and its valid range (:mod:`densecontact.checks`), atomic files, histories and
run directories (:mod:`densecontact.io`), the errors a run stops with (:class:`DivergenceError`,
:class:`RunLimitError`, :class:`RunInterrupted`), Ctrl-C as a checkpoint request
(:mod:`densecontact.interrupt`), the command lines' one error path (:mod:`densecontact.cli`) and an
optional progress bar (:mod:`densecontact.progress`).
"""

from importlib.metadata import PackageNotFoundError, version

from .errors import DivergenceError, RunInterrupted, RunLimitError

try:
    __version__ = version("densecontact")
except PackageNotFoundError:  # running from a source tree that was not installed
    __version__ = "0+unknown"

__all__ = ["DivergenceError", "RunInterrupted", "RunLimitError", "__version__"]
