"""γ against h stabilisation on a plastic hydrostatic compression of the octant.

For ν = 0.3, σy = 100 MPa, E = 10 GPa, the three walls are driven along a smooth ramp to a
wall position r = 0.9 R over 20 fundamental periods and held for 5. Per mesh and stabilisation it
prints the octant wall force, the force spread among the three walls, the symmetry-plane
reaction, V/V0, hourglass energy / external work, E_kin / external work and the energy-balance
error, then the relative γ–h difference of the force per mesh. First, the patch-test error of both
variants on distorted blocks.

    python -m validation.studies.study_fem_element [--meshes 6,8,12]
"""

import argparse
import os

import numpy as np

from fem_reference import HexMesh, Material, Simulation, Solid, WallSchedule, octant_mesh

RADIUS = 0.5e-3
MESH_M = {4: 3, 6: 4, 8: 6, 12: 8, 16: 11, 24: 16}


def block_mesh(n, size, perturbation, seed):
    """n³ hexahedra on [0, size]³, interior nodes moved by up to ``perturbation``·h at random."""
    grid = np.linspace(0.0, size, n + 1)
    points = np.stack(np.meshgrid(grid, grid, grid, indexing="ij"), axis=-1).reshape(-1, 3)
    ids = np.arange(len(points)).reshape(n + 1, n + 1, n + 1)
    lo, hi = slice(0, -1), slice(1, None)
    corners = [ids[lo, lo, lo], ids[hi, lo, lo], ids[hi, hi, lo], ids[lo, hi, lo],
               ids[lo, lo, hi], ids[hi, lo, hi], ids[hi, hi, hi], ids[lo, hi, hi]]
    cells = np.stack([c.ravel() for c in corners], axis=1)
    interior = np.all((points > 0) & (points < size), axis=1)
    rng = np.random.default_rng(seed)
    points[interior] += perturbation * size / n * rng.uniform(-1, 1, (interior.sum(), 3))
    return HexMesh(points, cells), interior


def relaxed_interior(solid, interior, F):
    """Newton solve of f_int = 0 at the interior nodes, boundary nodes at x = F X."""
    X = solid.mesh.points
    u = X @ F.T - X
    free = np.flatnonzero(np.repeat(interior, 3))
    u.ravel()[free] += 1e-3 * np.abs(u).max()  # start away from the answer
    step = 1e-6 * np.abs(u).max()
    for _ in range(6):
        residual = solid.internal_forces(u).ravel()[free]
        K = np.empty((len(free), len(free)))
        for j, dof in enumerate(free):
            du = np.zeros(u.size)
            du[dof] = step
            K[:, j] = (solid.internal_forces(u + du.reshape(u.shape)).ravel()[free]
                       - solid.internal_forces(u - du.reshape(u.shape)).ravel()[free]) / (2 * step)
        u.ravel()[free] -= np.linalg.solve(K, residual)
    return u


def patch_test_error(material, stabilisation, perturbation, seed, n=3):
    """docs/fem.md §6 test 1a: max interior-node error / max displacement of a relaxed linear field.

    Boundary nodes of an n³ block with randomly moved interior nodes get x = F X; the interior is
    relaxed to equilibrium (Newton); a patch-test-passing element returns x = F X exactly.
    """
    mesh, interior = block_mesh(n, 1e-4, perturbation, seed)
    F = np.array([[1.01, 0.004, 0.0], [0.002, 0.995, 0.003], [0.001, 0.0, 1.008]])
    exact = mesh.points @ F.T - mesh.points
    u = relaxed_interior(Solid(mesh, material, stabilisation), interior, F)
    return np.abs(u - exact)[interior].max() / np.abs(exact).max()


def run(n, stabilisation, material, bulge):
    mesh = octant_mesh(radius=RADIUS, n=n, m=MESH_M[n], bulge=bulge)
    period = material.fundamental_period(RADIUS)
    walls = (
        WallSchedule(start=RADIUS)
        .move(duration=20 * period, to=0.9 * RADIUS, damping=0.1, profile="smooth")
        .hold(duration=5 * period, damping=1.0)
    )
    sim = Simulation(mesh, material, walls, stabilisation=stabilisation)
    return mesh, sim.run(progress=False).final


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--meshes", default="6,8,12")
    args = parser.parse_args()
    material = Material(E=10e9, nu=0.3, yield_stress=100e6)
    print(f"load average {os.getloadavg()}")
    print("patch test on a 3×3×3 block with interior nodes moved by up to p·h (max error / max u):")
    for perturbation in (0.05, 0.1, 0.2, 0.3):
        errors = [patch_test_error(Material(E=10e9, nu=0.3), s, perturbation, seed=8) for s in ("gamma", "h")]
        print(f"  p = {perturbation:.2f}: gamma {errors[0]:.1e}, h {errors[1]:.1e}")
    print("n   bulge stab   F_octant [N]  spread    F/reaction  V/V0      E_hg/W_ext  E_kin/W_ext  balance")
    for n in (int(v) for v in args.meshes.split(",")):
        for bulge in (0.6, 0.0):
            forces = {}
            for stabilisation in ("gamma", "h"):
                mesh, o = run(n, stabilisation, material, bulge)
                force = o.wall_force.mean()
                forces[stabilisation] = force
                print(f"{n:<3d} {bulge:.1f}   {stabilisation:6s} {force:11.5f}  {np.ptp(o.wall_force) / force:.1e}  "
                      f"{force / o.symmetry_reaction.mean():.5f}     {o.volume / mesh.volume():.5f}   "
                      f"{o.hourglass_energy / o.external_work:.4f}      {o.kinetic_energy / o.external_work:.1e}      "
                      f"{o.energy_balance_error:+.1e}")
            print(f"    n={n} bulge={bulge}: (h − γ)/γ = {(forces['h'] - forces['gamma']) / forces['gamma']:+.4f}")
    print(f"load average {os.getloadavg()}")


if __name__ == "__main__":
    main()
