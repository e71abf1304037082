"""Loading-rate study of fem_reference: do the wall forces change when the loading time is doubled?

Runs the hydrostatic scene (or, with ``--rates``, a triaxial path) to ρ = ``--to`` (0.78) with
loading times P·T₁ (T₁ the fundamental period) for each P of ``--periods`` and each case, then
prints, for every consecutive pair (P, 2P), the largest and the median relative change of the wall
forces |F_P − F_2P| / F_2P over ρ ∈ [to, 0.98] (ρ of the fastest wall; rows at the same wall
positions; the largest change of the three walls at each row over the largest wall force there),
the largest KE/internal-energy ratio and the largest relative difference between the fastest
wall's force and its symmetry-plane reaction (inertia plus damping) at P.
The quasi-static criterion of the issue is a change below 0.5 %. Runs are kept in ``--runs`` and
reused, so the study can be interrupted and rerun.

``--correct-from M`` asks whether the rate change measured on a coarser mesh M can correct the
fast run of level n: for the first and last loading time it predicts the slow force at level n
as F_fast(n) + [F_slow(M) − F_fast(M)] and prints the largest and median error of that
prediction next to that of the uncorrected fast run, and how often the fast run's error at level
n leaves the rate-error band of level M, without and with the safety factor that makes it the
dataset's FEM uncertainty (``validation.fem_data.RATE_SAFETY``).

    nice -n 15 python -m validation.studies.study_fem_rate [--n 12 --cases 0.3:100e6,0.49:100e6 --periods 15,30,60]
    nice -n 15 python -m validation.studies.study_fem_rate --n 16 --periods 30,480 --correct-from 12
    nice -n 15 python -m validation.studies.study_fem_rate --n 16 --cases 0.3:100e6 --rates 1,0,0 --to 0.6 --periods 480,960
"""

import argparse
import os
from pathlib import Path

import numpy as np

from fem_reference import Material, hydrostatic, octant_mesh, triaxial
from fem_reference.scenes import DEFAULT_DAMPING, DEFAULT_RAMP_PERIODS
from validation.fem_data import run_scene
from validation.fem_data import RATE_SAFETY, at_positions, change_over, rate_error

RADIUS = 0.5e-3
MESH_M = {6: 4, 8: 6, 12: 8, 16: 11, 24: 16}
RANGE = (0.78, 0.98)
HYDROSTATIC = (1.0, 1.0, 1.0)
AXES = "xyz"


def run_case(runs, n, nu, yield_stress, periods, damping, ramp, outputs=440, rates=HYDROSTATIC, to=RANGE[0]):
    """(history, wall time [s]) of one run in ``runs``, run, resumed or read back (:func:`run_scene`)."""
    name = f"rate_n{n}_nu{nu:g}_sy{yield_stress / 1e6:g}_P{periods:g}_xi{damping:g}_ramp{ramp:g}"
    if tuple(rates) != HYDROSTATIC:
        name += "_rates" + "-".join(f"{r:g}" for r in rates)
    if to != RANGE[0]:
        name += f"_to{to:g}"
    directory = Path(runs) / (name if outputs == 440 else f"{name}_out{outputs}")
    material = Material(E=10e9, nu=nu, yield_stress=yield_stress)
    mesh = octant_mesh(radius=RADIUS, n=n, m=MESH_M[n])
    options = dict(to=to, loading_periods=periods, damping=damping, ramp_periods=ramp, outputs=outputs)
    if tuple(rates) == HYDROSTATIC:
        scene = hydrostatic(material, mesh, **options)
    else:
        scene = triaxial(material, mesh, rates, **options)
    return run_scene(scene, directory)


def at_rows(history, rho, axis="x", wall="x"):
    """The force on ``wall`` of ``history`` linearly interpolated at the positions ``rho`` of ``axis``."""
    return at_positions(rho, history[f"relative_position_{axis}"], history[f"force_{wall}"])


def compare(slow, fast, axis="x", low=RANGE[0]):
    """(max, median relative force change, ρ of the max, max shift in ρ, fraction of rows > 0.5 %,
    fraction of rows where the fast run's force on ``axis`` exceeds the slow run's).

    Forces are compared at equal ρ of the fastest wall ``axis`` over [``low``, 0.98] (the slow run
    linearly interpolated, Δρ ≈ 0.0005 between rows): at each row the largest change of the three
    walls' forces relative to the largest of the slow run's three (hydrostatic: |ΔF|/F; a lateral
    wall that is barely touched has a tiny force whose own relative change says nothing). The
    shift is the distance in ρ from each fast-run row to where the slow run has the same force on
    ``axis``: where the force is steep (bulk branch) a tiny lag in position is a large change.
    """
    rho = fast[f"relative_position_{axis}"]
    inside = (rho >= low) & (rho <= RANGE[1])
    # the ramp-up lasts a fixed 2 T1, so rows of different loading times sit at different ρ:
    # compare at the fast run's ρ, the slow run interpolated
    slow_forces = np.array([at_rows(slow, rho[inside], axis, wall) for wall in AXES])
    fast_forces = np.array([fast[f"force_{wall}"][inside] for wall in AXES])
    change = change_over(np.max(np.abs(fast_forces - slow_forces), axis=0), np.max(slow_forces, axis=0))
    rising = np.maximum.accumulate(slow[f"force_{axis}"])
    matched = np.interp(fast[f"force_{axis}"][inside], rising, slow[f"relative_position_{axis}"])
    shift = np.abs(matched - rho[inside])
    higher = np.mean(fast[f"force_{axis}"][inside] > slow_forces[AXES.index(axis)])
    return (change.max(), np.median(change), rho[inside][np.argmax(change)], shift.max(), np.mean(change > 0.005),
            higher)


def correction_errors(fast, slow, coarse_fast, coarse_slow):
    """Errors over ``RANGE``, at every second row of the fast run of the fine level (the rows of
    the dataset's CSVs), against the slow run of the fine level: (max, median) of the fast run,
    (max, median) of the fast run corrected by the coarse level's change F_slow − F_fast, and the
    fraction of rows and the largest amount by which the fast run's error exceeds the coarse
    level's rate-error band (``validation.fem_data.rate_error``, the dataset's FEM uncertainty)."""
    fast = {name: values[::2] for name, values in fast.items()}  # the dataset's rows (Δρ ≈ 0.001)
    rho = fast["relative_position_x"]
    inside = (rho >= RANGE[0]) & (rho <= RANGE[1])
    truth = at_rows(slow, rho)[inside]
    coarse = at_rows(coarse_fast, rho)
    change = (at_rows(coarse_slow, rho) - coarse)[inside]
    errors = []
    for estimate in (fast["force_x"][inside], fast["force_x"][inside] + change):
        relative = np.abs(estimate - truth) / truth
        errors += [relative.max(), np.median(relative)]
    for safety in (1.0, RATE_SAFETY):
        band = rate_error(rho, coarse, coarse_slow["relative_position_x"], coarse_slow["force_x"], safety=safety)
        excess = np.abs(fast["force_x"][inside] - truth) / truth - band[inside]
        errors += [np.mean(excess > 0.0), max(excess.max(), 0.0)]
    return errors


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=12)
    parser.add_argument("--cases", default="0.3:100e6,0.49:100e6", help="nu:yield_stress,...")
    parser.add_argument("--periods", default="15,30,60")
    parser.add_argument("--rates", default="1,1,1", help="relative wall rates x,y,z (1,1,1: hydrostatic)")
    parser.add_argument("--to", type=float, default=RANGE[0], help="final ρ of the fastest wall (0.78)")
    parser.add_argument("--damping", type=float, default=DEFAULT_DAMPING)
    parser.add_argument("--ramp", type=float, default=DEFAULT_RAMP_PERIODS, help="ramp-up from rest [T1]")
    parser.add_argument("--outputs", type=int, default=440,
                        help="history rows per run (the dataset's 440 rows are 5e-4 apart in ρ; more rows "
                             "remove the error of interpolating one run at the other's ρ where F is steep)")
    parser.add_argument("--runs", default="runs/fem/rate")
    parser.add_argument("--correct-from", type=int, default=None, metavar="M",
                        help="also correct the fast run by the rate change of mesh level M (module docstring)")
    args = parser.parse_args()
    for name, level in (("--n", args.n), ("--correct-from", args.correct_from)):
        if level is not None and level not in MESH_M:
            parser.error(f"{name} must be one of the mesh levels {sorted(MESH_M)}, got {level}")
    rates = tuple(float(r) for r in args.rates.split(","))
    if len(rates) != 3 or min(rates) < 0.0 or max(rates) <= 0.0:
        parser.error(f"--rates must be three rates >= 0, at least one > 0, got {args.rates}")
    if not 0.5 <= args.to < RANGE[1]:
        parser.error(f"--to must be in [0.5, {RANGE[1]}), got {args.to}")
    if args.correct_from is not None and rates != HYDROSTATIC:
        parser.error("--correct-from compares hydrostatic runs only (--rates 1,1,1)")
    axis = AXES[int(np.argmax(rates))]
    periods = [float(p) for p in args.periods.split(",")]
    scene = "hydrostatic" if rates == HYDROSTATIC else f"triaxial, rates {args.rates} (ρ of wall {axis})"
    print(f"{scene} to ρ = {args.to}, n = {args.n}, ξ = {args.damping}, ramp {args.ramp} T1, {args.outputs} rows; "
          f"load average {os.getloadavg()}")
    print("nu    σy[MPa]  P → 2P     max |ΔF|/F   median  > 0.5 %   at ρ    max Δρ   F_P > F_2P  max KE/IE(P)  "
          "max |F−R|/F(P)  wall time(P)")
    for case in args.cases.split(","):
        nu, yield_stress = (float(v) for v in case.split(":"))
        histories = {}
        for p in periods:
            histories[p] = run_case(args.runs, args.n, nu, yield_stress, p, args.damping, args.ramp, args.outputs,
                                    rates, args.to)
        for fast, slow in zip(periods[:-1], periods[1:]):
            hf, wall = histories[fast]
            worst, median, where, shift, above, higher = compare(histories[slow][0], hf, axis, args.to)
            rho = hf[f"relative_position_{axis}"]
            inside = (rho >= args.to) & (rho <= RANGE[1])
            ke = hf["kinetic_to_internal"][inside].max()
            force = hf[f"force_{axis}"][inside]
            imbalance = (np.abs(force - hf[f"reaction_{axis}"][inside]) / force).max()
            print(f"{nu:<5g} {yield_stress / 1e6:<8g} {fast:>3g} → {slow:<4g}  {worst:10.2%}  {median:8.2%}  {above:6.0%}  "
                  f"{where:.3f}  {shift:.1e}  {higher:8.0%}    {ke:.2e}      {imbalance:.2%}          {wall:.0f} s", flush=True)
        if args.correct_from is not None:
            first, last = periods[0], periods[-1]
            coarse = [run_case(args.runs, args.correct_from, nu, yield_stress, p, args.damping, args.ramp,
                               args.outputs)[0] for p in (first, last)]
            raw_max, raw_median, max_error, median_error, *outside = correction_errors(
                histories[first][0], histories[last][0], *coarse)
            print(f"      F({first:g} T1) against F({last:g} T1) at n = {args.n}: max {raw_max:.2%}, median {raw_median:.2%}; "
                  f"corrected by the change at n = {args.correct_from}: max {max_error:.2%}, median {median_error:.2%}\n"
                  f"      outside the n = {args.correct_from} rate-error band: {outside[0]:.0%} of rows, by at most "
                  f"{outside[1]:.2%}; outside {RATE_SAFETY:g} × the band (the dataset's FEM uncertainty): "
                  f"{outside[2]:.0%} of rows, by at most {outside[3]:.2%}", flush=True)
    print(f"load average {os.getloadavg()}")


if __name__ == "__main__":
    main()
