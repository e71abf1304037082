"""dem_mini against closed forms and conservation laws: Hertz impact, lattices, virial, momentum."""

import numpy as np
import pytest
from scipy.special import beta

from dem_contact import FrenningLaw, HertzLaw, StorakersLaw, ThorntonNingLaw, TruncatedGeometryLaw
from dem_mini import Compression, Packing, Simulation, random_packing, run, simple_cubic_packing

RADIUS = 1e-3
RHO = 1000.0


def hertz_pairs_numpy(packing, e_modulus, nu):
    """Independent numpy twin: every overlapping pair by brute force, its Hertz force and branch vector."""
    x, r, lengths = packing.positions, packing.radii, packing.lengths
    i, j = np.triu_indices(packing.n, k=1)
    branch = x[j] - x[i]
    branch -= lengths * np.round(branch / lengths)
    distance = np.linalg.norm(branch, axis=1)
    overlap = r[i] + r[j] - distance
    touching = overlap > 0
    e_star = e_modulus / (2.0 * (1.0 - nu**2))
    r_star = r[i] * r[j] / (r[i] + r[j])
    force = np.where(touching, 4.0 / 3.0 * e_star * np.sqrt(r_star * np.clip(overlap, 0, None)) * np.clip(overlap, 0, None), 0.0)
    return force[touching], branch[touching], distance[touching]


def test_hertz_two_particle_collision_matches_contact_duration_and_conserves_momentum():
    law = HertzLaw(E=1e7, nu=0.3, radius=RADIUS)
    lengths = np.full(3, 10 * RADIUS)
    gap = 1e-3 * RADIUS
    centre = 5 * RADIUS
    positions = [[centre - RADIUS - gap / 2, centre, centre], [centre + RADIUS + gap / 2, centre, centre]]
    packing = Packing(positions, [RADIUS, RADIUS], lengths)
    v_rel = 0.2
    mass = RHO * 4 / 3 * np.pi * RADIUS**3
    m_eff, r_eff, e_eff = mass / 2, RADIUS / 2, law.params[0] / 2
    max_overlap = (15 * m_eff * v_rel**2 / (16 * e_eff * np.sqrt(r_eff))) ** 0.4
    duration = 2 * (2 / 5) * beta(2 / 5, 1 / 2) * max_overlap / v_rel  # = 2.9432 delta_max / v
    dt = duration / 4000
    sim = Simulation(packing, law, particle_density=RHO, local_damping=0.0, dt=dt)
    sim.set_velocities([[v_rel / 2, 0, 0], [-v_rel / 2, 0, 0]])
    in_contact = 0
    while True:
        sim.advance(1)
        touching = sim.contact_force.max() > 0.0  # the force of the only pair, recorded each call
        in_contact += touching
        if in_contact and not touching:
            break
        momentum = (mass * sim.velocities()).sum(axis=0)
        assert np.all(np.abs(momentum) <= 1e-15 * mass * v_rel)
    assert in_contact * dt == pytest.approx(duration, rel=1e-3)
    velocities = sim.velocities()
    np.testing.assert_allclose(velocities[:, 0], [-v_rel / 2, v_rel / 2], rtol=1e-5)


LATTICE_LAWS = {
    "hertz": lambda: HertzLaw(E=1e9, nu=0.3, radius=RADIUS),
    "thornton_ning": lambda: ThorntonNingLaw(E=10e9, nu=0.3, yield_stress=200e6, radius=RADIUS),
    "storakers": lambda: StorakersLaw(yield_stress=200e6, radius=RADIUS),
    "truncated_geometry": lambda: TruncatedGeometryLaw(yield_stress=200e6, radius=RADIUS),
    "frenning": lambda: FrenningLaw(E=10e9, nu=0.3, yield_stress=200e6, radius=RADIUS),
}


@pytest.mark.parametrize("name", sorted(LATTICE_LAWS))
def test_simple_cubic_lattice_gives_every_law_its_single_contact_force(name):
    """A simple-cubic lattice compressed hydrostatically: each contact carries exactly the law's
    single-contact force at its overlap (loading path), and P = F / a^2."""
    law = LATTICE_LAWS[name]()
    packing = simple_cubic_packing(3, RADIUS, 2 * RADIUS)
    target = packing.relative_density / 0.96**3
    history = run(packing, law, [Compression(to_density=target, rate=200.0)], history_interval=4,
                  control_interval=2)
    spacing = 2 * RADIUS * np.exp(-history["strain_xx"])
    force = law.force(2 * RADIUS - spacing)
    np.testing.assert_allclose(history["pressure"], force / spacing**2, rtol=1e-9, atol=1e-12 * force.max() / RADIUS**2)
    np.testing.assert_allclose(history["coordination"][1:], 6.0)
    for axis in ("xx", "yy", "zz"):
        np.testing.assert_allclose(history[f"stress_{axis}"], history["pressure"], rtol=1e-9, atol=1e-6)
    one_step = 3 * 200.0 * history["dt"][-1]  # volumetric strain of one step
    assert target <= history["relative_density"][-1] <= target * (1 + one_step)
    if name == "hertz":  # the work done on the cell is the elastic energy 2/5 F delta of 81 contacts
        overlap = 2 * RADIUS - spacing[-1]  # (trapezoid over 2-step intervals: 4e-5 off)
        assert history["boundary_work"][-1] == pytest.approx(81 * 0.4 * force[-1] * overlap, rel=1e-4)


@pytest.mark.parametrize("spacing_ratio", [1.9, 1.7, 1.63])
def test_frenning_particle_variant_converges_to_the_single_particle_law(spacing_ratio):
    """Per-particle R_eq updated by the engine from each particle's contact virial (docs/model.md (M-35), (M-36)):
    on a simple-cubic lattice (up to D = 0.97) it reaches the law's hydrostatic R_eq at the plane
    distance within a few steps, and every contact then carries exactly the single-particle force.
    (A compressed simple-cubic lattice of frictionless spheres is unstable; round-off perturbations
    take some hundred steps to grow, so the check is made before that.)"""
    law = FrenningLaw(E=10e9, nu=0.3, yield_stress=200e6, radius=RADIUS, variant="particle")
    reference = FrenningLaw(E=10e9, nu=0.3, yield_stress=200e6, radius=RADIUS)
    spacing = spacing_ratio * RADIUS
    sim = Simulation(simple_cubic_packing(3, RADIUS, spacing), law, particle_density=RHO)
    sim.advance(20)
    np.testing.assert_allclose(sim.req, reference.equivalent_radius(spacing / 2), rtol=1e-13)
    forces = sim.contact_force[sim.contact_force > 0]
    assert forces.size == 27 * 3  # each pair once
    np.testing.assert_allclose(forces, reference.force(2 * RADIUS - spacing), rtol=1e-12)
    measured = sim.measure()
    assert measured["min_req_ratio"] == pytest.approx(reference.equivalent_radius(spacing / 2) / RADIUS, rel=1e-13)
    assert measured["pressure"] == pytest.approx(forces.mean() / spacing**2, rel=1e-12)


def test_love_weber_stress_equals_the_virial_pressure_of_a_numpy_twin():
    law = HertzLaw(E=1e8, nu=0.3, radius=RADIUS)
    loose = random_packing(200, RADIUS, 0.6, seed=3, polydispersity=0.2)
    squeezed = Packing(loose.positions * 0.97, loose.radii, loose.lengths * 0.97)
    sim = Simulation(squeezed, law, particle_density=RHO)
    measured = sim.measure()
    force, branch, distance = hertz_pairs_numpy(squeezed, 1e8, 0.3)
    volume = squeezed.volume
    pressure = np.sum(force * distance) / (3 * volume)
    tensor = np.einsum("c,ca,cb->ab", force / distance, branch, branch) / volume
    assert measured["pressure"] == pytest.approx(pressure, rel=1e-12)
    for a, b in ((0, 0), (1, 1), (2, 2), (0, 1), (1, 2), (0, 2)):
        assert measured["stress_" + "xyz"[a] + "xyz"[b]] == pytest.approx(tensor[a, b], rel=1e-10, abs=1e-10 * pressure)
    assert measured["coordination"] == pytest.approx(2 * force.size / squeezed.n)


@pytest.mark.parametrize("friction", [0.0, 0.5])
def test_momentum_is_conserved_with_internal_damping_friction_and_cell_deformation(friction):
    law = HertzLaw(E=1e8, nu=0.3, radius=RADIUS)
    loose = random_packing(150, RADIUS, 0.62, seed=5, polydispersity=0.2)
    sim = Simulation(loose, law, particle_density=RHO, local_damping=0.0, viscous_damping=0.3, friction=friction)
    rng = np.random.default_rng(0)
    velocities = rng.normal(0.0, 0.05, (sim.n, 3))
    mass = RHO * 4 / 3 * np.pi * loose.radii**3
    velocities -= (mass[:, None] * velocities).sum(axis=0) / mass.sum()
    sim.set_velocities(velocities)
    sim.rates[:] = np.array([1.0, 0.6, 1.4]) * 0.03 / (1500 * sim.dt)
    sim.advance(1500)
    assert sim.measure()["coordination"] > 3.0
    momentum = (mass[:, None] * sim.velocities()).sum(axis=0)
    scale = float(np.sum(mass * np.linalg.norm(sim.velocities(), axis=1)))
    assert np.all(np.abs(momentum) <= 1e-12 * scale)
    if friction:
        assert np.any(sim.tangential != 0.0)
        assert sim.omega.shape == (sim.n, 3)
    else:
        assert sim.tangential.shape == (0, 3) and sim.omega.shape == (0, 3)


def test_a_16_sphere_cell_compacts_as_its_tiled_copy(tmp_path):
    """The small cell (2.1-2.4 diameters, a thinner skin) and its 2 x 2 x 2 copy (the default skin)
    are one periodic packing: the pressure at the same density agrees (the runs take different
    steps: the rate control sees different fluctuations)."""
    from dem_mini import compress

    law = FrenningLaw(E=10e9, nu=0.3, yield_stress=100e6, radius=RADIUS)
    packing = random_packing(16, RADIUS, 0.6, seed=1)
    small = compress(packing, law, 0.8, tmp_path / "small", progress=False)
    tiled = compress(packing.tiled((2, 2, 2)), law, 0.8, tmp_path / "tiled", progress=False)
    assert small["relative_density"][-1] == pytest.approx(0.8, abs=1e-4)
    pressure = np.interp(0.8, tiled["relative_density"], tiled["pressure"])
    assert small["pressure"][-1] == pytest.approx(pressure, rel=5e-3)  # 1.4e-4 measured
