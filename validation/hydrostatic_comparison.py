"""Hydrostatic comparison: every law against the FEM octants of the paper's eight cases.

``compare(curves, out_dir)`` calibrates each candidate's free parameters on the training cases
(:data:`validation.cases.TRAINING`), evaluates every candidate on every case, and writes

- ``hydrostatic_errors.csv``: per law and case the median and maximum |F_law/F_FEM − 1| over
  ρ ∈ [0.78, 0.98] and over the rows with D > 0.9, the FEM's own uncertainty there, the
  fraction of rows where the difference is resolvable and the largest |error| − uncertainty
  (a lower bound on the true maximum error; :func:`fem_uncertainty`);
- ``calibration.csv``: the calibrated parameters and the training fit;
- figures: ``scaled_force.png`` (F̄/σy against r̄: does the R_eq reduction collapse the cases?),
  ``pressure.png`` (p/σy against D), ``cell_stress.png`` (Σ/σy against ln(1/(1 − D))),
  ``hydrostatic_forces.png`` (F against ρ per case) and ``hydrostatic_errors.png`` (error
  against ρ).

The FEM is uncertain by its discretisation error (the Richardson estimate of
``convergence_<case>.csv``, at the dataset's finest level) plus its loading-rate error (the
same file's ``force_x_rate_error``: the difference of the n = 12 level over the dataset's 480 T₁
from a run over 960 T₁, widened over ±2 rows, extrapolated to infinitely slow loading and doubled
for the finer meshes; ``validation.fem_data.rate_columns``); a law–FEM difference larger
than that sum is *resolvable*. Without a convergence file, or without the rate error in it, the
uncertainty is unknown (NaN).
"""

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dem_contact import hydrostatic

from .calibration import calibrate, law_force, relative_errors, CaseErrors
from .candidates import CANDIDATES, DEFAULT_LAW
from .cases import DENSE, ERROR_WINDOW, HELD_OUT, HYDROSTATIC_CASES, RADIUS, TRAINING, Case
from .fem_data import convergence, dataset_curve, discrete_radius_scale, richardson
from .plotting import LAW_STYLES, case_style, pyplot, save

RIGID_PLASTIC = ("rigid_plastic_hydrostatic_nu0.30_sy10", Case(0.3, 10e6))
"""The dataset's E/σy = 1000 hydrostatic run: the rigid-plastic limit of the R_eq collapse."""
MAIN_LAWS = ("Model A+G (α=3, β=1)", "Model A+G", DEFAULT_LAW, "Storåkers",
             "Thornton–Ning", "Truncated geometry")
"""Laws drawn in the per-case figures (all are in the tables)."""


@dataclass
class HydrostaticResult:
    """What :func:`compare` found: the calibrations, the error rows and the figure paths."""

    calibrations: dict
    rows: list
    collapse: dict
    figures: dict
    sources: dict
    pressure_profile: dict

    def row(self, law, case_name):
        """The error row of ``law`` on the case called ``case_name``."""
        for row in self.rows:
            if row["law"] == law and row["case"] == case_name:
                return row
        raise KeyError((law, case_name))


def hydrostatic_curves(data_dir, fallback=None):
    """The FEM curve of each case: the dataset's where it has landed, else ``fallback[name]``."""
    curves = {}
    for case in HYDROSTATIC_CASES:
        curve = dataset_curve(case.name, data_dir)
        if curve is None and fallback:
            curve = fallback.get(case.name)
        if curve is not None:
            curves[case.name] = curve
    return curves


def fem_uncertainty(case_name, curve, data_dir):
    """Relative FEM uncertainty at each of ``curve``'s rows: (discretisation, loading rate).

    The discretisation part is ``force_x_error`` (Richardson, three levels) or, where only
    n = 12 and 16 have finished, ``force_x_difference`` = |F(16) − F(12)|/|F(16)| (an estimate
    of the n = 16 error of the right size for a first- to second-order method); the rate part
    is ``force_x_rate_error`` (module docstring). Both NaN where no convergence table exists or
    the curve is not the dataset's finest level; either NaN where its column is missing.
    """
    table = convergence(case_name, data_dir)
    unknown = np.full(curve.rho.shape, np.nan)
    if table is None or not curve.source.startswith("dataset"):
        return unknown, unknown
    rho = table["relative_position_x"]
    order = np.argsort(rho)

    def at_rows(column):
        return unknown if column is None else np.interp(curve.rho, rho[order], column[order])

    return (at_rows(table.get("force_x_error", table.get("force_x_difference"))),
            at_rows(table.get("force_x_rate_error")))


def error_rows(curves, calibrations, data_dir, candidates=CANDIDATES):
    """One dict per (law, case): errors, split, FEM uncertainty and resolvable fraction."""
    rows = []
    held_out = {c.name for c in HELD_OUT}
    for candidate in candidates:
        parameters = calibrations[candidate.name].parameters
        for case in HYDROSTATIC_CASES:
            curve = curves.get(case.name)
            if curve is None:
                continue
            rho, errors, density = relative_errors(candidate, case, curve, parameters)
            summary = CaseErrors.from_errors(errors, density)
            inside = curve.window(*ERROR_WINDOW) & (curve.force > 0.0)
            discretisation, rate = (part[inside] for part in fem_uncertainty(case.name, curve, data_dir))
            uncertainty = discretisation + rate
            known = np.isfinite(uncertainty)
            rows.append({
                "law": candidate.name, "kind": candidate.kind, "case": case.name, "label": case.label,
                "split": "held-out" if case.name in held_out else "training",
                "fem_source": curve.source, "rows": summary.rows,
                "median": summary.median, "max": summary.max,
                "rho_of_max": float(rho[np.argmax(np.abs(errors))]) if errors.size else float("nan"),
                "signed_error_at_max": float(errors[np.argmax(np.abs(errors))]) if errors.size else float("nan"),
                "median_dense": summary.median_dense, "max_dense": summary.max_dense,
                "fem_uncertainty_median": float(np.median(uncertainty)) if known.all() else float("nan"),
                "fem_rate_error_median": float(np.median(rate)) if np.isfinite(rate).all() else float("nan"),
                "fem_rate_error_max": float(np.max(rate)) if np.isfinite(rate).all() else float("nan"),
                "resolvable_fraction": float(np.mean(np.abs(errors) > uncertainty)) if known.all() else float("nan"),
                "max_beyond_uncertainty": float(np.max(np.abs(errors) - uncertainty)) if known.all() else float("nan"),
            })
    return rows


def rigid_plastic_offset(curves, rigid, grid=None):
    """Median over 0.82 ≤ r̄ ≤ 0.98 of F̄_rp/mean(F̄_ep) − 1: the E/σy = 1000 curve against the eight cases."""
    if rigid is None:
        return float("nan")
    curve, case = rigid
    elastoplastic = [_curve(curves[k.name], k.yield_stress) for k in HYDROSTATIC_CASES if k.name in curves]
    return _offset(_curve(curve, case.yield_stress), elastoplastic, grid)


def _curve(curve, yield_stress):
    return curve.r_bar, curve.force, curve.equivalent_radius, yield_stress


def rigid_plastic_offset_by_level(data_dir, grid=None):
    """{n: :func:`rigid_plastic_offset` of mesh level n} for every level that the convergence tables
    of the rigid-plastic run and of all eight cases hold, each curve at that level ({} without them).

    The offset's trend with n tells a discretisation error from a physical one: the rigid-plastic
    run's hourglass energy is a far larger share of its internal energy than in the eight cases."""
    rigid_table = convergence(RIGID_PLASTIC[0], data_dir)
    tables = [(convergence(k.name, data_dir), k.yield_stress) for k in HYDROSTATIC_CASES]
    if rigid_table is None or any(table is None for table, _ in tables):
        return {}
    levels = sorted(int(key[len("force_x_n"):]) for key in rigid_table
                    if key.startswith("force_x_n") and key[len("force_x_n"):].isdigit())
    levels = [n for n in levels if all(f"force_x_n{n}" in table for table, _ in tables)]
    return {n: _offset(_level_curve(rigid_table, n, RIGID_PLASTIC[1].yield_stress),
                       [_level_curve(table, n, sy) for table, sy in tables], grid) for n in levels}


def _level_curve(table, n, yield_stress):
    """(r̄, F, R_eq, σy) of level n of a convergence table, R_eq scaled by the mesh's radius scale
    as :meth:`FemCurve.from_history` does."""
    radius = discrete_radius_scale(n) * table[f"equivalent_radius_n{n}"]
    return table["relative_position_x"] * RADIUS / radius, table[f"force_x_n{n}"], radius, yield_stress


def _offset(rigid, elastoplastic, grid=None):
    """Median over ``grid`` (default 0.82 ≤ r̄ ≤ 0.98) of F̄_rp/mean(F̄_ep) − 1, F̄ = F/(σy R_eq²);
    each curve is (r̄, F, R_eq, σy)."""
    if not elastoplastic:
        return float("nan")
    grid = np.linspace(0.82, 0.98, 81) if grid is None else grid

    def scaled(r_bar, force, radius, yield_stress):
        order = np.argsort(r_bar)
        return np.interp(grid, r_bar[order], (force / radius**2 / yield_stress)[order])

    return float(np.median(scaled(*rigid) / np.mean([scaled(*c) for c in elastoplastic], axis=0) - 1.0))


def collapse_spread(curves, r_bar_grid=None):
    """How well R_eq collapses the cases: the spread across cases with and without the reduction.

    Returns the median over a grid of the coefficient of variation (std/mean across the eight
    cases) of F̄/σy = F/(σy R_eq²) at fixed r̄ = w/R_eq, and of F/(σy R_p0²) at fixed ρ = w/R_p0,
    on the common range 0.82 <= r̄, ρ <= 0.98 (where no case is yet on its bulk branch).
    """
    grid = np.linspace(0.82, 0.98, 81) if r_bar_grid is None else r_bar_grid
    reduced, nominal = [], []
    for case in HYDROSTATIC_CASES:
        curve = curves.get(case.name)
        if curve is None:
            continue
        scaled = curve.force / curve.equivalent_radius**2 / case.yield_stress
        order = np.argsort(curve.r_bar)
        reduced.append(np.interp(grid, curve.r_bar[order], scaled[order]))
        order = np.argsort(curve.rho)
        nominal.append(np.interp(grid, curve.rho[order], (curve.force / case.force_scale)[order]))
    if len(reduced) < 2:
        return {"reduced": float("nan"), "nominal": float("nan"), "cases": len(reduced)}
    spread = lambda values: float(np.median(np.std(values, axis=0) / np.mean(values, axis=0)))
    return {"reduced": spread(np.array(reduced)), "nominal": spread(np.array(nominal)), "cases": len(reduced)}


PROFILE_DENSITIES = (0.56, 0.6, 0.7, 0.8, 0.9, 0.95)


def pressure_profile(curves, densities=PROFILE_DENSITIES):
    """Median over the cases (and range) of the FEM's p/σy = F/(σy A_FEM) at the given D.

    Returns ``{D: (median, low, high)}`` on the measured (interpolated-boundary) contact area.
    """
    values = {d: [] for d in densities}
    for case in HYDROSTATIC_CASES:
        curve = curves.get(case.name)
        if curve is None:
            continue
        keep = (curve.area > 0.0) & (curve.rho < 0.995)
        order = np.argsort(curve.density[keep])
        pressure = (curve.force[keep] / curve.area[keep] / case.yield_stress)[order]
        for d in densities:
            values[d].append(float(np.interp(d, curve.density[keep][order], pressure)))
    return {d: (float(np.median(v)), float(np.min(v)), float(np.max(v))) for d, v in values.items() if v}


def write_csv(path, rows):
    """Write a list of dicts as CSV (the union of their keys, first-seen order; a missing key is an
    empty cell); floats with 6 significant digits."""
    if not rows:
        Path(path).write_text("")
        return path
    with open(path, "w", newline="", encoding="utf-8") as handle:
        writer = csv.DictWriter(handle, list(dict.fromkeys(k for row in rows for k in row)), restval="")
        writer.writeheader()
        for row in rows:
            writer.writerow({k: f"{v:.6g}" if isinstance(v, float) else v for k, v in row.items()})
    return path


def calibration_rows(calibrations):
    """Rows of ``calibration.csv``: law, parameter values, RMS log error, rows, evaluations, cases."""
    return [{"law": name, "parameters": " ".join(f"{k}={v:.4g}" for k, v in c.parameters.items()),
             "rms_log_error": c.rms_log_error, "rows": c.rows, "evaluations": c.evaluations,
             "training_cases": " ".join(c.training)} for name, c in calibrations.items()]


# -- figures -----------------------------------------------------------------------------------

def _r_bar_grid():
    return np.concatenate([np.linspace(0.999, 0.82, 400), np.linspace(0.82, 0.8061, 300)])


def _master_curves(calibrations):
    """r̄ and (label, style, f = F̄/σy) of the rigid-plastic master curves of the Frenning models.

    The default law (P-1) depends on E*/σy through its elastic–plastic onset: drawn for ν = 0.3 at
    σy = 100 MPa (solid) and 200 MPa (dashed).
    """
    r = _r_bar_grid()
    a_g = calibrations["Model A+G"].parameters
    curves = [("Model A+G (α=3, β=1)", LAW_STYLES["Model A+G (α=3, β=1)"], hydrostatic.scaled_force(r, 3.0, 1.0)),
              ("Model A+G", LAW_STYLES["Model A+G"], hydrostatic.scaled_force(r, a_g["alpha"], a_g["beta"]))]
    parameters = calibrations[DEFAULT_LAW].parameters
    for sy, dash in ((100e6, "-"), (200e6, "--")):
        case = Case(0.3, sy)
        law = _candidate(DEFAULT_LAW).law(case, parameters)
        style = {**LAW_STYLES[DEFAULT_LAW], "linestyle": dash}
        curves.append((f"{DEFAULT_LAW}, E*/σy={case.modulus_ratio:.0f}", style,
                       hydrostatic.scaled_force(r, **law.pressure_options)))
    return r, curves


def plot_scaled_force(curves, calibrations, path, rigid_plastic=None):
    """F̄/σy against r̄ for every case (the R_eq collapse), with the master curves; and F/(σy R_p0²) against ρ."""
    plt = pyplot()
    figure, (left, right) = plt.subplots(1, 2, figsize=(11, 4.3))
    for case in HYDROSTATIC_CASES:
        curve = curves.get(case.name)
        if curve is None:
            continue
        style = case_style(case)
        left.plot(curve.r_bar, curve.force / curve.equivalent_radius**2 / case.yield_stress,
                  lw=1.2, label=f"FEM {case.label}", **style)
        right.plot(curve.rho, curve.force / case.force_scale, lw=1.2, **style)
    if rigid_plastic is not None:
        curve, case = rigid_plastic
        left.plot(curve.r_bar, curve.force / curve.equivalent_radius**2 / case.yield_stress, color="k",
                  lw=2.2, alpha=0.5, label="FEM E/σy=1000 (rigid-plastic limit)")
    r, masters = _master_curves(calibrations)
    for label, style, force in masters:
        left.plot(r, force, lw=1.6, label=label, **style)
    for axis in (left, right):
        axis.axvline(hydrostatic.R_BAR_IMPINGEMENT, color="0.6", lw=0.8)
        axis.set_yscale("log")
    left.axvline(hydrostatic.R_BAR_FULL_DENSITY, color="0.3", lw=0.8)
    left.set(xlim=(0.80, 1.0), ylim=(0.05, 40), xlabel="r̄ = w / R_eq",
             ylabel="F̄ / σy = F / (σy R_eq²)", title="Reduced by R_eq: one rigid-plastic master curve?")
    right.set(xlim=(0.76, 1.0), ylim=(0.05, 2000), xlabel="ρ = w / R_p0", ylabel="F / (σy R_p0²)",
              title="Not reduced: the cases fan out at high density")
    left.text(hydrostatic.R_BAR_IMPINGEMENT + 0.001, 0.07, "impingement", fontsize=7, color="0.4")
    left.legend(loc="upper right", ncol=2, fontsize=6.5)
    return save(figure, path)


def _model_pressure(r, force):
    area = hydrostatic.contact_area(r)
    return np.pi / (6.0 * r**3), force / area, force / (4.0 * r**2)


def plot_pressure(curves, calibrations, path):
    """Mean contact pressure p/σy against D: FEM (measured area and model area) and the laws."""
    plt = pyplot()
    figure, (left, right) = plt.subplots(1, 2, figsize=(11, 4.3), sharey=True)
    for case in HYDROSTATIC_CASES:
        curve = curves.get(case.name)
        if curve is None:
            continue
        style = case_style(case)
        measured = curve.force / np.maximum(curve.area, 1e-30) / case.yield_stress
        model_area = hydrostatic.contact_area(np.maximum(curve.r_bar, hydrostatic.R_BAR_FULL_DENSITY))
        on_model = curve.force / curve.equivalent_radius**2 / case.yield_stress / np.maximum(model_area, 1e-30)
        keep = curve.rho < 0.995
        left.plot(curve.density[keep], measured[keep], lw=1.1, label=f"FEM {case.label}", **style)
        right.plot(curve.density[keep], on_model[keep], lw=1.1, **style)
    r, masters = _master_curves(calibrations)
    for label, style, force in masters:
        density, pressure, _ = _model_pressure(r, force)
        right.plot(density, pressure, lw=1.6, label=label, **style)
    density = np.linspace(0.53, 0.9999, 400)
    for axis in (left, right):
        axis.axvline(1.0 - hydrostatic.CORNER_COEFFICIENT, color="0.6", lw=0.8)
        axis.set(xlim=(0.52, 1.0), ylim=(0, 8), xlabel="relative density D = V / (2w)³")
    left.plot(density, np.full_like(density, 3.0), color="0.5", lw=0.8, ls=":")
    left.set(ylabel="p / σy", title="FEM: F / (σy A_FEM), measured contact area")
    right.set(title="F̄ / (σy Ā(r̄)): on the model's volume-conserving area")
    left.legend(loc="upper left", fontsize=6.5)
    right.legend(loc="upper left", fontsize=6.5)
    return save(figure, path)


def plot_cell_stress(curves, calibrations, path):
    """Σ/σy = F/(4w²σy) against ln(1/(1 − D)), with the slope 2/3 of (M-27)."""
    plt = pyplot()
    figure, axis = plt.subplots(figsize=(6.2, 4.3))
    for case in HYDROSTATIC_CASES:
        curve = curves.get(case.name)
        if curve is None:
            continue
        wall = curve.rho * case.radius
        keep = curve.density < 1.0 - 1e-9
        axis.plot(np.log(1.0 / (1.0 - curve.density[keep])),
                  (curve.force / (4.0 * wall**2) / case.yield_stress)[keep], lw=1.1,
                  label=f"FEM {case.label}", **case_style(case))
    r, masters = _master_curves(calibrations)
    for label, style, force in masters:
        density, _, stress = _model_pressure(r, force)
        axis.plot(np.log(1.0 / (1.0 - density)), stress, lw=1.6, label=label, **style)
    x = np.linspace(0.5, 10, 50)
    axis.plot(x, (2.0 / 3.0) * x, color="k", lw=0.8, ls=":", label="(2/3) ln(1/(1−D)), (M-27) β=1")
    axis.axvline(np.log(1.0 / hydrostatic.CORNER_COEFFICIENT), color="0.6", lw=0.8)
    axis.set(xlim=(0.6, 10), ylim=(0, 8), xlabel="ln(1 / (1 − D))", ylabel="Σ / σy = F / (4 w² σy)",
             title="Cell stress against pore-closure strain")
    axis.legend(loc="upper left", fontsize=6.5)
    return save(figure, path)


def _case_panels(title, curves):
    """A 2 × 4 figure, one titled panel per case: (figure, axes, [(axis, case, curve or None)])."""
    plt = pyplot()
    figure, axes = plt.subplots(2, 4, figsize=(14, 6.2), sharex=True)
    figure.suptitle(title + " (training cases marked T)", fontsize=10)
    axes = axes.ravel()
    training = {c.name for c in TRAINING}
    for axis, case in zip(axes, HYDROSTATIC_CASES):
        axis.set_title(case.label + " MPa" + (" (T)" if case.name in training else ""), fontsize=8.5)
    return figure, axes, [(axis, case, curves.get(case.name)) for axis, case in zip(axes, HYDROSTATIC_CASES)]


MDR_STYLES = ({"color": "#e377c2", "linestyle": (0, (1, 1)), "lw": 1.4}, {"color": "#bcbd22", "linestyle": (0, (1, 1)), "lw": 1.4})
"""Line styles of the MDR row sets in the figures (ψ_b = 0.5, the best of the sweep)."""


def _mdr_lines(axis, mdr_forces, case, curve, errors=False):
    """MDR's force (or its error against the FEM) along ``curve``, one dotted line per row set."""
    for style, (label, forces) in zip(MDR_STYLES, (mdr_forces or {}).items()):
        if case.name in forces:
            values = forces[case.name] / curve.force - 1.0 if errors else forces[case.name]
            axis.plot(curve.rho, values, label=label, **style)


def plot_forces(curves, calibrations, path, mdr_forces=None):
    """F against ρ per case: FEM, the main laws and MDR (``mdr_forces``: {label: {case: forces at
    the curve's rows}}; log scale)."""
    figure, axes, panels = _case_panels("Face force against wall position", curves)
    for axis, case, curve in panels:
        if curve is None:
            axis.text(0.5, 0.5, "no FEM data", transform=axis.transAxes, ha="center")
            continue
        axis.plot(curve.rho, curve.force, color="#f2a33a", lw=4.0, alpha=0.75, label=f"FEM ({curve.source})")
        rho = np.linspace(0.775, 0.995, 300)
        for name in MAIN_LAWS:
            candidate = _candidate(name)
            force = law_force(candidate, case, curve, rho, calibrations[name].parameters)
            axis.plot(rho, force, lw=1.2, label=name, **LAW_STYLES[name])
        _mdr_lines(axis, mdr_forces, case, curve)
        axis.set(yscale="log", xlim=(0.775, 0.99), ylim=(max(curve.force.min(), 1.0), 10.0 * curve.force.max()))
    for axis in axes[4:]:
        axis.set_xlabel("ρ = w / R_p0")
    axes[0].set_ylabel("F [N]")
    axes[4].set_ylabel("F [N]")
    axes[0].legend(loc="upper right", fontsize=6)
    return save(figure, path)


def plot_errors(curves, calibrations, path, mdr_forces=None):
    """F_law/F_FEM − 1 against ρ per case for the main laws and MDR, with the ±5 % and ±10 % bands."""
    figure, axes, panels = _case_panels("Relative force error F_law / F_FEM − 1", curves)
    for axis, case, curve in panels:
        axis.axhspan(-0.10, 0.10, color="0.92", zorder=0)
        axis.axhspan(-0.05, 0.05, color="0.80", zorder=0)
        if curve is None:
            continue
        for name in MAIN_LAWS:
            rho, errors, _ = relative_errors(_candidate(name), case, curve, calibrations[name].parameters)
            axis.plot(rho, errors, lw=1.1, label=name, **LAW_STYLES[name])
        _mdr_lines(axis, mdr_forces, case, curve, errors=True)
        dense = curve.rho[np.argmax(curve.density > DENSE)] if np.any(curve.density > DENSE) else None
        if dense is not None:
            axis.axvline(dense, color="k", lw=0.7, ls=":")
        axis.set(xlim=ERROR_WINDOW, ylim=(-0.6, 0.6))
    for axis in axes[4:]:
        axis.set_xlabel("ρ = w / R_p0   (dotted: D = 0.9)")
    axes[0].legend(loc="lower left", fontsize=6)
    return save(figure, path)


def _candidate(name):
    from .candidates import candidate

    return candidate(name)


# -- the stage -----------------------------------------------------------------------------------

def compare(curves, out_dir, data_dir, candidates=CANDIDATES, log=print, mdr_forces=None):
    """Calibrate, evaluate and plot; write the CSVs and PNGs into ``out_dir`` (``mdr_forces``: MDR's
    forces along the curves for the figures, ``validation.mdr.MdrComparison.hydrostatic_forces``)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    calibrations = {}
    for candidate in candidates:
        calibrations[candidate.name] = calibrate(candidate, TRAINING, curves)
        if candidate.free:
            fitted = ", ".join(f"{k}={calibrations[candidate.name].parameters[k]:.4g}" for k in candidate.free)
            log(f"  calibrated {candidate.name}: {fitted}")
    rows = error_rows(curves, calibrations, data_dir, candidates)
    write_csv(out_dir / "hydrostatic_errors.csv", rows)
    write_csv(out_dir / "calibration.csv", calibration_rows(calibrations))
    rigid = dataset_curve(RIGID_PLASTIC[0], data_dir)
    figures = {
        "scaled_force": plot_scaled_force(curves, calibrations, out_dir / "scaled_force.png",
                                          None if rigid is None else (rigid, RIGID_PLASTIC[1])),
        "pressure": plot_pressure(curves, calibrations, out_dir / "pressure.png"),
        "cell_stress": plot_cell_stress(curves, calibrations, out_dir / "cell_stress.png"),
        "forces": plot_forces(curves, calibrations, out_dir / "hydrostatic_forces.png", mdr_forces),
        "errors": plot_errors(curves, calibrations, out_dir / "hydrostatic_errors.png", mdr_forces),
    }
    sources = {name: curve.source for name, curve in curves.items()}
    collapse = collapse_spread(curves)
    collapse["rigid_plastic_offset"] = rigid_plastic_offset(curves, None if rigid is None else (rigid, RIGID_PLASTIC[1]))
    by_level = collapse["rigid_plastic_offset_by_level"] = rigid_plastic_offset_by_level(data_dir)
    if len(by_level) == 3:  # (offset*, observed order) of the three levels (order NaN: not monotone)
        collapse["rigid_plastic_offset_extrapolated"] = richardson(*by_level.values(), h=tuple(1 / n for n in by_level))[:2]
    return HydrostaticResult(calibrations, rows, collapse, figures, sources,
                             pressure_profile(curves))
