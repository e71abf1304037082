"""Cost of a dem_mini step per contact law on one dense packing, the phases of a step, and scaling.

Prints, from one run on this machine:

1. particle-steps per second of dem_mini on a frictionless periodic packing of ``--n`` spheres
   (default 8000, mean radius 50 um, 10 % polydispersity) compressed once with the tabulated
   Frenning law to D = 0.85 (``bench_lammps``'s packing, cached in ``--workdir``), a fixed cell
   with Cundall damping 0.7 and one fixed time step for every law: Hertz, the tabulated Frenning
   law, the per-particle-R_eq Frenning law (exact kernel, and its tabulated master curve) and the
   particle-state law, each on 1 and 2 numba threads, interleaved (each round times every law and
   thread count once, so a drift of the load hits all), medians of ``--repeats`` rounds, min-max,
   and every law's step time as a multiple of the Hertz step of the same thread count;
2. ``--profile``: the time per step of each phase (neighbour rebuild per step it is amortised
   over, drift, forces, per-particle pass, kick, a ``Simulation.measure`` call), each kernel
   called on its own on the same state, 1 thread;
3. ``--scaling N1,N2,...``: Hertz and tabulated Frenning particle-steps/s against N (random
   packings at D = 0.6 squeezed affinely to D = 0.7 and relaxed by 1000 damped steps; the cost per particle-step depends on the
   contacts per particle, so the figures compare sizes, not laws), the bytes per particle the
   simulation holds, and a plot ``scaling.png`` in ``--workdir``.

Run::

    python -m validation.benchmarks.bench_dem_laws --workdir runs/bench_dem_laws
"""

import argparse
import os
import time
from pathlib import Path

import numba
import numpy as np

from dem_contact import FrenningLaw, HertzLaw, ParticleStateLaw, tabulate, tabulate_master_curve
from dem_mini import Packing, Simulation, compress, random_packing
from dem_mini import _state_kernels, _step_kernels

RADIUS = 50e-6
PARTICLE_DENSITY = 1500.0
DAMPING = 0.7
MATERIAL = {"E": 10e9, "nu": 0.3, "yield_stress": 200e6, "radius": RADIUS}
SCALING_DENSITY = 0.7
SETTLE_STEPS = 1000
SCALING_STEPS = 200
"""Fewest timed steps per scaling run (a run of fewer is dominated by its start-up)."""


def laws():
    """The laws timed, name -> law (Hertz first: the reference)."""
    return {"Hertz": HertzLaw(E=MATERIAL["E"], nu=MATERIAL["nu"], radius=RADIUS),
            "Frenning tabulated": tabulate(FrenningLaw(**MATERIAL)),
            "Frenning per-particle R_eq": FrenningLaw(**MATERIAL, variant="particle"),
            "Frenning per-particle R_eq, tabulated": tabulate_master_curve(FrenningLaw(**MATERIAL, variant="particle")),
            "particle state": ParticleStateLaw(**MATERIAL)}


def dense_packing(n, workdir):
    """``n`` polydisperse spheres compressed by dem_mini (tabulated Frenning, rate 4000/s, dt 1e-8 s)
    to D = 0.85, cached in ``workdir`` (the packing of ``bench_lammps``)."""
    path = workdir / f"dense_{n}.npz"
    if not path.exists():
        loose = random_packing(n, RADIUS, 0.6, seed=1, polydispersity=0.1)
        compress(loose, laws()["Frenning tabulated"], 0.85, workdir / f"make_{n}", rate=4000.0, dt=1e-8,
                 resume=True, particle_density=PARTICLE_DENSITY, progress=False, history_interval=5000)
        Packing.load(workdir / f"make_{n}" / "final_packing.npz").save(path)
    return Packing.load(path)


def common_time_step(packing, all_laws):
    """The smallest of dem_mini's adaptive time steps over the laws on this packing [s]."""
    numba.set_num_threads(1)
    return min(Simulation(packing, law, particle_density=PARTICLE_DENSITY, local_damping=DAMPING).dt
               for law in all_laws.values())


def warmed(packing, law, threads, dt, **settings):
    """A simulation of ``packing`` on ``threads`` threads after 20 warm-up steps (``settings``: more
    :class:`dem_mini.Simulation` settings, e.g. ``state_interval``)."""
    numba.set_num_threads(threads)
    sim = Simulation(packing, law, particle_density=PARTICLE_DENSITY, local_damping=DAMPING, dt=dt, **settings)
    sim.advance(20)
    return sim


def rate(packing, law, threads, steps, dt, cpu=None):
    """Particle-steps/s of ``steps`` steps of a fixed cell on ``threads`` threads (wall clock); with
    a list ``cpu``, also appends the rate per second of the calling thread's CPU time (on one
    thread the work runs on the calling thread: a figure that time spent descheduled on a busy
    machine does not lower)."""
    sim = warmed(packing, law, threads, dt)
    start, start_cpu = time.perf_counter(), time.thread_time()
    sim.advance(steps)
    if cpu is not None:
        cpu.append(packing.n * steps / (time.thread_time() - start_cpu))
    return packing.n * steps / (time.perf_counter() - start)


def law_table(packing, options, dt):
    """Part 1: rates per law and thread count, interleaved; printed as a table."""
    all_laws = laws()
    fewer = {"Frenning per-particle R_eq": 4, "Frenning per-particle R_eq, tabulated": 2, "particle state": 10}  # the slow laws run fewer steps
    steps = {name: max(options.steps // fewer.get(name, 1), 10) for name in all_laws}
    cases = [(name, threads) for threads in options.threads for name in all_laws]
    samples = {case: [] for case in cases}
    cpu = {name: [] for name in all_laws if 1 in options.threads}
    for _ in range(options.repeats):
        for name, threads in cases:
            samples[(name, threads)].append(rate(packing, all_laws[name], threads, steps[name], dt,
                                                 cpu[name] if threads == 1 else None))
    medians = {case: float(np.median(values)) for case, values in samples.items()}
    cpu_medians = {name: float(np.median(values)) for name, values in cpu.items()}
    print(f"load average after timing: {os.getloadavg()}")
    print()
    print("| law | threads | steps | Mparticle-step/s (median) | min-max | step time / Hertz step |")
    print("|---|---|---|---|---|---|")
    for name, threads in cases:
        values = samples[(name, threads)]
        ratio = medians[("Hertz", threads)] / medians[(name, threads)]
        print(f"| {name} | {threads} | {steps[name]} | {medians[(name, threads)] / 1e6:.3f} | "
              f"{min(values) / 1e6:.3f}-{max(values) / 1e6:.3f} | {ratio:.2f}x |")
    print()
    if not cpu:
        return medians
    print("One thread, per second of the stepping thread's CPU time (medians of the same runs):")
    print()
    print("| law | Mparticle-step per CPU-s | min-max | step CPU time / Hertz step |")
    print("|---|---|---|---|")
    for name, values in cpu.items():
        print(f"| {name} | {cpu_medians[name] / 1e6:.3f} | {min(values) / 1e6:.3f}-{max(values) / 1e6:.3f} | "
              f"{cpu_medians['Hertz'] / cpu_medians[name]:.2f}x |")
    print()
    return medians


def _timed(call, repeats):
    """Median seconds of ``repeats`` calls of ``call()``."""
    seconds = []
    for _ in range(repeats):
        start = time.perf_counter()
        call()
        seconds.append(time.perf_counter() - start)
    return float(np.median(seconds))


def phase_profile(packing, law, dt, repeats=50):
    """Seconds per step of each phase of a step of ``law`` on 1 thread: name -> seconds."""
    sim = warmed(packing, law, 1, dt)
    phases = {}
    steps_before, rebuilds_before = sim.step, sim.rebuilds
    sim.advance(200)
    per_rebuild = max(sim.rebuilds - rebuilds_before, 1)
    rebuild_interval = (sim.step - steps_before) / per_rebuild
    phases["neighbour rebuild (per step, amortised)"] = _timed(sim.rebuild, 5) / rebuild_interval
    s, u, acc, empty = sim.s, sim.u, sim.acc, np.zeros((0, 3))
    # the drift: sign-alternating so that the state stays where it was
    phases["kick + drift"] = _timed(lambda: _step_kernels.kick_drift(s, u, acc, empty, empty, sim.lengths,
                                                                     sim.s_build, 0.0), repeats)
    if sim.particle_state:
        stiffness_scale = 2.0 * law.E / (1.0 - law.nu**2)

        def particle(refresh_cell, refresh_slope):
            return lambda: _state_kernels.particle_pass(
                law.params, law.table, s, sim.radius, sim.req.copy(), sim.free.copy(), sim.slope.copy(),
                sim.cell_volume.copy(), sim.cell_open.copy(), sim.lengths, sim.adj_start, sim.adj_other,
                sim.facet_slot.copy(), sim.reference_slot.copy(), sim.particle_blocks, refresh_cell,
                refresh_slope, sim.max_planes, sim.side_force, sim.side_area, sim.pass_distance,
                sim.side_stiffness, stiffness_scale, law.bulk_modulus)
        copies = _timed(lambda: (sim.req.copy(), sim.free.copy(), sim.slope.copy(), sim.cell_volume.copy(),
                                 sim.cell_open.copy(), sim.facet_slot.copy(), sim.reference_slot.copy()), repeats)
        plain = _timed(particle(False, False), repeats // 5) - copies
        cells = _timed(particle(True, False), repeats // 5) - copies
        slopes = _timed(particle(False, True), repeats // 5) - copies
        from dem_mini.simulation import CELL_INTERVAL, SLOPE_INTERVAL
        phases["per-particle pass (forces, free radius, R_eq)"] = plain
        phases[f"  + cell rebuild (every {CELL_INTERVAL} steps, amortised)"] = (cells - plain) / CELL_INTERVAL
        phases[f"  + dS/dR_eq refresh (every {SLOPE_INTERVAL} steps, amortised)"] = (slopes - plain) / SLOPE_INTERVAL

        def pair(carried):
            return lambda: _state_kernels.pair_pass(
                s, sim.radius, sim.lengths, sim.start, sim.neighbours, sim.blocks, sim.pair_slots, sim.side_force,
                sim.side_area, sim.pass_distance, sim.side_stiffness, carried, carried, stiffness_scale,
                law.bulk_modulus, sim.contact_force, sim.force_parts, sim.stiffness_parts)
        phases["pair pass (mean of sides, stiffness)"] = _timed(pair(False), repeats)
        phases["pair pass between full passes (state_interval > 1: sides carried to first order)"] = _timed(
            pair(True), repeats)
    else:
        req = sim.req.copy()
        history = sim.history.copy()
        phases["contact forces"] = _timed(lambda: _step_kernels.contact_forces(
            law.law_id, law.params, law.table, s, u, sim.omega, sim.radius, req, sim.mass, sim.lengths, sim.rates,
            sim.start, sim.neighbours, sim.blocks, history, sim.tangential, sim.contact_force, False, 0.0,
            sim.settings["tangential_ratio"], 0.0, dt, sim.force_parts, sim.stiffness_parts, sim.torque_parts,
            sim.virial_parts), repeats)
        if sim.req.shape[0]:
            phases["R_eq update"] = _timed(lambda: _step_kernels.update_equivalent_radii(
                law.law_id, law.params, sim.radius, req, sim.virial_parts), repeats)
    phases["kick (sum parts, damping)"] = _timed(lambda: _step_kernels.kick(
        u, acc, sim.force, sim.force_parts, sim.stiffness_parts, sim.mass, sim.omega, sim.angular_acc, sim.torque,
        sim.torque_parts, sim.inertia, 0.0, 0.0, False), repeats)
    total = rate(packing, law, 1, 200, dt)
    phases["whole step (advance)"] = packing.n / total
    phases["Simulation.measure (per call)"] = _timed(sim.measure, 5)
    return phases


def profile(packing, dt):
    """Part 2: the phase table of every law."""
    print("Phases of a step, 1 thread, microseconds per step (each kernel timed on its own):")
    for name, law in laws().items():
        phases = phase_profile(packing, law, dt)
        whole = phases["whole step (advance)"]
        print(f"- {name}:")
        for phase, seconds in phases.items():
            print(f"    {phase}: {seconds * 1e6:.0f} us ({seconds / whole * 100:.0f} % of a step)")
    print()


def bytes_per_particle(sim):
    """Bytes of the numpy arrays a simulation holds, per particle."""
    total = sum(value.nbytes for value in vars(sim).values() if isinstance(value, np.ndarray))
    return total / sim.n


def settled_packing(n, all_laws):
    """A random packing of ``n`` spheres at D = 0.6 squeezed affinely to D = 0.7 and relaxed for
    :data:`SETTLE_STEPS` damped Hertz steps (straight after the squeeze the overlaps push the
    particles apart so fast that the list is rebuilt every few steps, which no compaction run
    sees), and the common time step of ``all_laws`` on it [s]."""
    loose = random_packing(n, RADIUS, 0.6, seed=2, polydispersity=0.1)
    scale = (0.6 / SCALING_DENSITY) ** (1.0 / 3.0)
    squeezed = Packing(loose.positions * scale, loose.radii, loose.lengths * scale)
    numba.set_num_threads(1)
    dt = min(Simulation(squeezed, law, particle_density=PARTICLE_DENSITY).dt for law in all_laws.values())
    sim = Simulation(squeezed, all_laws["Hertz"], particle_density=PARTICLE_DENSITY, local_damping=DAMPING, dt=dt)
    sim.advance(SETTLE_STEPS)
    return sim.packing(), dt


def scaling(sizes, workdir, repeats):
    """Part 3: particle-steps/s against N (Hertz and tabulated Frenning, loose packings), a plot."""
    all_laws = {name: law for name, law in laws().items() if name in ("Hertz", "Frenning tabulated")}
    rows = []
    for n in sizes:
        packing, dt = settled_packing(n, all_laws)
        steps = max(SCALING_STEPS, int(2e7 / n / 10))
        for name, law in all_laws.items():
            for threads in (1, 2):
                values = [rate(packing, law, threads, steps, dt) for _ in range(repeats)]
                sim = warmed(packing, law, threads, dt)
                z = 2.0 * np.count_nonzero(sim.contact_force > 0) / n
                rows.append((n, name, threads, float(np.median(values)), bytes_per_particle(sim), z))
                print(f"  N = {n}, {name}, {threads} thread(s): {rows[-1][3] / 1e6:.3f} Mparticle-step/s, "
                      f"{rows[-1][4]:.0f} B/particle, Z = {z:.2f} (load {os.getloadavg()[0]:.2f})", flush=True)
    print()
    print("| N | law | threads | Mparticle-step/s | bytes/particle | Z |")
    print("|---|---|---|---|---|---|")
    for n, name, threads, value, size, z in rows:
        print(f"| {n} | {name} | {threads} | {value / 1e6:.3f} | {size:.0f} | {z:.2f} |")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axis = plt.subplots(figsize=(6, 4))
    for name in all_laws:
        for threads in (1, 2):
            points = [(n, value) for n, law, t, value, _, _ in rows if law == name and t == threads]
            axis.semilogx(*zip(*[(n, value / 1e6) for n, value in points]), marker="o",
                          label=f"{name}, {threads} thread{'s' * (threads > 1)}")
    axis.set_xlabel("particles N")
    axis.set_ylabel("million particle-steps / s")
    axis.set_ylim(bottom=0)
    axis.grid(True, which="both", alpha=0.3)
    axis.legend()
    axis.set_title(f"dem_mini, D = {SCALING_DENSITY}, frictionless, 10 % polydisperse")
    figure.tight_layout()
    path = workdir / "scaling.png"
    figure.savefig(path, dpi=120)
    print(f"plot: {path}")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=8000)
    parser.add_argument("--steps", type=int, default=1000,
                        help="steps per timing (fewer for the slow laws: a half, a quarter, a tenth)")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--threads", default="1,2", type=lambda text: [int(t) for t in text.split(",")],
                        help="comma-separated numba thread counts of the law table")
    parser.add_argument("--workdir", default="runs/bench_dem_laws", help="packing cache and plot")
    parser.add_argument("--profile", action="store_true", help="time the phases of a step")
    parser.add_argument("--skip-laws", action="store_true", help="no law table")
    parser.add_argument("--scaling", default="", help="comma-separated N for the scaling part")
    options = parser.parse_args(argv)
    workdir = Path(options.workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    print(f"# bench_dem_laws on {os.cpu_count()} cores; load average before: {os.getloadavg()}")
    packing = dense_packing(options.n, workdir)
    dt = common_time_step(packing, laws())
    state = warmed(packing, laws()["Frenning tabulated"], 1, dt).measure()
    print(f"packing: {packing.n} spheres, mean radius {RADIUS:g} m, polydispersity 0.1, D = "
          f"{packing.relative_density:.4f}, Z = {state['coordination']:.2f} (tabulated Frenning); fixed cell, "
          f"Cundall damping {DAMPING}, dt = {dt:.4g} s for every law; median of {options.repeats} interleaved rounds")
    if not options.skip_laws:
        law_table(packing, options, dt)
    if options.profile:
        profile(packing, dt)
    if options.scaling:
        scaling([int(n) for n in options.scaling.split(",")], workdir, options.repeats)
    print(f"load average at the end: {os.getloadavg()}")


if __name__ == "__main__":
    main()
