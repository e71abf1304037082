"""Hertz study of fem_reference: an elastic sphere between two rigid plates, FE force / Hertz.

The octant is compressed by the z wall only (x and y walls out of reach), with a smooth ramp to
δ = 0.01 R, a damped hold, a second ramp to 0.02 R and a hold; per mesh and stabilisation it
prints FE/Hertz at both δ (Hertz: F = (4/3) E* √R δ^(3/2), E* = E/(1 − ν²), octant force F/4),
the wall force against the symmetry-plane reaction, the nodes in contact, the hourglass share of
the stored energy, the energy-balance error, and the wall time.

    python -m validation.studies.study_fem_hertz [--meshes 8,12,16,24]
"""

import argparse
import math
import os
import time

from fem_reference import Material, Simulation, WallSchedule, octant_mesh

RADIUS = 0.5e-3
MESH_M = {6: 4, 8: 6, 12: 8, 16: 11, 24: 16, 32: 21}


def hertz_octant_force(material, delta):
    return 4.0 / 3.0 * material.E / (1.0 - material.nu**2) * math.sqrt(RADIUS) * delta**1.5 / 4.0


def run(n, stabilisation, material):
    mesh = octant_mesh(radius=RADIUS, n=n, m=MESH_M[n])
    period = material.fundamental_period(RADIUS)
    far = 2.0 * RADIUS
    walls = WallSchedule(start=(far, far, RADIUS))
    for delta in (0.01, 0.02):
        walls = walls.move(duration=6 * period, to=(far, far, RADIUS * (1 - delta)), damping=0.2, profile="smooth")
        walls = walls.hold(duration=4 * period, damping=1.0)
    sim = Simulation(mesh, material, walls, stabilisation=stabilisation)
    start = time.perf_counter()
    result = sim.run(output_every=100, progress=False)
    elapsed = time.perf_counter() - start
    rows = []
    for delta, end in ((0.01, walls.times[2]), (0.02, walls.times[4])):
        index = max(i for i, t in enumerate(result.time) if t <= end)
        o = result.outputs[index]
        stored = o.elastic_energy + o.hourglass_energy
        rows.append((delta, o.wall_force[2] / hertz_octant_force(material, delta * RADIUS),
                     o.wall_force[2] / o.symmetry_reaction[2], int(o.contact_nodes[2]),
                     o.hourglass_energy / stored, o.energy_balance_error))
    return mesh, rows, elapsed, sim.step


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--meshes", default="8,12,16,24")
    parser.add_argument("--h-meshes", default="8,12,16", help="meshes also run with the h variant")
    args = parser.parse_args()
    material = Material(E=10e9, nu=0.3)
    print(f"E = {material.E:g} Pa, nu = {material.nu}, R = {RADIUS} m; load average {os.getloadavg()}")
    print("n   stab   elements  delta/R  FE/Hertz  wall/reaction  contact nodes  E_hg/E_stored  "
          "balance error  steps  wall time")
    plan = [(int(n), "gamma") for n in args.meshes.split(",")]
    plan += [(int(n), "h") for n in args.h_meshes.split(",") if n]
    for n, stabilisation in plan:
        mesh, rows, elapsed, steps = run(n, stabilisation, material)
        for delta, ratio, equilibrium, contact, hourglass, balance in rows:
            print(f"{n:<3d} {stabilisation:6s} {mesh.n_elements:8d}  {delta:.2f}     {ratio:.4f}    "
                  f"{equilibrium:.5f}        {contact:3d}           {hourglass:.3f}          "
                  f"{balance:+.1e}    {steps}  {elapsed:.0f} s")
    print(f"load average {os.getloadavg()}")


if __name__ == "__main__":
    main()
