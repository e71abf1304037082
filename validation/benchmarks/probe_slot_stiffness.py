"""How good is the multi-rate pass's slot stiffness? Against a finite difference of the law.

On ``bench_dem_laws``'s packing (8000 spheres at D = 0.85, cached in ``--workdir``) after 30
steps under the particle-state law at ``--dt``, for the contacts of 200 random particles: the true
-dF_q/dr_q at fixed R_eq (central difference of ``particle_state_forces`` at a relative step of
1e-7 of one plane distance, the cell carried to first order as in the engine) against the two
estimates of ``dem_mini._state_kernels``: 2 pi r F / A (``slot_stiffness`` before its cap) and
the side's elastic stiffness 2 E* a + kappa A^2 / V_p0 (the time-step bookkeeping). Prints the
percentiles (1, 10, 50, 90, 99) of each ratio.

Run::

    python -m validation.benchmarks.probe_slot_stiffness --workdir runs/bench_dem_laws
"""

import argparse
import math
from pathlib import Path

import numba
import numpy as np

from dem_contact import engine
from dem_mini import _state_kernels

from . import bench_dem_laws

PERCENTILES = (1, 10, 50, 90, 99)


def contact_stiffnesses(sim, law, particles):
    """Rows (true -dF/dr, elastic estimate, 2 pi r F / A) for every loaded contact of ``particles``."""
    planes = sim.max_planes
    polygons, counts, scratch, bases, inner, areas, omegas, facets, strain = engine.particle_state_work(planes)
    normals, distances, forces = np.empty((planes, 3)), np.empty(planes), np.empty(planes)
    stiffness_scale = 2.0 * law.E / (1.0 - law.nu**2)
    rows = []
    for i in particles:
        count = _state_kernels._planes(sim.s, sim.radius, sim.lengths, sim.adj_start, sim.adj_other, i, normals,
                                       distances)
        volume, is_open = engine.particle_state_cell(normals, distances, count, polygons, counts, scratch, bases,
                                                     inner, facets)
        built = distances.copy()

        def sides(plane_distances):
            carried = volume + float(np.sum(facets[:count] * (plane_distances[:count] - built[:count])))
            engine.particle_state_forces(law.params, law.table, normals, plane_distances, count, sim.radius[i],
                                         sim.req[i], sim.free[i], carried, is_open, facets.copy(), polygons, counts,
                                         scratch, bases, inner, areas, omegas, strain, forces)
            return forces[:count].copy(), areas[:count].copy()

        force, area = sides(built.copy())
        for c in np.flatnonzero(force > 0.0):
            step = 1e-7 * built[c]
            up, down = built.copy(), built.copy()
            up[c] += step
            down[c] -= step
            true = -(sides(up)[0][c] - sides(down)[0][c]) / (2.0 * step)
            elastic = (stiffness_scale * math.sqrt(area[c] / math.pi)
                       + law.bulk_modulus * area[c] ** 2 / (4.0 * math.pi * sim.radius[i] ** 3 / 3.0))
            rows.append((true, elastic, 2.0 * math.pi * built[c] * force[c] / area[c]))
    return np.array(rows)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=8000)
    parser.add_argument("--particles", type=int, default=200)
    parser.add_argument("--workdir", default="runs/bench_dem_laws", help="packing cache (bench_dem_laws')")
    parser.add_argument("--dt", type=float, default=1.194e-10,
                        help="time step [s] (bench_dem_laws' common step on its 8000-sphere packing)")
    options = parser.parse_args(argv)
    numba.set_num_threads(1)
    packing = bench_dem_laws.dense_packing(options.n, Path(options.workdir))
    law = bench_dem_laws.laws()["particle state"]
    sim = bench_dem_laws.warmed(packing, law, 1, options.dt)
    sim.advance(10)
    particles = np.random.default_rng(0).choice(sim.n, options.particles, replace=False)
    rows = contact_stiffnesses(sim, law, particles)
    print(f"{len(rows)} loaded contacts of {options.particles} particles; {np.sum(rows[:, 0] <= 0)} with -dF/dr <= 0")
    print(f"percentiles {PERCENTILES}:")
    print("  true -dF/dr [N/m]:", np.percentile(rows[:, 0], PERCENTILES).round(0))
    print("  elastic (2 E* a + kappa A^2/V_p0) / true:", np.percentile(rows[:, 1] / rows[:, 0], PERCENTILES).round(3))
    print("  2 pi r F / A / true:", np.percentile(rows[:, 2] / rows[:, 0], PERCENTILES).round(3))


if __name__ == "__main__":
    main()
