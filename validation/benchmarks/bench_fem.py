"""Benchmark of fem_reference: element-steps per second on the paper mesh, 1 and 2 threads.

Runs a plastic hydrostatic compression of the n = 24, m = 16 octant (41 472 elements), first far
enough for plasticity and contact to be active, then times chunks of steps with 1 and 2 numba
threads alternately, side by side in one process, and prints the medians, their ratio, the
element pass and node pass alone, and the load average (other processes distort the figures).

    python -m validation.benchmarks.bench_fem [--n 24 --m 16 --repeats 5]
"""

import argparse
import os
import statistics
import time

import numba

from fem_reference import Material, Simulation, WallSchedule, octant_mesh
from fem_reference import _element_kernels, _solver_kernels


def timed(function, repeats):
    samples = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        samples.append(time.perf_counter() - start)
    return statistics.median(samples)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=24)
    parser.add_argument("--m", type=int, default=16)
    parser.add_argument("--steps", type=int, default=40, help="steps per timed chunk")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--stabilisation", default="gamma", choices=("gamma", "h"))
    args = parser.parse_args()

    radius = 0.5e-3
    mesh = octant_mesh(radius=radius, n=args.n, m=args.m)
    material = Material(E=10e9, nu=0.3, yield_stress=100e6)
    period = material.fundamental_period(radius)
    walls = WallSchedule(start=radius).move(duration=20 * period, to=0.8 * radius, damping=0.1)
    sim = Simulation(mesh, material, walls, stabilisation=args.stabilisation)
    print(f"mesh n={args.n} m={args.m}: {mesh.n_elements} elements, {mesh.n_nodes} nodes; "
          f"stabilisation {args.stabilisation}; numba {numba.__version__}, "
          f"threading layer {numba.config.THREADING_LAYER}")
    sim.advance(1)
    warm = int(0.5 * period / sim.time_step)
    sim.advance(warm)  # contact and plasticity under way
    plastic = (sim.solid.state.plastic_strain > 0).mean()
    print(f"after {sim.step} steps: {plastic:.1%} of elements plastic, "
          f"{sim.contact.sum()} contact dofs")

    solid = sim.solid
    flat = solid.element_forces.reshape(-1, 3)
    walls_now = sim.walls.position(sim.time)

    def element_pass():
        _element_kernels.element_pass(
            *solid.element_pass_arguments(sim.displacement), False, solid.element_forces, solid.element_energies, False,
        )

    def node_pass():
        _solver_kernels.node_pass(
            flat, solid.node_offsets, solid.node_slots, sim.masses, sim.fixed, mesh.points,
            sim.displacement.copy(), sim.velocity.copy(), sim.contact.copy(), sim.walls.axis_walls, walls_now,
            0.0, sim.time_step, sim.time_step, sim.totals.copy(), sim.work.copy(),
        )

    results = {1: {}, 2: {}}
    for _ in range(2):  # alternate so that a burst of foreign load hits both alike
        for threads in (1, 2):
            numba.set_num_threads(threads)
            results[threads].setdefault("step", []).append(
                timed(lambda: sim.advance(args.steps), args.repeats) / args.steps
            )
            results[threads].setdefault("element", []).append(timed(element_pass, args.repeats * 4))
            results[threads].setdefault("node", []).append(timed(node_pass, args.repeats * 4))
            print(f"  threads={threads} load average {os.getloadavg()}")
    rates = {}
    for threads in (1, 2):
        rates[threads] = {k: mesh.n_elements / min(v) for k, v in results[threads].items()}
        r = rates[threads]
        print(f"{threads} thread(s): full step {r['step'] / 1e6:.2f} M element-steps/s "
              f"({1e6 / r['step']:.3f} µs/element-step); element pass {r['element'] / 1e6:.2f} M/s; "
              f"node pass {r['node'] / 1e6:.2f} M element-equivalents/s")
    print(f"2-thread / 1-thread ratio: full step {rates[2]['step'] / rates[1]['step']:.2f}, "
          f"element pass {rates[2]['element'] / rates[1]['element']:.2f}")
    print(f"goal 4.0 M element-steps/s on 2 cores: reached {rates[2]['step'] / 4e6:.0%}")
    print(f"load average at the end {os.getloadavg()}")


if __name__ == "__main__":
    main()
