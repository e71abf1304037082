"""The engine interface: law ids dispatch to the same numbers as the numpy law objects."""

import numba
import numpy as np
import pytest

from dem_contact import HertzLaw, engine


@numba.njit(cache=True)
def _pair_sweep(law_id, params, table, distances, radius):
    out = np.empty((distances.size, 2))
    for k in range(distances.size):
        force, stiffness, _, _, _ = engine.pair_force(
            law_id, params, table, distances[k], radius, radius, radius, radius, 0.0
        )
        out[k, 0] = force
        out[k, 1] = stiffness
    return out


def test_hertz_kernel_equals_numpy_law_and_closed_form():
    law = HertzLaw(E=10e9, nu=0.3, radius=0.5e-3)
    distances = 2 * law.radius - np.linspace(-1e-5, 2e-5, 31)
    out = _pair_sweep(law.law_id, law.params, law.table, distances, law.radius)
    overlap = 2 * law.radius - distances
    e_star = 10e9 / (2 * (1 - 0.3**2))
    closed = 4 / 3 * e_star * np.sqrt(law.radius / 2) * np.clip(overlap, 0, None) ** 1.5
    np.testing.assert_allclose(out[:, 0], closed, rtol=1e-14, atol=0)
    np.testing.assert_allclose(out[:, 0], law.force(overlap), rtol=1e-14, atol=0)
    np.testing.assert_allclose(out[:, 1], law.stiffness(overlap), rtol=1e-14, atol=0)


def test_hertz_stiffness_is_derivative_of_force():
    law = HertzLaw(E=10e9, nu=0.3, radius=0.5e-3)
    overlap, h = 1e-5, 1e-10
    numeric = (law.force(overlap + h) - law.force(overlap - h)) / (2 * h)
    assert law.stiffness(overlap) == pytest.approx(numeric, rel=1e-7)


def test_radical_plane_gives_equal_contact_radius_from_both_sides():
    d, ri, rj = 1.4, 1.0, 0.6
    r_i = engine.radical_plane_distance(d, ri, rj)
    r_j = engine.radical_plane_distance(d, rj, ri)
    assert r_i + r_j == pytest.approx(d, rel=1e-15)
    assert ri**2 - r_i**2 == pytest.approx(rj**2 - r_j**2, rel=1e-13)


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
