"""The particle-state law and its clipped-sphere cell geometry (docs/model.md §9.5).

Independent checks: Monte Carlo volumes and areas of clipped balls, the truncated sphere (M-40)
before impingement, dV/dR by finite differences, numba kernels against the numpy twins of
:mod:`dem_contact.cell_geometry` and :mod:`dem_contact.particle_state`, Gurson's surface and
normality, the six-equal-walls reduction to the default FrenningLaw to round-off, and bad input.
"""

import numpy as np
import pytest

from dem_contact import FrenningLaw, ParticleStateLaw
from dem_contact import _cell_kernels as cell_kernels
from dem_contact import _particle_state_kernels as kernels
from dem_contact import cell_geometry
from dem_contact.particle_state import (BOX_NORMALS, box_planes, free_direction, gurson_point, strain_measures,
                                        twin_side_forces)

E, RADIUS = 10e9, 0.5e-3
RNG = np.random.default_rng(20)


def random_cell(k, low=0.6, high=1.0, rng=RNG):
    normals = rng.normal(size=(k, 3))
    normals /= np.linalg.norm(normals, axis=1)[:, None]
    return normals, rng.uniform(low, high, k)


def monte_carlo(normals, distances, radius, n=1_000_000, rng=None):
    rng = np.random.default_rng(5) if rng is None else rng
    x = rng.uniform(-radius, radius, (n, 3))
    inside = (np.sum(x * x, axis=1) <= radius * radius) & np.all(x @ normals.T <= distances, axis=1)
    fraction = inside.mean()
    scale = (2.0 * radius) ** 3
    return fraction * scale, np.sqrt(fraction * (1 - fraction) / n) * scale


@pytest.mark.parametrize("k", [5, 8, 14])
def test_clipped_volume_agrees_with_monte_carlo(k):
    normals, distances = random_cell(k, rng=np.random.default_rng(k))
    polygons, _, _ = cell_geometry.facets(normals, distances)
    for radius in (0.95, 1.15):
        volume = cell_geometry.clipped_volume(polygons, distances, radius)[0]
        estimate, error = monte_carlo(normals, distances, radius)
        assert abs(volume - estimate) <= 4.5 * error


def test_clipped_volume_is_the_truncated_sphere_before_impingement_and_its_slope_the_free_surface():
    distances = np.full(6, 0.9)
    polygons, _, _ = cell_geometry.facets(BOX_NORMALS, distances)
    for radius in (0.95, 1.05, 1.2, 1.27):  # caps meet at R = sqrt(2) 0.9 = 1.273
        volume, slope, _, _ = cell_geometry.clipped_volume(polygons, distances, radius)
        assert volume == pytest.approx(cell_geometry.truncated_volume(distances, radius), rel=1e-14)
        h = 1e-6
        numeric = (cell_geometry.clipped_volume(polygons, distances, radius + h)[0]
                   - cell_geometry.clipped_volume(polygons, distances, radius - h)[0]) / (2 * h)
        assert slope == pytest.approx(numeric, rel=1e-8)


def test_contact_patch_area_agrees_with_monte_carlo_after_impingement():
    """The rounded-square contact of a ball R = 1.25 on the face x = 0.8 of the box (0.8, 0.9, 0.7)."""
    walls = np.array([0.8, 0.9, 0.7])
    normals, distances = box_planes(walls)
    polygons, _, _ = cell_geometry.facets(normals, distances)
    area, _ = cell_geometry.contact_patch(polygons[0], 0.8, 1.25)
    rng = np.random.default_rng(3)
    y, z = rng.uniform(-0.9, 0.9, 2_000_000), rng.uniform(-0.7, 0.7, 2_000_000)
    inside = y * y + z * z <= 1.25**2 - 0.8**2
    assert area == pytest.approx(inside.mean() * 1.8 * 1.4, rel=3e-3)
    assert area < np.pi * (1.25**2 - 0.8**2)  # cut by the neighbouring walls


def test_numba_cell_kernels_equal_the_numpy_twin():
    worst = 0.0
    for trial in range(60):
        normals, distances = random_cell(int(RNG.integers(4, 16)))
        polygons, _, open_cell = cell_geometry.facets(normals, distances)
        work = cell_kernels.work_arrays(distances.size)
        assert cell_kernels.build_facets(normals, distances, distances.size, *work) == open_cell
        areas, omegas = np.empty(distances.size), np.empty(distances.size)
        for radius in (0.9, 1.1, 1.4):
            twin = cell_geometry.clipped_volume(polygons, distances, radius)
            ours = cell_kernels.clipped_volume(work[0], work[1], work[4], distances, distances.size, radius, areas,
                                               omegas)
            worst = max(worst, abs(ours[0] / twin[0] - 1), np.max(np.abs(areas - twin[2])))
    assert worst < 1e-12


def test_free_radius_of_six_equal_walls_is_the_truncated_sphere_of_the_model():
    """(M-8): R_bar(0.9) = 1.02114 before impingement; the ball covers the cube at full density."""
    free, state = cell_geometry.free_radius(BOX_NORMALS, np.full(6, 0.9), 4 * np.pi / 3)
    assert free == pytest.approx(1.0211381880452, rel=1e-12)
    assert state["areas"][0] == pytest.approx(np.pi * (free**2 - 0.81), rel=1e-13)
    full = (np.pi / 6) ** (1 / 3) * 1.000001
    free, state = cell_geometry.free_radius(BOX_NORMALS, np.full(6, full), 4 * np.pi / 3)
    assert free < np.sqrt(3) * full and state["areas"][0] > 0.99 * 4 * full**2


def test_gurson_point_lies_on_the_surface_with_the_normality_ratio():
    for f in (0.9, 0.3, 1e-3):
        mean, eq = gurson_point(f, 0.0)
        assert mean == pytest.approx(2 / 3 * np.log(1 / f), rel=1e-14) and eq == 0.0  # the hollow sphere (M-27)
        for ratio in (0.1, 2 / 3, 5.0):
            mean, eq = gurson_point(f, ratio)
            x = 1.5 * mean
            assert eq**2 + 2 * f * np.cosh(x) - 1 - f * f == pytest.approx(0.0, abs=1e-12)
            assert 2 * eq / (3 * f * np.sinh(x)) == pytest.approx(ratio, rel=1e-10)
            assert kernels.gurson_point(f, ratio) == pytest.approx((mean, eq), rel=1e-12)
    mean, eq = gurson_point(0.2, 1e9)  # no volume change: shear at the porous flow stress
    assert mean == pytest.approx(0.0, abs=1e-6) and eq == pytest.approx(1 - 0.2, rel=1e-6)


def test_strain_measure_recovers_a_known_strain_and_its_invariants():
    normals, _ = random_cell(12, rng=np.random.default_rng(1))
    strain = np.array([[0.10, 0.02, -0.01], [0.02, 0.04, 0.0], [-0.01, 0.0, 0.03]])
    distances = RADIUS * np.exp(-np.einsum("ki,ij,kj->k", normals, strain, normals))
    tensor, volumetric, equivalent = strain_measures(normals, distances, RADIUS)
    np.testing.assert_allclose(tensor, strain, atol=1e-12)
    out = np.empty(54)  # the strain and the work space of its normal equations
    kv, ke = kernels.strain_measures(normals, distances, normals.shape[0], RADIUS, np.ones(12), out)
    assert (kv, ke) == pytest.approx((volumetric, equivalent), rel=1e-9)
    np.testing.assert_allclose(out[:6], [0.10, 0.04, 0.03, 0.02, -0.01, 0.0], atol=1e-10)
    box = strain_measures(*box_planes(RADIUS * np.array([0.8, 1.0, 1.0])), RADIUS)  # the closed die
    assert box[1] == pytest.approx(np.log(1 / 0.8)) and box[2] == pytest.approx(2 / 3 * np.log(1 / 0.8))
    far = np.zeros(12)
    far[:6] = 1.0  # planes out of contact do not count
    assert strain_measures(normals, distances, RADIUS, far)[1] == pytest.approx(
        strain_measures(normals[:6], distances[:6], RADIUS)[1])


@pytest.mark.parametrize("walls", [(0.9, 0.9, 0.9), (0.7, 1.0, 1.0), (0.8, 0.9, 0.95), (0.62, 0.81, 1.0),
                                   (0.80, 0.80, 0.80)])
def test_side_force_kernel_equals_its_numpy_twin(walls):
    law = ParticleStateLaw(E, 0.3, 100e6, RADIUS)
    normals, distances = box_planes(RADIUS * np.array(walls))
    req = 0.995 * RADIUS
    twin, twin_areas, twin_free, twin_porosity = twin_side_forces(law, normals, distances, req, RADIUS)
    work = kernels.work_arrays(6)
    forces = np.empty(6)
    free, porosity, _, _ = kernels.side_forces(law.params, law.table, normals, distances, 6, RADIUS, req, RADIUS,
                                               *work, forces)
    np.testing.assert_allclose(forces, twin, rtol=2e-7, atol=1e-12)
    assert free == pytest.approx(twin_free, rel=1e-12) and porosity == pytest.approx(twin_porosity, rel=1e-12)


def test_random_cells_equal_the_numpy_twin():
    law = ParticleStateLaw(E, 0.3, 100e6, RADIUS)
    rng = np.random.default_rng(11)
    for trial in range(8):
        normals, distances = random_cell(int(rng.integers(8, 14)), 0.75, 1.02, rng)
        distances *= RADIUS
        twin, _, _, _ = twin_side_forces(law, normals, distances, 0.99 * RADIUS, RADIUS)
        work = kernels.work_arrays(distances.size)
        forces = np.empty(distances.size)
        kernels.side_forces(law.params, law.table, normals, distances, distances.size, RADIUS, 0.99 * RADIUS,
                            RADIUS, *work, forces)
        np.testing.assert_allclose(forces, twin, rtol=2e-7, atol=1e-9 * max(twin.max(), 1.0))


@pytest.mark.parametrize("nu, sigma", [(0.3, 100e6), (0.3, 200e6), (0.45, 100e6), (0.49, 200e6)])
def test_six_equal_walls_reproduce_the_default_frenning_law_to_round_off(nu, sigma):
    state, default = ParticleStateLaw(E, nu, sigma, RADIUS), FrenningLaw(E, nu, sigma, RADIUS)
    rho = np.concatenate([np.linspace(0.999, 0.80, 41), default.full_density_distance / RADIUS * np.array([1.001])])
    np.testing.assert_allclose(state.wall_force(rho * RADIUS), default.wall_force(rho * RADIUS), rtol=1e-10)
    out = state.cell_forces(*box_planes(np.full(3, 0.85 * RADIUS)))
    assert out["equivalent_radius"] == pytest.approx(float(default.equivalent_radius(0.85 * RADIUS)), rel=1e-12)
    assert out["area"][0] == pytest.approx(np.pi * (out["free_radius"] ** 2 - (0.85 * RADIUS) ** 2), rel=1e-12)


def test_a_wall_beyond_the_initial_radius_carries_force_once_the_particle_reaches_it():
    """Closed die: the lateral walls stay at R_p0 and receive force from the bulging particle."""
    law = ParticleStateLaw(E, 0.3, 100e6, RADIUS)
    early = law.box_forces(RADIUS * np.array([0.99, 1.0, 1.0]))
    late = law.box_forces(RADIUS * np.array([0.8, 1.0, 1.0]))
    assert early[0] > 0 and early[1] == 0.0
    assert late[1] > 0.01 * late[0] and late[1] == late[2]
    beyond = law.box_forces(RADIUS * np.array([0.7, 1.02, 1.02]))  # walls beyond R_p0 are reached too
    assert beyond[1] > 0


def test_forces_grow_monotonically_along_a_closed_die_path_into_the_dense_branch():
    law = ParticleStateLaw(E, 0.3, 100e6, RADIUS)
    rho = np.linspace(0.99, 0.40, 120)
    forces = np.array([law.box_forces(RADIUS * np.array([r, 1.0, 1.0])) for r in rho])
    assert np.all(np.isfinite(forces)) and np.all(forces >= 0.0)
    assert np.all(np.diff(forces[:, 0]) >= -1e-9 * forces[:, 0].max())
    dense = law.cell_forces(*box_planes(RADIUS * np.array([0.40, 1.0, 1.0])))
    assert dense["dense"] and np.isinf(dense["free_radius"])


def test_equivalent_planes_carry_equal_forces():
    """FCC die: the 12 {110} planes at equal distance carry one force to round-off."""
    normals = np.array([(a, b, 0) for a in (1, -1) for b in (1, -1)] + [(a, 0, b) for a in (1, -1) for b in (1, -1)]
                       + [(0, a, b) for a in (1, -1) for b in (1, -1)], float) / np.sqrt(2)
    law = ParticleStateLaw(E, 0.3, 100e6, RADIUS)
    out = law.cell_forces(normals, np.full(12, 0.93 * RADIUS))
    assert out["force"].min() > 0 and np.ptp(out["force"]) <= 1e-10 * out["force"].max()
    assert 0 < out["porosity"] < 1 - np.pi / (3 * np.sqrt(2))


def test_an_open_cell_has_no_confinement_but_finite_forces():
    """Two plates: the particle spreads freely sideways."""
    law = ParticleStateLaw(E, 0.3, 100e6, RADIUS)
    normals = np.array([[0, 0, 1.0], [0, 0, -1.0]])
    out = law.cell_forces(normals, np.full(2, 0.7 * RADIUS))
    assert out["porosity"] == 1.0 and np.all(np.isfinite(out["force"])) and out["force"][0] == out["force"][1] > 0


def _signed_normals(base):
    """Unit normals of every sign variant of the integer vector ``base`` and of its cyclic permutations."""
    rotations = {tuple(np.roll(base, shift)) for shift in range(3)}
    vectors = {tuple(-v if flip else v for v, flip in zip(vector, flips))
               for vector in rotations for flips in np.ndindex(2, 2, 2)}
    normals = np.array(sorted(vectors), dtype=np.float64)
    return normals / np.linalg.norm(normals, axis=1)[:, None]


@pytest.mark.parametrize("normals, expected", [
    (BOX_NORMALS, 0.0),  # six equal walls: isotropic fabric
    (np.vstack([_signed_normals((1, 1, 1)), BOX_NORMALS]), 0.0),  # BCC: {111} and {100}
    (_signed_normals((1, 1, 0)), 0.0),  # FCC {110}
    (BOX_NORMALS[:4], 1.0),  # plates 1:1:0, no z wall
    (BOX_NORMALS[:2], 1.0),  # two plates
])
def test_free_direction_vanishes_for_isotropic_contacts_and_is_one_for_contacts_in_a_plane(normals, expected):
    law = ParticleStateLaw(E, 0.3, 100e6, RADIUS)
    normals = np.ascontiguousarray(normals)
    areas = np.full(len(normals), 0.1 * RADIUS**2)
    assert kernels.free_direction(law.params, normals, areas, len(normals), RADIUS)[0] == expected
    assert free_direction(law, normals, areas, RADIUS)[0] == pytest.approx(expected, abs=1e-12)


def test_free_direction_kernel_equals_its_numpy_twin_on_random_contacts():
    law = ParticleStateLaw(E, 0.3, 100e6, RADIUS)
    rng = np.random.default_rng(7)
    values = []
    for trial in range(40):
        k = int(rng.integers(2, 12))
        normals, _ = random_cell(k, rng=rng)
        areas = rng.uniform(-0.002, 0.01, k) * RADIUS**2  # some planes not in contact, some below a_0
        kernel = kernels.free_direction(law.params, normals, areas, k, RADIUS)
        twin, fabric = free_direction(law, normals, areas, RADIUS)
        assert kernel[0] == pytest.approx(twin, abs=1e-7)
        np.testing.assert_allclose(kernel[1:], fabric[[0, 1, 2, 0, 0, 1], [0, 1, 2, 1, 2, 2]], rtol=0, atol=1e-14)
        values.append(kernel[0])
    assert 0.0 < np.mean(values) < 1.0 and min(values) >= 0.0 and max(values) <= 1.0


def test_a_free_particle_spread_over_its_section_is_pressed_at_the_yield_stress():
    """The prism limit of (M-55): with a free direction (eta = 1) and a_bar >= 1 the indentation
    pressure is sigma_y exactly, F = sigma_y A; with eta = 0 it is (P-1)'s; linear in eta between."""
    law = ParticleStateLaw(E, 0.3, 100e6, RADIUS)
    req = RADIUS
    args = (law.params, law.table, 1.2 * np.pi * req**2, 0.95 * req, req, 1.001 * req, 0.0)
    hydrostatic = kernels.contact_pressure(*args, 0.0)
    assert hydrostatic != pytest.approx(1.0, abs=0.05)
    assert kernels.contact_pressure(*args, 1.0) == 1.0
    assert kernels.contact_pressure(*args, 0.5) == pytest.approx(0.5 * (1.0 + hydrostatic), rel=1e-14)
    small = (law.params, law.table, 0.04 * np.pi * req**2, 0.95 * req, req, 1.001 * req, 0.0)  # a_bar = 0.2
    assert kernels.contact_pressure(*small, 1.0) == pytest.approx(
        kernels.contact_pressure(*small, 0.0) * 0.96 + 0.04, rel=1e-14)


def test_four_walls_in_a_plane_touch_the_ball_of_the_particles_own_volume():
    """(M-56) with eta = 1 and every contact normal to the free direction: R_j = R_eq, so before
    impingement each wall's contact is the disk pi (R_eq^2 - w^2) (the displaced volume has gone
    out along z), while the free radius R of (M-47) is larger."""
    law = ParticleStateLaw(E, 0.3, 100e6, RADIUS)
    w = 0.85 * RADIUS
    out = law.cell_forces(BOX_NORMALS[:4], np.full(4, w))
    req = out["equivalent_radius"]
    np.testing.assert_allclose(out["area"], np.pi * (req**2 - w**2), rtol=1e-12)
    assert out["free_radius"] > 1.01 * req


def test_four_walls_in_a_plane_press_less_than_with_the_free_direction_closed():
    """Plates 1:1:0: the walls are softer than those of the same particle with its z walls touching
    (1:1:1 at the same x, y walls), and a z wall it never reaches changes nothing."""
    law = ParticleStateLaw(E, 0.3, 100e6, RADIUS)
    w = 0.8 * RADIUS
    plates = law.cell_forces(BOX_NORMALS[:4], np.full(4, w))["force"]
    far = law.box_forces(np.array([w, w, 2.0 * RADIUS]))
    np.testing.assert_allclose(far[:2], plates[::2], rtol=1e-12)
    assert far[2] == 0.0 and plates[0] < law.box_forces(np.array([w, w, 0.95 * RADIUS]))[0]


@pytest.mark.parametrize("normals, distances, message", [
    ([[1.0, 0, 0], [0, 2.0, 0]], [1e-4, 1e-4], "normals must be unit vectors"),
    ([[1.0, 0, 0], [0, 1.0, 0]], [1e-4, np.nan], "distances must contain only finite"),
    ([[1.0, 0, 0], [-1.0, 0, 0]], [1e-4, -1e-4], "distances must be > 0"),
    ([[1.0, 0, 0]], [1e-4, 2e-4], "normals must have shape"),
])
def test_bad_planes_are_refused_with_the_argument_named(normals, distances, message):
    with pytest.raises(ValueError, match=message):
        ParticleStateLaw(E, 0.3, 100e6, RADIUS).cell_forces(normals, distances)


@pytest.mark.parametrize("kwargs, message", [({"bulge_pressure": 0.0}, "bulge_pressure must be in"),
                                             ({"share_onset": 1.5}, "share_onset must be in"),
                                             ({"onset_density": 0.4}, "onset_density must be in"),
                                             ({"nu": 0.5}, "nu must be in"),
                                             ({"free_fabric": 0.5}, "free_fabric must be in"),
                                             ({"free_ramp": -1.0}, "free_ramp must be in")])
def test_bad_parameters_are_refused_with_their_name(kwargs, message):
    arguments = {"E": E, "nu": 0.3, "yield_stress": 100e6, "radius": RADIUS} | kwargs
    with pytest.raises(ValueError, match=message):
        ParticleStateLaw(**arguments)
