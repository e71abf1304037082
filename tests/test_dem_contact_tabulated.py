"""Tabulated fast paths (hydrostatic law, per-particle master curve): within their stated bounds of
the exact law, monotone, and the kernel's twin."""

import functools

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from dem_contact import FrenningLaw, HertzLaw, engine, tabulate
from dem_contact import _table_kernels as layout
from dem_contact._frenning_kernels import master_curves
from dem_contact._frenning_layout import SWITCH_RADIUS
from dem_contact.tabulated import PHI_FLOOR, porosity_of, tabulate_master_curve

E, RADIUS = 10e9, 0.5e-3
OPTIONS = [
    (),
    (("pressure", "hardness"),),
    (("pressure", "cavity"),),
    (("pressure", "hardness"), ("hardening", False)),
    (("nu", 0.49), ("yield_stress", 200e6)),
    (("volumetric", "logarithmic"),),
    (("pressure", "hardness"), ("alpha", 2.0), ("beta", 1.5)),
    (("onset_density", 0.85), ("beta", 2.0)),
]
IDS = ["default", "A+G", "cavity", "A", "stiff", "logarithmic", "offset", "state-onset"]


@functools.lru_cache(maxsize=None)
def laws(options, rtol=1e-8):
    arguments = {"E": E, "nu": 0.3, "yield_stress": 100e6, "radius": RADIUS} | dict(options)
    exact = FrenningLaw(**arguments)
    return exact, tabulate(exact, rtol)


def _bound(exact, table, rho):
    reference, _ = exact._scaled(rho)
    tabulated, _ = table.scaled_force(rho)
    return np.abs(tabulated - reference) / (table.rtol * (np.abs(reference) + PHI_FLOOR))


@pytest.mark.parametrize("options", OPTIONS, ids=IDS)
def test_tabulated_force_is_within_its_stated_bound_everywhere(options):
    exact, table = laws(options)
    rho = np.random.default_rng(7).uniform(-0.5, 1.0, 100_000)
    assert np.max(_bound(exact, table, rho)) <= 1.0
    assert table.n_nodes < 4000  # a few tens of kB: stays in cache


@given(st.sampled_from(OPTIONS), st.floats(0.55, 1.0))
def test_tabulated_bound_at_arbitrary_points(options, rho):
    exact, table = laws(options)
    assert _bound(exact, table, np.array([rho]))[0] <= 1.0


def test_looser_tolerance_gives_a_smaller_table_within_its_own_bound():
    exact, fine = laws(())
    _, coarse = laws((), 1e-5)
    assert coarse.n_nodes < fine.n_nodes / 2
    rho = np.random.default_rng(3).uniform(0.6, 1.0, 50_000)
    assert np.max(_bound(exact, coarse, rho)) <= 1.0


@pytest.mark.parametrize("options", OPTIONS, ids=IDS)
def test_tabulated_force_is_monotone_and_its_slope_close_to_exact(options):
    exact, table = laws(options)
    rho = np.linspace(1.0, -0.5, 300001)
    force, slope = table.scaled_force(rho)
    assert np.all(np.diff(force) >= 0.0)
    _, exact_slope = exact._scaled(rho)
    assert np.max(np.abs(slope - exact_slope) / (np.abs(exact_slope) + 1.0)) < 1e-4


def _numpy_hermite(table, rho):
    """Independent evaluation of the table layout (documented in _table_kernels)."""
    n_segments, n_cells = int(table[0]), int(table[4])
    rows = table[layout.HEADER + n_cells : layout.HEADER + n_cells + layout.SEGMENT * n_segments].reshape(
        n_segments, 5
    )
    t = np.sqrt(1.0 - rho)
    k = np.clip(np.searchsorted(rows[:, 1], t, side="left"), 0, n_segments - 1)
    start, inverse_step, n, offset = rows[k, 0], rows[k, 2], rows[k, 3], rows[k, 4]
    s = (t - start) * inverse_step
    index = np.clip(np.floor(s), 0, n - 1)
    s -= index
    node = (offset + 2 * index).astype(int)
    v0, m0, v1, m1 = table[node], table[node + 1], table[node + 2], table[node + 3]
    return (
        (2 * s**3 - 3 * s**2 + 1) * v0
        + (s**3 - 2 * s**2 + s) * m0
        + (3 * s**2 - 2 * s**3) * v1
        + (s**3 - s**2) * m1
    )


@pytest.mark.parametrize("options", OPTIONS[:3], ids=IDS[:3])
def test_table_kernel_equals_numpy_twin(options):
    _, table = laws(options)
    rho = np.random.default_rng(11).uniform(table.table[1] + 1e-9, 1.0 - 1e-12, 20_000)
    np.testing.assert_allclose(
        table.scaled_force(rho)[0], _numpy_hermite(table.table, rho), rtol=1e-13, atol=1e-15
    )


def test_tabulated_law_reproduces_the_exact_laws_interface_and_continuation():
    exact, table = laws(())
    wall = np.array([0.95, 0.8, 0.3, -0.2]) * RADIUS
    np.testing.assert_allclose(table.wall_force(wall), exact.wall_force(wall), rtol=1e-8)
    np.testing.assert_allclose(table.force(0.2 * RADIUS), exact.force(0.2 * RADIUS), rtol=1e-8)
    np.testing.assert_array_equal(table.equivalent_radius(wall), exact.equivalent_radius(wall))
    below_floor = np.array([0.2, -1.0])
    np.testing.assert_allclose(table.scaled_force(below_floor)[0], exact._scaled(below_floor)[0], rtol=1e-13)
    assert table.wall_force(1.01 * RADIUS) == 0.0 and table.law_id != exact.law_id


def test_tabulate_rejects_bad_input():
    exact, _ = laws(())
    with pytest.raises(ValueError, match=r"rtol must be in \[1e-12, 0.01\]"):
        tabulate(exact, rtol=0.5)
    with pytest.raises(ValueError, match="law must be a FrenningLaw"):
        tabulate(HertzLaw(E, 0.3, RADIUS))


# -- the tabulated master curve of the per-particle law ------------------------------------------


@functools.lru_cache(maxsize=None)
def particle_laws(options, rtol=1e-8):
    arguments = {"E": E, "nu": 0.3, "yield_stress": 100e6, "radius": RADIUS, "variant": "particle"}
    exact = FrenningLaw(**(arguments | dict(options)))
    return exact, tabulate_master_curve(exact, rtol)


def _master_curve_bound(exact, table, r_bar):
    phi = porosity_of(r_bar)
    reference = master_curves(exact.params, r_bar, phi)[0]
    tabulated = table.master_curve(r_bar)[0]
    return np.abs(tabulated - reference) / (table.rtol * (np.abs(reference) + PHI_FLOOR))


@pytest.mark.parametrize("options", OPTIONS, ids=IDS)
def test_tabulated_master_curve_is_within_its_stated_bound(options):
    exact, table = particle_laws(options)
    switch = exact.params[SWITCH_RADIUS]
    t = np.random.default_rng(17).uniform(0.0, np.sqrt(1.0 - switch), 100_000)
    assert np.max(_master_curve_bound(exact, table, 1.0 - t * t)) <= 1.0
    assert table.n_nodes < 4000 and table.law_id == engine.FRENNING_PARTICLE_TABULATED


@given(st.sampled_from(OPTIONS), st.floats(0.0, 1.0))
def test_tabulated_master_curve_bound_at_arbitrary_points(options, fraction):
    exact, table = particle_laws(options)
    r_bar = exact.params[SWITCH_RADIUS] + fraction * (1.0 - exact.params[SWITCH_RADIUS])
    assert _master_curve_bound(exact, table, np.array([r_bar]))[0] <= 1.0


@pytest.mark.parametrize("options", OPTIONS[:3], ids=IDS[:3])
def test_master_curve_table_kernel_equals_numpy_twin(options):
    _, table = particle_laws(options)
    r_bar = np.random.default_rng(13).uniform(table.table[1] + 1e-9, 1.0 - 1e-12, 20_000)
    np.testing.assert_allclose(table.master_curve(r_bar)[0], _numpy_hermite(table.table, r_bar), rtol=1e-13, atol=1e-15)


@pytest.mark.parametrize("options", OPTIONS, ids=IDS)
def test_tabulated_side_force_is_the_exact_side_within_the_bound(options):
    """Every branch: master curve, its tangent continuation below r_bar_sw, and the bulk branch (exact)."""
    exact, table = particle_laws(options)
    rng = np.random.default_rng(23)
    req = RADIUS * rng.uniform(2 ** (-1 / 3), 1.0, 50_000)
    r = req * rng.uniform(0.6, 1.05, req.size)
    force, dforce_dr, dforce_dreq = table.local_force(r, req)
    reference, dreference_dr, dreference_dreq = exact.local_force(r, req)
    sigma = exact.yield_stress
    assert np.all(np.abs(force - reference) <= table.rtol * (np.abs(reference) + PHI_FLOOR * sigma * req**2))
    np.testing.assert_allclose(dforce_dr, dreference_dr, rtol=1e-4, atol=1e-4 * sigma * RADIUS)
    np.testing.assert_allclose(dforce_dreq, dreference_dreq, rtol=1e-4, atol=1e-4 * sigma * RADIUS)
    bulk = reference > sigma * req**2 * np.maximum(master_curves(exact.params, r / req, porosity_of(r / req))[0], 0) + 1
    np.testing.assert_array_equal(force[bulk], reference[bulk])  # the bulk branch is not tabulated


def test_tabulated_particle_law_keeps_the_exact_update_and_interface():
    exact, table = particle_laws(())
    assert table.uses_equivalent_radius and not table.has_history
    virial = np.linspace(0.0, 2.0, 9) * 4 * np.pi * RADIUS**3 * exact.yield_stress
    np.testing.assert_array_equal(
        table.update_equivalent_radius(virial, RADIUS), exact.update_equivalent_radius(virial, RADIUS)
    )
    wall = np.array([0.95, 0.8, 0.3]) * RADIUS
    np.testing.assert_array_equal(table.wall_force(wall), exact.wall_force(wall))
    assert exact.max_stiffness <= table.max_stiffness <= exact.max_stiffness * (1 + 1e-3)
    tabulated_from_hydrostatic = tabulate_master_curve(FrenningLaw(E, 0.3, 100e6, RADIUS))
    np.testing.assert_array_equal(tabulated_from_hydrostatic.table, table.table)


def test_tabulate_master_curve_rejects_bad_input():
    with pytest.raises(ValueError, match="law must be a FrenningLaw"):
        tabulate_master_curve(HertzLaw(E, 0.3, RADIUS))
    with pytest.raises(ValueError, match=r"rtol must be in \[1e-12, 0.01\]"):
        tabulate_master_curve(particle_laws(())[0], rtol=0.0)
    with pytest.raises(ValueError, match="equivalent_radius must be in"):
        particle_laws(())[1].local_force(0.9 * RADIUS, 0.0)
