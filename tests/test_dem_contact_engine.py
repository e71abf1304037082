"""The engine interface: law ids dispatch to the same numbers as the numpy law objects."""

import numba
import numpy as np
import pytest

from dem_contact import (
    FrenningLaw,
    HertzLaw,
    ParticleStateLaw,
    StorakersLaw,
    ThorntonNingLaw,
    TruncatedGeometryLaw,
    engine,
    tabulate,
)
from dem_contact.tabulated import tabulate_master_curve

E, NU, SIGMA, RADIUS = 10e9, 0.3, 100e6, 0.5e-3


@numba.njit(cache=True)
def _pairs(law_id, params, table, distance, radius_i, radius_j, req_i, req_j, history):
    out = np.empty((distance.size, 5))
    for k in range(distance.size):
        out[k, 0], out[k, 1], out[k, 2], out[k, 3], out[k, 4] = engine.pair_force(
            law_id, params, table, distance[k], radius_i[k], radius_j[k], req_i[k], req_j[k], history[k]
        )
    return out


@numba.njit(cache=True)
def _walls(law_id, params, table, distance, radius, req, history):
    out = np.empty((distance.size, 4))
    for k in range(distance.size):
        out[k, 0], out[k, 1], out[k, 2], out[k, 3] = engine.wall_force(
            law_id, params, table, distance[k], radius, req[k], history[k]
        )
    return out


def _constant_pairs(law, distance, radius_i, radius_j, req_i, req_j, history=0.0):
    """``engine.pair_force`` over ``distance`` with the same radii, R_eq and history for every pair."""
    full = lambda value: np.full(distance.size, value, dtype=np.float64)  # noqa: E731
    return _pairs(
        law.law_id,
        law.params,
        law.table,
        distance,
        full(radius_i),
        full(radius_j),
        full(req_i),
        full(req_j),
        full(history),
    )


def _equal_pairs(law, distance, req=RADIUS, history=0.0):
    return _constant_pairs(law, distance, RADIUS, RADIUS, req, req, history)


FRENNING = FrenningLaw(E, NU, SIGMA, RADIUS)
STATELESS = [
    HertzLaw(E, NU, RADIUS),
    ThorntonNingLaw(E, NU, SIGMA, RADIUS),
    StorakersLaw(SIGMA, RADIUS),
    TruncatedGeometryLaw(SIGMA, RADIUS),
    FRENNING,
    tabulate(FRENNING),
]


@pytest.mark.parametrize("law", STATELESS, ids=[law.name for law in STATELESS])
def test_kernels_equal_numpy_laws_for_pairs_and_walls(law):
    overlap = np.linspace(-0.05, 0.6, 261) * RADIUS
    pair = _equal_pairs(law, 2 * RADIUS - overlap)
    exact_overlap = 2 * RADIUS - (2 * RADIUS - overlap)
    np.testing.assert_allclose(pair[:, 0], law.force(exact_overlap), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(pair[:, 1], law.stiffness(exact_overlap), rtol=1e-12, atol=1e-9)
    wall_distance = RADIUS - overlap
    wall = _walls(
        law.law_id,
        law.params,
        law.table,
        wall_distance,
        RADIUS,
        np.full(overlap.size, RADIUS),
        np.zeros(overlap.size),
    )
    np.testing.assert_allclose(wall[:, 0], law.wall_force(wall_distance), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(wall[:, 1], law.wall_stiffness(wall_distance), rtol=1e-12, atol=1e-9)
    assert np.all(pair[overlap <= 0, :4] == 0.0) and np.all(wall[overlap <= 0, :3] == 0.0)


def test_hertz_kernel_equals_closed_form():
    law = HertzLaw(E, NU, RADIUS)
    overlap = np.linspace(0.0, 2e-5, 21)
    out = _equal_pairs(law, 2 * RADIUS - overlap)
    closed = (
        4 / 3 * E / (2 * (1 - NU**2)) * np.sqrt(RADIUS / 2) * (2 * RADIUS - (2 * RADIUS - overlap)) ** 1.5
    )
    np.testing.assert_allclose(out[:, 0], closed, rtol=1e-12, atol=0)


def test_thornton_ning_history_through_the_engine():
    law = ThorntonNingLaw(E, NU, SIGMA, RADIUS)
    path = np.concatenate([np.linspace(0, 2e-5, 20), np.linspace(2e-5, 0, 20)])
    history, forces = 0.0, []
    for overlap in path:
        force, _, _, _, history = _equal_pairs(law, np.array([2 * RADIUS - overlap]), history=history)[0]
        forces.append(force)
    assert history == pytest.approx(2e-5, rel=1e-12)
    overlaps = 2 * RADIUS - (2 * RADIUS - path)
    np.testing.assert_allclose(
        forces, law.force(overlaps, max_overlap=np.maximum.accumulate(overlaps)), rtol=1e-12, atol=1e-12
    )
    assert forces[-1] == 0.0 and forces[25] < law.force(overlaps[25])  # unloading is below loading


PARTICLE = FrenningLaw(E, NU, SIGMA, RADIUS, variant="particle")
PARTICLE_TABULATED = tabulate_master_curve(PARTICLE)


def _assert_stiffness_is_minus_force_derivative(law, distance, radius_i, radius_j, req_i, req_j, out):
    """Column 1 of ``out`` (the pairs at ``distance``) against central differences of column 0."""
    h = 1e-10 * RADIUS
    plus = _constant_pairs(law, distance + h, radius_i, radius_j, req_i, req_j)
    minus = _constant_pairs(law, distance - h, radius_i, radius_j, req_i, req_j)
    numeric = (minus[:, 0] - plus[:, 0]) / (2 * h)
    touching = out[:, 0] > 0
    agree = np.abs(numeric - out[:, 1]) <= 1e-4 * np.abs(out[:, 1]) + 1e-6 * np.max(out[:, 1])
    assert agree[touching].mean() > 0.97  # all but points within h of a kink


@pytest.mark.parametrize(
    "law",
    [TruncatedGeometryLaw(SIGMA, RADIUS), FRENNING, PARTICLE, PARTICLE_TABULATED],
    ids=["truncated_geometry", "frenning", "frenning_particle", "frenning_particle_tabulated"],
)
def test_unequal_pairs_are_symmetric_and_stiffness_is_minus_force_derivative(law):
    radius_i, radius_j, req_i, req_j = RADIUS, 0.6 * RADIUS, 0.99 * RADIUS, 0.595 * RADIUS
    distance = np.linspace(0.9, 1.55, 131) * RADIUS
    ij = _constant_pairs(law, distance, radius_i, radius_j, req_i, req_j)
    ji = _constant_pairs(law, distance, radius_j, radius_i, req_j, req_i)
    np.testing.assert_allclose(ij[:, :2], ji[:, :2], rtol=1e-11)
    np.testing.assert_allclose(ij[:, 2], ji[:, 3], rtol=1e-11)
    _assert_stiffness_is_minus_force_derivative(law, distance, radius_i, radius_j, req_i, req_j, ij)


def test_equal_radii_with_different_equivalent_radii_join_the_radical_plane_branch():
    """Equal radii, distinct R_eq: both sides on the mid-plane (``radical_plane_distance`` returns
    d/2 exactly). The result must be what unequal radii give as they become equal, be symmetric,
    and its stiffness must be the derivative of its force."""
    distance = np.linspace(0.9, 1.99, 110) * RADIUS
    req_i, req_j = 0.99 * RADIUS, 0.95 * RADIUS
    equal = _constant_pairs(PARTICLE, distance, RADIUS, RADIUS, req_i, req_j)
    near = _constant_pairs(PARTICLE, distance, RADIUS, RADIUS * (1 + 1e-11), req_i, req_j)
    swapped = _constant_pairs(PARTICLE, distance, RADIUS, RADIUS, req_j, req_i)
    touching = equal[:, 0] > 0
    assert touching.sum() > 50
    np.testing.assert_allclose(equal[:, 0], near[:, 0], rtol=1e-6, atol=1e-9 * equal[:, 0].max())
    loaded = equal[:, 0] > 1e-6 * equal[:, 0].max()  # both branches past the onset kink of a side
    np.testing.assert_allclose(equal[loaded, 1:4], near[loaded, 1:4], rtol=1e-6)
    np.testing.assert_allclose(equal[:, :2], swapped[:, :2], rtol=1e-14)
    np.testing.assert_allclose(equal[:, 2], swapped[:, 3], rtol=1e-14)
    _assert_stiffness_is_minus_force_derivative(PARTICLE, distance, RADIUS, RADIUS, req_i, req_j, equal)


@pytest.mark.parametrize("law", [PARTICLE, PARTICLE_TABULATED], ids=lambda law: law.name)
def test_per_particle_pair_reports_the_equivalent_radius_sensitivity(law):
    distance, req = np.array([1.7 * RADIUS]), 0.99 * RADIUS
    out = _equal_pairs(law, distance, req=req)
    h = 1e-10 * RADIUS
    bumped = _constant_pairs(law, distance, RADIUS, RADIUS, req + h, req)
    assert out[0, 2] == pytest.approx((bumped[0, 0] - out[0, 0]) / h, rel=1e-4)
    assert out[0, 2] == pytest.approx(out[0, 3], rel=1e-12) and out[0, 2] > 0


def test_tabulated_per_particle_pairs_and_walls_are_the_exact_law_within_its_bound():
    rng = np.random.default_rng(3)
    n = 4000
    radius_j = np.where(rng.random(n) < 0.5, RADIUS, RADIUS * rng.uniform(0.6, 1.0, n))
    req_i, req_j = RADIUS * rng.uniform(0.8, 1.0, n), radius_j * rng.uniform(0.8, 1.0, n)
    req_j[:500] = req_i[:500] * radius_j[:500] / RADIUS  # some equal pairs: one side evaluated
    distance = (RADIUS + radius_j) * rng.uniform(0.6, 1.02, n)
    full = lambda value: np.full(n, value)  # noqa: E731
    args = (distance, full(RADIUS), radius_j, req_i, req_j, full(0.0))
    table = _pairs(PARTICLE_TABULATED.law_id, PARTICLE_TABULATED.params, PARTICLE_TABULATED.table, *args)
    exact = _pairs(PARTICLE.law_id, PARTICLE.params, PARTICLE.table, *args)
    scale = PARTICLE_TABULATED.rtol * (np.abs(exact[:, 0]) + 1e-3 * SIGMA * np.maximum(req_i, req_j) ** 2)
    assert np.all(np.abs(table[:, 0] - exact[:, 0]) <= scale)
    np.testing.assert_allclose(table[:, 1:4], exact[:, 1:4], rtol=1e-4, atol=1e-4 * SIGMA * RADIUS)
    wall = np.linspace(0.5, 1.05, 301) * RADIUS
    walls = [_walls(law.law_id, law.params, law.table, wall, RADIUS, full(0.97 * RADIUS)[:301], full(0.0)[:301])
             for law in (PARTICLE_TABULATED, PARTICLE)]
    assert np.all(np.abs(walls[0][:, 0] - walls[1][:, 0]) <= 1e-8 * (walls[1][:, 0] + 1e-3 * SIGMA * RADIUS**2))


@numba.njit(cache=True)
def _tabulated_particle_fast(table, distance, radius_j, req_i, req_j):
    out = np.empty((distance.size, 4))
    for k in range(distance.size):
        out[k, 0], out[k, 1], out[k, 2], out[k, 3] = engine.tabulated_particle_pair_force(
            table, distance[k], RADIUS, radius_j, req_i, req_j
        )
    return out


def test_one_array_tabulated_particle_entry_equals_the_generic_dispatcher():
    law = PARTICLE_TABULATED
    distance = np.linspace(0.5, 1.05, 221) * (RADIUS + 0.7 * RADIUS)
    fast = _tabulated_particle_fast(law.table, distance, 0.7 * RADIUS, 0.98 * RADIUS, 0.69 * RADIUS)
    generic = _constant_pairs(law, distance, RADIUS, 0.7 * RADIUS, 0.98 * RADIUS, 0.69 * RADIUS)
    np.testing.assert_array_equal(fast, generic[:, :4])


def _neighbour_loop(law_id, params, table, positions, radius, start, neighbours, forces, stiffness):
    """An engine's force pass: CSR rows of a half list, f_i in registers, f_j scattered."""
    for i in range(radius.size):
        fx = 0.0
        k_sum = 0.0
        for p in range(start[i], start[i + 1]):
            j = neighbours[p]
            d = abs(positions[j] - positions[i])
            force, k, _, _, _ = engine.pair_force(law_id, params, table, d, radius[i], radius[j],
                                                  radius[i], radius[j], 0.0)
            fx -= force
            forces[j] += force
            k_sum += k
            stiffness[j] += k
        forces[i] += fx
        stiffness[i] += k_sum


def test_engine_pair_loop_compiles_without_reference_counting_per_pair():
    """numba's reference-count pruning removes every incref/decref from the pair loop of an engine
    that calls pair_force with a run-time law id (each costs an atomic operation per pair): the
    only ones left are those of the loop function's own 8 array arguments, once each at entry."""
    loop = numba.njit(error_model="numpy")(_neighbour_loop)  # not cached: its LLVM IR is inspected
    law = HertzLaw(E, NU, RADIUS)
    zeros = np.zeros(3)
    loop(law.law_id, law.params, law.table, zeros, np.full(3, RADIUS), np.zeros(4, dtype=np.int64),
         np.zeros(0, dtype=np.int64), zeros.copy(), zeros.copy())
    ir = loop.inspect_llvm(loop.signatures[0])
    body = ir[ir.index("define"):ir.index("define", ir.index("define") + 1)]
    assert body.count("@NRT_incref(") <= 8 and "@NRT_incref(" in ir  # the count is of a real IR


@pytest.mark.parametrize(
    "law", STATELESS + [PARTICLE, PARTICLE_TABULATED], ids=lambda law: law.name
)
def test_coincident_and_inverted_contacts_stay_finite(law):
    distance = np.array([0.0, 1e-300, 1e-12, 0.1 * RADIUS])
    out = _constant_pairs(law, distance, RADIUS, 0.7 * RADIUS, RADIUS, 0.7 * RADIUS)
    assert np.all(np.isfinite(out)) and np.all(out[:, 0] >= 0)
    wall = _walls(
        law.law_id,
        law.params,
        law.table,
        np.array([-RADIUS, 0.0, 0.3 * RADIUS]),
        RADIUS,
        np.full(3, RADIUS),
        np.zeros(3),
    )
    assert np.all(np.isfinite(wall)) and np.all(wall[:, 0] > 0)


def test_radical_plane_gives_equal_contact_radius_from_both_sides():
    d, ri, rj = 1.4, 1.0, 0.6
    r_i = engine.radical_plane_distance(d, ri, rj)
    r_j = engine.radical_plane_distance(d, rj, ri)
    assert r_i + r_j == pytest.approx(d, rel=1e-15)
    assert ri**2 - r_i**2 == pytest.approx(rj**2 - r_j**2, rel=1e-13)


def test_law_flags_and_names():
    assert PARTICLE.uses_equivalent_radius and PARTICLE_TABULATED.uses_equivalent_radius
    assert not FRENNING.uses_equivalent_radius
    assert ThorntonNingLaw(E, NU, SIGMA, RADIUS).has_history and not FRENNING.has_history
    state = ParticleStateLaw(E, NU, SIGMA, RADIUS)
    assert state.uses_equivalent_radius and not state.has_history and state.law_id == engine.PARTICLE_STATE
    names = {law.name for law in STATELESS} | {PARTICLE.name, PARTICLE_TABULATED.name, state.name}
    assert names == set(engine.LAW_NAMES.values())


def test_law_objects_are_immutable_and_validate():
    law = HertzLaw(E=1e9, nu=0.25, radius=1e-3)
    with pytest.raises(AttributeError):
        law.E = 2e9
    with pytest.raises(ValueError):
        law.params[0] = 1.0
    with pytest.raises(ValueError, match=r"nu must be in \(-1, 0.5\)"):
        HertzLaw(E=1e9, nu=0.5, radius=1e-3)
    with pytest.raises(ValueError, match="E must be"):
        HertzLaw(E=-1.0, nu=0.3, radius=1e-3)


@numba.njit(cache=True)
def _tabulated_fast(table, distance, radius_i, radius_j):
    out = np.empty((distance.size, 4))
    for k in range(distance.size):
        out[k, 0], out[k, 1] = engine.tabulated_pair_force(table, distance[k], radius_i, radius_j)
        out[k, 2], out[k, 3] = engine.tabulated_wall_force(table, 0.5 * distance[k], radius_i)
    return out


@pytest.mark.parametrize("radius_j", [RADIUS, 0.7 * RADIUS])
def test_one_array_tabulated_entries_equal_the_generic_dispatcher(radius_j):
    law = STATELESS[-1]
    distance = np.linspace(0.5, 1.05, 221) * (RADIUS + radius_j)
    n = distance.size
    fast = _tabulated_fast(law.table, distance, RADIUS, radius_j)
    full = lambda value: np.full(n, value)  # noqa: E731
    generic = _constant_pairs(law, distance, RADIUS, radius_j, RADIUS, radius_j)
    np.testing.assert_array_equal(fast[:, :2], generic[:, :2])
    wall = _walls(law.law_id, law.params, law.table, 0.5 * distance, RADIUS, full(RADIUS), full(0.0))
    np.testing.assert_array_equal(fast[:, 2:], wall[:, :2])
