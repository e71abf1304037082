"""Cost of a dem_mini step under the particle-state law against a Hertz step, and where it goes.

On ``bench_dem_laws``'s packing (8000 polydisperse spheres at D = 0.85, cached in ``--workdir``),
one numba thread, fixed cell, Cundall damping 0.7 and ``bench_dem_laws``' time step (the smallest
adaptive one of its laws). Figures are CPU time of the stepping thread (``time.thread_time``) per particle-step, so
that time spent descheduled on a busy machine does not count; each round times both laws once
(interleaved), and the table gives medians over ``--rounds`` rounds.

1. the step of each law and their ratio, the particle-state law at every ``--intervals`` value of
   ``state_interval`` (the full per-particle pass every k steps, the sides carried to first order
   between; 1 is the exact scheme; a tree whose Simulation has no ``state_interval`` times 1 only),
   each run over :data:`STATE_STEPS` steps (a multiple of every interval timed);
2. ``--phases``: the per-particle pass taken apart on the state after the warm-up, each stage
   run over every particle on its own (the planes and the cell volume carried forward; then
   + the contact facets; + one clipped volume at the previous free radius, or instead the free
   radius by Newton; + the strain fit; + Gurson's point; the whole force kernel), and the cell
   rebuild (every ``CELL_INTERVAL`` steps) and the dS/dR_eq refresh (every ``SLOPE_INTERVAL``);
3. ``--compare NAME=PATH ...``: parts 1-2 in a subprocess per source tree (``PYTHONPATH=PATH``,
   this module and ``bench_dem_laws`` from this checkout if PATH has none; e.g. an export of the
   branch point, ``git archive <commit> dem_contact dem_mini densecontact | tar -x -C runs/base``),
   the trees alternating invocation by invocation.

Run::

    python -m validation.benchmarks.bench_particle_state --workdir runs/bench_dem_laws --phases \\
        --compare base=runs/base branch=.
    python -m validation.benchmarks.bench_particle_state --workdir runs/bench_dem_laws --intervals 1,5,10,20
"""

import argparse
import inspect
import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import numba
import numpy as np

from dem_contact import _cell_kernels as cell
from dem_contact import _particle_state_kernels as kernels
from dem_contact import engine
from dem_mini import Simulation, _state_kernels

from . import bench_dem_laws

HERTZ_STEPS = 300
STATE_STEPS = 60
"""Timed steps of the particle-state law: a multiple of every interval timed by default (1, 5, 10, 20)."""
STAGES = ("planes, carried cell volume", "+ contact facets", "+ one clipped volume", "+ free radius (Newton)",
          "+ strain fit", "+ Gurson point", "whole force kernel")


def the_laws():
    """Hertz and the particle-state law of ``bench_dem_laws``."""
    every = bench_dem_laws.laws()
    return {name: every[name] for name in ("Hertz", "particle state")}


def step_cost(packing, law, dt, steps, **settings):
    """CPU microseconds per particle-step of ``steps`` steps after 20 warm-up steps, 1 thread."""
    sim = bench_dem_laws.warmed(packing, law, 1, dt, **settings)
    start = time.thread_time()
    sim.advance(steps)
    return (time.thread_time() - start) / steps / packing.n * 1e6


@numba.njit(cache=False)
def _stage(stage, params, table, s, radius, req, free, cell_volume, cell_open, lengths, adj_start, adj_other,
           facet_slot, reference_slot, max_planes):
    """One stage of the per-particle pass (index into :data:`STAGES`) over every particle."""
    polygons, counts, scratch, bases, inner, areas, omegas, facets, strain = engine.particle_state_work(max_planes)
    normals, distances, forces = np.empty((max_planes, 3)), np.empty(max_planes), np.empty(max_planes)
    total = 0.0
    for i in range(radius.shape[0]):
        count = _state_kernels._planes(s, radius, lengths, adj_start, adj_other, i, normals, distances)
        volume = cell_volume[i]
        for c in range(count):
            facets[c] = facet_slot[adj_start[i] + c]
            volume += facets[c] * (distances[c] - reference_slot[adj_start[i] + c])
        if stage == 0:
            total += volume
        elif stage == 6:
            total += kernels.state_forces(params, table, normals, distances, count, radius[i], req[i], free[i],
                                          volume, cell_open[i], facets, polygons, counts, scratch, bases, inner,
                                          areas, omegas, strain, forces)[0]
        else:
            particle = 4.0 * math.pi * req[i] ** 3 / 3.0
            reach = kernels.TOUCH_MARGIN * max(free[i], req[i])
            cell.contact_facets(normals, distances, count, reach, polygons, counts, scratch, bases, inner)
            if stage == 2:
                total += cell.clipped_volume(polygons, counts, inner, distances, count, free[i], areas, omegas)[0]
            elif stage >= 3:
                total += cell.free_radius(polygons, counts, inner, distances, count, particle, min(free[i], reach),
                                          areas, omegas)
            if stage == 4:
                total += kernels.strain_measures(normals, distances, count, radius[i], areas, strain)[0]
            elif stage == 5:
                porosity = 1.0 if cell_open[i] else 1.0 - particle / volume
                total += kernels.cell_stress(params, normals, distances, count, radius[i], porosity, areas, strain)[0]
    return total


def phases(packing, law, dt, rounds):
    """CPU microseconds per particle of each stage of :data:`STAGES`, and of the cell rebuild and the
    slope refresh per refresh (medians over ``rounds``)."""
    sim = bench_dem_laws.warmed(packing, law, 1, dt)
    sim.advance(10)
    fixed = (law.params, law.table, sim.s, sim.radius, sim.req, sim.free, sim.cell_volume, sim.cell_open,
             sim.lengths, sim.adj_start, sim.adj_other, sim.facet_slot, sim.reference_slot, sim.max_planes)

    # the slot arrays of the multi-rate pass, in a tree that has them
    slots = ((sim.pass_distance, sim.side_stiffness, 2.0 * law.E / (1.0 - law.nu**2), law.bulk_modulus)
             if hasattr(sim, "side_stiffness") else ())

    def timed_pass(refresh_cell, refresh_slope):
        copies = (sim.req.copy(), sim.free.copy(), sim.slope.copy(), sim.cell_volume.copy(), sim.cell_open.copy())
        start = time.thread_time()
        _state_kernels.particle_pass(law.params, law.table, sim.s, sim.radius, *copies, sim.lengths, sim.adj_start,
                                     sim.adj_other, sim.facet_slot.copy(), sim.reference_slot.copy(),
                                     sim.particle_blocks, refresh_cell, refresh_slope, sim.max_planes,
                                     sim.side_force.copy(), sim.side_area.copy(), *slots)
        return (time.thread_time() - start) / sim.n * 1e6

    for stage in range(len(STAGES)):
        _stage(stage, *fixed)
    samples = {name: [] for name in STAGES + ("pass", "pass + cell rebuild", "pass + slope refresh")}
    for _ in range(rounds):
        for stage, name in enumerate(STAGES):
            start = time.thread_time()
            _stage(stage, *fixed)
            samples[name].append((time.thread_time() - start) / sim.n * 1e6)
        samples["pass"].append(timed_pass(False, False))
        samples["pass + cell rebuild"].append(timed_pass(True, False))
        samples["pass + slope refresh"].append(timed_pass(False, True))
    return {name: float(np.median(values)) for name, values in samples.items()}


def cases(intervals):
    """Timed cases: name -> (law name, steps, Simulation settings); Hertz first, then the
    particle-state law at each of ``intervals`` (only 1 if this tree's Simulation has no
    ``state_interval``)."""
    if "state_interval" not in inspect.signature(Simulation).parameters:
        return {"Hertz": ("Hertz", HERTZ_STEPS, {}), "particle state": ("particle state", STATE_STEPS, {})}
    timed = {"Hertz": ("Hertz", HERTZ_STEPS, {})}
    for k in intervals:
        timed[state_case(k)] = ("particle state", STATE_STEPS, {"state_interval": k})
    return timed


def state_case(interval):
    """The name of the particle-state case at ``state_interval`` = ``interval``."""
    return "particle state" if interval == 1 else f"particle state, state_interval {interval}"


def worker(options):
    """Parts 1-2 in this process: a JSON line of per-round step costs and the phase medians."""
    numba.set_num_threads(1)
    packing = bench_dem_laws.dense_packing(options.n, Path(options.workdir))
    laws = the_laws()
    dt = bench_dem_laws.common_time_step(packing, bench_dem_laws.laws())  # bench_dem_laws' time step
    timed = cases(options.intervals)
    costs = {name: [] for name in timed}
    for _ in range(options.rounds):
        for name, (law_name, steps, settings) in timed.items():
            costs[name].append(step_cost(packing, laws[law_name], dt, steps, **settings))
    result = {"costs": costs, "dt": dt}
    if options.phases:
        result["phases"] = phases(packing, laws["particle state"], dt, options.rounds)
    return result


def print_tables(results):
    """The step table (and the phase table) of ``results``, tree name -> list of worker results."""
    print("| tree | case | step [us/particle] (min-max) | / Hertz step | / exact particle-state step | rounds |")
    print("|---|---|---|---|---|---|")
    for tree, runs in results.items():
        samples = {name: [value for run in runs for value in run["costs"][name]] for name in runs[0]["costs"]}
        hertz, exact = np.median(samples["Hertz"]), np.median(samples.get("particle state", [math.nan]))
        for name, values in samples.items():
            median = np.median(values)
            print(f"| {tree} | {name} | {median:.3f} ({min(values):.3f}-{max(values):.3f}) | {median / hertz:.1f}x | "
                  f"{median / exact:.3f} | {len(values)} |")
    if all("phases" in run for runs in results.values() for run in runs):
        print()
        print("Per-particle pass, CPU microseconds per particle (medians over the runs' medians):")
        print()
        print("| stage | " + " | ".join(results) + " |")
        print("|---|" + "---|" * len(results))
        for name in results[next(iter(results))][0]["phases"]:
            row = [np.median([run["phases"][name] for run in runs]) for runs in results.values()]
            print(f"| {name} | " + " | ".join(f"{value:.2f}" for value in row) + " |")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=8000)
    parser.add_argument("--rounds", type=int, default=3, help="interleaved rounds (per tree and invocation)")
    parser.add_argument("--workdir", default="runs/bench_dem_laws", help="packing cache (bench_dem_laws')")
    parser.add_argument("--phases", action="store_true", help="take the per-particle pass apart")
    parser.add_argument("--intervals", default=[1], type=lambda text: [int(k) for k in text.split(",")],
                        help="comma-separated state_interval values of the particle-state law (1)")
    parser.add_argument("--compare", nargs="*", default=[], help="NAME=PATH source trees, alternated")
    parser.add_argument("--invocations", type=int, default=3, help="subprocesses per tree with --compare")
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    options = parser.parse_args(argv)
    if options.worker:
        print(json.dumps(worker(options)))
        return
    print(f"# bench_particle_state on {os.cpu_count()} cores; load average before: {os.getloadavg()}")
    if not options.compare:
        print_tables({"this tree": [worker(options)]})
        return
    trees = dict(item.split("=", 1) for item in options.compare)
    workdir = str(Path(options.workdir).resolve())
    results = {name: [] for name in trees}
    for _ in range(options.invocations):
        for name, path in trees.items():
            command = [sys.executable, "-m", "validation.benchmarks.bench_particle_state", "--worker", "--n",
                       str(options.n), "--rounds", str(options.rounds), "--workdir", workdir, "--intervals",
                       ",".join(str(k) for k in options.intervals)]
            command += ["--phases"] if options.phases else []
            root = str(Path(path).resolve())
            python_path = os.pathsep.join((root, str(Path(__file__).resolve().parents[2])))  # this module if not in root
            output = subprocess.run(command, cwd=root, env={**os.environ, "PYTHONPATH": python_path}, check=True,
                                    capture_output=True, text=True).stdout
            results[name].append(json.loads(output.strip().splitlines()[-1]))
    print(f"packing: {options.n} spheres at D = 0.85 ({workdir}), dt = {results[name][0]['dt']:.4g} s, 1 thread, "
          f"{options.invocations} invocations per tree x {options.rounds} interleaved rounds")
    print()
    print_tables(results)
    print(f"load average at the end: {os.getloadavg()}")


if __name__ == "__main__":
    main()
