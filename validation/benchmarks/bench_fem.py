"""Benchmark of fem_reference: element-steps per second against the mesh size, 1 and 2 threads.

Each mesh (octant n, m = round(2n/3); the paper mesh is n = 24, m = 16, 41 472 elements) runs a
plastic hydrostatic compression, first far enough for plasticity and contact to be active, then
times chunks of ``--steps`` steps (:meth:`Simulation.advance`) with 1 and 2 numba threads
alternately in one process. Two figures per chunk: the wall-clock rate and, for one thread, the
rate from the thread's own CPU time, which other processes on the machine barely change (the wall
rate of two threads is the one they distort most: a step waits for the slower thread).

``--before DIR`` times a second source tree the same way (e.g. ``git worktree add ../p1 p1``):
each mesh runs in a child process per tree (``PYTHONPATH=DIR``), the trees alternating round by
round, so that the before and after figures are measured side by side in one session. The phases
of a step (element pass, node pass) are timed for the current tree at ``--phases-n``. The load
average is printed with every figure.

    python -m validation.benchmarks.bench_fem [--n 8,12,16,24,32 --threads 1,2 --before DIR --rounds 2]
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

# 480 T₁ of the hydrostatic ν = 0.3 scene at n = 24 (the dataset's loading time) take 16 × the steps
# that bench_fem_scenes --full 0.3 counted at 30 T₁ (docs/benchmarks.md §2): the step is set by the
# mesh, so the step count scales with the loading time.
DATASET_STEPS_N24 = 16 * 14077


def simulation(n):
    from fem_reference import Material, Simulation, WallSchedule, octant_mesh

    radius = 0.5e-3
    mesh = octant_mesh(radius=radius, n=n, m=max(1, round(2 * n / 3)))
    material = Material(E=10e9, nu=0.3, yield_stress=100e6)
    period = material.fundamental_period(radius)
    walls = WallSchedule(start=radius).move(duration=20 * period, to=0.8 * radius, damping=0.1)
    sim = Simulation(mesh, material, walls)
    sim.advance(1)
    sim.advance(max(1, int(0.5 * period / sim.time_step)))  # contact and plasticity under way
    return sim


def measure(n, threads, steps, repeats):
    """{threads: {"wall": [s/step], "cpu": [s/step]}} of one mesh, thread counts alternating."""
    import numba

    sim = simulation(n)
    samples = {t: {"wall": [], "cpu": []} for t in threads}
    for _ in range(repeats):
        for t in threads:
            numba.set_num_threads(t)
            wall, cpu = time.perf_counter(), time.thread_time()
            sim.advance(steps)
            samples[t]["cpu"].append((time.thread_time() - cpu) / steps)
            samples[t]["wall"].append((time.perf_counter() - wall) / steps)
    return {
        "n": n, "elements": sim.mesh.n_elements, "load": os.getloadavg(),
        "plastic": float((sim.solid.state.plastic_strain > 0).mean()), "samples": samples,
    }


def phases(n, repeats):
    """Element pass and node pass alone, 1 and 2 threads, for the current tree."""
    import numba

    from fem_reference import _element_kernels, _solver_kernels

    sim = simulation(n)
    solid = sim.solid
    flat = solid.element_forces.reshape(-1, 3)
    walls_now = sim.walls.position(sim.time)

    def element_pass():
        _element_kernels.element_pass(
            *solid.element_pass_arguments(sim.displacement), False, solid.element_forces,
            solid.element_energies, False,
        )

    state = (sim.displacement.copy(), sim.velocity.copy(), sim.contact.copy(), sim.totals.copy(), sim.work.copy())

    def node_pass():
        u, v, contact, totals, work = state
        _solver_kernels.node_pass(
            flat, solid.node_offsets, solid.node_slots, sim.masses, sim.fixed, sim.mesh.points,
            u, v, contact, sim.walls.axis_walls, walls_now, 0.0, sim.time_step, sim.time_step, totals, work,
        )

    for t in (1, 2):
        numba.set_num_threads(t)
        line = []
        for name, function in (("element pass", element_pass), ("node pass", node_pass)):
            function()
            walls, cpus = [], []
            for _ in range(repeats):
                wall, cpu = time.perf_counter(), time.thread_time()
                function()
                cpus.append(time.thread_time() - cpu)
                walls.append(time.perf_counter() - wall)
            rate = sim.mesh.n_elements / statistics.median(walls) / 1e6
            text = f"{name} {statistics.median(walls) * 1e3:.2f} ms ({rate:.2f} M element-equivalents/s"
            if t == 1:
                text += f", CPU {sim.mesh.n_elements / min(cpus) / 1e6:.2f} M/s"
            line.append(text + ")")
        print(f"  phases n={n} {t} thread(s): " + "; ".join(line) + f"; load {_load()}", flush=True)


def child(tree, n, threads, steps, repeats):
    environment = dict(os.environ, PYTHONPATH=os.pathsep.join([tree, os.environ.get("PYTHONPATH", "")]))
    command = [sys.executable, str(Path(__file__).resolve()), "--child", str(n), "--threads", threads,
               "--steps", str(steps), "--repeats", str(repeats)]
    result = subprocess.run(command, env=environment, capture_output=True, text=True, check=True)
    return json.loads(result.stdout.splitlines()[-1])


def _load(average=None):
    return "/".join(f"{v:.2f}" for v in (average or os.getloadavg()))


def _rates(result, threads):
    s = result["samples"][str(threads)]
    wall = result["elements"] / statistics.median(s["wall"]) / 1e6
    cpu = result["elements"] / min(s["cpu"]) / 1e6 if threads == 1 else None
    return wall, cpu


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", default="8,12,16,24,32", help="mesh levels n (m = round(2n/3))")
    parser.add_argument("--threads", default="1,2")
    parser.add_argument("--steps", type=int, default=40, help="steps per timed chunk")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--rounds", type=int, default=1, help="child runs per tree and mesh")
    parser.add_argument("--before", help="source tree of the code to compare with")
    parser.add_argument("--phases-n", type=int, default=24, help="mesh of the phase timing (0: none)")
    parser.add_argument("--child", type=int, help=argparse.SUPPRESS)
    args = parser.parse_args()
    threads = [int(t) for t in args.threads.split(",")]
    if args.child is not None:
        print(json.dumps(measure(args.child, threads, args.steps, args.repeats)))
        return

    import numba

    import fem_reference

    here = str(Path(fem_reference.__file__).resolve().parent.parent)
    trees = {"after": here} if args.before is None else {"before": args.before, "after": here}
    print(f"numba {numba.__version__}; trees: " + ", ".join(f"{k} {v}" for k, v in trees.items())
          + f"; {os.cpu_count()} CPUs; load {_load()}", flush=True)
    results = {}
    for n in (int(v) for v in args.n.split(",")):
        for _ in range(args.rounds):
            for name, tree in trees.items():
                result = child(tree, n, args.threads, args.steps, args.repeats)
                results.setdefault((n, name), []).append(result)
                text = []
                for t in threads:
                    wall, cpu = _rates(result, t)
                    text.append(f"{t} thr {wall:.2f} M/s" + (f" (CPU {cpu:.2f})" if cpu else ""))
                print(f"  n={n:<3} {result['elements']:>6} elements {name:>6}: " + ", ".join(text)
                      + f"; {result['plastic']:.1%} plastic; load {_load(result['load'])}", flush=True)
    print("\nmedians over rounds, M element-steps/s (wall; one thread also from its CPU time):")
    for n in sorted({k[0] for k in results}):
        row = {}
        for name in trees:
            for t in threads:
                rates = [_rates(r, t) for r in results[(n, name)]]
                row[(name, t)] = (statistics.median(r[0] for r in rates),
                                  statistics.median(r[1] for r in rates) if t == 1 else None)
        text = []
        for name in trees:
            parts = [f"{t} thr {row[(name, t)][0]:.2f}" + (f" (CPU {row[(name, t)][1]:.2f})" if t == 1 else "")
                     for t in threads]
            if 1 in threads and 2 in threads:
                parts.append(f"2/1 {row[(name, 2)][0] / row[(name, 1)][0]:.2f}")
            text.append(f"{name}: " + ", ".join(parts))
        if "before" in trees:
            text.append("after/before: " + ", ".join(
                f"{t} thr {row[('after', t)][0] / row[('before', t)][0]:.2f}" for t in threads)
                + (f", CPU {row[('after', 1)][1] / row[('before', 1)][1]:.2f}" if 1 in threads else ""))
        print(f"n={n:<3} " + " | ".join(text))
        if n == 24 and 2 in threads:
            rate = row[("after", 2)][0] * 1e6
            print(f"       goal 8 M element-steps/s on 2 threads: {rate / 8e6:.0%}; projected hydrostatic "
                  f"ν = 0.3, 480 T₁ ({DATASET_STEPS_N24} steps × 41 472 elements) at this rate: "
                  f"{DATASET_STEPS_N24 * 41472 / rate / 60:.0f} min (goal 30; an extrapolation)")
    if args.phases_n:
        phases(args.phases_n, 4 * args.repeats)
    print(f"load average at the end {_load()}")


if __name__ == "__main__":
    main()
