"""The particle-state law against the FEM: its one triaxial calibration, and its forces on any FEM path.

``dem_contact.ParticleStateLaw(E, nu, yield_stress, radius)`` takes the state-dependent pressure
(P-1) and its confinement from the default law's calibration on the hydrostatic training cases
(:mod:`validation.default_law`), and adds one parameter that only a path with contacts made by
bulging can determine: the bulge pressure c_b of docs/model.md (M-51). It is fitted here on the
**closed die** (the dataset's only such path: its lateral walls are reached by the particle
bulging, never by indentation), by least squares of ln(F_law/F_FEM) over the closed die's rows of
all three walls, and written to ``dem_contact/data/particle_state_defaults.json``:

    python -m validation.state_law            # refit and print; writes nothing
    python -m validation.state_law --write    # ... and rewrite the shipped file

The other triaxial paths (and every lattice case) are held out. The share onset sigma_c of (M-50)
is held at 0.5: no contact of the dataset has an indentation share between zero (the bulging
walls) and 0.6 (the slowest indenting walls), so the data do not see it. Neither do they see the
two constants of the free-direction measure (M-54), lambda_c = 1/6 and a_0 = 0.05: the training
paths leave no direction free (the closed die's only while its lateral contacts are smaller than
a_0), so both are held at their defaults and c_b is fitted with (M-54)-(M-56) in the law.
"""

import argparse
import sys
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

from dem_contact import ParticleStateLaw
from dem_contact.particle_state import DEFAULT_FREE_FABRIC, DEFAULT_FREE_RAMP, STATE_DEFAULTS_FILE, box_planes
from densecontact import io

from .cases import TRIAXIAL_CASE, triaxial_case_name
from .fem_data import DATA_DIR, dataset_curve

SHIPPED = Path(__file__).resolve().parents[1] / "dem_contact" / "data" / STATE_DEFAULTS_FILE
"""The file the law reads its calibrated c_b from."""
TRAINING_PATH = "closed_die"
"""The triaxial path c_b is fitted on."""
WINDOWS = {"closed_die": (0.6, 0.98)}
DEFAULT_WINDOW = (0.78, 0.98)
FORCE_FLOOR = 0.01
"""Rows count where the FEM wall force exceeds this fraction of its largest value (as in
:mod:`validation.triaxial_comparison`)."""
AXES = "xyz"


def path_rows(history, path, window=None):
    """Indices of the rows of a triaxial FEM ``history`` inside the path's window of the fastest wall."""
    low, high = window or WINDOWS.get(path, DEFAULT_WINDOW)
    fastest = np.min(np.stack([history[f"relative_position_{a}"] for a in AXES], axis=1), axis=1)
    return np.flatnonzero((fastest >= low - 1e-12) & (fastest <= high + 1e-12) & (history["time"] > 0.0))


def box_forces(law, history, rows, radius):
    """Wall forces [N] (rows, 3) of ``law`` for a particle of initial radius ``radius`` between
    the FEM's walls at ``rows`` (one self-consistent particle state per row)."""
    out = np.empty((len(rows), 3))
    for k, i in enumerate(rows):
        walls = np.array([history[f"wall_position_{a}"][i] for a in AXES])
        normals, distances = box_planes(walls)
        out[k] = law.cell_forces(normals, distances, radius)["force"][::2]
    return out


def used_rows(history, rows, axis):
    """Mask over ``rows`` where the FEM force on wall ``axis`` exceeds the floor."""
    force = history[f"force_{axis}"]
    return force[rows] > FORCE_FLOOR * force[rows].max()


def training_curve(data_dir=DATA_DIR):
    curve = dataset_curve(triaxial_case_name(TRAINING_PATH), data_dir)
    if curve is None:
        raise ValueError(f"data_dir {data_dir} lacks the {TRAINING_PATH} FEM curve")
    return curve


def calibrate_bulge_pressure(curve=None, stride=2, start=1.0):
    """Fit c_b on the closed die: (c_b, RMS of ln(F_law/F_FEM), rows)."""
    curve = training_curve() if curve is None else curve
    case, history = TRIAXIAL_CASE, curve.history
    rows = path_rows(history, TRAINING_PATH)[::stride]
    radius = curve.radius_scale * case.radius
    masks = [used_rows(history, rows, a) for a in AXES]

    def residuals(x):
        law = ParticleStateLaw(case.E, case.nu, case.yield_stress, case.radius, bulge_pressure=float(x[0]))
        forces = box_forces(law, history, rows, radius)
        return np.concatenate([np.log(np.maximum(forces[m, k], 1e-300)) - np.log(history[f"force_{a}"][rows][m])
                               for k, (a, m) in enumerate(zip(AXES, masks))])

    fit = least_squares(residuals, [start], bounds=([0.2], [5.0]), diff_step=1e-4, xtol=1e-10, ftol=1e-12)
    return float(fit.x[0]), float(np.sqrt(np.mean(fit.fun**2))), int(fit.fun.size)


def record(bulge_pressure, rms, rows):
    return {"law": "dem_contact.ParticleStateLaw, docs/model.md §9.5",
            "parameters": {"bulge_pressure": bulge_pressure},
            "training_path": triaxial_case_name(TRAINING_PATH), "window": list(WINDOWS[TRAINING_PATH]),
            "rms_log_error": rms, "rows": rows,
            "fixed": {"share_onset": 0.5, "free_fabric": DEFAULT_FREE_FABRIC, "free_ramp": DEFAULT_FREE_RAMP},
            "hydrostatic_parameters": "dem_contact/data/frenning_defaults.json",
            "written_by": "python -m validation.state_law --write", "dataset": "validation/data/fem"}


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python -m validation.state_law", description=__doc__.split("\n")[0])
    parser.add_argument("--write", action="store_true", help=f"rewrite dem_contact/data/{STATE_DEFAULTS_FILE}")
    arguments = parser.parse_args(argv)
    try:
        value, rms, rows = calibrate_bulge_pressure()
    except ValueError as error:
        print(f"python -m validation.state_law: {error}", file=sys.stderr)
        return 2
    print(f"bulge pressure c_b = {value:.6g} (fitted on the {TRAINING_PATH}: RMS ln(F_law/F_FEM) = {rms:.5f} "
          f"over {rows} wall rows)")
    if arguments.write:
        io.atomic_write_json(SHIPPED, record(value, rms, rows))
        print(f"wrote {SHIPPED.relative_to(SHIPPED.parents[2])}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
