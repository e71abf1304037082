"""The multi-rate particle state of dem_mini (``state_interval``, dem_mini/_state_kernels.py).

- ``state_interval=1`` reproduces, bit for bit, the run stored in ``tests/data/state_interval_reference.npz``,
  written by the branch point (74fc246, before the multi-rate pass existed) with
  ``PYTHONPATH=<export of 74fc246> python -m tests.test_dem_mini_state_interval --write``;
- ``state_interval`` 5 and 10 stay close to 1 on the same scene (tolerances from the measured
  differences, see :data:`TOLERANCE`);
- the slot model (:func:`dem_mini._state_kernels.slot_force`, ``slot_stiffness``) and the pair
  pass that uses it equal a numpy twin;
- bad ``state_interval`` values raise a ``ValueError`` naming it.
"""

import math
import sys
from pathlib import Path

import numba
import numpy as np
import pytest

from dem_contact import HertzLaw, ParticleStateLaw
from dem_mini import Packing, Simulation, random_packing

REFERENCE = Path(__file__).parent / "data" / "state_interval_reference.npz"
RADIUS = 50e-6
MATERIAL = {"E": 10e9, "nu": 0.3, "yield_stress": 200e6, "radius": RADIUS}
STEPS = 120
TOLERANCE = {"pressure": 0.01, "positions": 0.2}
"""k = 5 and 10 against k = 1 after :data:`STEPS` steps of the scene: relative pressure difference,
and the largest position difference (nearest image) over the mean radius. Measured: 2.9e-3 and
0.080 (k = 5), 3.5e-3 and 0.106 (k = 10); the scene is a transient (8 list rebuilds in 120
steps), whose trajectories part quickly."""


def scene(state_interval=None, steps=STEPS):
    """A 250-sphere packing squeezed to D = 0.72, compressed for ``steps`` steps, one thread: the
    simulation (``state_interval`` omitted: the default, so that the branch point can write the reference)."""
    numba.set_num_threads(1)
    loose = random_packing(n=250, radius=RADIUS, density=0.62, seed=7, polydispersity=0.1)
    scale = (0.62 / 0.72) ** (1.0 / 3.0)
    packing = Packing(loose.positions * scale, loose.radii, loose.lengths * scale)
    settings = {} if state_interval is None else {"state_interval": state_interval}
    sim = Simulation(packing, ParticleStateLaw(**MATERIAL), particle_density=1500.0, local_damping=0.7, **settings)
    sim.rates[:] = (300.0, 300.0, 300.0)
    sim.advance(steps)
    return sim


def arrays(sim):
    """Positions, velocities, R_eq, free radii (input order), cell lengths, pressure, steps, rebuilds."""
    order = np.argsort(sim.ids)
    return {"positions": sim.packing().positions, "velocities": sim.velocities(), "req": sim.req[order],
            "free": sim.free[order], "lengths": sim.lengths.copy(), "pressure": np.array(sim.measure()["pressure"]),
            "dt": np.array(sim.dt), "rebuilds": np.array(sim.rebuilds)}


@pytest.fixture(scope="module")
def exact():
    return scene(1)


def test_interval_one_is_bit_identical_to_the_branch_point(exact):
    stored = np.load(REFERENCE)
    result = arrays(exact)
    assert result["rebuilds"] >= 2
    for key, value in result.items():
        np.testing.assert_array_equal(value, stored[key], err_msg=key)


@pytest.mark.parametrize("interval", [5, 10])
def test_longer_intervals_stay_close_to_the_exact_scheme(exact, interval):
    sim = scene(interval)
    reference, result = arrays(exact), arrays(sim)
    assert sim.rebuilds == exact.rebuilds
    assert abs(result["pressure"] / reference["pressure"] - 1.0) < TOLERANCE["pressure"]
    shift = result["positions"] - reference["positions"]
    shift = np.max(np.abs(shift - np.round(shift / reference["lengths"]) * reference["lengths"]))  # nearest image
    assert shift / RADIUS < TOLERANCE["positions"]


def twin_slot_stiffness(force, area, distance, radius, stiffness_scale, bulk_scale):
    """numpy twin: min(2 pi r F / A, 2 E* sqrt(A/pi) + kappa A^2 / V_p0), 0 without force or area."""
    safe = np.where(area > 0.0, area, 1.0)
    elastic = stiffness_scale * np.sqrt(safe / np.pi) + bulk_scale * safe**2 / (4.0 * np.pi * radius**3 / 3.0)
    return np.where((force > 0.0) & (area > 0.0), np.minimum(2.0 * np.pi * distance * force / safe, elastic), 0.0)


def planes_now(sim):
    """numpy twin of the radical-plane distances (M-38) of every pair, (row side, column side) [m]."""
    rows = np.repeat(np.arange(sim.n), np.diff(sim.start))
    ds = sim.s[sim.neighbours] - sim.s[rows]
    ds -= np.round(ds)
    d = np.linalg.norm(ds * sim.lengths, axis=1)
    r_i, r_j = sim.radius[rows], sim.radius[sim.neighbours]
    return (d**2 + r_i**2 - r_j**2) / (2.0 * d), (d**2 + r_j**2 - r_i**2) / (2.0 * d)


def twin_pair_forces(sim):
    """numpy twin of the pair forces between full passes: the mean of the two sides'
    max(F_ref - k (r - r_ref), 0) at the current radical-plane distances, 0 for a side without F_ref."""
    sides = []
    for column, plane in enumerate(planes_now(sim)):
        q = sim.pair_slots[:, column]
        f_ref = sim.side_force[q]
        carried = np.maximum(f_ref - sim.side_stiffness[q] * (plane - sim.pass_distance[q]), 0.0)
        sides.append(np.where(f_ref > 0.0, carried, 0.0))
    return 0.5 * (sides[0] + sides[1])


def test_slot_stiffness_equals_its_numpy_twin(exact):
    law = exact.law
    stiffness_scale, bulk_scale = 2.0 * law.E / (1.0 - law.nu**2), law.bulk_modulus
    owner = np.repeat(np.arange(exact.n), np.diff(exact.adj_start))
    expected = twin_slot_stiffness(exact.side_force, exact.side_area, exact.pass_distance, exact.radius[owner],
                                   stiffness_scale, bulk_scale)
    assert np.count_nonzero(expected) > exact.n  # contacts with force, so the comparison means something
    np.testing.assert_allclose(exact.side_stiffness, expected, rtol=1e-12, atol=0)


def test_carried_pair_forces_equal_the_numpy_twin():
    from dem_mini import _state_kernels

    sim = scene(10, steps=100)  # a full pass at step 100
    rebuilds = sim.rebuilds
    sim.advance(3)
    assert sim.rebuilds == rebuilds  # no list rebuild, so no pass since step 100: the forces are carried
    law = sim.law
    before = sim.contact_force.copy()
    force_parts, stiffness_parts = np.zeros_like(sim.force_parts), np.zeros_like(sim.stiffness_parts)
    _state_kernels.pair_pass(sim.s, sim.radius, sim.lengths, sim.start, sim.neighbours, sim.blocks, sim.pair_slots,
                             sim.side_force, sim.side_area, sim.pass_distance, sim.side_stiffness, True, True,
                             2.0 * law.E / (1.0 - law.nu**2), law.bulk_modulus, sim.contact_force, force_parts,
                             stiffness_parts)
    np.testing.assert_array_equal(sim.contact_force, before)  # the engine's own last pass
    expected = twin_pair_forces(sim)
    assert np.count_nonzero(expected) > sim.n
    scale = np.max(expected)
    np.testing.assert_allclose(sim.contact_force, expected, rtol=0, atol=1e-12 * scale)
    moved = np.abs(planes_now(sim)[0] - sim.pass_distance[sim.pair_slots[:, 0]])
    assert np.max(moved) > 1e-6 * RADIUS  # the planes moved since the pass: the model was exercised


@pytest.mark.parametrize("value", [0, -3, 2.5, True, "5"])
def test_bad_state_interval_is_refused(value):
    packing = random_packing(n=20, radius=RADIUS, density=0.5, seed=1)
    with pytest.raises(ValueError, match="state_interval"):
        Simulation(packing, ParticleStateLaw(**MATERIAL), state_interval=value)


def test_state_interval_is_refused_for_a_pair_law():
    packing = random_packing(n=20, radius=RADIUS, density=0.5, seed=1)
    with pytest.raises(ValueError, match="state_interval"):
        Simulation(packing, HertzLaw(E=10e9, nu=0.3, radius=RADIUS), state_interval=5)
    assert Simulation(packing, HertzLaw(E=10e9, nu=0.3, radius=RADIUS), state_interval=1).dt > 0.0
    assert math.isfinite(Simulation(packing, HertzLaw(E=10e9, nu=0.3, radius=RADIUS)).dt)


if __name__ == "__main__" and "--write" in sys.argv:
    np.savez(REFERENCE, **arrays(scene()))
    print(f"wrote {REFERENCE}")
