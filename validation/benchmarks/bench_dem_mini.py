"""Benchmark of dem_mini against LAMMPS on the same dense packing, law and time step.

Prints, side by side from one run on this machine:

1. particle-steps per second of dem_mini (frictionless Hertz, no damping, fixed dt) on 1 and 2
   numba threads, and of LAMMPS (PyPI ``lammps[mpi]`` wheel, ``lmp``) on 1 and 2 MPI ranks with
   ``pair_style granular`` (``hertz/material``, no damping, no tangential force: the like-for-like
   law, size-aware like dem_mini) and ``pair_style table`` (the same monodisperse Hertz force
   tabulated, LAMMPS's fastest path for it, not size-aware), with the initial virial pressures as
   a cross-check of the physics;
2. the cost of the Frenning law relative to Hertz on the same packing (when ``dem_contact`` has it);
3. the wall time to compress 10 000 particles from D = 0.60 to 0.95 on 2 threads.

Run under the heavy-compute lock::

    python -m validation.benchmarks.bench_dem_mini

Timings are medians of ``--repeats`` runs; the load average is printed next to them.
"""

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numba
import numpy as np

import dem_contact
from dem_contact import HertzLaw
from dem_mini import Packing, Simulation, compress, random_packing, write_lammps_data

RADIUS = 0.5e-3
DENSITY = 1000.0
E_MODULUS, NU = 1e9, 0.3
DT = 2e-7
PACKING_DENSITY = 0.654


def dense_packing(n, workdir):
    """A dense frictionless Hertz packing (D = 0.654) made by dem_mini, cached in ``workdir``."""
    path = workdir / f"dense_{n}.npz"
    if not path.exists():
        loose = random_packing(n, RADIUS, 0.6, seed=1)
        law = HertzLaw(E=E_MODULUS, nu=NU, radius=RADIUS)
        compress(loose, law, PACKING_DENSITY, workdir / f"make_{n}", particle_density=DENSITY,
                 hold_unbalanced_force_ratio=1e-2, progress=False)
        Packing.load(workdir / f"make_{n}" / "final_packing.npz").save(path)
    return Packing.load(path)


def time_dem_mini(packing, law, threads, steps):
    """Particle-steps/s of ``steps`` NVE steps (fixed dt, no damping) on ``threads`` threads."""
    numba.set_num_threads(threads)
    sim = Simulation(packing, law, particle_density=DENSITY, local_damping=0.0, dt=DT)
    sim.advance(20)  # compile / warm caches
    start = time.perf_counter()
    sim.advance(steps)
    return packing.n * steps / (time.perf_counter() - start)


def write_lammps_inputs(workdir, packing, steps):
    """Data file, Hertz table and the two LAMMPS inputs (granular, table) for the benchmark."""
    write_lammps_data(workdir / "data.packing", packing, DENSITY)
    e_pair = E_MODULUS / (2.0 * (1.0 - NU**2))
    stiffness = 4.0 / 3.0 * e_pair * np.sqrt(RADIUS / 2.0)
    r = np.linspace(1.6 * RADIUS, 2.0 * RADIUS, 2000)
    overlap = 2.0 * RADIUS - r
    lines = ["HERTZ", f"N {r.size} R {r[0]:.17g} {r[-1]:.17g}", ""]
    lines += [f"{k} {rk:.17g} {0.4 * stiffness * ok**2.5:.17g} {stiffness * ok**1.5:.17g}"
              for k, (rk, ok) in enumerate(zip(r, overlap), start=1)]
    (workdir / "hertz.table").write_text("\n".join(lines) + "\n")
    skin = 0.1 * 2.0 * RADIUS  # dem_mini's default skin: 0.1 mean diameter
    common = f"""units si
atom_style sphere
boundary p p p
read_data data.packing
neighbor {skin:.17g} bin
neigh_modify delay 0 every 1 check yes
timestep {DT:.17g}
fix 1 all nve
compute virial all pressure NULL virial
thermo_style custom step c_virial
thermo {steps}
"""
    granular = ("newton off\ncomm_modify vel yes\n" + common
                + f"pair_style granular\npair_coeff * * hertz/material {E_MODULUS:.17g} 0.0 {NU} "
                  "tangential linear_nohistory 0.0 0.0\n")
    table = common + f"pair_style table linear 2000\npair_coeff 1 1 hertz.table HERTZ {2 * RADIUS:.17g}\n"
    for name, text in (("granular", granular), ("table", table)):
        (workdir / f"in.{name}").write_text(text + f"run 20\nrun {steps}\n")


def time_lammps(workdir, style, ranks):
    """Particle-steps/s of one LAMMPS run and the initial virial pressure [Pa] it reports."""
    binary = Path(sys.executable).parent
    command = [str(binary / "lmp"), "-in", f"in.{style}", "-log", "none", "-screen", "screen.txt"]
    if ranks > 1:
        command = [str(binary / "mpirun"), "-np", str(ranks)] + command
    subprocess.run(command, cwd=workdir, check=True, capture_output=True)
    screen = (workdir / "screen.txt").read_text()
    loops = re.findall(r"Loop time of ([\d.eE+-]+) on \d+ procs for (\d+) steps with (\d+) atoms", screen)
    seconds, steps, atoms = loops[-1]
    pressure = float(re.search(r"^\s*0\s+([-\d.eE+]+)\s*$", screen, re.MULTILINE).group(1))
    return int(atoms) * int(steps) / float(seconds), pressure


def frenning_laws(radius):
    """The Frenning law of dem_contact, both engine variants ({} while it is not there)."""
    cls = getattr(dem_contact, "FrenningLaw", None)
    if cls is None:
        return {}
    return {f"Frenning ({variant})": cls(E=10e9, nu=0.3, yield_stress=200e6, radius=radius, variant=variant)
            for variant in ("hydrostatic", "particle")}


def compression_wall_time(n, law, threads):
    """Wall time [s] and steps of compressing n particles from D = 0.60 to 0.95 at I = 1e-3."""
    numba.set_num_threads(threads)
    loose = random_packing(n, 50e-6, 0.6, seed=1)
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        history = compress(loose, law, 0.95, tmp, particle_density=1500.0, progress=False,
                           history_interval=5000)
        return time.perf_counter() - start, history


def main(argv=None):
    args = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    args.add_argument("--n", type=int, default=8000)
    args.add_argument("--steps", type=int, default=5000)
    args.add_argument("--repeats", type=int, default=3)
    args.add_argument("--compress-n", type=int, default=10000)
    args.add_argument("--workdir", default=None, help="keep inputs here (default: a temporary directory)")
    args.add_argument("--skip-lammps", action="store_true")
    options = args.parse_args(argv)
    if options.workdir is None:
        with tempfile.TemporaryDirectory(prefix="bench_dem_mini-") as tmp:
            return benchmark(options, Path(tmp))
    Path(options.workdir).mkdir(parents=True, exist_ok=True)
    return benchmark(options, Path(options.workdir))


def benchmark(options, workdir):
    """Run and print every figure of the benchmark, with inputs kept in ``workdir``."""
    print(f"# bench_dem_mini on {os.cpu_count()} cores; load average before: {os.getloadavg()}")

    packing = dense_packing(options.n, workdir)
    hertz = HertzLaw(E=E_MODULUS, nu=NU, radius=RADIUS)
    initial = Simulation(packing, hertz, particle_density=DENSITY, local_damping=0.0, dt=DT).measure()
    print(f"packing: {packing.n} spheres, d = {2 * RADIUS * 1e3:g} mm, D = {packing.relative_density:.4f}, "
          f"Z = {initial['coordination']:.3f}; Hertz E = {E_MODULUS:g} Pa, nu = {NU}, dt = {DT:g} s, "
          f"{options.steps} steps; engines interleaved, median of {options.repeats} rounds")
    print(f"initial virial pressure: dem_mini {initial['pressure']:.6e} Pa")
    engines = {f"dem_mini, {t} thread{'s' * (t > 1)}": ("dem_mini", t) for t in (1, 2)}
    if not options.skip_lammps and shutil.which("lmp", path=str(Path(sys.executable).parent)):
        write_lammps_inputs(workdir, packing, options.steps)
        for style in ("granular", "table"):
            for ranks in (1, 2):
                engines[f"LAMMPS pair {style}, {ranks} rank{'s' * (ranks > 1)}"] = (style, ranks)
    samples = {name: [] for name in engines}
    pressures = {}
    for _ in range(options.repeats):  # one round times every engine once, so load drifts hit all
        for name, (kind, workers) in engines.items():
            if kind == "dem_mini":
                samples[name].append(time_dem_mini(packing, hertz, workers, options.steps))
            else:
                rate, pressures[kind] = time_lammps(workdir, kind, workers)
                samples[name].append(rate)
    for style, pressure in pressures.items():
        print(f"initial virial pressure: LAMMPS pair {style} {pressure:.6e} Pa")
    rows = [(name, float(np.median(values)), float(np.min(values)), float(np.max(values)))
            for name, values in samples.items()]
    lammps = {engines[name]: rate for name, rate, _, _ in rows if engines[name][0] != "dem_mini"}
    print(f"load average after timing: {os.getloadavg()}")
    print()
    print("| engine | Matom-step/s (median) | min-max | vs LAMMPS granular 1 rank | vs LAMMPS table 1 rank |")
    print("|---|---|---|---|---|")
    for name, rate, low, high in rows:
        ratios = [f"{rate / lammps[(s, 1)]:.2f}x" if (s, 1) in lammps else "n/a" for s in ("granular", "table")]
        print(f"| {name} | {rate / 1e6:.2f} | {low / 1e6:.2f}-{high / 1e6:.2f} | {ratios[0]} | {ratios[1]} |")
    print("(like-for-like law: pair granular hertz/material, size-aware as dem_mini; pair table is the "
          "monodisperse tabulated Hertz)")
    print()

    frenning = frenning_laws(RADIUS)
    if not frenning:
        print("Frenning law cost: dem_contact has no FrenningLaw yet")
    for name, law in frenning.items():
        ratios = []
        for _ in range(options.repeats):  # interleaved with Hertz, as above
            base = time_dem_mini(packing, hertz, 1, options.steps // 5)
            ratios.append(base / time_dem_mini(packing, law, 1, options.steps // 5))
        print(f"{name} law cost relative to Hertz (1 thread, same packing, {options.steps // 5} steps): "
              f"{np.median(ratios):.2f}x the time per step (median of {options.repeats})")

    laws = {"Hertz E = 10 GPa": HertzLaw(E=10e9, nu=0.3, radius=50e-6), **frenning_laws(50e-6)}
    for name, law in laws.items():
        wall, history = compression_wall_time(options.compress_n, law, 2)
        print(f"compress {options.compress_n} particles D 0.60 -> {history['relative_density'][-1]:.4f}, "
              f"{name}, I = 1e-3, 2 threads: {wall:.1f} s wall, {int(history['step'][-1])} steps, "
              f"final P = {history['pressure'][-1]:.4g} Pa, Z = {history['coordination'][-1]:.2f} "
              f"(load average {os.getloadavg()})")


if __name__ == "__main__":
    main()
