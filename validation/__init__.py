"""validation: the contact laws against the FEM octants, error against cost, stability, snapshots.

``python -m validation`` (or :func:`run_validation`) runs every stage and writes
``validation/REPORT.md``; the stages are importable on their own (:mod:`.hydrostatic_comparison`,
:mod:`.triaxial_comparison`, :mod:`.error_vs_cost`, :mod:`.stability_matrix`, :mod:`.snapshots`).
:mod:`.default_law` calibrates the default ``FrenningLaw`` (the state-dependent pressure P-1) on the
committed FEM dataset; :mod:`.pressure_model` is its independent numpy twin, used by the tests.
Beside the library, :mod:`validation.studies` holds the studies that made
and checked the FEM dataset and :mod:`validation.benchmarks` the speed measurements; both are
scripts (``python -m validation.studies.<name>``) that import the library, never the reverse.
"""

from .cases import HELD_OUT, HYDROSTATIC_CASES, TRAINING, Case
from .pipeline import run_validation

__all__ = ["Case", "HELD_OUT", "HYDROSTATIC_CASES", "TRAINING", "run_validation"]
