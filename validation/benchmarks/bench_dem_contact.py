"""Benchmark and figures of dem_contact: kernel throughput, R_eq-update stability, accuracy.

Run (heavy; never overlap with other benchmarks)::

    python -m validation.benchmarks.bench_dem_contact

Prints, from one run on this machine:

1. pair-force evaluations per second on one core for the exact per-particle-R_eq kernel, the exact
   hydrostatic (root-solving) kernel, the tabulated kernel and Hertz, each called through
   ``dem_contact.engine.pair_force`` inside one numba loop over the same contacts (and the tabulated
   law once more through the one-array ``engine.tabulated_pair_force``); medians of repeats, and
   ratios to Hertz (and the per-particle law with the cavity pressure model, exact and tabulated);
2. the R_eq update on a simple-cubic cell: fixed-point iteration (S' = 0) against the linearised
   update, from a cold start and along a gradual compression;
   then where the exact per-particle pair's time goes: the loop with the two divisions r / R_eq,
   plus the two stage-1 areas, plus the rest of both sides inlined into an FMA-contracted loop (so
   that the difference to ``engine.pair_force`` is the out-of-line call);
3. accuracy figures: the tabulated law against its stated bound, the bulk-switch effect, the
   docs/model.md §8.2 force table, and the largest stiffness of each variant.

Contacts: monodisperse pairs (R = 0.5 mm, E = 10 GPa, nu = 0.3, sigma_y = 100 MPa), 15 % of them
not touching (a neighbour list with a skin), the others at plane distances rho = r / R drawn as
1 - |N(0, 0.06)| clipped to [0.76, 1) (mostly small overlaps, a tail to full density). For the
per-particle law each contact's two particles carry different R_eq (their hydrostatic value with
a relative jitter of 1e-3), so both sides are evaluated; one more row gives both particles the
same R_eq, so that a pair is one side (the cost of a wall contact, or of a pair on the mid-plane).
"""

import os
import time

import numba
import numpy as np

from dem_contact import FrenningLaw, HertzLaw, engine, simple_cubic_updates, tabulate, tabulate_master_curve
from dem_contact.tabulated import PHI_FLOOR
from densecontact.io import environment
from dem_contact._frenning_kernels import parameter_tuple
from dem_contact._geometry_kernels import R_BAR_IMPINGEMENT, stage_one_area
from densecontact.numba_options import CONTRACT_OPTIONS, NUMBA_OPTIONS
from validation.law_timing import pair_force_loop

E, NU, SIGMA, RADIUS = 10e9, 0.3, 100e6, 0.5e-3
N_CONTACTS = 2_000_000
REPEATS = 9


@numba.njit(**NUMBA_OPTIONS)
def _tabulated_loop(law_id, params, table, distance, req_i, req_j, radius):
    """The same loop through the one-array entry ``engine.tabulated_pair_force``."""
    total = 0.0
    for k in range(distance.size):
        force, stiffness = engine.tabulated_pair_force(table, distance[k], radius, radius)
        total += force + 1e-9 * stiffness
    return total


@numba.njit(**NUMBA_OPTIONS)
def _divisions_only(distance, req_i, req_j, radius):
    """The floor of a two-sided pair: the loop, the overlap test and r / R_eq of both sides."""
    total = 0.0
    for k in range(distance.size):
        if distance[k] < 2.0 * radius:
            r = 0.5 * distance[k]
            total += min(r / req_i[k], 1.0) + min(r / req_j[k], 1.0)
    return total


@numba.njit(**CONTRACT_OPTIONS)
def _stage_one_areas(distance, req_i, req_j, radius):
    """The same plus the stage-1 contact area and slope of both sides (FMA, as the exact kernel)."""
    total = 0.0
    for k in range(distance.size):
        if distance[k] < 2.0 * radius:
            r = 0.5 * distance[k]
            for req in (req_i[k], req_j[k]):
                r_bar = r / req
                if R_BAR_IMPINGEMENT <= r_bar < 1.0:
                    area, slope = stage_one_area(1.0 - r_bar)
                    total += area + slope
    return total


@numba.njit(**CONTRACT_OPTIONS)
def _inlined_pair_loop(params, distance, req_i, req_j, radius):
    """The exact per-particle pair inlined into an FMA-contracted loop: no out-of-line call."""
    frozen = parameter_tuple(params, 0)
    total = 0.0
    for k in range(distance.size):
        if distance[k] < 2.0 * radius:
            force, stiffness, _, _ = engine._two_sided(
                engine.FRENNING_PARTICLE, frozen, distance[k], radius, radius, req_i[k], req_j[k]
            )
            total += force + 1e-9 * stiffness
    return total


def interleaved_times(calls):
    """Wall times [s] of each call over REPEATS rounds, interleaved so that load changes hit all alike.

    ``calls`` maps names to argument-free callables; each is called once first (compilation).
    """
    for call in calls.values():
        call()
    times = {name: [] for name in calls}
    for _ in range(REPEATS):
        for name, call in calls.items():
            start = time.perf_counter()
            call()
            times[name].append(time.perf_counter() - start)
    return times


def cost_breakdown(law, contacts, hertz_ns, exact_ns):
    """Where the exact per-particle pair's time goes (the same ``contacts`` as section 1)."""
    distance, req_i, req_j = contacts
    times = interleaved_times({
        "loop + overlap test + r / R_eq of both sides": lambda: _divisions_only(distance, req_i, req_j, RADIUS),
        "  + stage-1 area and slope of both sides": lambda: _stage_one_areas(distance, req_i, req_j, RADIUS),
        "  + the rest of both sides, inlined (no call)": lambda: _inlined_pair_loop(
            law.params, distance, req_i, req_j, RADIUS),
    })
    print("\n1b. where the exact per-particle pair's time goes (same contacts; cumulative, ns per pair)")
    for name, samples in times.items():
        ns = ns_median(np.median(samples))
        print(f"   {name:48s} {ns:9.2f}  ({ns / hertz_ns:.2f} x Hertz)")
    print(f"   {'  engine.pair_force (out of line, above)':48s} {exact_ns:9.2f}  ({exact_ns / hertz_ns:.2f} x Hertz)")


def _contacts(hydrostatic):
    rng = np.random.default_rng(2015)
    rho = np.clip(1.0 - np.abs(rng.normal(0.0, 0.06, N_CONTACTS)), 0.76, 1.0 - 1e-12)
    apart = rng.random(N_CONTACTS) < 0.15
    rho[apart] = 1.0 + 0.05 * rng.random(apart.sum())
    req = hydrostatic.equivalent_radius(rho * RADIUS)
    req_i = req * (1.0 + 1e-3 * rng.standard_normal(N_CONTACTS))
    req_j = req * (1.0 + 1e-3 * rng.standard_normal(N_CONTACTS))
    return 2.0 * rho * RADIUS, np.minimum(req_i, RADIUS), np.minimum(req_j, RADIUS)


def ns_median(seconds):
    return 1e9 * seconds / N_CONTACTS


def throughput():
    hydrostatic = FrenningLaw(E, NU, SIGMA, RADIUS)
    cavity = {"E": E, "nu": NU, "yield_stress": SIGMA, "radius": RADIUS, "pressure": "cavity"}
    table = tabulate(hydrostatic)
    laws = {
        "Hertz": HertzLaw(E, NU, RADIUS),
        "Frenning per-particle R_eq (exact)": FrenningLaw(E, NU, SIGMA, RADIUS, variant="particle"),
        "  the same, equal R_eq (one side per pair)": FrenningLaw(E, NU, SIGMA, RADIUS, variant="particle"),
        "Frenning per-particle R_eq (tabulated f)": tabulate_master_curve(hydrostatic),
        "Frenning per-particle, cavity pressure (exact)": FrenningLaw(**cavity, variant="particle"),
        "Frenning per-particle, cavity pressure (tab. f)": tabulate_master_curve(FrenningLaw(**cavity)),
        "Frenning hydrostatic (exact, root solve)": hydrostatic,
        "Frenning tabulated": table,
        "Frenning tabulated, tabulated_pair_force": table,
    }
    loops = {name: pair_force_loop for name in laws} | {
        "Frenning tabulated, tabulated_pair_force": _tabulated_loop
    }
    distance, req_i, req_j = _contacts(hydrostatic)
    contacts = {name: (distance, req_i, req_j) for name in laws}
    contacts["  the same, equal R_eq (one side per pair)"] = (distance, req_i, req_i)
    times = interleaved_times({
        name: (lambda law=law, loop=loops[name], arrays=contacts[name]:
               loop(law.law_id, law.params, law.table, *arrays, RADIUS))
        for name, law in laws.items()
    })
    hertz = np.median(times["Hertz"])
    print(f"\n1. pair_force throughput, one core, {N_CONTACTS} contacts, median of {REPEATS} repeats")
    print(f"   {'law':48s} {'ns/eval':>9s} {'evals/s':>10s} {'x Hertz':>8s}  (min..max ns)")
    for name, samples in times.items():
        median = np.median(samples)
        ns = 1e9 * np.array(samples) / N_CONTACTS
        rate = N_CONTACTS / median
        spread = f"({ns.min():.2f}..{ns.max():.2f})"
        print(f"   {name:48s} {ns_median(median):9.2f} {rate:10.3e} {median / hertz:8.2f}  {spread}")
    exact = "Frenning per-particle R_eq (exact)"
    cost_breakdown(laws[exact], (distance, req_i, req_j), ns_median(hertz), ns_median(np.median(times[exact])))
    return laws


def update_stability():
    print("\n2. R_eq update on a simple-cubic cell (per-particle variant), error |R_eq - (M-31) root| / R_p0")
    print(f"   {'case':22s} {'cold start rho=0.79, 80 updates':>34s} {'gradual 1 -> 0.77, 2300 steps':>32s}")
    print(f"   {'':22s} {'fixed-point':>16s} {'linearised':>17s} {'fixed-point':>15s} {'linearised':>16s}")
    for nu, sigma in [(0.3, 200e6), (0.3, 100e6), (0.45, 100e6), (0.49, 200e6)]:
        law = FrenningLaw(E, nu, sigma, RADIUS, variant="particle")
        cold = np.full(80, 0.79 * RADIUS)
        path = np.linspace(1.0, 0.77, 2301)[1:] * RADIUS
        row = []
        for walls in (cold, path):
            exact = law.equivalent_radius(walls)
            for linearised in (False, True):
                req = simple_cubic_updates(law, walls, RADIUS, linearised)
                error = np.abs(req - exact) / RADIUS
                row.append(error[-10:].max() if walls is cold else error.max())
        errors = f"{row[0]:16.2e} {row[1]:17.2e} {row[2]:15.2e} {row[3]:16.2e}"
        print(f"   nu={nu:<4} {sigma / 1e6:5.0f} MPa      {errors}")
    print("   (cold start: largest error over the last 10 updates; fixed-point = (M-36) with lagged forces)")


def table_accuracy():
    rng = np.random.default_rng(1)
    for options in ({}, {"hardening": False}, {"pressure": "cavity"}, {"nu": 0.49}):
        arguments = {"E": E, "nu": NU, "yield_stress": SIGMA, "radius": RADIUS} | options
        exact = FrenningLaw(**arguments)
        start = time.perf_counter()
        table = tabulate(exact)
        build = time.perf_counter() - start
        rho = rng.uniform(0.5, 1.0, 1_000_000)
        reference, reference_slope = exact._scaled(rho)
        tabulated, slope = table.scaled_force(rho)
        bound = np.max(np.abs(tabulated - reference) / (table.rtol * (np.abs(reference) + PHI_FLOOR)))
        slope_error = np.max(np.abs(slope - reference_slope) / (np.abs(reference_slope) + 1.0))
        print(
            f"   tabulated {str(options or 'defaults'):22s} rtol {table.rtol:.0e}: max error / bound = "
            f"{bound:.3f} (1e6 random rho), slope rel. error {slope_error:.1e}, {table.n_nodes} nodes, "
            f"built in {build:.2f} s"
        )


def switch_effect():
    """The bulk switch at 1 - D = 1e-6 against one at 1e-12, for the eight paper cases."""
    worst_force, worst_shift = 0.0, 0.0
    wall = np.linspace(0.99, 0.60, 3901) * RADIUS
    for nu in (0.3, 0.4, 0.45, 0.49):
        for sigma in (100e6, 200e6):
            default = FrenningLaw(E, nu, sigma, RADIUS)
            force = default.wall_force(wall)
            reference = FrenningLaw(E, nu, sigma, RADIUS, full_density_porosity=1e-12).wall_force(wall)
            scale = 4 * wall**2 * default.bulk_modulus * default.full_density_porosity
            worst_force = max(worst_force, np.max(np.abs(force - reference) / scale))
            shift = np.interp(force, reference, wall) - wall  # where the reference gives the same force
            worst_shift = max(worst_shift, np.max(np.abs(shift) / wall))
    print("   bulk switch at 1 - D = 1e-6 against 1e-12 (8 paper cases, rho = 0.99 ... 0.60):")
    print(f"     max |dF| / (4 r^2 kappa epsilon) = {worst_force:.3f}")
    print(
        f"     max shift of the wall distance at equal force, / r = {worst_shift:.2e} (epsilon/3 = 3.3e-07)"
    )


def note_table():
    note = {
        (0.3, 100e6): [24.05, 52.25, 90.06, 126.5, 146.8, 159.5, 184.6, 232.2, 306.5, 475.0, 632.9],
        (0.4, 100e6): [24.53, 53.51, 93.16, 134.0, 159.1, 185.2, 259.5, 425.7, 607.1, 949.8, 1266],
        (0.49, 200e6): [49.85, 109.1, 191.7, 282.4, 351.5, 561.3, 2363, 4253, 6071, 9498, 12657],
    }
    rho = np.array([0.95, 0.90, 0.85, 0.82, 0.81, 0.805, 0.80, 0.795, 0.79, 0.78, 0.77])
    deviation = max(
        np.max(np.abs(FrenningLaw(E, nu, s, RADIUS, pressure="hardness").wall_force(rho * RADIUS) / v - 1))
        for (nu, s), v in note.items()
    )
    print(
        f"   docs/model.md §8.2 wall forces (3 of 8 rows; all 8 in the tests): max rel. deviation {deviation:.1e}"
    )


def stiffness(laws):
    print("   largest stiffness dF/d(delta) of a wall contact, R = 0.5 mm (engines: critical time step):")
    soft = FrenningLaw(E, NU, SIGMA, RADIUS, variant="particle", full_density_porosity=1e-3)
    rows = {
        "per-particle R_eq": laws["Frenning per-particle R_eq (exact)"].max_stiffness,
        "per-particle, full_density_porosity=1e-3": soft.max_stiffness,
        "hydrostatic (and tabulated)": laws["Frenning hydrostatic (exact, root solve)"].max_stiffness,
        "Hertz at delta = 0.2 R (for scale)": float(laws["Hertz"].wall_stiffness(0.8 * RADIUS)),
    }
    for name, value in rows.items():
        print(f"     {name:42s} {value:.3e} N/m")


def main():
    print("bench_dem_contact:", environment())
    print("load average before:", os.getloadavg())
    laws = throughput()
    print("load average after throughput:", os.getloadavg())
    update_stability()
    print("\n3. accuracy")
    table_accuracy()
    switch_effect()
    note_table()
    stiffness(laws)
    print("\nload average at end:", os.getloadavg())


if __name__ == "__main__":
    main()
