"""Stability matrix: FEM, law and DEM under stiff and extreme conditions.

Every row ends in one of four outcomes:

``passed``
    the run finished and every "silently wrong" check below holds;
``detected``
    the code stopped with ``densecontact.DivergenceError`` (a divergence it noticed itself), or,
    for an FEM run, every failed check below is one that the scene's own end-of-run quality check
    reports (``fem_reference.quality``: written to ``outcome.json`` and raised as a
    ``QualityWarning``), so the user is told that the curve is no good reference;
``refused``
    the code refused the set-up with a ``ValueError`` naming the parameter (bad or unstable input);
``SILENTLY WRONG``
    the run finished without complaint but a check failed: the outcome the matrix exists to catch.

Silently-wrong checks, per system:

- **FEM** (hydrostatic octant): hourglass energy < 5 % of the internal energy at the end; smallest
  scaled Jacobian > 0; energy balance |W_ext − ΣE|/W_ext < 1 %; the three wall forces equal to
  0.1 %; a smooth force (no fall below its running maximum > 1 %, deviation from a moving
  quadratic < 2 %, :func:`fem_reference.force_smoothness`; for ν = 0.49 also on the
  dataset's curves); past full density (D > 0.999) the pressure on the bulk law,
  |P/[κ(1 − V/V_p0)] − 1| < 2 %; for a time-step factor, the final force within 1 % of the run at
  half the estimated critical step.
- **law** (on ρ = w/R_p0 ∈ [0.5, 1], through D = 0.999 and past full density): force finite,
  non-negative and non-increasing in ρ; docs/model.md (S-5) solved, |P_contact/P_bulk − 1| < 10⁻⁶ off the bulk
  branch, with P_contact = 3r̄F̄/(2π) = 2wF/V and P_bulk = κ(1 − J); on the bulk branch
  F = 4w²κ(1 − 8w³/V_p0) to 10⁻³ (down to J = 1/2, below which the law continues linearly by
  design); the tabulated law within its stated bound.
- **DEM** (simple-cubic lattice, 27 spheres): at every history row P = F_law(δ)/d² (10⁻⁶) and
  R_eq = R_eq,law (10⁻⁶); the work done on the cell equals 81 ∫F_law dδ (energy closure, 10⁻³);
  for a random packing, P(D) within 3 % of the run at the smallest time-step factor (10 % at
  N = 200, :data:`RANDOM_PACKING_TOLERANCE`).

The FEM time-step factors are fractions of the critical step, estimated as 1.2 L_e/c_d (docs/fem.md §0:
measured by power iteration), so a factor f is ``time_step_safety`` = 1.2 f; the constructor
accepts safety <= 1, larger factors are also forced past that check to see whether the run itself
notices. The DEM factors are fractions of the adaptive Gershgorin bound √(2m/Σk).
"""

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dem_contact import FrenningLaw, tabulate
from densecontact import DivergenceError
from fem_reference import force_smoothness
from fem_reference.quality import LIMITS as QUALITY_LIMITS

from .candidates import DEFAULT_LAW
from .cases import HYDROSTATIC_CASES, RADIUS, Case
from .hydrostatic_comparison import write_csv

CRITICAL_SAFETY = 1.2
"""Critical FEM step over L_e/c_d (docs/fem.md §0)."""
FILLED = 0.999
"""D above which the FEM cell counts as filled (a coarse faceted octant keeps corner pores of ~1e-4)."""
RANDOM_PACKING_TOLERANCE = {200: 0.10}
"""Largest P(D) difference between time-step factors accepted for a random packing of N spheres:
at N = 200 runs at different steps differ by up to ~6 % in places (in part trajectory divergence:
in some runs the difference is not monotone in the step), so only a gross error is caught; 3 % for
larger packings."""


@dataclass
class Row:
    """One line of the matrix."""

    system: str
    case: str
    condition: str
    outcome: str
    detail: str

    def as_dict(self):
        return {"system": self.system, "case": self.case, "condition": self.condition,
                "outcome": self.outcome, "detail": self.detail}


def _verdict(failures):
    return "passed" if not failures else "SILENTLY WRONG"


_SCENE_CHECKS = {"hg/IE end": "hourglass_to_internal", "force drop": "force_drop", "roughness": "force_roughness"}
"""The checks of :func:`fem_history_checks` that a scene itself runs at its end, with the same
measure and limit (``fem_reference.quality``)."""


def _fem_verdict(failures):
    """:func:`_verdict`, but ``detected`` when the scene's own quality check flags every failure."""
    if failures and set(failures) <= set(_SCENE_CHECKS):
        return "detected"
    return _verdict(failures)


# -- FEM -----------------------------------------------------------------------------------------

def fem_history_checks(history):
    """(failures, summary) of the silently-wrong checks of a hydrostatic FEM history."""
    loaded = history["time"] > 0.0
    h = {k: np.asarray(v)[loaded] for k, v in history.items()}
    inside = (h["relative_position_x"] >= 0.78) & (h["relative_position_x"] <= 0.98)
    measured = {
        "hg/IE end": float(h["hourglass_to_internal"][-1]),
        "min scaled J": float(np.min(h["min_scaled_jacobian"])),
        "energy balance": float(np.max(np.abs(h["energy_balance_error"][inside]))),
        "wall asymmetry": float(np.max(np.abs(h["force_y"][inside] / h["force_x"][inside] - 1.0))),
    }
    measured["force drop"], measured["roughness"] = force_smoothness(h)
    scene = {check: QUALITY_LIMITS[name] for check, name in _SCENE_CHECKS.items()}
    limits = {"hg/IE end": scene["hg/IE end"], "energy balance": 0.01, "wall asymmetry": 1e-3,
              "force drop": scene["force drop"], "roughness": scene["roughness"]}
    failures = [k for k, limit in limits.items() if not measured[k] < limit]
    if not measured["min scaled J"] > 0.0:
        failures.append("min scaled J")
    summary = ", ".join(f"{k} {v:.2g}" for k, v in measured.items())
    return failures, summary


def fem_rows(quick_curves, work_dir, n=6, data_dir=None):
    """Stiff cases (from the quick runs), past full density, time-step factors, bad input."""
    from fem_reference import Material, hydrostatic, octant_mesh

    from .fem_data import dataset_curve, quick_hydrostatic

    rows = []
    for case in (c for c in HYDROSTATIC_CASES if c.nu == 0.49):
        curve = quick_curves.get(case.name)
        if curve is None:
            curve = quick_hydrostatic(case, n, Path(work_dir) / f"{case.name}_n{n}")
        reference = dataset_curve(case.name, data_dir) if data_dir is not None else None
        for shown in (curve, reference):
            if shown is None:
                continue
            failures, summary = fem_history_checks(shown.history)
            rows.append(Row("FEM", f"{case.label} (E/σy = {case.E / case.yield_stress:.0f}), {shown.source}",
                            "ν = 0.49 to ρ = 0.78", _fem_verdict(failures), summary +
                            (f"; failed: {', '.join(failures)}" if failures else "")))
    case = Case(0.3, 100e6)
    dense = quick_hydrostatic(case, n, Path(work_dir) / f"bulk_nu0.30_sy100_n{n}_to0.74", to=0.74)
    h = dense.history
    kappa = case.bulk_modulus
    ratio = h["pressure"][-1] / (kappa * (1.0 - h["volume_ratio"][-1]))
    failures = [] if abs(ratio - 1.0) < 0.02 and h["relative_density"][-1] > FILLED else ["bulk law"]
    rows.append(Row("FEM", f"{case.label}, n={n}", "past full density, ρ = 0.74", _verdict(failures),
                    f"D = {h['relative_density'][-1]:.6f}, P/[κ(1 − V/V_p0)] = {ratio:.4f}"))
    rows += fem_time_step_rows(n)
    for label, build in (("ν = 0.5", lambda: Material(E=10e9, nu=0.5, yield_stress=100e6)),
                         ("to = 0.4 (ρ below 0.5)",
                          lambda: hydrostatic(Material(E=10e9, nu=0.3), octant_mesh(n=2, m=1), to=0.4))):
        rows.append(attempt("FEM", "input", label, build))
    return rows


def fem_time_step_rows(n, to=0.85):
    """Hydrostatic ν = 0.3 runs at time-step factors 0.5, 0.7, 1.0 and 1.2 of the critical step."""
    from fem_reference import Material, Simulation, hydrostatic, octant_mesh

    mesh = octant_mesh(radius=RADIUS, n=n, m=max(1, round(2 * n / 3)))
    material = Material(E=10e9, nu=0.3, yield_stress=100e6)
    walls = hydrostatic(material, mesh, to=to).walls
    rows, reference = [], {}
    case = f"ν = 0.3, σy = 100, n={n}, to ρ = {to}"

    def forced_run(safety):
        simulation = Simulation(mesh, material, walls, time_step_safety=min(safety, 1.0))
        simulation.time_step_safety = safety  # past the constructor's check when safety > 1
        return simulation.run(progress=False)

    def check(result):
        force = 4.0 * float(result.final.wall_force[0])
        balance = float(np.max(np.abs(result.energy_balance_error[1:])))
        reference.setdefault("force", force)
        change = force / reference["force"] - 1.0
        failures = [k for k, bad in (("force vs factor 0.5", abs(change) > 0.01),
                                     ("energy balance", balance > 0.01)) if bad]
        return failures, f"final force {force:.2f} N ({change:+.2%} vs factor 0.5), energy balance {balance:.2g}"

    for factor in (0.5, 0.7, 1.0, 1.2):
        safety = CRITICAL_SAFETY * factor
        condition = f"time step {factor:g} × critical (safety {safety:.2f})"
        if safety > 1.0:
            rows.append(attempt("FEM", case, condition + ", at construction",
                                lambda: Simulation(mesh, material, walls, time_step_safety=safety)))
            condition += ", forced past the check"
        rows.append(attempt("FEM", case, condition, lambda: forced_run(safety), check))
    return rows


def attempt(system, case, condition, action, check=None):
    """Run ``action()`` and classify it: refused (ValueError), detected (DivergenceError), or checked.

    ``check(result)`` returns ``(failures, summary)``; without it, finishing at all is the failure
    (the action was expected to be refused or stopped).
    """
    try:
        result = action()
    except ValueError as error:
        return Row(system, case, condition, "refused", str(error))
    except DivergenceError as error:
        return Row(system, case, condition, "detected", str(error))
    if check is None:
        return Row(system, case, condition, "SILENTLY WRONG", "accepted and ran without complaint")
    failures, summary = check(result)
    return Row(system, case, condition, _verdict(failures),
               summary + (f"; failed: {', '.join(failures)}" if failures else ""))


# -- law -----------------------------------------------------------------------------------------

def law_checks(law, case, rho):
    """(failures, summary) of the silently-wrong checks of a Frenning-type law on a ρ grid."""
    wall = rho * case.radius
    force = law.wall_force(wall)
    req = law.equivalent_radius(wall)
    failures = []
    if not np.all(np.isfinite(force)) or np.any(force < 0.0):
        failures.append("finite, >= 0")
    if np.any(np.diff(force) < -1e-12 * np.max(force)):  # the grid runs from rho = 1 down
        failures.append("monotone")
    volume0 = 4.0 * np.pi * case.radius**3 / 3.0
    J = (req / case.radius) ** 3
    contact_pressure = 2.0 * wall * force / (J * volume0)
    bulk_pressure = case.bulk_modulus * (1.0 - J)
    dense = (np.pi / 6.0) * (req / wall) ** 3 >= 1.0 - 1e-5
    plastic = (rho < 0.999) & ~dense
    residual = np.max(np.abs(contact_pressure[plastic] / bulk_pressure[plastic] - 1.0)) if plastic.any() else 0.0
    if residual > 1e-6:
        failures.append("(S-5)")
    bulk_force = 4.0 * wall**2 * case.bulk_modulus * (1.0 - 8.0 * wall**3 / volume0)
    # the exact bulk law down to J = 1/2; the Frenning law continues linearly below (its docs)
    exact_range = (8.0 * wall**3 / volume0) >= 0.5
    deep = dense & exact_range & (rho < 0.995 * rho[dense].max()) if dense.any() else dense
    bulk_error = np.max(np.abs(force[deep] / bulk_force[deep] - 1.0)) if deep.any() else 0.0
    if bulk_error > 1e-3:
        failures.append("bulk branch")
    density = (np.pi / 6.0) * (req / wall) ** 3
    return failures, f"D up to {min(density.max(), 1.0):.6f}, (S-5) residual {residual:.1e}, bulk-branch error {bulk_error:.1e}"


def tabulated_checks(law, case, rho):
    """(failures, summary) of :func:`law_checks` plus the tabulated law against its stated bound."""
    failures, summary = law_checks(law, case, rho)
    wall = rho * case.radius
    exact, fast = law.wall_force(wall), tabulate(law)
    bound = float(np.max(np.abs(fast.wall_force(wall) - exact)
                         / (fast.rtol * (np.abs(exact) + 1e-3 * case.force_scale))))
    if bound > 1.0:
        failures.append("tabulated bound")
    return failures, f"{summary}, tabulated error / bound {bound:.2f}"


def law_rows(calibrations):
    """The default law, calibrated Model A+G and the paper's constants on every case, ρ = 1 → 0.5; bad input."""
    rho = np.linspace(1.0, 0.5, 5001)
    rows = []
    a_g = calibrations["Model A+G"].parameters
    for case in HYDROSTATIC_CASES:
        for label, options in (("Model A+G calibrated", {"alpha": a_g["alpha"], "beta": a_g["beta"]}),
                               ("Model A+G α=3, β=1", {"alpha": 3.0, "beta": 1.0})):
            rows.append(attempt("law", case.label, f"{label}, ρ 1 → 0.5",
                                lambda options=options, case=case: FrenningLaw(
                                    case.E, case.nu, case.yield_stress, case.radius, pressure="hardness", **options),
                                lambda law, case=case: tabulated_checks(law, case, rho)))
        rows.append(attempt("law", case.label, f"{DEFAULT_LAW}, ρ 1 → 0.5",
                            lambda case=case: FrenningLaw(case.E, case.nu, case.yield_stress, case.radius),
                            lambda law, case=case: tabulated_checks(law, case, rho)))
    for label, build in (("ν = 0.5", lambda: FrenningLaw(10e9, 0.5, 100e6, RADIUS)),
                         ("α = 0", lambda: FrenningLaw(10e9, 0.3, 100e6, RADIUS, alpha=0.0, pressure="hardness")),
                         ("σy = −1", lambda: FrenningLaw(10e9, 0.3, -1.0, RADIUS)),
                         ("wall distance NaN",
                          lambda: FrenningLaw(10e9, 0.3, 100e6, RADIUS).wall_force(np.array([np.nan])))):
        rows.append(attempt("law", "input", label, build))
    return rows


# -- DEM -----------------------------------------------------------------------------------------

def lattice_run(law, target_density, dt_safety=0.5, dt=None, rate=200.0):
    """Compress a 3×3×3 simple-cubic lattice to the nominal density ``target_density``; the history."""
    from dem_mini import Compression, run, simple_cubic_packing

    packing = simple_cubic_packing(3, RADIUS, 2 * RADIUS)
    settings = {"dt_safety": dt_safety, "particle_density": 1000.0}
    if dt is not None:
        settings["dt"] = dt
    return run(packing, law, [Compression(to_density=target_density, rate=rate)], settings=settings,
               history_interval=20, control_interval=10, progress=False)


def lattice_checks(law, history):
    """(failures, summary): P = F(δ)/d², R_eq = R_eq,law, boundary work = 81 ∫F dδ."""
    reference = law if law.variant == "hydrostatic" else FrenningLaw(**(law.arguments | {"variant": "hydrostatic"}))
    spacing = 2 * RADIUS * np.exp(-history["strain_xx"])
    force = reference.force(2 * RADIUS - spacing)
    pressure_error = float(np.max(np.abs(history["pressure"] - force / spacing**2)) / np.max(force / spacing**2))
    overlap = np.linspace(0.0, 2 * RADIUS - spacing[-1], 4001)
    work = 81.0 * float(np.trapezoid(reference.force(overlap), overlap))
    work_error = abs(history["boundary_work"][-1] / work - 1.0)
    failures = [k for k, bad in (("P = F/d²", pressure_error > 1e-6), ("energy closure", work_error > 1e-3)) if bad]
    summary = f"max |P − F/d²|/P_max {pressure_error:.1e}, boundary work / 81∫F dδ − 1 = {work_error:.1e}"
    if "min_req_ratio" in history:
        req = reference.equivalent_radius(spacing / 2) / RADIUS
        req_error = float(np.max(np.abs(history["min_req_ratio"] - req)))
        summary += f", R_eq error {req_error:.1e}"
        if req_error > 1e-6:
            failures.append("R_eq")
    return failures, summary


def dem_rows(dem_runs=None):
    """Lattice to D = 0.999 at two adaptive factors, steps past the bound, and the random packing."""
    case = Case(0.3, 100e6)
    law = FrenningLaw(case.E, case.nu, case.yield_stress, case.radius)
    # the wall position where the law's current density D = V/(2w)³ reaches 0.999
    rho = np.linspace(0.83, 0.78, 5001)
    req = law.equivalent_radius(rho * RADIUS) / RADIUS
    rho_999 = float(rho[np.argmax((np.pi / 6.0) * (req / rho) ** 3 >= 0.999)])
    target = (np.pi / 6.0) / rho_999**3
    lattice = f"SC lattice to D = 0.999 (ρ = {rho_999:.4f})"
    check = lambda history: lattice_checks(law, history)
    rows = [attempt("DEM", case.label, f"{lattice}, adaptive dt factor {factor:g}",
                    lambda factor=factor: lattice_run(law, target, dt_safety=factor), check)
            for factor in (0.5, 1.0)]
    rows.append(attempt("DEM", case.label, f"{lattice}, adaptive dt factor 1.2",
                        lambda: lattice_run(law, target, dt_safety=1.2), check))
    bound = _initial_bound(law)
    for factor in (1.2, 0.9):
        rows.append(attempt("DEM", case.label,
                            f"{lattice}, fixed dt {factor:g} × bound at 0.1 % overlap ({factor * bound:.3g} s)",
                            lambda factor=factor: lattice_run(law, target, dt=factor * bound), check))
    if dem_runs:
        rows += random_packing_rows(dem_runs)
    return rows


def _initial_bound(law):
    from dem_mini import Simulation, simple_cubic_packing

    simulation = Simulation(simple_cubic_packing(3, RADIUS, 2 * RADIUS * 0.999), law, particle_density=1000.0)
    return math.sqrt(2.0 / simulation.max_stiffness_over_mass)


def random_packing_rows(dem_runs):
    """The error-vs-cost compactions at time-step factors 1 and 0.5 against the smallest factor."""
    from .dem_runs import pressure_density_error

    dt_rate = min(dem_runs, key=lambda key: key[1])[0]  # the time-step study's inertial number
    by_factor = {factor: run for (rate, factor), run in dem_runs.items() if rate == dt_rate}
    if not by_factor:
        return []
    smallest = min(by_factor)
    rows = []
    for factor in sorted(by_factor, reverse=True):
        if factor == smallest:
            continue
        history = by_factor[factor].history
        median, largest = pressure_density_error(history, by_factor[smallest].history)
        finite = all(np.all(np.isfinite(history[k])) for k in ("pressure", "relative_density"))
        n = by_factor[factor].directory.name.split("_")[1]
        tolerance = RANDOM_PACKING_TOLERANCE.get(int(n[1:]), 0.03)
        failures = [k for k, bad in ((f"P(D) within {tolerance:.0%}", largest > tolerance),
                                     ("finite", not finite)) if bad]
        rows.append(Row("DEM", f"random packing {n}", f"I = {dt_rate:g}, adaptive dt factor {factor:g}",
                        _verdict(failures), f"P(D) vs factor {smallest:g}: median {median:.2%}, max {largest:.2%}"))
    return rows


def matrix(quick_curves, calibrations, work_dir, out_dir, dem_runs=None, n=6, data_dir=None):
    """All rows (the ν = 0.49 FEM checks also on ``data_dir``'s curves); writes ``stability_matrix.csv``."""
    rows = fem_rows(quick_curves, work_dir, n, data_dir) + law_rows(calibrations) + dem_rows(dem_runs)
    write_csv(Path(out_dir) / "stability_matrix.csv", [r.as_dict() for r in rows])
    return rows
