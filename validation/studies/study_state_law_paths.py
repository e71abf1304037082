"""The particle-state law on every triaxial path and lattice die, wall by wall (issue 20).

``table`` prints the held-out metrics of validation/REPORT.md §2 for
:class:`dem_contact.ParticleStateLaw` alone: per triaxial path and wall the median and max of
|F_law/F_FEM − 1| over the rows of :func:`validation.triaxial_comparison.error_rows` (the fastest
wall's ρ in the path's window, FEM force above 1 % of its largest), and per lattice die and face
family those of :func:`validation.lattice_comparison.error_rows` (all rows and D > 0.9).
``trace`` prints, along one path against the fastest wall's ρ, per wall: the FEM force, the law's,
the FEM's mean contact pressure F/A (``area_*`` columns, the interpolated contact boundary) and
the law's contact area and F/A, pressures in units of σy:

    python -m validation.studies.study_state_law_paths table
    python -m validation.studies.study_state_law_paths trace --path plates_1-1-0 [--every 10]

``--law key=value,...`` passes numeric constructor arguments to the law (e.g. ``free_ramp=0.1``,
``bulge_pressure=1.0``) to see what a parameter does.
"""

import argparse

import numpy as np

from dem_contact import ParticleStateLaw
from dem_contact.particle_state import box_planes

from .. import lattice_comparison as lattice
from ..cases import TRIAXIAL_CASE, Case
from ..fem_data import DATA_DIR, dataset_histories
from ..triaxial_comparison import AXES, path_histories, window


def state_law(case, overrides):
    """The particle-state law of ``case``'s material and radius with constructor ``overrides``."""
    return ParticleStateLaw(case.E, case.nu, case.yield_stress, case.radius, **overrides)


def triaxial_case(scale):
    """The triaxial material for the FEM's discrete particle of radius s R_p0."""
    return Case(TRIAXIAL_CASE.nu, TRIAXIAL_CASE.yield_stress, radius=scale * TRIAXIAL_CASE.radius)


def path_states(law, history):
    """Per row of ``history``: the law's wall forces (rows, 3) and contact areas (rows, 3)."""
    rows = len(history["time"])
    forces, areas = np.empty((rows, 3)), np.empty((rows, 3))
    for i in range(rows):
        normals, distances = box_planes([history[f"wall_position_{a}"][i] for a in AXES])
        state = law.cell_forces(normals, distances)
        forces[i], areas[i] = state["force"][::2], state["area"][::2]
    return forces, areas


def fastest_position(history):
    return np.min(np.stack([history[f"relative_position_{a}"] for a in AXES], axis=1), axis=1)


def triaxial_metrics(overrides):
    """Rows (path, wall, rows, median, max) of the law on every triaxial path of the dataset."""
    out = []
    for path, (history, _, scale) in path_histories(DATA_DIR).items():
        forces, _ = path_states(state_law(triaxial_case(scale), overrides), history)
        low, high = window(path)
        rho = fastest_position(history)
        inside = (rho >= low - 1e-12) & (rho <= high + 1e-12)
        for k, axis in enumerate(AXES):
            fem = history[f"force_{axis}"]
            use = inside & (fem > 0.01 * fem.max())
            if np.any(use):
                errors = np.abs(forces[use, k] / fem[use] - 1.0)
                out.append((path, axis, int(use.sum()), float(np.median(errors)), float(np.max(errors))))
    return out


def lattice_metrics(overrides):
    """Rows (case, family, median, max, median D > 0.9, max D > 0.9) of the law on every lattice die."""
    out = []
    for name, (history, _, scale) in dataset_histories(DATA_DIR, "lattice").items():
        case = lattice.case_of(name, scale)
        kind = lattice.lattice_kind(name)
        forces = lattice.state_forces(state_law(case, overrides), history, kind, case.radius)
        for wall in lattice.FAMILIES[kind]:
            fem = history[f"force_{wall}"]
            row = [name, wall]
            for dense in (False, True):
                use = lattice.used_rows(history, wall, kind, dense)
                errors = np.abs(forces[wall][use] / fem[use] - 1.0) if np.any(use) else np.array([np.nan])
                row += [float(np.median(errors)), float(np.max(errors))]
            out.append(tuple(row))
    return out


def print_table(overrides):
    print("triaxial (held out except closed_die): |F_law/F_FEM - 1| in %")
    print(f"{'path':<26}{'wall':>5}{'rows':>6}{'median':>9}{'max':>9}")
    for path, axis, rows, median, largest in triaxial_metrics(overrides):
        print(f"{path:<26}{axis:>5}{rows:>6}{100 * median:9.1f}{100 * largest:9.1f}")
    print("\nlattice dies (all held out): |F_law/F_FEM - 1| in %")
    print(f"{'case':<28}{'face':>5}{'median':>9}{'max':>9}{'med D>.9':>10}{'max D>.9':>10}")
    for name, wall, *values in lattice_metrics(overrides):
        print(f"{name:<28}{wall:>5}" + "".join(f"{100 * v:9.1f}" if k < 2 else f"{100 * v:10.1f}"
                                               for k, v in enumerate(values)))


def print_trace(path, every, overrides):
    history, source, scale = path_histories(DATA_DIR)[path]
    case = triaxial_case(scale)
    forces, areas = path_states(state_law(case, overrides), history)
    rho = fastest_position(history)
    sigma = case.yield_stress
    print(f"{path} ({source}); pressures F/A in units of sigma_y; areas in mm^2")
    header = "".join(f"{'F_fem_' + a:>9}{'F_law_' + a:>9}{'A_fem':>8}{'A_law':>8}{'p_fem':>7}{'p_law':>7}"
                     for a in AXES)
    print(f"{'rho':>6}{'D0':>7}{'D':>7}" + header)
    for i in range(1, len(rho), every):
        line = f"{rho[i]:6.3f}{history['nominal_relative_density'][i]:7.3f}{history['relative_density'][i]:7.3f}"
        for k, a in enumerate(AXES):
            fem, area = history[f"force_{a}"][i], history[f"area_{a}"][i]
            p_fem = fem / area / sigma if area > 0 else 0.0
            p_law = forces[i, k] / areas[i, k] / sigma if areas[i, k] > 0 else 0.0
            line += f"{fem:9.2f}{forces[i, k]:9.2f}{1e6 * area:8.3f}{1e6 * areas[i, k]:8.3f}{p_fem:7.2f}{p_law:7.2f}"
        print(line)


def parse_overrides(text):
    out = {}
    for item in filter(None, (text or "").split(",")):
        key, value = item.split("=")
        out[key.strip()] = float(value)
    return out


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python -m validation.studies.study_state_law_paths",
                                     description=__doc__.split("\n")[0])
    parser.add_argument("mode", choices=("table", "trace"))
    parser.add_argument("--path", default="plates_1-1-0")
    parser.add_argument("--every", type=int, default=10)
    parser.add_argument("--law", default="", help="constructor arguments key=value,... of the law")
    arguments = parser.parse_args(argv)
    overrides = parse_overrides(arguments.law)
    if arguments.mode == "table":
        print_table(overrides)
    else:
        print_trace(arguments.path, arguments.every, overrides)


if __name__ == "__main__":
    main()
