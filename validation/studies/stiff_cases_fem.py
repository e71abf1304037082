"""Stiff and extreme cases of fem_reference, one table row each: passed, or detected and reported.

1. ν = 0.49 with E/σy = 50 and 100 (σy = 200, 100 MPa), hydrostatic to ρ = 0.78: hourglass energy
   below 5 % of the internal energy at the end, no inverted element (smallest scaled Jacobian over
   the run > 0), a smooth wall force, KE/internal energy small. Smoothness, over ρ ∈ [0.78, 0.98]
   (rows Δρ ≈ 0.0005 apart): the *drop*, the largest fall of F below its running maximum (a
   loading curve that rings falls back; a smooth one never does), and the *roughness*, the largest
   relative deviation of F from a centred least-squares quadratic in ρ through 9 rows, where
   D < 0.99 (the onset of the bulk branch is a genuine kink; ``fem_reference.force_smoothness``,
   which every scene also runs at its end, see ``fem_reference.quality``). Measured: drop 0 and roughness
   0.6–1.1 % for ν = 0.3 and 0.45 (n = 12–24; the roughness is the steps of nodes entering
   contact); for ν = 0.49 loaded too fast (15 T₁ at n = 12, 10 T₁ at n = 8) drop 3–12 % and
   roughness 4–7 %. "Smooth" is drop < 1 % and roughness < 2 %.
2. Past full density (bulk branch): ν = 0.3, σy = 100 MPa to ρ = 0.74. Once the cell is filled
   (D = V_h/w³ → 1) the pressure must follow the bulk law of the volumetric function,
   P ≈ κ(1 − V/V_p0) (docs/model.md (S-4)) for ``quadratic``; printed: D at the end and P/[κ(1 − V/V_p0)].
3. A time step above the stable one: the constructor refuses safety > 1, and a step forced to
   2× the estimate (past the check) is caught as a DivergenceError with its step and time.

Runs are kept in ``--runs``; a finished run there is reused only if it is the same scene (the
dataset's ν = 0.49 runs at n = 24 are: ``--runs runs/fem480 --loading-periods 480``).

    nice -n 15 python -m validation.studies.stiff_cases_fem [--n 24 --yield-stress 200e6,100e6 --runs runs/fem
                                                      --loading-periods 30]
"""

import argparse
import os
import time
from pathlib import Path

from densecontact import DivergenceError
from fem_reference import Material, Simulation, force_smoothness as smoothness, hydrostatic, octant_mesh
from fem_reference.scenes import DEFAULT_LOADING_PERIODS
from validation.cases import mesh_shell_divisions
from validation.fem_data import run_scene

RADIUS = 0.5e-3


def run(runs, name, material, n, to, loading_periods=DEFAULT_LOADING_PERIODS):
    """The history of the hydrostatic scene in ``runs/<name>_n<n>``: run, resumed, or read back if
    a finished run of this very scene is there (a run of another loading time is refused)."""
    mesh = octant_mesh(radius=RADIUS, n=n, m=mesh_shell_divisions(n))
    scene = hydrostatic(material, mesh, to=to, loading_periods=loading_periods)
    return run_scene(scene, Path(runs) / f"{name}_n{n}")[0]


def stiff_rows(runs, n, yield_stresses=(200e6, 100e6), loading_periods=DEFAULT_LOADING_PERIODS):
    print(f"hydrostatic, loaded over {loading_periods:g} T1")
    print("case                          E/σy  hg/IE end  min scaled J  KE/IE max  drop    roughness  F(0.78) [N]  verdict")
    for sy in yield_stresses:
        material = Material(E=10e9, nu=0.49, yield_stress=sy)
        h = run(runs, f"hydrostatic_nu0.49_sy{sy / 1e6:g}", material, n, 0.78, loading_periods)
        inside = (h["relative_position_x"] >= 0.78) & (h["relative_position_x"] <= 0.98)
        hg, jac = h["hourglass_to_internal"][-1], h["min_scaled_jacobian"].min()
        ke, (drop, rough) = h["kinetic_to_internal"][inside].max(), smoothness(h)
        ok = hg < 0.05 and jac > 0 and drop < 0.01 and rough < 0.02
        print(f"ν=0.49 σy={sy / 1e6:g} MPa n={n:<10d} {10e9 / sy:5.0f}  {hg:8.2%}   {jac:10.3f}    "
              f"{ke:.2e}   {drop:5.2%}   {rough:6.2%}    {h['force_x'][-1]:10.1f}   {'passed' if ok else 'FAILED'}")


def bulk_row(runs, n):
    material = Material(E=10e9, nu=0.3, yield_stress=100e6)
    h = run(runs, "bulk_nu0.30_sy100_to0.74", material, n, 0.74)
    bulk = material.bulk_modulus * (1.0 - h["volume_ratio"][-1])
    ratio = h["pressure"][-1] / bulk
    dense = h["relative_density"][-1]
    print(f"past full density ν=0.3 σy=100 MPa n={n} to ρ=0.74: D = {dense:.5f}, P = {h['pressure'][-1] / 1e6:.1f} MPa, "
          f"κ(1 − V/V_p0) = {bulk / 1e6:.1f} MPa, ratio {ratio:.3f}, min scaled J {h['min_scaled_jacobian'].min():.3f}, "
          f"hg/IE {h['hourglass_to_internal'][-1]:.2%}")


def time_step_rows():
    mesh = octant_mesh(radius=RADIUS, n=6, m=4)
    material = Material(E=10e9, nu=0.49, yield_stress=100e6)
    walls = hydrostatic(material, mesh, to=0.78).walls
    try:
        Simulation(mesh, material, walls, time_step_safety=1.5)
        print("time step safety 1.5: NOT refused")
    except ValueError as error:
        print(f"time step safety 1.5 at construction: refused ({error})")
    sim = Simulation(mesh, material, walls)
    sim.time_step_safety = 2.0  # past the check, as if the stable-step estimate were 2× too large
    try:
        for _ in range(200):
            sim.advance(20)
        print("time step 2× the estimate: NOT caught")
    except DivergenceError as error:
        print(f"time step 2× the estimate: caught ({error})")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=24)
    parser.add_argument("--bulk-n", type=int, default=12)
    parser.add_argument("--yield-stress", default="200e6,100e6", help="σy of the ν = 0.49 rows [Pa]")
    parser.add_argument("--runs", default="runs/fem")
    parser.add_argument("--loading-periods", type=float, default=DEFAULT_LOADING_PERIODS,
                        help=f"loading time of the ν = 0.49 rows [T1] ({DEFAULT_LOADING_PERIODS:g}; the dataset's: 480)")
    args = parser.parse_args()
    print(f"load average {os.getloadavg()}")
    start = time.perf_counter()
    stiff_rows(args.runs, args.n, [float(v) for v in args.yield_stress.split(",")], args.loading_periods)
    bulk_row(args.runs, args.bulk_n)
    time_step_rows()
    print(f"wall time {time.perf_counter() - start:.0f} s; load average {os.getloadavg()}")


if __name__ == "__main__":
    main()
