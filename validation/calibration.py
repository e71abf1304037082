"""Force errors of a law against FEM curves, and calibration of its free parameters.

The error of a law at an FEM row is e = F_law(ρ)/F_FEM(ρ) − 1 at the same wall position
ρ = w/R_p0; a case's figures are the median and the maximum of |e| over ρ ∈ [0.78, 0.98], and the
same over the rows with current relative density D > 0.9 (the dense regime). Calibration
minimises the sum of squared log ratios ln(F_law/F_FEM) over the training cases' rows in the same
window (scipy's bounded trust-region least squares, started from the defaults), so that every
part of the curve counts by its relative, not absolute, error.
"""

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from .cases import DENSE, ERROR_WINDOW


@dataclass(frozen=True)
class CaseErrors:
    """Force errors of one law on one case (fractions, not percent)."""

    median: float
    max: float
    median_dense: float
    max_dense: float
    rows: int

    @classmethod
    def from_errors(cls, errors, density):
        e = np.abs(errors)
        dense = e[density > DENSE]
        pick = (lambda f, x: float(f(x)) if x.size else float("nan"))
        return cls(pick(np.median, e), pick(np.max, e), pick(np.median, dense), pick(np.max, dense), e.size)


def law_force(candidate, case, curve, rho, parameters=None):
    """Face force [N] of the law for the FEM's discrete particle, s² F_law(ρ/s) (see :mod:`validation.fem_data`)."""
    s = curve.radius_scale
    return s * s * candidate.wall_force(case, np.asarray(rho) / s, parameters)


def relative_errors(candidate, case, curve, parameters=None, window=ERROR_WINDOW):
    """(ρ, e, D) over the curve's rows in ``window``: e = F_law/F_FEM − 1."""
    inside = curve.window(*window) & (curve.force > 0.0)
    rho = curve.rho[inside]
    predicted = law_force(candidate, case, curve, rho, parameters)
    return rho, predicted / curve.force[inside] - 1.0, curve.density[inside]


@dataclass(frozen=True)
class Calibration:
    """Result of :func:`calibrate`: the parameters, and the fit's quality on the training rows."""

    parameters: dict
    rms_log_error: float
    rows: int
    evaluations: int
    training: tuple


def calibrate(candidate, cases, curves, window=ERROR_WINDOW, stride=2):
    """Fit ``candidate.free`` on ``cases`` (their curves in the dict ``curves``, keyed by name).

    Parameters
    ----------
    candidate : Candidate
        The law; a candidate without free parameters returns its defaults.
    cases : sequence of Case
        Training cases; those without a curve are skipped (the result lists the ones used).
    curves : dict
        ``case.name -> FemCurve``.
    window : (float, float)
        ρ range of the rows fitted.
    stride : int
        Use every ``stride``-th row (the dataset has Δρ = 0.001, far denser than the curves' detail).
    """
    used = tuple(c for c in cases if curves.get(c.name) is not None)
    if not candidate.free or not used:
        return Calibration(dict(candidate.defaults), float("nan"), 0, 0, tuple(c.name for c in used))
    rows = []
    for case in used:
        curve = curves[case.name]
        inside = np.flatnonzero(curve.window(*window) & (curve.force > 0.0))[::stride]
        rows.append((case, curve, curve.rho[inside], np.log(curve.force[inside])))
    names = candidate.free
    low = np.array([candidate.bounds[n][0] for n in names])
    high = np.array([candidate.bounds[n][1] for n in names])
    start = np.clip(np.array([candidate.defaults[n] for n in names], dtype=np.float64), low, high)

    def residuals(x):
        parameters = dict(zip(names, x))
        parts = []
        for case, curve, rho, log_force in rows:
            predicted = law_force(candidate, case, curve, rho, parameters)
            parts.append(np.log(np.maximum(predicted, 1e-300)) - log_force)
        return np.concatenate(parts)

    fit = least_squares(residuals, start, bounds=(low, high), x_scale=np.maximum(np.abs(start), 0.1),
                        diff_step=1e-4, xtol=1e-10, ftol=1e-12)
    parameters = {**candidate.defaults, **{n: float(v) for n, v in zip(names, fit.x)}}
    rms = float(np.sqrt(np.mean(fit.fun**2)))
    return Calibration(parameters, rms, int(fit.fun.size), int(fit.nfev), tuple(c.name for c in used))
