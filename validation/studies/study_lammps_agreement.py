"""Agreement of LAMMPS (densecontact plug-in) with dem_contact and dem_mini.

Part 1, the law. Forces of isolated pairs computed by LAMMPS ``run 0`` with each plug-in pair
style against dem_contact's numba engine at the same distances (400 pairs, radii 0.6-1.4 R, half
of them equal, distinct R_eq for the per-particle law, plus its R_eq update), and the
interpolation error of a ``pair_style table`` export, stated by ``write_pair_table`` and measured
through LAMMPS against the exact law.

Part 2, the experiment. One random packing (default 2000 spheres, mean radius 50 um, 10 %
polydispersity, D0 = 0.60) is compressed isotropically at a constant true strain rate to D = 0.95
by dem_mini (2 numba threads) and by LAMMPS with the plug-in on ``mpirun -np 2`` (and on 1 rank:
two runs of one code, which differ by round-off only, show how far two realisations of the same
experiment drift apart), with the same law, time step, skin and damping (dem_mini's Cundall rule
and coefficient 0.7; the plug-in's ``fix dc/damping``). Laws: the tabulated Frenning law
(``dc/frenning/table``) and the per-particle R_eq variant (``dc/frenning/particle``).

Metric: both engines write a history row at the same steps, where they have the same cell, hence
the same mass-based relative density D (to round-off). The agreement is the largest relative
pressure difference max |P_LAMMPS - P_dem_mini| / P_dem_mini over the rows with 0.70 <= D <= 0.95;
printed beside it: its mean, the same maximum for the curves averaged over bins of dD = 0.01 and
over 0.75 <= D <= 0.95 (away from jamming, where P is small and fluctuates most), and the same
figures for LAMMPS on 1 against 2 ranks, the scatter between two realisations of one experiment.

Run (a long production run, tens of minutes: niced and resumable, finished runs in ``--out`` are
reused)::

    nice -n 15 python -m validation.studies.study_lammps_agreement --out runs/lammps_agreement
"""

import argparse
import os
import time
from pathlib import Path

import numba
import numpy as np

from dem_contact import FrenningLaw, HertzLaw, tabulate
from dem_contact.lammps import (build_plugin, engine_pair_forces, lammps_pair_forces, sweep_pairs,
                                write_pair_table)
from dem_mini import Packing, compress, lammps, random_packing

WINDOW = (0.70, 0.95)
BIN = 0.01


def material(radius):
    return {"E": 10e9, "nu": 0.3, "yield_stress": 200e6, "radius": radius}


def laws(radius):
    """The laws of part 2: short name -> (description, law)."""
    return {"table": ("Frenning, tabulated (dc/frenning/table)", tabulate(FrenningLaw(**material(radius)))),
            "particle": ("Frenning, per-particle R_eq (dc/frenning/particle)",
                         FrenningLaw(**material(radius), variant="particle"))}


# -- part 1 ----------------------------------------------------------------------------------

def law_identity(plugin, radius, workdir, n=400):
    """Rows (pair style, pairs, max relative force difference, max relative R_eq difference)."""
    rng = np.random.default_rng(7)
    cases = {"dc/hertz": (HertzLaw(E=10e9, nu=0.3, radius=radius), 0.55),
             "dc/frenning": (FrenningLaw(**material(radius)), 0.70),
             "dc/frenning/table": (tabulate(FrenningLaw(**material(radius))), 0.70),
             "dc/frenning/particle": (FrenningLaw(**material(radius), variant="particle"), 0.70)}
    rows = []
    for style, (law, low) in cases.items():
        radius_i, radius_j, distance = sweep_pairs(n, radius, low, seed=len(style))
        req_i, req_j = radius_i.copy(), radius_j.copy()
        if law.uses_equivalent_radius:
            req_i, req_j = radius_i * rng.uniform(0.97, 1.0, n), radius_j * rng.uniform(0.97, 1.0, n)
        sweep = lammps_pair_forces(law, distance, radius_i, radius_j, req_i, req_j, plugin=plugin,
                                   directory=workdir / style.replace("/", "_"))
        reference = engine_pair_forces(law, sweep.distance, radius_i, radius_j, req_i, req_j)
        touching = reference.force > 0
        force_error = float(np.max(np.abs(sweep.force - reference.force)[touching] / reference.force[touching]))
        new = np.concatenate([reference.req_i, reference.req_j])
        req_error = (float(np.max(np.abs(np.concatenate([sweep.req_i, sweep.req_j]) - new) / new))
                     if law.uses_equivalent_radius else None)
        rows.append((style, int(touching.sum()), force_error, req_error))
    return rows


def table_error(radius, workdir, points=10000):
    """(stated max relative error, the same measured through LAMMPS at 2000 random distances)."""
    law = FrenningLaw(**material(radius))
    table = write_pair_table(workdir / "frenning.table", law, points)
    distance = np.random.default_rng(8).uniform(table.min_distance, table.cutoff, 2000)
    sweep = lammps_pair_forces(law, distance, radius, radius, pair_commands=table.commands, directory=workdir)
    exact = law.force(2 * radius - sweep.distance)
    significant = exact >= 1e-3 * law.force(2 * radius - table.min_distance)
    measured = float(np.max(np.abs(sweep.force - exact)[significant] / exact[significant]))
    return table, measured


# -- part 2 ----------------------------------------------------------------------------------

def _matched(reference, other):
    steps, ours, theirs = np.intersect1d(reference["step"], other["step"], return_indices=True)
    density = reference["relative_density"][ours]
    if np.max(np.abs(density - other["relative_density"][theirs])) > 1e-9:
        raise RuntimeError("the two runs are not at the same density at the same step")
    return density, reference["pressure"][ours], other["pressure"][theirs]


def agreement(reference, other, window=WINDOW, bin_width=BIN):
    """(max, mean) of |P_other - P_ref| / P_ref over common rows with D in ``window``, the max for
    the curves averaged over bins of ``bin_width`` in D, and the number of rows."""
    density, p_ref, p_other = _matched(reference, other)
    keep = (density >= window[0]) & (density <= window[1] * (1 + 1e-12))
    ratio = np.abs(p_other[keep] - p_ref[keep]) / p_ref[keep]
    bins = np.minimum(((density[keep] - window[0]) / bin_width).astype(int),
                      int(round((window[1] - window[0]) / bin_width)) - 1)
    binned = [abs(p_other[keep][bins == b].mean() / p_ref[keep][bins == b].mean() - 1.0) for b in np.unique(bins)]
    return float(ratio.max()), float(ratio.mean()), float(max(binned)), int(keep.sum())


def _timed(directory, run):
    """Run (continuing or reusing a run in ``directory``); return (history, wall seconds of the run
    that finished it)."""
    stamp = directory / "wall_seconds.txt"
    if stamp.exists():
        return run(resume=True), float(stamp.read_text())
    start = time.perf_counter()
    history = run(resume=True)
    wall = time.perf_counter() - start
    stamp.write_text(f"{wall:.3f}\n")
    return history, wall


def experiment(packing, law, tag, out, plugin, options):
    """dem_mini and LAMMPS (2 and 1 ranks) on one law: histories and wall times."""
    common = {"rate": options.rate, "history_interval": options.history_interval, "particle_density": 1500.0,
              "dt": options.dt}
    numba.set_num_threads(2)
    mini = _timed(out / f"{tag}_dem_mini", lambda resume: compress(
        packing, law, options.to_density, out / f"{tag}_dem_mini", resume=resume, progress=False, **common))
    runs = {}
    for ranks in (2, 1):
        directory = out / f"{tag}_lammps_{ranks}"
        runs[ranks] = _timed(directory, lambda resume, ranks=ranks, directory=directory: lammps.compress(
            packing, law, options.to_density, directory, ranks=ranks, plugin=plugin, resume=resume, **common))
    return mini, runs


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=2000)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--polydispersity", type=float, default=0.1)
    parser.add_argument("--radius", type=float, default=50e-6)
    parser.add_argument("--rate", type=float, default=1000.0, help="true strain rate per axis [1/s]")
    parser.add_argument("--dt", type=float, default=5e-9, help="time step [s], both engines and laws")
    parser.add_argument("--to-density", type=float, default=0.95)
    parser.add_argument("--history-interval", type=int, default=200)
    parser.add_argument("--laws", default="table,particle", help="comma-separated: table, particle")
    parser.add_argument("--skip-law-check", action="store_true", help="only part 2")
    parser.add_argument("--out", default="runs/lammps_agreement", help="run directories (reused)")
    options = parser.parse_args(argv)
    if not options.to_density > WINDOW[0] + 0.05:
        parser.error(f"--to-density must exceed {WINDOW[0] + 0.05:g}: the pressures are compared over "
                     f"D in [{WINDOW[0]:g}, {WINDOW[1]:g}] (and from {WINDOW[0] + 0.05:g}), got {options.to_density:g}")
    out = Path(options.out)
    out.mkdir(parents=True, exist_ok=True)
    print(f"# study_lammps_agreement on {os.cpu_count()} cores; load average {os.getloadavg()}")
    plugin = build_plugin()
    print(f"plug-in: {plugin}")

    if not options.skip_law_check:
        print("\n## 1. The law through LAMMPS (run 0 on isolated pairs) against dem_contact's engine\n")
        print("| pair style | touching pairs | max relative force difference | max relative R_eq difference |")
        print("|---|---|---|---|")
        for style, count, force_error, req_error in law_identity(plugin, options.radius, out / "law_check"):
            req = "-" if req_error is None else f"{req_error:.2g}"
            print(f"| {style} | {count} | {force_error:.2g} | {req} |")
        table, measured = table_error(options.radius, out / "table_check")
        print(f"\npair_style table export (Frenning hydrostatic, {table.n_points} points, r in "
              f"[{table.min_distance:.6g}, {table.cutoff:.6g}] m): stated max relative force error "
              f"{table.max_relative_error:.3g} (where F >= 1e-3 F_max), measured through LAMMPS at 2000 random "
              f"distances {measured:.3g}")

    packing_path = out / f"packing_{options.n}_{options.seed}.npz"
    if not packing_path.exists():
        random_packing(options.n, options.radius, 0.6, seed=options.seed,
                       polydispersity=options.polydispersity).save(packing_path)
    packing = Packing.load(packing_path)
    print(f"\n## 2. Compaction to D = {options.to_density}: dem_mini against LAMMPS\n")
    print(f"packing: {packing.n} spheres, mean radius {options.radius:g} m, polydispersity "
          f"{options.polydispersity}, D0 = {packing.relative_density:.4f}; rate {options.rate:g} 1/s, "
          f"dt {options.dt:g} s, rho_s 1500 kg/m^3, Cundall damping 0.7")
    rows = []
    for tag in options.laws.split(","):
        name, law = laws(options.radius)[tag]
        (mini, mini_wall), runs = experiment(packing, law, law.name, out, plugin, options)
        worst, mean, binned, count = agreement(mini, runs[2][0])
        above_jamming = agreement(mini, runs[2][0], window=(WINDOW[0] + 0.05, WINDOW[1]))[0]
        floor, floor_mean, floor_binned, _ = agreement(runs[1][0], runs[2][0])
        rows.append((name, worst, mean, binned, above_jamming, count, floor, floor_mean, floor_binned,
                     mini["pressure"][-1],
                     runs[2][0]["pressure"][-1], mini["relative_density"][-1], mini_wall, runs[2][1], runs[1][1],
                     int(mini["step"][-1])))
        print(f"{name}: done (load average {os.getloadavg()})")
    print()
    print("| law | dem_mini vs LAMMPS 2 ranks: max / mean rel. dP, D in [0.70, 0.95] | max, dD = 0.01 bins "
          "| max, D in [0.75, 0.95] | rows | LAMMPS 1 vs 2 ranks: max / mean | max, bins "
          "| P(D_end) dem_mini / LAMMPS | D_end | wall: dem_mini 2 thr / LAMMPS 2 ranks / 1 rank | steps |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for (name, worst, mean, binned, above_jamming, count, floor, floor_mean, floor_binned, p_mini, p_lmp, d_end,
         w_mini, w2, w1, steps) in rows:
        print(f"| {name} | {100 * worst:.2f} % / {100 * mean:.2f} % | {100 * binned:.2f} % | "
              f"{100 * above_jamming:.2f} % | {count} | "
              f"{100 * floor:.2f} % / {100 * floor_mean:.2f} % | {100 * floor_binned:.2f} % | {p_mini:.4g} / "
              f"{p_lmp:.4g} Pa | {d_end:.4f} | {w_mini:.0f} s / {w2:.0f} s / {w1:.0f} s | {steps} |")
    print(f"\nload average at the end: {os.getloadavg()} (wall times of a shared machine; throughput: "
          "validation/benchmarks/bench_lammps.py)")


if __name__ == "__main__":
    main()
