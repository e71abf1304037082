"""Relaxed wall forces: does the loading-rate error of fem_reference relax away at fixed walls?

The hydrostatic scene loads continuously over P·T₁ (``validation/studies/study_fem_rate.py``: its wall
forces change by up to 1 % (ν = 0.3) and 4 % (ν = 0.49) when P doubles from 30). This study runs
the same scene and, at a set of wall positions ρ = w/R_p0, branches off: it saves the state, holds
the walls at exactly ρ with damping ratio 1 (every mode decays at least like (1 + ω₁t) e^(−ω₁t))
for ``--hold`` T₁, records the relaxed wall force, restores the state and loads on. It prints,
for each pair of loading times (P, 2P), the largest and median change of the dynamic force (at the
same ρ, interpolated between steps) and of the relaxed force, and how much the relaxed force still
moves over the last half of the hold (its own convergence).

If the relaxed forces of P and 2P agree where the dynamic ones do not, the rate error is a
dynamic lag and relaxed branch points give quasi-static reference values; if not, the loading
rate has changed the plastic state itself.

    nice -n 15 python -m validation.studies.study_fem_relaxation [--n 12 --periods 30,60 --points 20 --hold 2]
"""

import argparse
import math
import os
import time

import numpy as np

from fem_reference import Material, WallSchedule, hydrostatic, octant_mesh
from validation.studies.study_fem_rate import MESH_M

RADIUS = 0.5e-3


def time_at(walls, position, end):
    """The time at which wall x reaches ``position`` (bisection: the walls only close in)."""
    low, high = 0.0, end
    for _ in range(100):
        middle = 0.5 * (low + high)
        if walls.position(middle)[0] > position:
            low = middle
        else:
            high = middle
    return high


def advance_to(sim, target):
    """Advance ``sim`` to at least time ``target``; the Output of the last step."""
    steps = max(1, math.ceil((target - sim.time) / sim.planned_time_step() - 1e-9))
    return sim.advance(steps)


def branch(sim, rho, hold, period):
    """Relaxed full-particle wall force at walls held at ρ for ``hold`` T₁: (F at ½ hold, F at the end)."""
    state, loading = sim.state(), sim.walls
    sim.walls = WallSchedule(start=np.full(3, rho * RADIUS)).hold(duration=sim.time + hold * period, damping=1.0)
    start = sim.time
    half = advance_to(sim, start + 0.5 * hold * period)
    end = advance_to(sim, start + hold * period)
    sim.load_state(state)
    sim.walls = loading
    return 4.0 * half.wall_force[0], 4.0 * end.wall_force[0]


def run(nu, yield_stress, n, periods, targets, hold):
    """(dynamic F at targets, relaxed F at targets, relaxed F at half hold, wall time)."""
    material = Material(E=10e9, nu=nu, yield_stress=yield_stress)
    scene = hydrostatic(material, octant_mesh(radius=RADIUS, n=n, m=MESH_M[n]), to=0.78, loading_periods=periods)
    sim = scene.simulation()
    end = scene.walls.duration
    dynamic, relaxed, halfway = [], [], []
    started = time.perf_counter()
    for rho in targets:
        target = time_at(scene.walls, rho * RADIUS, end)
        before = sim.walls.position(sim.time)[0], 4.0 * sim.totals[0]
        output = advance_to(sim, target)
        after = output.wall_position[0], 4.0 * output.wall_force[0]
        # the dynamic force at exactly ρ, linear between the last two steps
        weight = 0.0 if after[0] == before[0] else (rho * RADIUS - before[0]) / (after[0] - before[0])
        dynamic.append(before[1] + weight * (after[1] - before[1]))
        mid, last = branch(sim, rho, hold, scene.period)
        halfway.append(mid)
        relaxed.append(last)
    return np.array(dynamic), np.array(relaxed), np.array(halfway), time.perf_counter() - started


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=12)
    parser.add_argument("--cases", default="0.3:100e6,0.49:100e6", help="nu:yield_stress,...")
    parser.add_argument("--periods", default="30,60")
    parser.add_argument("--points", type=int, default=20, help="branch points, ρ evenly in [0.79, 0.98]")
    parser.add_argument("--hold", type=float, default=2.0, help="length of each relaxation [T1]")
    args = parser.parse_args()
    periods = [float(p) for p in args.periods.split(",")]
    targets = np.linspace(0.98, 0.79, args.points)
    print(f"hydrostatic, n = {args.n}, {args.points} branch points ρ = 0.98 … 0.79, hold {args.hold} T1 at "
          f"damping ratio 1; load average {os.getloadavg()}")
    print("nu    σy[MPa]  P → 2P    dynamic: max / median |ΔF|/F, median ΔF/F   relaxed: max / median |ΔF|/F, "
          "median ΔF/F   at ρ    relaxed F, last half of hold: max change   relaxation ΔF/F: median at P, 2P   "
          "wall time (P, 2P)")
    for case in args.cases.split(","):
        nu, yield_stress = (float(v) for v in case.split(":"))
        results = {p: run(nu, yield_stress, args.n, p, targets, args.hold) for p in periods}
        for fast, slow in zip(periods[:-1], periods[1:]):
            (df, rf, hf, tf), (ds, rs, hs, ts) = results[fast], results[slow]
            dynamic = np.abs(df - ds) / ds
            relaxed = np.abs(rf - rs) / rs
            settling = max(np.max(np.abs(rf - hf) / rf), np.max(np.abs(rs - hs) / rs))
            print(f"{nu:<5g} {yield_stress / 1e6:<8g} {fast:>3g} → {slow:<4g}  {dynamic.max():9.2%} / {np.median(dynamic):6.2%}, "
                  f"{np.median((df - ds) / ds):+6.2%}        {relaxed.max():7.2%} / {np.median(relaxed):6.2%}, "
                  f"{np.median((rf - rs) / rs):+6.2%}   {targets[np.argmax(relaxed)]:.3f}   {settling:10.2%}   "
                  f"{np.median((rf - df) / df):+6.2%}, {np.median((rs - ds) / ds):+6.2%}   {tf:.0f} s, {ts:.0f} s", flush=True)
    print(f"load average {os.getloadavg()}")


if __name__ == "__main__":
    main()
