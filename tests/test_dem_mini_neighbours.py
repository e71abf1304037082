"""Neighbour lists against brute force, including during a fast polydisperse compression."""

import numpy as np
import pytest

from dem_contact import HertzLaw
from dem_mini import Packing, Simulation, neighbour_list, random_packing
from dem_mini.neighbours import bin_order

RADIUS = 1e-3


def brute_force_pairs(s, radii, lengths, reach_extra):
    """Independent numpy twin: pairs (i < j) with |x_j - x_i| < R_i + R_j + reach_extra."""
    i, j = np.triu_indices(len(radii), k=1)
    ds = s[j] - s[i]
    ds -= np.round(ds)
    distance = np.linalg.norm(ds * lengths, axis=1)
    close = distance < radii[i] + radii[j] + reach_extra
    return set(zip(i[close].tolist(), j[close].tolist()))


def listed_pairs(start, neighbours):
    rows = np.repeat(np.arange(len(start) - 1), np.diff(start))
    return set(zip(rows.tolist(), neighbours.tolist()))


@pytest.mark.parametrize("n, polydispersity, distribution", [(40, 0.0, "uniform"), (400, 0.3, "lognormal"),
                                                             (600, 0.25, "uniform")])
def test_neighbour_list_equals_brute_force(n, polydispersity, distribution):
    packing = random_packing(n, RADIUS, 0.5, seed=7, polydispersity=polydispersity, distribution=distribution)
    s = packing.fractional()
    skin = 0.2 * RADIUS
    start, neighbours = neighbour_list(s, packing.radii, packing.lengths, skin)
    assert listed_pairs(start, neighbours) == brute_force_pairs(s, packing.radii, packing.lengths, skin)
    order = bin_order(s, packing.lengths, 2 * packing.radii.max() + skin)
    assert sorted(order.tolist()) == list(range(n))


def listed_matrix(start, neighbours):
    n = len(start) - 1
    listed = np.zeros((n, n), dtype=bool)
    listed[np.repeat(np.arange(n), np.diff(start)), neighbours] = True
    return listed | listed.T


def touching_pairs(s, radii, lengths):
    i, j = np.triu_indices(len(radii), k=1)
    ds = s[j] - s[i]
    ds -= np.round(ds)
    close = np.linalg.norm(ds * lengths, axis=1) < radii[i] + radii[j]
    return i[close], j[close]


def test_no_contact_is_missed_during_a_fast_polydisperse_compression():
    packing = random_packing(300, RADIUS, 0.55, seed=11, polydispersity=0.3, distribution="lognormal")
    sim = Simulation(packing, HertzLaw(E=1e8, nu=0.3, radius=RADIUS), skin_fraction=0.05)
    sim.rates[:] = [1.0, 0.5, 1.5]
    sim.rates *= 0.2 / (np.sum(sim.rates) * 400 * sim.dt)  # about 20 % volume strain in 400 steps
    rebuilds = sim.rebuilds
    for _ in range(400):
        sim.advance(1)
        i, j = touching_pairs(sim.s, sim.radius, sim.lengths)
        assert np.all(listed_matrix(sim.start, sim.neighbours)[i, j])
        if sim.rebuilds > rebuilds:  # a fresh list holds exactly the pairs within reach + skin
            rebuilds = sim.rebuilds
            assert listed_pairs(sim.start, sim.neighbours) == brute_force_pairs(sim.s, sim.radius, sim.lengths, sim.skin)
    assert sim.rebuilds > 10
    assert sim.relative_density > 0.65
    assert sim.measure()["coordination"] > 4


def test_contact_state_follows_particles_across_rebuilds():
    """Tangential forces are carried to the new list after re-sorting: same pairs, same forces."""
    packing = random_packing(200, RADIUS, 0.6, seed=2, polydispersity=0.2)
    squeezed = Packing(packing.positions * 0.97, packing.radii, packing.lengths * 0.97)
    sim = Simulation(squeezed, HertzLaw(E=1e8, nu=0.3, radius=RADIUS), friction=0.5, local_damping=0.0)
    sim.set_velocities(np.random.default_rng(1).normal(0, 0.05, (sim.n, 3)))
    sim.advance(50)

    def force_on_lower_id():
        rows = np.repeat(np.arange(sim.n), np.diff(sim.start))
        carried = {}
        for a, b, f in zip(rows, sim.neighbours, sim.tangential):
            if np.any(f != 0):
                i, j = sim.ids[a], sim.ids[b]
                carried[(min(i, j), max(i, j))] = tuple(f if i < j else -f)
        return carried

    before = force_on_lower_id()
    assert len(before) > 100
    reverse = np.arange(sim.n)[::-1]  # store the particles in reverse order, then rebuild
    for name in ("s", "u", "acc", "omega", "angular_acc", "radius", "mass", "inertia", "ids"):
        setattr(sim, name, np.ascontiguousarray(getattr(sim, name)[reverse]))
    rows = np.repeat(np.arange(sim.n), np.diff(sim.start))
    new_rows, new_cols = reverse[sim.neighbours], reverse[rows]  # i < j became j' < i'
    order = np.lexsort((new_cols, new_rows))
    sim.start = np.concatenate([[0], np.cumsum(np.bincount(new_rows, minlength=sim.n))]).astype(np.int64)
    sim.neighbours = np.ascontiguousarray(new_cols[order])
    sim.tangential = np.ascontiguousarray(-sim.tangential[order])  # now the force on the other particle
    sim.rebuild()
    assert force_on_lower_id() == before
