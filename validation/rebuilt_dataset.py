"""The FEM reference data rebuilt by the main job's ``--full`` mode, in the committed dataset's format.

From the hydrostatic runs at three mesh levels it writes, into its own directory, what
``validation/studies/study_fem_dataset.py`` writes into ``validation/data/fem/``: ``<case>.csv``
(the finest level), ``convergence_<case>.csv`` (the levels, the Richardson value, order and error
at every row, by :func:`validation.fem_data.richardson`, and the loading-rate error of the n = 12
level against a slow run over twice the mode's loading time made here, by
:func:`validation.fem_data.rate_error`), the triaxial paths and the rigid-plastic hydrostatic
check (at the three levels too, with its convergence table), all over the mode's loading time
(the dataset's ``LOADING_PERIODS`` in ``--full``; the closed die over ``CLOSED_DIE_FACTOR`` times
that), and ``index.csv`` (case, level, file, wall time). The comparison stages then read this
directory exactly as they read the committed one.
"""

import csv
import math
from pathlib import Path

import numpy as np

from .cases import TRIAXIAL_CASE, TRIAXIAL_PATHS, Case, case_by_name, triaxial_case_name, triaxial_final_position
from .fem_data import (
    RATE_LEVEL, RIGID_PLASTIC, quick_hydrostatic, quick_triaxial, rate_columns, richardson, slow_case,
    triaxial_loading_periods, write_csv,
)

QUANTITIES = ("force_x", "area_x", "equivalent_radius")


def convergence_columns(levels):
    """Richardson table of three curves (dict n -> FemCurve with the same rows), as columns."""
    ns = sorted(levels)
    h = tuple(1.0 / n for n in ns)
    rows = min(len(levels[n].rho) for n in ns)
    table = {"relative_position_x": levels[ns[-1]].rho[:rows]}
    for name in QUANTITIES:
        values = [levels[n].history[name][:rows] for n in ns]
        for n, v in zip(ns, values):
            table[f"{name}_n{n}"] = v
        fits = np.array([richardson(*f, h=h) if f[2] != 0 else (0.0, math.nan, math.nan) for f in zip(*values)])
        table[f"{name}_extrapolated"], table[f"{name}_order"], table[f"{name}_error"] = fits.T
    return table


def slow_run_columns(curve, name, runs_dir, rows, loading_periods):
    """The slow run of case ``name`` at ``curve``'s level (twice ``loading_periods``, the loading
    time of ``curve`` in T₁), run or read back here, and the dataset's loading-rate columns
    (:func:`validation.fem_data.rate_columns`) of ``curve``'s first ``rows`` rows against it."""
    directory = Path(runs_dir) / f"{slow_case(name, 2 * loading_periods)}_n{curve.n}"
    slow = quick_hydrostatic(case_by_name(name), curve.n, directory, loading_periods=2 * loading_periods)
    return rate_columns(curve.rho[:rows], curve.force[:rows], slow.rho, slow.force,
                        periods=loading_periods, slow_periods=2 * loading_periods)


def _write_levels(out_dir, name, by_level, index):
    """Write ``<name>.csv`` from the finest of ``by_level`` (level -> FemCurve), append one index row
    per level, and return the convergence columns (None below three levels)."""
    finest = by_level[max(by_level)]
    write_csv(out_dir / f"{name}.csv", finest.history)
    index += [{"case": name, "n": n, "file": f"{name}.csv" if curve is finest else "", "wall_time_seconds": curve.wall_time}
              for n, curve in sorted(by_level.items())]
    return convergence_columns(by_level) if len(by_level) >= 3 else None


def write_reference_data(curves, out_dir, mode, runs_dir, log=print):
    """Write the reference directory from ``curves`` (case name -> [FemCurve]); return its path."""
    from fem_reference.scenes import DEFAULT_LOADING_PERIODS

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    index = []
    for name, levels in curves.items():
        by_level = {c.n: c for c in levels if c.n in mode.hydrostatic_levels}
        table = _write_levels(out_dir, name, by_level, index)
        if table is not None:
            if RATE_LEVEL in by_level:
                periods = DEFAULT_LOADING_PERIODS if mode.loading_periods is None else mode.loading_periods
                table.update(slow_run_columns(by_level[RATE_LEVEL], name, runs_dir,
                                              len(table["relative_position_x"]), periods))
            write_csv(out_dir / f"convergence_{name}.csv", table)
    n = mode.triaxial_level
    for path, rates in TRIAXIAL_PATHS.items():
        stem = triaxial_case_name(path)
        periods = None if mode.loading_periods is None else triaxial_loading_periods(path, mode.loading_periods)
        history = quick_triaxial(TRIAXIAL_CASE, rates, n, Path(runs_dir) / f"{stem}_n{n}",
                                 triaxial_final_position(path), loading_periods=periods)
        write_csv(out_dir / f"{stem}.csv", history)
        index.append({"case": stem, "n": n, "file": f"{stem}.csv", "wall_time_seconds": math.nan})
        log(f"  triaxial {path} n={n} done")
    # at every hydrostatic level: its hourglass share is large
    rigid = {m: quick_hydrostatic(Case(0.3, 10e6), m, Path(runs_dir) / f"rigid_plastic_n{m}",
                                  loading_periods=mode.loading_periods) for m in mode.hydrostatic_levels}
    table = _write_levels(out_dir, RIGID_PLASTIC, rigid, index)
    if table is not None:
        write_csv(out_dir / f"convergence_{RIGID_PLASTIC}.csv", table)
    log(f"  rigid-plastic hydrostatic n={sorted(rigid)} done")
    with open(out_dir / "index.csv", "w", newline="", encoding="utf-8") as handle:
        writer = csv.DictWriter(handle, ["case", "n", "file", "wall_time_seconds"])
        writer.writeheader()
        writer.writerows(index)
    return out_dir
