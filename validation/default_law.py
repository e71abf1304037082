"""The default ``FrenningLaw``: the state-dependent pressure (P-1) calibrated on the FEM dataset.

``FrenningLaw(E, nu, yield_stress, radius)`` with no other argument uses the pressure (P-1)
(docs/model.md) with the parameters this module fits and writes to
``dem_contact/data/frenning_defaults.json``:

    python -m validation.default_law            # refit and print; writes nothing
    python -m validation.default_law --write    # ... and rewrite the shipped file

The fit is that of :func:`validation.calibration.calibrate` (least squares of ln(F_law/F_FEM) over
ρ ∈ [0.78, 0.98]) on the four **training** cases of :mod:`validation.cases` only, so the errors on
the four held-out cases that ``python -m validation`` reports are a fair test of the default.

What the data determine, and what is fixed (printed by the CLI as the onset profile and the
parameter correlations):

- h, k (the softened hardness p_s = h[1 − exp(−k ā^(−m))]) and β (the confinement factor) are
  free. β comes out at 0.99, the hollow-sphere value 1 of (M-27), without being told.
- The onset density D₀ of the confinement branch is **fixed at π/6**, the cell's density at first
  contact: refitting h, k, β at fixed D₀ from 0.9 down to π/6, the training error falls
  monotonically all the way (:func:`onset_profile`); the fit's optimum is the physical end of
  the range, not a bound we chose. So the confinement stress counts from the porosity of the loose
  cell, Σ_G = β(2/3)σy ln[(1 − π/6)/(1 − D)], and has no onset parameter at all.
- The exponent m is **fixed at 0.7**, Jackson & Green's value: freeing it lowers the training
  error by 1 % of itself while h doubles and k runs to its bound (the three are nearly
  degenerate on these data: only the large-contact asymptote p_s ≈ h k ā^(−m) is seen, because
  the cavity pressure p_c is the smaller one for small contacts).
"""

import argparse
import sys
from pathlib import Path

import numpy as np

from dem_contact import FrenningLaw
from dem_contact.frenning import DEFAULTS_FILE, STATE_PARAMETERS
from densecontact import io

from .calibration import calibrate, relative_errors
from .candidates import Candidate
from .cases import ERROR_WINDOW, HELD_OUT, HYDROSTATIC_CASES, TRAINING
from .fem_data import DATA_DIR, dataset_curve

SHIPPED = Path(__file__).resolve().parents[1] / "dem_contact" / "data" / DEFAULTS_FILE
"""The file the law reads (inside the ``dem_contact`` package)."""

FIXED = {"exponent": 0.7, "onset_density": float(np.pi / 6.0)}
"""Parameters held fixed, with the reasons of the module docstring."""
START = {"hardness": 2.84, "softening": 0.82, "beta": 1.0}
"""Start of the fit: Jackson & Green's h and k, the hollow sphere's β = 1."""
BOUNDS = {"hardness": (1.0, 20.0), "softening": (0.05, 5.0), "beta": (0.0, 5.0)}
"""Bounds of the free parameters (none is active at the optimum; the CLI says if one is)."""


def _state_law(case, **parameters):
    return FrenningLaw(case.E, case.nu, case.yield_stress, case.radius, pressure="state", **parameters)


def state_candidate(fixed=FIXED):
    """The P-1 law as a calibration :class:`~validation.candidates.Candidate` with ``fixed`` held."""
    free = tuple(name for name in START if name not in fixed)
    return Candidate("Frenning (P-1)", "frenning", _state_law, {**START, **fixed}, free,
                     {name: BOUNDS[name] for name in free})


def training_curves(data_dir=DATA_DIR):
    """The dataset curves of the eight hydrostatic cases, by case name (missing ones refused)."""
    curves = {case.name: dataset_curve(case.name, data_dir) for case in HYDROSTATIC_CASES}
    missing = [name for name, curve in curves.items() if curve is None]
    if missing:
        raise ValueError(f"data_dir {data_dir} lacks the dataset curves {missing}")
    return curves


def calibrate_defaults(curves=None, data_dir=DATA_DIR):
    """Fit the default law's free parameters on the training cases: a :class:`Calibration`."""
    curves = training_curves(data_dir) if curves is None else curves
    return calibrate(state_candidate(), TRAINING, curves)


def held_out_errors(parameters, curves):
    """{case name: (median, max)} of |F_law/F_FEM − 1| on the held-out cases over ρ ∈ [0.78, 0.98]."""
    candidate = state_candidate()
    out = {}
    for case in HELD_OUT:
        _, errors, _ = relative_errors(candidate, case, curves[case.name], parameters, ERROR_WINDOW)
        out[case.name] = (float(np.median(np.abs(errors))), float(np.max(np.abs(errors))))
    return out


def onset_profile(curves, densities=(0.9, 0.8, 0.7, 0.6, np.pi / 6.0)):
    """Training RMS of ln(F_law/F_FEM) with h, k, β refitted at each fixed onset density D₀."""
    rows = []
    for density in densities:
        fit = calibrate(state_candidate({**FIXED, "onset_density": float(density)}), TRAINING, curves)
        rows.append({"onset_density": float(density), "rms_log_error": fit.rms_log_error,
                     **{name: fit.parameters[name] for name in START}})
    return rows


def record(calibration):
    """The JSON record of the shipped file for ``calibration``."""
    return {
        "law": "dem_contact.FrenningLaw(pressure='state'), docs/model.md (P-1)",
        "parameters": {name: calibration.parameters[name] for name in STATE_PARAMETERS},
        "free": list(START),
        "fixed": dict(FIXED),
        "training_cases": list(calibration.training),
        "window": list(ERROR_WINDOW),
        "rms_log_error": calibration.rms_log_error,
        "rows": calibration.rows,
        "written_by": "python -m validation.default_law --write",
        "dataset": "validation/data/fem",
    }


def write_defaults(calibration, path=SHIPPED):
    """Write the shipped parameters file atomically."""
    return io.atomic_write_json(path, record(calibration))


def _print_report(calibration, curves, profile):
    p = calibration.parameters
    print("Default FrenningLaw: the state-dependent pressure (P-1), calibrated on the training cases")
    print("  " + ", ".join(calibration.training))
    print("  " + ", ".join(f"{name} = {p[name]:.6g}" for name in STATE_PARAMETERS)
          + f"  (fixed: {', '.join(FIXED)})")
    at_bound = [name for name in START if name not in FIXED and min(abs(p[name] - b) for b in BOUNDS[name]) < 1e-6]
    print(f"  training RMS ln(F_law/F_FEM) = {calibration.rms_log_error:.5f} over {calibration.rows} rows; "
          f"parameters at a bound: {', '.join(at_bound) or 'none'}")
    print("Held-out errors |F_law/F_FEM - 1| over rho in [0.78, 0.98] (median / max):")
    for name, (median, largest) in held_out_errors(p, curves).items():
        print(f"  {name}: {100 * median:.2f} % / {100 * largest:.2f} %")
    if profile:
        print("Onset profile (h, k, beta refitted at fixed D0):")
        for row in profile:
            print(f"  D0 = {row['onset_density']:.4f}: RMS {row['rms_log_error']:.5f}, h = {row['hardness']:.4g}, "
                  f"k = {row['softening']:.4g}, beta = {row['beta']:.4g}")


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python -m validation.default_law", description=__doc__.split("\n")[0])
    parser.add_argument("--write", action="store_true", help=f"rewrite dem_contact/data/{DEFAULTS_FILE}")
    parser.add_argument("--no-profile", action="store_true", help="skip the onset-density profile (5 more fits)")
    arguments = parser.parse_args(argv)
    try:
        curves = training_curves()
        calibration = calibrate_defaults(curves)
        _print_report(calibration, curves, [] if arguments.no_profile else onset_profile(curves))
        if arguments.write:
            print(f"wrote {write_defaults(calibration).relative_to(SHIPPED.parents[2])}")
    except ValueError as error:
        print(f"python -m validation.default_law: {error}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
