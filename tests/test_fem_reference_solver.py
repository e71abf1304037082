"""The explicit solver: energy conservation, Hertz, symmetry, walls, checkpoints, divergence."""

import math

import numpy as np
import pytest

from densecontact import DivergenceError
from fem_reference import Material, Simulation, WallSchedule, octant_mesh

R = 0.5e-3
ELASTIC = Material(E=10e9, nu=0.3)
PLASTIC = Material(E=10e9, nu=0.3, yield_stress=100e6)


def hydrostatic(material, mesh, strain=0.05, periods=6.0):
    T1 = material.fundamental_period(R)
    return WallSchedule(start=R).move(duration=periods * T1, to=R * (1 - strain), damping=0.1, profile="smooth")


def free_vibration(material, mesh, amplitude=1e-4, stabilisation="gamma"):
    """A smooth, roller-compatible velocity field v = a c_s (x, y, −2z)/R and walls out of reach."""
    x, y, z = mesh.points.T
    velocity = amplitude * material.shear_wave_speed * np.column_stack([x, y, -2 * z]) / R
    walls = WallSchedule(start=2 * R).hold(duration=1.0, damping=0.0)
    return Simulation(mesh, material, walls, stabilisation=stabilisation, initial_velocity=velocity)


@pytest.mark.parametrize("stabilisation", ["gamma", "h"])
def test_undamped_elastic_vibration_conserves_energy(stabilisation):
    """docs/fem.md §6 test 2f: ½ m v^(n−½)·v^(n+½) + W_el + W_hg stays constant over 10⁴ steps."""
    mesh = octant_mesh(radius=R, n=3, m=2)
    sim = free_vibration(ELASTIC, mesh, stabilisation=stabilisation)
    E0 = sim.initial_kinetic_energy
    totals, hourglass = [], []
    for _ in range(100):
        out = sim.advance(100)
        totals.append(out.kinetic_energy + out.elastic_energy + out.hourglass_energy)
        hourglass.append(out.hourglass_energy)
    totals = np.array(totals)
    drift = abs(totals[-20:].mean() - totals[:20].mean()) / E0
    assert drift < 1e-6
    assert np.abs(totals / E0 - 1).max() < 2e-4  # the O(Δt²) oscillation of the measured energy
    assert max(hourglass) > 1e-8 * E0  # the test does exercise the stabilisation
    assert abs(out.energy_balance_error) < 2e-4


def test_elastic_sphere_between_two_plates_matches_hertz():
    """docs/fem.md §6 test 6 at δ = 0.02 R on n = 12: within 6 % (validation/studies/study_fem_hertz.py: the mesh
    study gives FE/Hertz = 0.96–1.04 for n = 8…24 at this δ; node-based contact with 4–6 nodes
    across the contact radius and Hertz's half-space idealisation each carry a few per cent)."""
    mesh = octant_mesh(radius=R, n=12, m=8)
    T1 = ELASTIC.fundamental_period(R)
    delta = 0.02 * R
    walls = (
        WallSchedule(start=(2 * R, 2 * R, R))
        .move(duration=6 * T1, to=(2 * R, 2 * R, R - delta), damping=0.2, profile="smooth")
        .hold(duration=4 * T1, damping=1.0)
    )
    sim = Simulation(mesh, ELASTIC, walls)
    out = sim.run(output_every=10_000).final
    hertz = 4 / 3 * ELASTIC.E / (1 - ELASTIC.nu**2) * math.sqrt(R) * delta**1.5 / 4  # octant
    assert out.wall_force[2] / hertz == pytest.approx(1.0, abs=0.06)
    assert out.wall_force[2] == pytest.approx(out.symmetry_reaction[2], rel=2e-3)  # equilibrium
    assert out.wall_force[:2].tolist() == [0.0, 0.0]
    assert abs(out.energy_balance_error) < 1e-2
    assert out.kinetic_energy < 1e-3 * out.external_work


def test_hydrostatic_plastic_compression_is_symmetric_and_balances_energy():
    mesh = octant_mesh(radius=R, n=4, m=3)
    sim = Simulation(mesh, PLASTIC, hydrostatic(PLASTIC, mesh))
    result = sim.run()
    out = result.final
    assert np.ptp(out.wall_force) < 1e-6 * out.wall_force.mean()  # the mesh is symmetric
    assert out.plastic_dissipation > 0.3 * out.external_work  # well into plasticity
    # the closure error is O(Δt/t) at the first outputs (energies and work are half a step apart)
    assert np.abs(result.energy_balance_error[len(result) // 4:]).max() < 1e-2
    assert np.all(np.diff(result.time) > 0) and result.time[-1] <= sim.walls.duration
    assert out.wall_position == pytest.approx(np.full(3, 0.95 * R), rel=1e-3)
    assert 0.99 < out.volume / mesh.volume() < 1.0


def test_checkpoint_and_resume_reproduce_the_run_bit_for_bit(tmp_path):
    mesh = octant_mesh(radius=R, n=3, m=2)
    walls = hydrostatic(PLASTIC, mesh, strain=0.03, periods=3)
    straight = Simulation(mesh, PLASTIC, walls)
    straight.advance(150)
    straight.save(tmp_path / "checkpoint.npz")
    expected = straight.advance(200)
    resumed = Simulation(mesh, PLASTIC, walls)
    resumed.load(tmp_path / "checkpoint.npz")
    got = resumed.advance(200)
    assert np.array_equal(resumed.displacement, straight.displacement)
    assert np.array_equal(resumed.solid.state.plastic_strain, straight.solid.state.plastic_strain)
    for name in ("step", "time", "wall_force", "volume", "external_work", "elastic_energy", "plastic_dissipation"):
        assert np.array_equal(getattr(got, name), getattr(expected, name)), name
    assert straight.solid.state.plastic_strain.max() > 0


def test_stable_time_step_is_below_the_critical_step_of_the_mesh():
    """Power iteration on M⁻¹K (K by central differences of the internal forces) of a coarse octant."""
    mesh = octant_mesh(radius=R, n=3, m=2)
    for material in (ELASTIC, Material(E=10e9, nu=0.49)):
        sim = Simulation(mesh, material, WallSchedule(start=2 * R).hold(1.0), time_step_safety=1.0)
        solid, free = sim.solid, sim.fixed.ravel() == 0
        inverse_mass = np.repeat(1.0 / sim.masses, 3)
        rng = np.random.default_rng(10)
        v = rng.standard_normal(free.sum())
        scale = 1e-9 * R
        for _ in range(300):
            u = np.zeros(mesh.points.size)
            u[free] = scale * v / np.linalg.norm(v)
            Kv = (solid.internal_forces(u.reshape(-1, 3)) - solid.internal_forces(-u.reshape(-1, 3))).ravel() / 2
            w = (inverse_mass * Kv)[free] / scale
            omega_squared = w @ (v / np.linalg.norm(v))
            v = w
        critical = 2.0 / math.sqrt(omega_squared)
        ratio = sim.stable_time_step() / critical
        assert 0.4 < ratio < 1.0, ratio  # safety 1 still stable; see validation/studies/study_fem_mesh.py


def test_a_time_step_estimate_that_is_too_large_is_caught():
    mesh = octant_mesh(radius=R, n=3, m=2)
    sim = free_vibration(ELASTIC, mesh)
    sim.time_step_safety = 3.0  # past the constructor's check: as if the estimate were 3× off
    with pytest.raises(DivergenceError, match="energy blow-up|non-finite|inverted"):
        for _ in range(40):
            sim.advance(25)


def test_an_inverted_element_stops_the_run():
    mesh = octant_mesh(radius=R, n=3, m=2)
    velocity = np.zeros_like(mesh.points)
    pole = np.argmax(mesh.points[:, 2])
    velocity[pole, 2] = -5.0 * ELASTIC.dilatational_wave_speed  # drives the pole through its element
    sim = Simulation(mesh, ELASTIC, WallSchedule(start=2 * R).hold(1.0), initial_velocity=velocity)
    with pytest.raises(DivergenceError, match="inverted element") as error:
        sim.advance(1)
    assert error.value.step is not None and error.value.time > 0


def test_non_finite_values_stop_the_run():
    mesh = octant_mesh(radius=R, n=3, m=2)
    sim = free_vibration(ELASTIC, mesh)
    sim.velocity[np.argmax(mesh.points[:, 0]), 0] = np.nan  # a free dof (not on a roller)
    with pytest.raises(DivergenceError, match="non-finite"):
        sim.advance(10)


def test_bad_simulation_input_is_refused():
    mesh = octant_mesh(radius=R, n=2, m=1)
    walls = WallSchedule(start=R).move(duration=1e-3, rates=-1e-3)
    with pytest.raises(ValueError, match="time_step_safety must be in"):
        Simulation(mesh, ELASTIC, walls, time_step_safety=1.5)
    with pytest.raises(ValueError, match="no initial penetration"):
        Simulation(mesh, ELASTIC, WallSchedule(start=0.9 * R).hold(1e-3))
    with pytest.raises(ValueError, match="quasi-static"):
        Simulation(mesh, ELASTIC, WallSchedule(start=R).move(duration=1e-6, rates=-300.0))
    with pytest.raises(ValueError, match="walls must be a WallSchedule"):
        Simulation(mesh, ELASTIC, R)
    with pytest.raises(ValueError, match="initial_velocity must be zero on the roller"):
        Simulation(mesh, ELASTIC, walls, initial_velocity=np.ones_like(mesh.points))
    with pytest.raises(ValueError, match="n_steps must be an integer"):
        Simulation(mesh, ELASTIC, walls).advance(0)


def test_wall_schedule_positions_rates_and_holds():
    walls = (
        WallSchedule(start=(1.0, 2.0, 3.0))
        .move(duration=2.0, rates=(-0.1, 0.0, -0.2))
        .move(duration=1.0, to=(0.5, 2.0, 2.0), profile="smooth", damping=0.3)
        .hold(duration=1.0)
    )
    assert walls.duration == 4.0
    assert walls.position(1.0) == pytest.approx([0.9, 2.0, 2.8])
    assert walls.position(2.0) == pytest.approx([0.8, 2.0, 2.6])
    assert walls.position(2.5) == pytest.approx([0.65, 2.0, 2.3])  # S-ramp midpoint
    h = 1e-6
    speed = (walls.position(2.0 + h) - walls.position(2.0)) / h
    assert np.abs(speed).max() < 1e-4  # the S-ramp starts at rest
    assert walls.position(3.5) == pytest.approx([0.5, 2.0, 2.0])
    assert walls.position(10.0) == pytest.approx([0.5, 2.0, 2.0])
    assert [walls.damping_ratio(t) for t in (0.5, 2.5, 3.5, 9.0)] == [0.05, 0.3, 1.0, 1.0]
    assert walls.max_speed() == pytest.approx(2 * 0.6)  # S-ramp peak: twice its mean rate
    with pytest.raises(ValueError, match="exactly one of rates and to"):
        walls.move(duration=1.0)
    with pytest.raises(ValueError, match="pass the symmetry planes"):
        walls.move(duration=1.0, rates=-1.0)
    with pytest.raises(ValueError, match="start must be > 0"):
        WallSchedule(start=(1.0, 0.0, 1.0))
    with pytest.raises(ValueError, match="profile must be one of"):
        walls.move(duration=1.0, rates=0.0, profile="cubic")
