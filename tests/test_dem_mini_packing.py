"""Packings: no overlap, requested density, reproducibility, radius distributions, files."""

import numpy as np
import pytest

from dem_mini import Packing, random_packing, simple_cubic_packing, write_lammps_data
from dem_mini.lammps_io import read_lammps_positions

RADIUS = 1e-3


def smallest_gap_ratio(packing):
    """Independent numpy twin: min over pairs of (d - R_i - R_j) / mean(R_i, R_j) (minimum image)."""
    i, j = np.triu_indices(packing.n, k=1)
    dx = packing.positions[j] - packing.positions[i]
    dx -= packing.lengths * np.round(dx / packing.lengths)
    reach = packing.radii[i] + packing.radii[j]
    return np.min((np.linalg.norm(dx, axis=1) - reach) / (0.5 * reach))


@pytest.mark.parametrize("density, polydispersity, distribution", [
    (0.60, 0.0, "uniform"), (0.62, 0.2, "uniform"), (0.62, 0.3, "lognormal"), (0.3, 0.0, "uniform")])
def test_random_packing_has_no_overlap_and_the_requested_density(density, polydispersity, distribution):
    packing = random_packing(800, RADIUS, density, seed=1, polydispersity=polydispersity, distribution=distribution)
    assert packing.relative_density == pytest.approx(density, rel=1e-12)
    assert smallest_gap_ratio(packing) >= 5e-4
    assert np.all((packing.positions >= 0) & (packing.positions < packing.lengths))
    radii = packing.radii
    assert radii.mean() == pytest.approx(RADIUS, rel=0.05)
    assert radii.std() / radii.mean() == pytest.approx(polydispersity, abs=0.03)


def test_random_packing_is_reproducible_from_its_seed():
    a, b = (random_packing(300, RADIUS, 0.55, seed=9, polydispersity=0.1) for _ in range(2))
    c = random_packing(300, RADIUS, 0.55, seed=10, polydispersity=0.1)
    np.testing.assert_array_equal(a.positions, b.positions)
    np.testing.assert_array_equal(a.radii, b.radii)
    assert not np.array_equal(a.positions, c.positions)


def test_packing_round_trips_through_npz_and_lammps_data(tmp_path):
    packing = random_packing(100, RADIUS, 0.5, seed=2, polydispersity=0.2)
    packing.save(tmp_path / "p.npz")
    again = Packing.load(tmp_path / "p.npz")
    np.testing.assert_array_equal(again.positions, packing.positions)
    np.testing.assert_array_equal(again.radii, packing.radii)
    np.testing.assert_array_equal(again.lengths, packing.lengths)
    write_lammps_data(tmp_path / "data.packing", packing, 1500.0)
    text = (tmp_path / "data.packing").read_text()
    assert "100 atoms" in text and f"0.0 {packing.lengths[0]:.17g} xlo xhi" in text
    np.testing.assert_array_equal(read_lammps_positions(tmp_path / "data.packing", 100), packing.positions)


def test_simple_cubic_packing_geometry():
    packing = simple_cubic_packing(3, RADIUS, 2 * RADIUS)
    assert packing.n == 27
    assert packing.relative_density == pytest.approx(np.pi / 6)
    assert smallest_gap_ratio(packing) == pytest.approx(0.0, abs=1e-12)


def test_random_packing_near_jamming_fails_loudly():
    with pytest.raises(ValueError, match="could not remove overlaps"):
        random_packing(200, RADIUS, 0.66, seed=1, max_sweeps=200)


def test_tiled_packing_repeats_every_particle_at_the_same_density():
    packing = random_packing(16, RADIUS, 0.6, seed=3, polydispersity=0.1)
    tiled = packing.tiled((2, 1, 3))
    assert tiled.n == 6 * packing.n
    np.testing.assert_allclose(tiled.lengths, packing.lengths * [2, 1, 3])
    assert tiled.relative_density == pytest.approx(packing.relative_density, rel=1e-12)
    # every copy is the original shifted by whole cell lengths
    copies = tiled.positions.reshape(6, packing.n, 3)
    shifts = (copies - packing.positions) / packing.lengths
    np.testing.assert_allclose(shifts, np.round(shifts), atol=1e-9)
    assert len({tuple(row) for row in np.round(shifts[:, 0]).astype(int)}) == 6
    assert smallest_gap_ratio(tiled) == pytest.approx(smallest_gap_ratio(packing), rel=1e-9)
    with pytest.raises(ValueError, match="copies must be three integers"):
        packing.tiled((2, 0, 1))


def test_a_cell_of_two_diameters_gets_a_thinner_skin_not_a_refusal():
    # 16 spheres: at D = 0.6 the cell is 2.4 diameters, too small for random_packing's own skin;
    # squeezed to D = 0.9 it is 2.09 diameters, too small for the engine's default skin (0.1 d)
    packing = random_packing(16, RADIUS, 0.6, seed=1)
    assert smallest_gap_ratio(packing) > -1e-3
    from dem_contact import HertzLaw
    from dem_mini import Simulation

    scale = (0.6 / 0.9) ** (1.0 / 3.0)
    squeezed = Packing(packing.positions * scale, packing.radii, packing.lengths * scale)
    sim = Simulation(squeezed, HertzLaw(E=1e9, nu=0.3, radius=RADIUS))
    room = 0.5 * np.min(sim.lengths) - 2 * RADIUS
    assert sim.skin == pytest.approx(0.9 * room)
    assert 0.01 * 2 * RADIUS < sim.skin < 0.1 * 2 * RADIUS
    assert 2.0 * sim.list_reach < np.min(sim.lengths)
    tight = Packing(packing.positions * 0.8, packing.radii, packing.lengths * 0.8)  # L < 2 diameters
    with pytest.raises(ValueError, match="cell length"):
        Simulation(tight, HertzLaw(E=1e9, nu=0.3, radius=RADIUS))


@pytest.mark.parametrize("n", [16, 60])
def test_separated_expands_an_overlapping_packing_until_its_closest_pair_just_touches(n):
    loose = random_packing(n, RADIUS, 0.55, seed=4, polydispersity=0.1)
    assert loose.separated().relative_density == loose.relative_density  # no overlap: unchanged
    scale = (0.55 / 0.6) ** (1.0 / 3.0)
    squeezed = Packing(loose.positions * scale, loose.radii, loose.lengths * scale)
    assert smallest_gap_ratio(squeezed) < -0.01
    apart = squeezed.separated()
    assert smallest_gap_ratio(apart) == pytest.approx(0.0, abs=1e-9)  # the closest pair touches
    factor = apart.lengths[0] / squeezed.lengths[0]
    np.testing.assert_allclose(apart.lengths, squeezed.lengths * factor, rtol=1e-14)
    assert apart.relative_density == pytest.approx(squeezed.relative_density / factor**3, rel=1e-12)
