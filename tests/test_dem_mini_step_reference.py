"""dem_mini's step against a stored run of the same scene (the speed work must not change results).

A 300-sphere polydisperse packing squeezed to D = 0.70 is compressed for 60 steps (at least one
neighbour-list rebuild) under each engine law, on one thread; positions, velocities and the
per-particle state (R_eq, free radius) in the input order must equal those stored in
``tests/data/step_reference.npz`` to round-off. The stored file was written by this module
(``python -m tests.test_dem_mini_step_reference --write``) before the step kernels were optimised.
"""

import sys
from pathlib import Path

import numba
import numpy as np
import pytest

from dem_contact import FrenningLaw, HertzLaw, ParticleStateLaw, tabulate
from dem_mini import Packing, Simulation, random_packing

REFERENCE = Path(__file__).parent / "data" / "step_reference.npz"
RADIUS = 50e-6
MATERIAL = {"E": 10e9, "nu": 0.3, "yield_stress": 200e6, "radius": RADIUS}
LAWS = {
    "hertz": lambda: HertzLaw(E=10e9, nu=0.3, radius=RADIUS),
    "frenning_tabulated": lambda: tabulate(FrenningLaw(**MATERIAL)),
    "frenning_particle": lambda: FrenningLaw(**MATERIAL, variant="particle"),
    "particle_state": lambda: ParticleStateLaw(**MATERIAL),
}

TOLERANCE = {"hertz": 1e-10, "frenning_tabulated": 1e-10, "frenning_particle": 1e-10, "particle_state": 1e-6}
"""Allowed difference over the largest stored value. Round-off grows over the 60 steps: the pair laws
differ by up to 6e-13 between one and two threads (another summation order), the particle-state law
by 4e-8 (its finite-difference dS/dR_eq, at a relative step of 1e-7, amplifies round-off)."""


def reference_run(name, steps=60):
    """Arrays (input order) after ``steps`` steps of the scene under law ``name``, one thread."""
    numba.set_num_threads(1)
    loose = random_packing(n=300, radius=RADIUS, density=0.62, seed=5, polydispersity=0.1)
    scale = (0.62 / 0.70) ** (1.0 / 3.0)
    packing = Packing(loose.positions * scale, loose.radii, loose.lengths * scale)
    sim = Simulation(packing, LAWS[name](), particle_density=1500.0, local_damping=0.7)
    sim.rates[:] = (400.0, 200.0, 300.0)
    sim.advance(steps)
    order = np.argsort(sim.ids)
    result = {"positions": sim.packing().positions, "velocities": sim.velocities(), "lengths": sim.lengths.copy(),
              "rebuilds": np.array(sim.rebuilds), "pressure": np.array(sim.measure()["pressure"])}
    if sim.req.shape[0]:
        result["req"] = sim.req[order]
    if sim.free.shape[0]:
        result["free"] = sim.free[order]
    return result


@pytest.mark.parametrize("name", sorted(LAWS))
def test_step_equals_the_stored_run(name):
    stored = np.load(REFERENCE)
    result = reference_run(name)
    assert result["rebuilds"] >= 2  # the initial build and at least one during the run
    for key, value in result.items():
        expected = stored[f"{name}/{key}"]
        scale = np.max(np.abs(expected)) if expected.size else 1.0
        np.testing.assert_allclose(value, expected, rtol=0, atol=TOLERANCE[name] * scale, err_msg=f"{name}: {key}")


if __name__ == "__main__" and "--write" in sys.argv:
    arrays = {f"{name}/{key}": value for name in LAWS for key, value in reference_run(name).items()}
    np.savez(REFERENCE, **arrays)
    print(f"wrote {REFERENCE}: {sorted(arrays)}")
