"""Study of the multi-particle FEM (fem_reference.packing, docs/fem.md §7).

- the critical time step of two particles in contact (power iteration on M⁻¹K, K by central
  differences of the element and contact forces) against the step the simulation takes, per
  penalty α;
- two elastic particles in a line (a periodic chain) against Hertz, on two meshes;
- one particle in a cubic cell (contact with its own images) against the octant's simple-cubic
  scene (rigid walls);
- an undamped collision: momentum and energy; the energy balance of a chain at two rates;
- element-steps per second of a packing step against the octant's, in the same process;
- the jammed 16-sphere start packings of seeds 1–8 (dem_mini.jamming): density, rattlers, Z;
- the MPFEM dataset (validation/data/mpfem/): ``mpfem`` prints the command of every run (into
  ``runs/mpfem/``) and writes the dataset, its index and its mesh and rate checks from the
  finished runs.

    python -m validation.studies.study_fem_packing [critical|hertz|cubic|collision|energy|speed|jamming|mpfem ...]
"""

import math
import os
import sys
import time
from pathlib import Path

import numba
import numpy as np

from fem_reference import Material, Simulation, WallSchedule, octant_mesh
from fem_reference.packing import Packing, PackingSimulation

RADIUS = 0.5e-3
ELASTIC = Material(E=10e9, nu=0.3)
PLASTIC = Material(E=10e9, nu=0.3, yield_stress=100e6)


def chain(n, m, lateral=3.0):
    """Two particles of radius R touching along x in a cell 4R × (lateral R)²: a periodic chain."""
    length = 4 * RADIUS
    middle = 0.5 * lateral * RADIUS
    return Packing([[length / 4, middle, middle], [3 * length / 4, middle, middle]], RADIUS,
                   [length, lateral * RADIUS, lateral * RADIUS], n=n, m=m)


def chain_schedule(packing, overlap, material=ELASTIC, loading_periods=6.0, hold_periods=4.0):
    """Shorten the chain's cell so that each contact overlaps by ``overlap`` [m], S-ramp, then hold."""
    T1 = material.fundamental_period(RADIUS)
    end = packing.lengths - np.array([2 * overlap, 0.0, 0.0])
    return (WallSchedule(start=packing.lengths)
            .move(duration=loading_periods * T1, to=end, damping=0.2, profile="smooth")
            .hold(duration=hold_periods * T1, damping=1.0))


def hertz_force(overlap, material=ELASTIC, radius=RADIUS):
    """F = (4/3) E* √R* δ^(3/2) of two equal spheres: E* = E/(2(1 − ν²)), R* = R/2."""
    effective_modulus = material.E / (2.0 * (1.0 - material.nu**2))
    return 4.0 / 3.0 * effective_modulus * math.sqrt(radius / 2.0) * overlap**1.5


def critical_step(sim, iterations=300):
    """2/ω_max of M⁻¹K at the current state, K by central differences of :meth:`nodal_forces`."""
    inverse_mass = np.repeat(1.0 / sim.masses, 3)
    v = np.random.default_rng(0).standard_normal(sim.displacement.size)
    scale = 1e-9 * RADIUS
    omega_squared = 0.0
    lengths = sim.lengths
    for _ in range(iterations):
        v /= np.linalg.norm(v)
        du = scale * v.reshape(-1, 3)
        Kv = (sim.nodal_forces(sim.displacement + du, lengths)
              - sim.nodal_forces(sim.displacement - du, lengths)).ravel() / 2
        w = inverse_mass * Kv / scale
        omega_squared = w @ v
        v = w
    return 2.0 / math.sqrt(omega_squared)


def critical_table(n=4, m=3):
    print(f"\ncritical step of a loaded chain (n = {n}, m = {m}, overlap 0.05 R per contact) over L/c_d")
    print("penalty  in contact  dt_crit/(L/c_d)  simulation dt/(L/c_d)  dt_crit/dt")
    for penalty in (0.25, 0.5, 1.0, 2.0, 4.0):
        packing = chain(n, m)
        sim = PackingSimulation(packing, ELASTIC, chain_schedule(packing, 0.05 * RADIUS, loading_periods=3.0,
                                                                 hold_periods=0.5), penalty=penalty)
        sim.run(output_every=10_000)
        unit = sim._inspect()[1] / ELASTIC.dilatational_wave_speed
        contacts = int((sim.hit_face >= 0).sum())
        crit = critical_step(sim)
        dt = sim.stable_time_step()
        print(f"{penalty:7.2f}  {contacts:10d}  {crit / unit:15.3f}  {dt / unit:21.3f}  {crit / dt:10.3f}")


def hertz_table(meshes=((4, 3), (6, 4), (8, 5)), overlap=0.05):
    print(f"\ntwo elastic particles in a line, overlap {overlap} R per contact, against Hertz")
    print("n  m  elements  steps  F/F_Hertz  F/F_Hertz(δ − g_max)  g_max/δ  lateral/F  "
          "virial/element σxx  energy error  seconds")
    for n, m in meshes:
        packing = chain(n, m)
        sim = PackingSimulation(packing, ELASTIC, chain_schedule(packing, overlap * RADIUS))
        start = time.perf_counter()
        out = sim.run(output_every=10_000)[-1]
        seconds = time.perf_counter() - start
        delta = 2 * RADIUS - out.lengths[0] / 2
        force = np.abs(out.pair_force[:, 0]).mean()
        lateral = np.abs(out.pair_force[:, 1:]).max() / force
        corrected = hertz_force(delta - out.max_penetration)
        print(f"{n}  {m}  {packing.mesh.n_elements:8d}  {sim.step:5d}  {force / hertz_force(delta):9.4f}  "
              f"{force / corrected:20.4f}  {out.max_penetration / delta:7.4f}  {lateral:9.4f}  "
              f"{out.contact_stress[0, 0] / out.element_stress[0, 0]:18.5f}  {out.energy_balance_error:12.2e}  "
              f"{seconds:7.1f}")


def cubic_table(meshes=((4, 3), (6, 4)), wall=0.95, periods=8.0):
    """One particle in a cube 2w (its six images touch it) against the octant between walls at w."""
    print(f"\none plastic particle in a cubic cell against the octant's simple-cubic scene, w = {wall} R")
    print("n  m  F_cell/F_octant  E_el ratio  D_p ratio  volume ratio  F/(σy πR²)")
    T1 = PLASTIC.fundamental_period(RADIUS)
    for n, m in meshes:
        walls = (WallSchedule(start=RADIUS).move(duration=periods * T1, to=wall * RADIUS, profile="smooth")
                 .hold(duration=2 * T1, damping=1.0))
        octant = Simulation(octant_mesh(radius=RADIUS, n=n, m=m), PLASTIC, walls).run(output_every=10_000).final
        packing = Packing([[RADIUS] * 3], RADIUS, [2 * RADIUS] * 3, n=n, m=m)
        cell = (WallSchedule(start=packing.lengths)
                .move(duration=periods * T1, to=2 * wall * RADIUS, profile="smooth").hold(duration=2 * T1, damping=1.0))
        out = PackingSimulation(packing, PLASTIC, cell).run(output_every=10_000)[-1]
        axes = np.argmax(np.abs(out.pair_image), axis=1)
        force = np.abs(out.pair_force[np.argsort(axes), np.sort(axes)])  # one contact per axis x, y, z
        reference = 4 * octant.wall_force
        print(f"{n}  {m}  {np.array2string(force / reference, precision=4)}  "
              f"{out.elastic_energy / (8 * octant.elastic_energy):10.4f}  "
              f"{out.plastic_dissipation / (8 * octant.plastic_dissipation):9.4f}  "
              f"{out.solid_fraction * np.prod(out.lengths) / (8 * octant.volume):12.6f}  "
              f"{force.mean() / (PLASTIC.yield_stress * math.pi * RADIUS**2):10.4f}")


def collision_table(n=3, m=2):
    """An undamped collision across the cell face x = 0: momentum and energy over the run."""
    print(f"\nundamped collision of two elastic particles across the cell face (n = {n}, m = {m})")
    packing = chain(n, m)
    v = 0.01 * ELASTIC.shear_wave_speed
    velocity = np.where(packing.node_particle[:, None] == 0, [-v, 0.3 * v, 0.0], [v, 0.0, 0.0])
    cell = WallSchedule(start=packing.lengths).hold(duration=3 * ELASTIC.fundamental_period(RADIUS), damping=0.0)
    sim = PackingSimulation(packing, ELASTIC, cell, initial_velocity=velocity)
    momentum = sim.masses @ velocity
    outputs = sim.run(output_every=20)
    drift = max(np.abs(o.momentum - momentum).max() for o in outputs) / np.abs(momentum).max()
    error = max(abs(o.energy_balance_error) for o in outputs)
    peak = max(o.contact_energy for o in outputs) / sim.initial_kinetic_energy
    penetration = max(o.max_penetration for o in outputs) / RADIUS
    print(f"steps {sim.step}, max |Δp|/|p| = {drift:.2e}, max |energy error| = {error:.2e}, "
          f"peak E_c/E_kin,0 = {peak:.3f}, max penetration = {penetration:.4f} R")


def energy_table(n=4, m=3):
    """Energy balance of a chain compressed by 0.2 R per contact at constant rate, two loading times."""
    print(f"\nenergy balance of a chain at constant rate (n = {n}, m = {m}), 0.2 R per contact")
    print("material  periods  steps  error    damping/W  contact/W  kinetic/W")
    for material, name in ((ELASTIC, "elastic"), (PLASTIC, "plastic")):
        for periods in (6.0, 24.0):
            packing = chain(n, m)
            cell = WallSchedule(start=packing.lengths).move(
                duration=periods * material.fundamental_period(RADIUS), to=packing.lengths - [0.4 * RADIUS, 0, 0])
            sim = PackingSimulation(packing, material, cell)
            out = sim.run(output_every=200)[-1]  # Δt follows the flattening elements every 200 steps
            work = out.external_work
            print(f"{name:8s}  {periods:7.0f}  {sim.step:5d}  {out.energy_balance_error:7.4f}  "
                  f"{out.damping_dissipation / work:9.3f}  {out.contact_energy / work:9.4f}  "
                  f"{out.kinetic_energy / work:9.4f}")


def speed_table(n=6, m=4, steps=100):
    """Element-steps per second: a loaded chain (contact on) and the octant's hydrostatic scene."""
    print(f"\nelement-steps per second, {numba.get_num_threads()} thread(s), {steps} steps after warm-up")
    packing = chain(n, m)
    sim = PackingSimulation(packing, ELASTIC, chain_schedule(packing, 0.05 * RADIUS, loading_periods=2.0))
    octant = Simulation(octant_mesh(radius=RADIUS, n=2 * n, m=2 * m), ELASTIC,
                        WallSchedule(start=RADIUS).move(duration=1e-5, to=0.95 * RADIUS))
    for name, target, elements in (("packing (contact on)", sim, packing.mesh.n_elements),
                                   ("octant (walls)", octant, octant.mesh.n_elements)):
        target.advance(steps)  # warm-up and contact
        start = time.perf_counter()
        target.advance(steps)
        rate = elements * steps / (time.perf_counter() - start)
        print(f"{name:22s} {elements:7d} elements  {rate / 1e6:6.3f} M element-steps/s")


def jamming_table(seeds=range(1, 9), n=16, polydispersity=0.1):
    """The jammed packings of the CLI's defaults (``--n-particles 16 --polydispersity 0.1``)."""
    from dem_mini.jamming import jammed_packing

    print(f"\njammed packings of {n} spheres, {polydispersity:.0%} polydisperse (dem_mini.jamming.jammed_packing)")
    print("seed  rattlers   Z      D jammed  D touching")
    for seed in seeds:
        jammed = jammed_packing(n, RADIUS, seed=seed, polydispersity=polydispersity)
        print(f"{seed:4d}  {jammed.rattlers:8d}  {jammed.coordination:5.3f}  {jammed.jammed_density:8.5f}  "
              f"{jammed.packing.relative_density:10.5f}")


MPFEM_RUNS = Path("runs") / "mpfem"
MPFEM_OPTIONS = "--to-density 0.95 --nu 0.3 --yield-stress 100e6 --outputs 50"


def mpfem_command(seed, path, n=6, periods=50):
    """The command of one MPFEM run and its directory (under ``runs/mpfem``)."""
    out = MPFEM_RUNS / f"s{seed}_{path}_n{n}_T{periods}"
    return (f"python -m fem_reference packing --n-particles 16 --seed {seed} --path {path} {MPFEM_OPTIONS} "
            f"--n {n} --loading-periods {periods} --out {out.as_posix()}"), out


def mpfem_table():
    """The dataset's runs (two seeds × two paths at n = 6, 50 T₁; seed 2 hydrostatic also at n = 4
    and 8 over 50 T₁ for the mesh checks and at n = 4 over 100 T₁ for the rate check); writes the
    dataset once all have finished."""
    from validation import mpfem_comparison as mc

    runs = {f"s{seed}_{path}": mpfem_command(seed, path) for seed in (2, 6) for path in ("hydrostatic", "closed_die")}
    checks = {"convergence.csv": (mpfem_command(2, "hydrostatic", n=4), runs["s2_hydrostatic"]),
              "convergence_fine.csv": (runs["s2_hydrostatic"], mpfem_command(2, "hydrostatic", n=8)),
              "rate.csv": (mpfem_command(2, "hydrostatic", n=4, periods=100), mpfem_command(2, "hydrostatic", n=4))}
    every = dict([*runs.values(), *(run for pair in checks.values() for run in pair)])  # command → directory
    print("\nMPFEM dataset runs:")
    for command in every:
        print(f"  {command}")
    outs = set(every.values())
    finished = [out for out in outs if (out / "outcome.json").exists()]
    if len(finished) < len(outs):
        print(f"{len(finished)} of {len(outs)} runs finished: the dataset is not written")
        return
    mc.DATA_DIR.mkdir(parents=True, exist_ok=True)
    mc.write_dataset({name: out for name, (_, out) in runs.items()},
                     commands={name: command for name, (command, _) in runs.items()})
    for name, (first, second) in checks.items():
        mc.write_check(name, "s2_hydrostatic", first[1], second[1])
        print(mc.check_note(name))
    print(mc.mesh_order_note())
    print(f"written: {mc.DATA_DIR}")


if __name__ == "__main__":
    print(f"load average {os.getloadavg()}")
    tables = {"critical": critical_table, "hertz": hertz_table, "cubic": cubic_table, "collision": collision_table,
              "energy": energy_table, "speed": speed_table, "jamming": jamming_table,
              "mpfem": mpfem_table}
    for name in sys.argv[1:] or tables:
        tables[name]()
