"""Benchmark of fem_reference's walls: cost per element-step of the simple-cubic, BCC and FCC scenes.

Each scene (hydrostatic ``sc``, ``lattice(kind="bcc")``, ``lattice(kind="fcc")``; E = 10 GPa,
ν = 0.3, σy = 100 MPa, loading over ``--periods`` T₁ to the scene's default end) runs in a worker
process of its own, advanced first to ``--warm`` of its loading time so that contact and
plasticity are well under way. The parent then asks the workers in turn, round after round, to
time one chunk of ``--steps`` steps (``Simulation.advance``: element pass, node pass with the
walls, the per-chunk wall totals), so that a burst of foreign load hits every scene alike, and
prints the median and the lower quartile of the µs per element-step of each and their ratios to
``sc`` (where other processes share the cores, the lower quartile is the least disturbed), the
median CPU time per element-step of the worker (all its threads; less affected by other
processes, but it counts a thread's waiting at the end of a parallel loop), the node pass alone
(the only kernel of a step that the walls change; not for the baseline), and the nodes held by
walls.

``--baseline DIR`` adds a worker ``sc@DIR`` that imports fem_reference from the source tree DIR
(e.g. ``git archive main fem_reference densecontact | tar -x -C DIR``): the same simple-cubic
scene on another version of the code, timed in the same rounds. It uses only what both versions
have (``hydrostatic``, ``Scene.simulation``, ``Simulation.advance``).

    nice -n 10 python -m validation.benchmarks.bench_fem_walls [--n 16 --rounds 15 --steps 40 --threads 1 --baseline DIR]
"""

import argparse
import os
import statistics
import subprocess
import sys
import time

SCENES = ("sc", "bcc", "fcc")


def node_pass_timer(sim):
    """A function that runs this version's node pass once on copies of the state (None for a
    version without plane walls)."""
    import numpy as np

    from fem_reference import _solver_kernels as kernels

    if not hasattr(kernels, "node_pass_oblique"):
        return None
    walls, solid = sim.walls, sim.solid
    flat, distances = solid.element_forces.reshape(-1, 3), walls.position(sim.time)
    common = (flat, solid.node_offsets, solid.node_slots, sim.masses, sim.fixed, sim.mesh.points)

    def run():
        state = (sim.displacement.copy(), sim.velocity.copy(), sim.contact.copy())
        tail = (distances, 0.0, sim.time_step, sim.time_step, np.zeros(kernels.N_TOTALS), np.zeros(3))
        if (walls.axes < 0).any():
            kernels.node_pass_oblique(*common, *state, walls.normals, walls.axes, *tail)
        else:
            kernels.node_pass(*common, *state, walls.axis_walls, *tail)

    return run


def worker(scene, n, periods, warm, steps):
    """Serve timing requests on stdin: "go" → one timed chunk of ``steps`` steps, its wall-clock and
    CPU seconds (all threads of the process); "node" → the wall-clock seconds of one node pass
    alone (nan for a version without plane walls)."""
    import warnings

    import numpy as np

    import fem_reference
    from fem_reference import Material, hydrostatic, octant_mesh

    warnings.simplefilter("ignore")
    material = Material(E=10e9, nu=0.3, yield_stress=100e6)
    mesh = octant_mesh(radius=0.5e-3, n=n, m=max(1, round(2 * n / 3)))
    if scene == "sc":
        built = hydrostatic(material, mesh, to=0.78, loading_periods=periods)
    else:
        built = fem_reference.lattice(material, mesh, kind=scene, loading_periods=periods)
    sim = built.simulation()
    sim.advance(1)  # compiled kernels loaded before any timing
    while sim.time < warm * built.walls.duration:
        sim.advance(200)
    held = np.asarray(sim.contact).any(axis=1)
    print(f"ready {mesh.n_elements} {sim.step} {held.sum()} {len(held)} {os.path.dirname(fem_reference.__file__)}",
          flush=True)
    node_pass = node_pass_timer(sim)
    for line in sys.stdin:
        if line.strip() == "node":
            start = time.perf_counter()
            if node_pass is not None:
                node_pass()
            print(f"{time.perf_counter() - start if node_pass is not None else float('nan'):.9f}", flush=True)
            continue
        if line.strip() != "go":
            break
        start, cpu = time.perf_counter(), time.process_time()
        sim.advance(steps)
        print(f"{time.perf_counter() - start:.9f} {time.process_time() - cpu:.9f}", flush=True)


def start_worker(label, scene, source, args):
    env = dict(os.environ)
    if args.threads:
        env["NUMBA_NUM_THREADS"] = str(args.threads)
    if source is not None:
        env["PYTHONPATH"] = os.path.abspath(source)
    command = [sys.executable, os.path.abspath(__file__), "--worker", scene, "--n", str(args.n),
               "--periods", str(args.periods), "--warm", str(args.warm), "--steps", str(args.steps)]
    process = subprocess.Popen(command, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, env=env,
                               cwd=os.path.abspath(source) if source is not None else None)
    words = process.stdout.readline().split()
    if not words or words[0] != "ready":
        process.kill()
        raise SystemExit(f"worker {label} failed to start")
    elements, step, held, nodes, package = int(words[1]), int(words[2]), int(words[3]), int(words[4]), words[5]
    print(f"{label:>12}: {elements} elements, warmed over {step} steps, {held} of {nodes} nodes held by walls "
          f"({package})", flush=True)
    return process, elements


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=16, help="inner-cube divisions (m = round(2n/3))")
    parser.add_argument("--periods", type=float, default=10.0, help="loading time [T1] of the warm-up scenes")
    parser.add_argument("--warm", type=float, default=0.6, help="fraction of the loading time run before timing")
    parser.add_argument("--steps", type=int, default=40, help="steps per timed chunk")
    parser.add_argument("--rounds", type=int, default=15)
    parser.add_argument("--baseline", default=None, help="source tree of another version (adds sc@DIR)")
    parser.add_argument("--threads", type=int, default=0, help="numba threads of the workers (0: numba's default)")
    parser.add_argument("--worker", default=None, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        return worker(args.worker, args.n, args.periods, args.warm, args.steps)
    workers = {}
    for scene in SCENES:
        workers[scene] = start_worker(scene, scene, None, args)
    if args.baseline:
        workers["sc@baseline"] = start_worker("sc@baseline", "sc", args.baseline, args)
    samples = {label: [] for label in workers}
    cpu = {label: [] for label in workers}
    node = {label: [] for label in workers}
    load_before = os.getloadavg()
    for _ in range(args.rounds):
        for label, (process, elements) in workers.items():
            process.stdin.write("go\n")
            process.stdin.flush()
            wall, used = (float(v) for v in process.stdout.readline().split())
            samples[label].append(wall / (args.steps * elements))
            cpu[label].append(used / (args.steps * elements))
            for _ in range(5):  # the node pass alone (after the chunk: its forces are current)
                process.stdin.write("node\n")
                process.stdin.flush()
                node[label].append(float(process.stdout.readline()) / elements)
    for process, _ in workers.values():
        process.stdin.close()
        process.wait()
    print(f"µs per element-step over {args.rounds} rounds of {args.steps} steps (load average "
          f"{'/'.join(f'{v:.2f}' for v in load_before)} → {'/'.join(f'{v:.2f}' for v in os.getloadavg())}); "
          "the lower quartile is the figure least disturbed by other processes:")
    statistic = {label: (statistics.median(v), statistics.quantiles(v, n=4)[0], min(v)) for label, v in samples.items()}
    median_sc, quartile_sc, _ = statistic["sc"]
    cpu_sc = statistics.median(cpu["sc"])
    for label, (median, quartile, fastest) in statistic.items():
        used = statistics.median(cpu[label])
        print(f"{label:>12}: median {1e6 * median:.4f} ({median / median_sc:.3f} × sc), lower quartile "
              f"{1e6 * quartile:.4f} ({quartile / quartile_sc:.3f} × sc), fastest {1e6 * fastest:.4f}; "
              f"CPU time (all threads) median {1e6 * used:.4f} ({used / cpu_sc:.3f} × sc)")
    node_sc = statistics.median(node["sc"])
    print("the node pass alone (µs per element of the step, median of 5 per round):")
    for label, values in node.items():
        if not any(v == v for v in values):
            continue
        median = statistics.median(values)
        print(f"{label:>12}: {1e6 * median:.4f} ({median / node_sc:.3f} × sc; "
              f"{median / statistic[label][0]:.1%} of the median step)")


if __name__ == "__main__":
    main()
