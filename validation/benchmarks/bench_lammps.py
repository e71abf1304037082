"""Throughput of the LAMMPS plug-in beside dem_mini on the same dense packing, law and time step.

The packing (default 8000 spheres, mean radius 50 um, 10 % polydispersity) is compressed once by
dem_mini with the tabulated Frenning law to D = 0.85 and cached in ``--workdir``. On that state,
each engine runs ``--steps`` steps of a fixed cell with dem_mini's default Cundall damping (0.7) and
a fixed time step: dem_mini on 1 and 2 numba threads, LAMMPS (``lmp`` of the PyPI wheel, the input
that :mod:`dem_mini.lammps` writes) on 1 and 2 MPI ranks, for the Hertz law and both Frenning
variants (tabulated hydrostatic; per-particle R_eq). Figures are particle-steps per second:
medians of ``--repeats`` interleaved rounds (each round runs every engine once, so a drift of the
machine's load hits all), with min-max and the load average.

Run under the heavy-compute lock::

    python -m validation.benchmarks.bench_lammps
"""

import argparse
import os
import re
import time
from pathlib import Path

import numba
import numpy as np

from dem_contact import FrenningLaw, HertzLaw, tabulate
from dem_contact.lammps import build_plugin, run_lammps, write_law_file
from dem_mini import Hold, Packing, Simulation, compress, lammps, random_packing, write_lammps_data

RADIUS = 50e-6
PARTICLE_DENSITY = 1500.0
DT = 5e-9
DAMPING = 0.7


def laws():
    """The laws timed: name -> law."""
    material = {"E": 10e9, "nu": 0.3, "yield_stress": 200e6, "radius": RADIUS}
    return {"Hertz (dc/hertz)": HertzLaw(E=10e9, nu=0.3, radius=RADIUS),
            "Frenning tabulated (dc/frenning/table)": tabulate(FrenningLaw(**material)),
            "Frenning per-particle R_eq (dc/frenning/particle)": FrenningLaw(**material, variant="particle")}


def dense_packing(n, workdir):
    """A polydisperse packing compressed by dem_mini (tabulated Frenning, rate 4000/s, dt 1e-8 s)
    to D = 0.85, cached."""
    path = workdir / f"dense_{n}.npz"
    if not path.exists():
        loose = random_packing(n, RADIUS, 0.6, seed=1, polydispersity=0.1)
        law = laws()["Frenning tabulated (dc/frenning/table)"]
        compress(loose, law, 0.85, workdir / f"make_{n}", rate=4000.0, dt=1e-8, resume=True,
                 particle_density=PARTICLE_DENSITY, progress=False, history_interval=5000)
        Packing.load(workdir / f"make_{n}" / "final_packing.npz").save(path)
    return Packing.load(path)


def time_step(packing, law):
    """``DT``, or dem_mini's choice (half its stability bound) where the law is stiffer on this state:
    the per-particle law restarts from R_eq = R_0 on a packing made with the hydrostatic one."""
    return min(DT, Simulation(packing, law, particle_density=PARTICLE_DENSITY).dt)


def time_dem_mini(packing, law, threads, steps, dt):
    """Particle-steps/s of ``steps`` steps of a fixed cell on ``threads`` numba threads."""
    numba.set_num_threads(threads)
    sim = Simulation(packing, law, particle_density=PARTICLE_DENSITY, local_damping=DAMPING, dt=dt)
    sim.advance(20)  # compile, warm caches
    start = time.perf_counter()
    sim.advance(steps)
    return packing.n * steps / (time.perf_counter() - start)


def lammps_input(directory, packing, law, plugin, steps, dt):
    """The runner's input for a 20-step warm-up and a ``steps``-step hold (stop checks at the end only)."""
    write_lammps_data(directory / "data.packing", packing, PARTICLE_DENSITY)
    write_law_file(directory / "law.dclaw", law)
    never = 1e-300  # unbalanced-force ratio: the holds run their full length
    stages = [Hold(max_steps=20, unbalanced_force_ratio=never), Hold(max_steps=steps, unbalanced_force_ratio=never)]
    return lammps.lammps_input(packing, law, stages, plugin, dt=dt, particle_density=PARTICLE_DENSITY,
                               local_damping=DAMPING, history_interval=steps, control_interval=steps)


def time_lammps(directory, text, ranks):
    """Particle-steps/s of the last ``run`` of the input on ``ranks`` MPI ranks."""
    screen = run_lammps(text, directory, ranks=ranks)
    seconds, steps, atoms = re.findall(r"Loop time of ([\d.eE+-]+) on \d+ procs for (\d+) steps with (\d+) atoms",
                                       screen)[-1]
    return int(atoms) * int(steps) / float(seconds)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=8000)
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--workdir", default="runs/bench_lammps", help="packing cache and LAMMPS inputs")
    options = parser.parse_args(argv)
    workdir = Path(options.workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    print(f"# bench_lammps on {os.cpu_count()} cores; load average before: {os.getloadavg()}")
    packing = dense_packing(options.n, workdir)
    plugin = build_plugin()
    state = Simulation(packing, laws()["Frenning tabulated (dc/frenning/table)"], particle_density=PARTICLE_DENSITY,
                       dt=DT).measure()
    print(f"packing: {packing.n} spheres, mean radius {RADIUS:g} m, polydispersity 0.1, D = "
          f"{packing.relative_density:.4f}, Z = {state['coordination']:.2f}; dt = {DT:g} s (unless stated), Cundall damping "
          f"{DAMPING}, fixed cell, {options.steps} steps; median of {options.repeats} interleaved rounds")
    print(f"plug-in: {plugin}")
    engines = [(f"dem_mini, {t} thread{'s' * (t > 1)}", "dem_mini", t) for t in (1, 2)]
    engines += [(f"LAMMPS plug-in, {r} rank{'s' * (r > 1)}", "lammps", r) for r in (1, 2)]
    rows = []
    for law_name, law in laws().items():
        directory = workdir / law.name
        directory.mkdir(exist_ok=True)
        dt = time_step(packing, law)
        text = lammps_input(directory, packing, law, plugin, options.steps, dt)
        samples = {name: [] for name, _, _ in engines}
        for _ in range(options.repeats):
            for name, kind, workers in engines:
                rate = (time_dem_mini(packing, law, workers, options.steps, dt) if kind == "dem_mini"
                        else time_lammps(directory, text, workers))
                samples[name].append(rate)
        medians = {name: float(np.median(values)) for name, values in samples.items()}
        for name, values in samples.items():
            rows.append((law_name + ("" if dt == DT else f", dt = {dt:.3g} s"), name, medians[name], min(values),
                         max(values), medians[name] / medians["dem_mini, 1 thread"]))
            print(f"  {law_name}, {name}: {medians[name] / 1e6:.2f} Mparticle-step/s")
        print(f"{law_name}: done (load average {os.getloadavg()})")
    print(f"load average after timing: {os.getloadavg()}")
    print()
    print("| law | engine | Mparticle-step/s (median) | min-max | vs dem_mini 1 thread |")
    print("|---|---|---|---|---|")
    for law_name, name, median, low, high, ratio in rows:
        print(f"| {law_name} | {name} | {median / 1e6:.2f} | {low / 1e6:.2f}-{high / 1e6:.2f} | {ratio:.2f}x |")


if __name__ == "__main__":
    main()
