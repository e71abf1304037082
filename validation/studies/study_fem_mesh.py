"""Mesh study of fem_reference: element quality, volume error and its rate, stable time step.

Prints, per (n, m): elements, nodes, minimum and 5th-percentile scaled Jacobian, the relative
volume error against πR³/6 and the fitted convergence rate; then, on coarse meshes, the critical
time step from power iteration on M⁻¹K (K by central differences of the internal forces) against
the step the solver takes at safety 1, for ν = 0.3 and 0.49 and both stabilisations.

    python -m validation.studies.study_fem_mesh
"""

import math
import os

import numpy as np

from fem_reference import Material, Simulation, WallSchedule, octant_mesh

RADIUS = 0.5e-3
MESHES = [(4, 3), (6, 4), (8, 6), (12, 8), (16, 11), (24, 16), (32, 21)]


def quality_table():
    print("n   m  elements   nodes  minSJ  p5SJ   volume error   h-measure (mean, max)")
    sizes, errors = [], []
    for n, m in MESHES:
        mesh = octant_mesh(radius=RADIUS, n=n, m=m)
        sj = mesh.scaled_jacobians()
        error = mesh.volume_error()
        sizes.append(n)
        errors.append(-error)
        measure = non_parallelepiped_measure(mesh)
        print(f"{n:<3d} {m:<3d} {mesh.n_elements:8d} {mesh.n_nodes:7d}  {sj.min():.3f}  "
              f"{np.percentile(sj, 5):.3f}  {error:+.3e}     {measure.mean():.3f}, {measure.max():.3f}")
    rate = -np.polyfit(np.log(sizes), np.log(errors), 1)[0]
    print(f"fitted volume-error rate: O(h^{rate:.2f})")


def non_parallelepiped_measure(mesh):
    """max_α |h_α · X| / (8 min_k a_k): how far the h-variant is from the patch test (docs/fem.md §1.7)."""
    from fem_reference.element import HOURGLASS_VECTORS, ElementReference

    reference = ElementReference(mesh.points, mesh.cells, "gamma")
    projections = np.einsum("aI,eIj->eaj", HOURGLASS_VECTORS, mesh.points[mesh.cells])
    return np.abs(projections).max(axis=(1, 2)) / (8 * reference.half_lengths.min(axis=1))


def critical_step(sim, iterations=400):
    solid, free = sim.solid, sim.fixed.ravel() == 0
    inverse_mass = np.repeat(1.0 / sim.masses, 3)
    v = np.random.default_rng(0).standard_normal(free.sum())
    scale = 1e-9 * RADIUS
    omega_squared = 0.0
    for _ in range(iterations):
        v /= np.linalg.norm(v)
        u = np.zeros(sim.mesh.points.size)
        u[free] = scale * v
        Kv = (solid.internal_forces(u.reshape(-1, 3)) - solid.internal_forces(-u.reshape(-1, 3))).ravel() / 2
        w = (inverse_mass * Kv)[free] / scale
        omega_squared = w @ v
        v = w
    return 2.0 / math.sqrt(omega_squared)


def time_step_table():
    print("\ncritical time step (power iteration) vs the solver's dt at safety 1 (= min V/A_max / c_d)")
    print("n  m  nu    stabilisation  dt_crit/(L/c_d)")
    for n, m in [(3, 2), (4, 3), (6, 4)]:
        mesh = octant_mesh(radius=RADIUS, n=n, m=m)
        for nu in (0.3, 0.49):
            for stabilisation in ("gamma", "h"):
                sim = Simulation(mesh, Material(E=10e9, nu=nu), WallSchedule(start=2 * RADIUS).hold(1.0),
                                 stabilisation=stabilisation, time_step_safety=1.0)
                print(f"{n}  {m}  {nu:.2f}  {stabilisation:13s}  {critical_step(sim) / sim.stable_time_step():.3f}")


if __name__ == "__main__":
    print(f"load average {os.getloadavg()}")
    quality_table()
    time_step_table()
