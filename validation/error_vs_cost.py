"""Error against run time: FEM mesh levels, contact-law kernels, and DEM time step and rate.

Three studies, one CSV (``error_vs_cost.csv``) and one figure (``error_vs_cost.png``):

- **FEM**: each mesh level's force error against the Richardson-extrapolated force F*
  (``convergence_<case>.csv``; the finest level where only two levels have finished), median and
  maximum of |F_n/F* − 1| over ρ ∈ [0.78, 0.98], against the run's wall time (``index.csv`` for
  the dataset levels, measured here for the quick runs);
- **law**: the held-out force error against the FEM (from the hydrostatic comparison) against the
  cost of one pair-force evaluation, timed here through ``dem_contact.engine.pair_force`` in the
  numba loop of :mod:`validation.law_timing` (median of repeats, laws interleaved; the
  proposal has no kernel yet: it would be tabulated like the Frenning law, so it is placed at the
  tabulated cost and marked as such);
- **DEM**: ``dem_mini`` compactions of one packing at several inertial numbers I (strain rate)
  and time-step factors (fraction of the adaptive stability bound), error of the pressure–density
  curve P(D) against the finest run (smallest I and time step), median and maximum of
  |P/P_ref − 1| over D ∈ [0.65, 0.93], against wall time (an untimed warm-up run compiles the
  kernels first). ``dem_mini`` caps the strain rate at 1e-4 per step, so a large requested I is
  not reached; the rows give the median I actually run.
"""

import os
import time
from pathlib import Path

import numpy as np

from .candidates import DEFAULT_LAW
from .cases import ERROR_WINDOW, HELD_OUT, HYDROSTATIC_CASES
from .dem_runs import DEM_DENSITY_RANGE, compaction, dem_law, packing, pressure_density_error
from .fem_data import convergence, read_index
from .hydrostatic_comparison import write_csv
from .plotting import CASE_COLOURS, LAW_STYLES, pyplot, save

DEM_TARGET = 0.95
HISTORY_INTERVAL = 50
"""Steps between DEM history rows (the P(D) curves compared)."""
START_WARM_UP = 0.62
"""Target density of the untimed warm-up compaction (:func:`warm_up`)."""


def _window_errors(rho, force, reference_rho, reference_force):
    order = np.argsort(rho)
    inside = (reference_rho >= ERROR_WINDOW[0]) & (reference_rho <= ERROR_WINDOW[1]) & (reference_force > 0)
    values = np.interp(reference_rho[inside], rho[order], force[order])
    errors = np.abs(values / reference_force[inside] - 1.0)
    return float(np.median(errors)), float(np.max(errors))


def fem_rows(quick_curves, data_dir):
    """One row per (case, mesh level): error against F* (or the finest level) and wall time."""
    index = {(row["case"], row["n"]): row["wall_time_seconds"] for row in read_index(data_dir)}
    rows = []
    for case in HYDROSTATIC_CASES:
        table = convergence(case.name, data_dir)
        levels, reference = {}, None
        if table is not None:
            if "force_x_extrapolated" in table:
                reference = ("Richardson F*", table["relative_position_x"], table["force_x_extrapolated"])
            for key in table:
                level = key[len("force_x_n"):]
                if key.startswith("force_x_n") and level.isdigit():  # not force_x_n12_P960
                    n = int(level)
                    levels[n] = (f"dataset n={n}", table["relative_position_x"], table[key],
                                 index.get((case.name, n), np.nan))
        for curve in quick_curves.get(case.name, []):
            levels.setdefault(curve.n, (curve.source, curve.rho, curve.force, curve.wall_time))
        if reference is None:
            if not levels:
                continue
            finest = max(levels)
            reference = (f"finest level n={finest}", levels[finest][1], levels[finest][2])
            levels.pop(finest)
        for n in sorted(levels):
            source, rho, force, wall = levels[n]
            median, largest = _window_errors(rho, force, reference[1], reference[2])
            rows.append({"system": "FEM", "case": case.name, "label": f"{case.label} n={n}",
                         "setting": f"n={n}", "source": source, "cost": wall, "cost_unit": "s",
                         "error_median": median, "error_max": largest, "reference": reference[0]})
    return rows


def law_costs(laws, n_contacts=200_000, repeats=5):
    """ns per pair-force evaluation of each law (dict name -> law), timed side by side in one numba loop."""
    from .law_timing import pair_force_loop

    rng = np.random.default_rng(2015)
    radius = next(iter(laws.values())).radius
    rho = np.clip(1.0 - np.abs(rng.normal(0.0, 0.06, n_contacts)), 0.76, 1.0 - 1e-12)
    apart = rng.random(n_contacts) < 0.15
    rho[apart] = 1.0 + 0.05 * rng.random(apart.sum())
    distance = 2.0 * rho * radius
    req = np.full(n_contacts, radius)
    for law in laws.values():  # compile and warm up
        pair_force_loop(law.law_id, law.params, law.table, distance[:100], req[:100], req[:100], radius)
    times = {name: [] for name in laws}
    for _ in range(repeats):
        for name, law in laws.items():
            started = time.perf_counter()
            pair_force_loop(law.law_id, law.params, law.table, distance, req, req, radius)
            times[name].append(time.perf_counter() - started)
    return {name: 1e9 * float(np.median(samples)) / n_contacts for name, samples in times.items()}


def law_rows(hydrostatic_result, repeats=5, n_contacts=200_000):
    """One row per law: pooled held-out median and max error against its cost per evaluation."""
    from dem_contact import FrenningLaw, HertzLaw, tabulate

    from .candidates import candidate

    case = HELD_OUT[0]
    calibrated = hydrostatic_result.calibrations
    a_g = calibrated["Model A+G"].parameters
    exact = FrenningLaw(case.E, case.nu, case.yield_stress, case.radius, alpha=a_g["alpha"], beta=a_g["beta"],
                        pressure="hardness")
    default = FrenningLaw(case.E, case.nu, case.yield_stress, case.radius)
    kernels = {
        "Hertz": HertzLaw(case.E, case.nu, case.radius),
        "Storåkers": candidate("Storåkers").law(case, calibrated["Storåkers"].parameters),
        "Thornton–Ning": candidate("Thornton–Ning").law(case, calibrated["Thornton–Ning"].parameters),
        "Truncated geometry": candidate("Truncated geometry").law(case, calibrated["Truncated geometry"].parameters),
        "Model A+G (exact, hydrostatic R_eq solve)": exact,
        "Model A+G (exact, per-particle R_eq)": FrenningLaw(**(exact.arguments | {"variant": "particle"})),
        "Model A+G (tabulated)": tabulate(exact),
        f"{DEFAULT_LAW} (exact, hydrostatic R_eq solve)": default,
        f"{DEFAULT_LAW} (exact, per-particle R_eq)": FrenningLaw(**(default.arguments | {"variant": "particle"})),
        f"{DEFAULT_LAW} (tabulated)": tabulate(default),
    }
    costs = law_costs(kernels, n_contacts, repeats)
    errors = {row["law"]: [] for row in hydrostatic_result.rows}
    for row in hydrostatic_result.rows:
        if row["split"] == "held-out":
            errors[row["law"]].append((row["median"], row["max"]))
    pooled = {name: (float(np.median([e[0] for e in v])), float(np.max([e[1] for e in v])))
              for name, v in errors.items() if v}
    error_of = {"Storåkers": "Storåkers", "Thornton–Ning": "Thornton–Ning",
                "Truncated geometry": "Truncated geometry",
                "Model A+G (exact, hydrostatic R_eq solve)": "Model A+G",
                "Model A+G (exact, per-particle R_eq)": "Model A+G",
                "Model A+G (tabulated)": "Model A+G",
                **{f"{DEFAULT_LAW} ({kind})": DEFAULT_LAW for kind in (
                    "exact, hydrostatic R_eq solve", "exact, per-particle R_eq", "tabulated")}}
    rows = []
    for name, ns in costs.items():
        median, largest = pooled.get(error_of.get(name, ""), (np.nan, np.nan))
        rows.append({"system": "law", "case": "held-out", "label": name, "setting": "",
                     "source": "timed here", "cost": ns, "cost_unit": "ns/eval",
                     "error_median": median, "error_max": largest, "reference": "FEM"})
    return rows


DEM_SETTINGS = {
    "quick": {"n": 200, "rates": (3e-2, 1e-2, 3e-3), "factors": (1.0, 0.5, 0.25), "dt_rate": 3e-3},
    "full": {"n": 2000, "rates": (1e-2, 3e-3, 1e-3), "factors": (1.0, 0.5, 0.25, 0.125), "dt_rate": 1e-3},
}
"""Per mode: packing size, inertial numbers (at factor 0.5) and time-step factors (at I = dt_rate,
the smallest I); the reference of both studies is the smallest I at the smallest factor."""


def warm_up(law, directory):
    """A short compaction of a small packing, so that no timed run pays for numba compilation."""
    compaction(packing(64), law, directory, START_WARM_UP, inertial_number=1e-2, frames=1)


def dem_rows(work_dir, mode="quick", log=print):
    """Compactions over the settings of ``mode``; one row per run (error against the finest run)."""
    settings = DEM_SETTINGS[mode]
    start = packing(settings["n"])
    law = dem_law()
    work_dir = Path(work_dir)
    runs = {}
    dt_rate = settings["dt_rate"]
    plan = [(rate, 0.5) for rate in settings["rates"]] + [(dt_rate, f) for f in settings["factors"] if f != 0.5]
    warm_up(law, work_dir / "dem_warm_up")
    for rate, factor in dict.fromkeys(plan):
        directory = work_dir / f"dem_n{settings['n']}_I{rate:g}_dt{factor:g}"
        frames = 1 if (rate, factor) == (dt_rate, 0.5) else 0  # a frame per history row: the snapshot
        result = compaction(start, law, directory, DEM_TARGET, inertial_number=rate, dt_safety=factor,
                            frames=frames, history_interval=HISTORY_INTERVAL)
        runs[(rate, factor)] = result
        log(f"  dem_mini N={settings['n']} I={rate:g} dt factor {factor:g}: "
            f"{result.history['step'][-1]:.0f} steps, {result.wall_time:.1f} s")
    reference_key = (dt_rate, min(settings["factors"]))
    reference = runs[reference_key].history
    rows = []
    for (rate, factor), result in runs.items():
        if (rate, factor) == reference_key:
            continue
        median, largest = pressure_density_error(result.history, reference)
        effective = float(np.median(result.history["inertial_number"]))
        capped = f" (reached {effective:.2g}: rate cap)" if effective < 0.7 * rate else ""
        rows.append({"system": "DEM", "case": f"N={settings['n']}",
                     "label": f"I={rate:g}{capped}, dt factor {factor:g}",
                     "setting": f"I={rate:g};dt={factor:g}", "source": "run here",
                     "cost": result.wall_time, "cost_unit": "s", "error_median": median,
                     "error_max": largest,
                     "reference": f"I={reference_key[0]:g}, dt factor {reference_key[1]:g}"})
    return rows, runs


def dt_study_prefix(rows):
    """``"I=<rate>;"``: the setting prefix of the DEM time-step study (the reference run's rate)."""
    references = [r["reference"] for r in rows if r["system"] == "DEM"]
    return (references[0].split(",")[0] + ";") if references else "I=?;"


LAW_MARKERS = {"Hertz": "x", "Storåkers": "s", "Thornton–Ning": "D", "Truncated geometry": "^",
               "Model A+G (exact, hydrostatic R_eq solve)": "o", "Model A+G (exact, per-particle R_eq)": "P",
               "Model A+G (tabulated)": "*", f"{DEFAULT_LAW} (exact, hydrostatic R_eq solve)": "o",
               f"{DEFAULT_LAW} (exact, per-particle R_eq)": "P", f"{DEFAULT_LAW} (tabulated)": "*"}


def _fem_panel(axis, rows):
    by_case = {}
    for row in rows:
        if row["system"] == "FEM" and np.isfinite(row["cost"]):
            by_case.setdefault(row["case"], []).append(row)
    for name, case_rows in by_case.items():
        case = next(c for c in HYDROSTATIC_CASES if c.name == name)
        style = {"color": CASE_COLOURS[round(case.nu, 2)], "ls": "-" if case.yield_stress < 150e6 else "--"}
        case_rows.sort(key=lambda r: int(r["setting"][2:]))
        axis.plot([r["cost"] for r in case_rows], [r["error_median"] for r in case_rows], marker="o", ms=4,
                  label=case.label, **style)
        for r in case_rows:
            axis.annotate(r["setting"], (r["cost"], r["error_median"]), fontsize=6, xytext=(3, 3),
                          textcoords="offset points")
    axis.set(xscale="log", yscale="log", xlabel="wall time of the run [s] (dataset: niced, shared host)",
             ylabel="median |F_n / F_ref − 1|, ρ ∈ [0.78, 0.98]",
             title="FEM: mesh level n (ref.: Richardson F*, else finest n)")
    axis.legend(fontsize=6.5, loc="lower left")


def _law_panel(axis, rows):
    for row in (r for r in rows if r["system"] == "law" and np.isfinite(r["error_median"])):
        base = row["label"].split(" (")[0]
        colour = LAW_STYLES.get(base, {"color": "#1f77b4"})["color"]
        hollow = "if tabulated" in row["label"]
        axis.scatter(row["cost"], row["error_median"], s=60, marker=LAW_MARKERS.get(row["label"], "o"),
                     edgecolors=colour, facecolors="none" if hollow else colour, zorder=3,
                     label=f"{row['label']}: {row['cost']:.0f} ns")
    axis.set(xscale="log", yscale="log", xlabel="cost per pair-force evaluation [ns] (one core)",
             ylabel="median |F_law / F_FEM − 1|, held-out cases", title="Contact law (held-out error)")
    axis.legend(fontsize=6.3, loc="center right")


def _dem_panel(axis, rows):
    dem_rows_ = [r for r in rows if r["system"] == "DEM"]
    dt_prefix = dt_study_prefix(rows)
    for key, marker, label in (("dt=0.5", "o", "inertial number I (dt factor 0.5)"),
                               (dt_prefix, "s", f"dt factor ({dt_prefix[:-1]})")):
        setting = lambda r: float(r["setting"].split(";")[0 if key == "dt=0.5" else 1].split("=")[1])
        picked = sorted((r for r in dem_rows_ if key in r["setting"]), key=setting)
        if picked:
            axis.plot([r["cost"] for r in picked], [r["error_median"] for r in picked], marker=marker,
                      label=label)
            for r in picked:
                text = r["label"].split(",")[0] if key == "dt=0.5" else r["label"].split(", ")[1]
                axis.annotate(text, (r["cost"], r["error_median"]), fontsize=6.5,
                              xytext=(4, -10 if key == "dt=0.5" else 4), textcoords="offset points")
    reference = dem_rows_[0]["reference"] if dem_rows_ else ""
    axis.set(xscale="log", yscale="log", xlabel="wall time of the run [s] (compilation excluded)",
             ylabel=f"median |P / P_ref − 1|, D ∈ {list(DEM_DENSITY_RANGE)}",
             title=f"DEM N={dem_rows_[0]['case'][2:] if dem_rows_ else '?'}: rate, time step (ref. {reference})")
    axis.legend(fontsize=6.5)


def plot(rows, path):
    """Three panels: FEM error vs wall time, law error vs ns/eval, DEM error vs wall time."""
    plt = pyplot()
    figure, (fem, law, dem) = plt.subplots(1, 3, figsize=(17, 4.8))
    _fem_panel(fem, rows)
    _law_panel(law, rows)
    _dem_panel(dem, rows)
    figure.tight_layout(w_pad=2.5)
    return save(figure, path)


def study(quick_curves, hydrostatic_result, data_dir, out_dir, work_dir, mode="quick", log=print):
    """Run the three studies; write ``error_vs_cost.csv`` and ``.png``; return (rows, DEM runs)."""
    out_dir = Path(out_dir)
    log(f"  load average {os.getloadavg()[0]:.2f}")
    rows = fem_rows(quick_curves, data_dir)
    rows += law_rows(hydrostatic_result)
    dem, runs = dem_rows(work_dir, mode, log)
    rows += dem
    write_csv(out_dir / "error_vs_cost.csv", rows)
    return rows, runs, plot(rows, out_dir / "error_vs_cost.png")
