"""Benchmark of fem_reference scenes: wall time of the paper mesh (n = 24, m = 16) to ρ = 0.78.

Two measurements, side by side in one run, of the hydrostatic scene of the dataset's cases
(E = 10 GPa, σy = 100 MPa) at the scene's default loading time (30 T₁; the dataset's 480 T₁ takes
16 × as many steps) and damping:

- ``--full``: the scene end to end for each ν given (outputs, contact areas and checkpoints
  included), written to a scratch run directory under ``--runs`` (deleted first, so it is always
  re-timed; it is not a dataset run);
- ``--segment F``: for each ν of ``--nu`` and each thread count of ``--threads``, the first
  fraction F of the loading time with the bare :class:`Simulation` (chunks of 100 steps), giving
  element-steps/s and a projected full-run time = (steps so far × loading time / time so far) /
  (steps/s). The projection is a lower bound: the step shrinks as the elements are compressed
  (where ``--full`` ran the same ν, the two are printed together so the bias is visible).

Load average before and after every figure (other processes distort them). The speed goals
(the paper mesh to ρ = 0.78): ν = 0.3 in ≤ 5 min and ν = 0.49 in ≤ 15 min on 2 cores.

    python -m validation.benchmarks.bench_fem_scenes [--nu 0.3,0.49 --threads 1,2 --segment 0.2 --full 0.3]
"""

import argparse
import json
import os
import shutil
import time
from pathlib import Path

import numba

from fem_reference import Material, hydrostatic, octant_mesh


def scene_of(nu, mesh):
    return hydrostatic(Material(E=10e9, nu=nu, yield_stress=100e6), mesh, to=0.78)


def full_run(nu, mesh, runs):
    directory = Path(runs) / f"bench_hydrostatic_nu{nu:.2f}_sy100_n{mesh.n}"
    shutil.rmtree(directory, ignore_errors=True)
    scene = scene_of(nu, mesh)
    before = os.getloadavg()
    start = time.perf_counter()
    history = scene.run(out=directory, progress=False)
    elapsed = time.perf_counter() - start
    steps = json.loads((directory / "outcome.json").read_text())["steps"]
    print(f"full    ν = {nu:<4g} {numba.get_num_threads()} thr: {elapsed:6.0f} s = {elapsed / 60:5.1f} min for {steps} steps, "
          f"{steps * mesh.n_elements / elapsed / 1e6:.2f} M element-steps/s; F(0.78) = {history['force_x'][-1]:.1f} N; "
          f"load {_load(before)} → {_load(os.getloadavg())}", flush=True)


def segment(nu, mesh, fraction):
    scene = scene_of(nu, mesh)
    sim = scene.simulation()
    sim.advance(1)  # compiled kernels loaded outside the timing
    end = fraction * scene.walls.duration
    before = os.getloadavg()
    start, first = time.perf_counter(), sim.step
    while sim.time < end:
        sim.advance(100)
    elapsed, steps = time.perf_counter() - start, sim.step - first
    rate = steps * mesh.n_elements / elapsed
    projected_steps = sim.step * scene.walls.duration / sim.time
    projected = projected_steps * mesh.n_elements / rate
    print(f"segment ν = {nu:<4g} {numba.get_num_threads()} thr: {steps} steps ({fraction:.0%} of the loading time) in "
          f"{elapsed:.0f} s, {rate / 1e6:.2f} M element-steps/s; projected full run ≥ {projected_steps:.0f} steps, "
          f"≥ {projected / 60:.1f} min; load {_load(before)} → {_load(os.getloadavg())}", flush=True)


def _load(average):
    return "/".join(f"{v:.2f}" for v in average)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--nu", default="0.3,0.49", help="ν of the segment measurements")
    parser.add_argument("--threads", default="1,2", help="thread counts of the segment measurements")
    parser.add_argument("--segment", type=float, default=0.2, help="fraction of the loading time (0: none)")
    parser.add_argument("--full", default="0.3", help="ν of the end-to-end runs on the last thread count ('': none)")
    parser.add_argument("--n", type=int, default=24)
    parser.add_argument("--runs", default="runs/bench_fem_scenes")
    args = parser.parse_args()
    threads = [int(t) for t in args.threads.split(",")]
    m = round(2 * args.n / 3)
    mesh = octant_mesh(radius=0.5e-3, n=args.n, m=m)
    print(f"paper mesh n={args.n} m={m}: {mesh.n_elements} elements; threading layer {numba.config.THREADING_LAYER}; "
          f"load average {_load(os.getloadavg())}", flush=True)
    if args.segment > 0:
        for nu in (float(v) for v in args.nu.split(",")):
            for count in threads:
                numba.set_num_threads(count)
                segment(nu, mesh, args.segment)
    numba.set_num_threads(threads[-1])
    for nu in (float(v) for v in args.full.split(",") if v):
        full_run(nu, mesh, args.runs)


if __name__ == "__main__":
    main()
