"""validation: the contact laws against the FEM octants, error against cost, stability, snapshots.

``python -m validation`` (or :func:`run_validation`) runs every stage and writes
``validation/REPORT.md``; the stages are importable on their own (:mod:`.hydrostatic_comparison`,
:mod:`.triaxial_comparison`, :mod:`.error_vs_cost`, :mod:`.stability_matrix`, :mod:`.snapshots`).
:class:`ProposedLaw` is the prototype state-dependent pressure law docs/model.md (P-1) of
:mod:`.pressure_model`. Beside the library, :mod:`validation.studies` holds the studies that made
and checked the FEM dataset and :mod:`validation.benchmarks` the speed measurements; both are
scripts (``python -m validation.studies.<name>``) that import the library, never the reverse.
"""

from .cases import HELD_OUT, HYDROSTATIC_CASES, TRAINING, Case
from .pipeline import run_validation
from .pressure_model import ProposedLaw, proposed_master_curve

__all__ = ["Case", "HELD_OUT", "HYDROSTATIC_CASES", "ProposedLaw", "TRAINING", "proposed_master_curve",
           "run_validation"]
