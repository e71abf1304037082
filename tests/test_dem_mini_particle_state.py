"""dem_mini under the particle-state law: its per-particle pass against the law itself."""

import numpy as np
import pytest

from dem_contact import FrenningLaw, ParticleStateLaw
from dem_mini import Packing, Simulation, random_packing, simple_cubic_packing

RADIUS, RHO = 50e-6, 1500.0


@pytest.fixture(scope="module")
def law():
    return ParticleStateLaw(E=10e9, nu=0.3, yield_stress=200e6, radius=RADIUS)


@pytest.mark.parametrize("spacing_ratio", [1.9, 1.7, 1.63])
def test_simple_cubic_lattice_carries_the_hydrostatic_force_at_the_self_consistent_equivalent_radius(
        law, spacing_ratio):
    """Every particle of a simple-cubic lattice sits between six equal planes: the per-particle pass,
    its R_eq updated each step from the lagged virial, reaches the six-wall state, which is the
    default FrenningLaw's (docs/model.md §9.5, reduction)."""
    reference = FrenningLaw(E=10e9, nu=0.3, yield_stress=200e6, radius=RADIUS)
    spacing = spacing_ratio * RADIUS
    sim = Simulation(simple_cubic_packing(4, RADIUS, spacing), law, particle_density=RHO)
    sim.advance(40)
    np.testing.assert_allclose(sim.req, reference.equivalent_radius(spacing / 2), rtol=1e-9)
    forces = sim.contact_force[sim.contact_force > 0]
    assert forces.size == 64 * 3  # each pair once
    np.testing.assert_allclose(forces, reference.force(2 * RADIUS - spacing), rtol=1e-8)
    assert sim.measure()["pressure"] == pytest.approx(forces.mean() / spacing**2, rel=1e-8)


def test_random_packing_keeps_momentum(law):
    """Pair forces are the mean of the two sides, so the net contact force on the packing is zero."""
    packing = random_packing(n=60, radius=RADIUS, density=0.62, seed=3, polydispersity=0.1)
    squeezed = Packing(packing.positions * 0.93, packing.radii, packing.lengths * 0.93)
    sim = Simulation(squeezed, law, particle_density=RHO)
    sim.advance(30)
    assert np.all(np.isfinite(sim.force))
    assert np.linalg.norm(sim.force.sum(axis=0)) <= 1e-10 * np.abs(sim.force).sum()
    assert np.all(sim.req <= sim.radius) and np.all(sim.free >= 0.99 * sim.req)
    measured = sim.measure()
    assert measured["pressure"] > 0 and measured["coordination"] > 4


def test_friction_and_dashpots_are_refused_with_the_particle_state_law(law):
    packing = simple_cubic_packing(3, RADIUS, 1.9 * RADIUS)
    with pytest.raises(ValueError, match="friction and viscous_damping must be 0"):
        Simulation(packing, law, particle_density=RHO, friction=0.3)
