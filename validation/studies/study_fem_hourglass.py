"""How much of the FEM wall force is the hourglass stabilisation: hydrostatic runs with softened moduli.

The hourglass moduli of ``fem_reference`` are elastic (``hourglass_moduli``: the EAS-derived moduli
from μ and ν), so where elements flow plastically they resist the non-uniform part of the
deformation more than the material would, and the more so the smaller σy is against E. This
study runs the hydrostatic scene (ν = 0.3, E = 10 GPa) for σy = 100 MPa (E/σy = 100, the
dataset's cases) and σy = 10 MPa (E/σy = 1000, the rigid-plastic check) at mesh levels ``--n``
with the hourglass moduli × s (``hourglass_scale``) for each s of ``--scales``, all over the same
loading time, and prints at selected ρ

- F̄/σy = F/(σy R_eq²) at s = 1 and its relative change at every other s;
- the hourglass energy over the internal energy at s = 1;
- the rigid-plastic offset F̄(E/σy = 1000)/F̄(E/σy = 100) − 1 at every s,

and, per level and s, the median of those changes over ρ ∈ [0.82, 0.98]. A result that changes
little when the moduli are halved is not an artefact of the stabilisation; one that does is at
most as accurate as that change (the stabilisation cannot be removed: s → 0 lets the hourglass
modes go free).

    nice -n 15 python -m validation.studies.study_fem_hourglass [--n 8,12 --scales 1,0.5,0.25 --periods 120 --runs runs/fem/hourglass]
"""

import argparse
from pathlib import Path

import numpy as np

from fem_reference import Material, hydrostatic, octant_mesh
from validation.fem_data import run_scene

YIELD_STRESSES = (100e6, 10e6)
ROWS = (0.98, 0.95, 0.90, 0.85, 0.82)
RANGE = (0.82, 0.98)


def run(runs, n, yield_stress, scale, periods):
    """History of the hydrostatic scene at level n with the hourglass moduli × ``scale`` (run or read back)."""
    material = Material(E=10e9, nu=0.3, yield_stress=yield_stress)
    scene = hydrostatic(material, octant_mesh(radius=0.5e-3, n=n, m=max(1, round(2 * n / 3))), to=0.78,
                        loading_periods=periods, hourglass_scale=scale)
    directory = Path(runs) / f"hourglass_n{n}_sy{yield_stress / 1e6:g}_s{scale:g}_P{periods:g}"
    return run_scene(scene, directory)[0]


def scaled_force(history, yield_stress, rho):
    """F̄/σy = F/(σy R_eq²) interpolated at the positions ``rho`` (the rows run at equal times, so nearly equal ρ)."""
    order = np.argsort(history["relative_position_x"])
    values = history["force_x"] / history["equivalent_radius"] ** 2 / yield_stress
    return np.interp(rho, history["relative_position_x"][order], values[order])


def level_table(runs, n, scales, periods):
    """Report lines of one mesh level."""
    grid = np.linspace(*RANGE, 81)
    force, share = {}, {}
    for sy in YIELD_STRESSES:
        for s in scales:
            h = run(runs, n, sy, s, periods)
            force[sy, s] = scaled_force(h, sy, np.concatenate([ROWS, grid]))
            if s == scales[0]:
                order = np.argsort(h["relative_position_x"])
                share[sy] = np.interp(ROWS, h["relative_position_x"][order], h["hourglass_to_internal"][order])
    rows = len(ROWS)
    out = [f"\nn = {n}, loading over {periods:g} T₁; change = F̄(s)/F̄(s = {scales[0]:g}) − 1; offset = F̄(E/σy = 1000)/F̄(E/σy = 100) − 1"]
    header = "  ρ   "
    for sy in YIELD_STRESSES:
        header += f"{f'F̄/σy E/σy={10e9 / sy:.0f}':>17s}{'hg/IE':>7s}" + "".join(f"{f'Δ s={s:g}':>10s}" for s in scales[1:])
    out.append(header + "".join(f"{f'offset s={s:g}':>14s}" for s in scales))
    for i, rho in enumerate(ROWS):
        line = f"  {rho:.2f}"
        for sy in YIELD_STRESSES:
            base = force[sy, scales[0]][i]
            line += f"{base:17.4f}{share[sy][i]:7.1%}" + "".join(f"{force[sy, s][i] / base - 1:+10.2%}" for s in scales[1:])
        out.append(line + "".join(f"{force[YIELD_STRESSES[1], s][i] / force[YIELD_STRESSES[0], s][i] - 1:+14.2%}"
                                  for s in scales))
    for sy in YIELD_STRESSES:
        base = force[sy, scales[0]][rows:]
        out.append(f"  E/σy = {10e9 / sy:.0f}: median change over ρ ∈ [{RANGE[0]}, {RANGE[1]}]: "
                   + ", ".join(f"s = {s:g}: {np.median(force[sy, s][rows:] / base - 1):+.2%}" for s in scales[1:]))
    offsets = [np.median(force[YIELD_STRESSES[1], s][rows:] / force[YIELD_STRESSES[0], s][rows:] - 1) for s in scales]
    out.append(f"  offset, median over ρ ∈ [{RANGE[0]}, {RANGE[1]}]: "
               + ", ".join(f"s = {s:g}: {o:+.2%}" for s, o in zip(scales, offsets)))
    return out


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", default="8,12", help="mesh levels")
    parser.add_argument("--scales", default="1,0.5,0.25", help="factors on the hourglass moduli, the reference first")
    parser.add_argument("--periods", type=float, default=120.0, help="loading time [T₁]")
    parser.add_argument("--runs", default="runs/fem/hourglass")
    args = parser.parse_args()
    scales = [float(s) for s in args.scales.split(",")]
    for n in (int(v) for v in args.n.split(",")):
        print("\n".join(level_table(args.runs, n, scales, args.periods)), flush=True)


if __name__ == "__main__":
    main()
