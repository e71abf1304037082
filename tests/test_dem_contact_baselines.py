"""Baseline laws against their textbook limits, and against the note's comparison table (§10)."""

import numpy as np
import pytest

from dem_contact import HertzLaw, StorakersLaw, ThorntonNingLaw, TruncatedGeometryLaw, hydrostatic

E, NU, SIGMA, RADIUS = 10e9, 0.3, 100e6, 0.5e-3
E_STAR = E / (1 - NU**2)


def test_hertz_force_over_overlap_to_three_halves_is_constant():
    law = HertzLaw(E, NU, RADIUS)
    delta = np.geomspace(1e-9, 1e-4, 20)
    pair_constant = 4 / 3 * (E_STAR / 2) * np.sqrt(RADIUS / 2)  # E* = E/(2(1 - nu^2)), R* = R/2
    np.testing.assert_allclose(law.force(delta) / delta**1.5, pair_constant, rtol=1e-14)
    wall = RADIUS - delta
    np.testing.assert_allclose(
        law.wall_force(wall) / (RADIUS - wall) ** 1.5, 4 / 3 * E_STAR * np.sqrt(RADIUS), rtol=1e-14
    )
    np.testing.assert_allclose(law.stiffness(delta), 1.5 * law.force(delta) / delta, rtol=1e-12)


def _thornton_ning():
    return ThorntonNingLaw(E, NU, SIGMA, RADIUS)


def test_thornton_ning_force_and_slope_are_continuous_at_yield():
    law = _thornton_ning()
    yield_overlap = law.yield_overlap(E_STAR, RADIUS)
    assert yield_overlap == pytest.approx((np.pi * 3 * SIGMA / (2 * E_STAR)) ** 2 * RADIUS, rel=1e-15)
    below, above = yield_overlap * (1 - 1e-9), yield_overlap * (1 + 1e-9)
    wall = RADIUS - np.array([below, above])
    force, stiffness = law.wall_force(wall), law.wall_stiffness(wall)
    assert force[0] == pytest.approx(force[1], rel=1e-8)
    assert stiffness[0] == pytest.approx(stiffness[1], rel=1e-8)
    assert stiffness[1] == pytest.approx(np.pi * 3 * SIGMA * RADIUS, rel=1e-12)  # plastic slope pi p_y R*
    hertz = HertzLaw(E, NU, RADIUS)
    assert force[0] == pytest.approx(float(hertz.wall_force(wall[0])), rel=1e-14)


def test_thornton_ning_unloading_follows_the_hertz_curve_of_the_deformed_radius():
    law = _thornton_ning()
    peak_overlap = 20 * law.yield_overlap(E_STAR, RADIUS)
    peak = law.wall_force(RADIUS - peak_overlap)
    yield_force = float(HertzLaw(E, NU, RADIUS).wall_force(RADIUS - law.yield_overlap(E_STAR, RADIUS)))
    radius_p = 4 * E_STAR / (3 * peak) * ((2 * peak + yield_force) / (2 * np.pi * 3 * SIGMA)) ** 1.5
    plastic_overlap = peak_overlap - (3 * peak / (4 * E_STAR * np.sqrt(radius_p))) ** (2 / 3)
    assert 0 < plastic_overlap < peak_overlap
    overlaps = np.linspace(plastic_overlap, peak_overlap, 50)
    unloading = law.wall_force(RADIUS - overlaps, max_overlap=peak_overlap)
    np.testing.assert_allclose(
        unloading,
        4 / 3 * E_STAR * np.sqrt(radius_p) * (overlaps - plastic_overlap) ** 1.5,
        rtol=1e-12,
        atol=1e-12,
    )
    assert unloading[-1] == pytest.approx(peak, rel=1e-12)  # unloading starts at the peak force
    assert (
        unloading[0] == 0.0
        and law.wall_force(RADIUS - 0.5 * plastic_overlap, max_overlap=peak_overlap) == 0.0
    )
    # contact radius continuity: the unloading Hertz radius a^3 = 3 F* R_p / (4 E*) is the plastic one
    assert (3 * peak * radius_p / (4 * E_STAR)) ** (2 / 3) == pytest.approx(
        (2 * peak + yield_force) / (2 * np.pi * 3 * SIGMA), rel=1e-12
    )
    reloading = law.wall_force(RADIUS - 1.1 * peak_overlap, max_overlap=peak_overlap)
    assert reloading == pytest.approx(law.wall_force(RADIUS - 1.1 * peak_overlap), rel=1e-15)


def test_storakers_coefficient_and_truncated_geometry_area():
    storakers = StorakersLaw(SIGMA, RADIUS)
    delta = np.linspace(0, 1e-4, 11)
    np.testing.assert_allclose(
        storakers.wall_force(RADIUS - delta), 26.95 * SIGMA * RADIUS * delta, rtol=5e-4
    )
    np.testing.assert_allclose(storakers.force(delta), 26.95 * SIGMA * RADIUS / 2 * delta, rtol=5e-4)
    truncated = TruncatedGeometryLaw(SIGMA, RADIUS)
    np.testing.assert_allclose(
        truncated.wall_force(RADIUS - delta), 3 * SIGMA * np.pi * (2 * RADIUS * delta - delta**2), rtol=1e-12
    )
    np.testing.assert_allclose(
        truncated.force(delta), 3 * SIGMA * np.pi * (RADIUS * delta - delta**2 / 4), rtol=1e-12
    )
    h = 1e-12
    np.testing.assert_allclose(
        truncated.stiffness(delta[1:]),
        (truncated.force(delta[1:] + h) - truncated.force(delta[1:] - h)) / (2 * h),
        rtol=1e-4,
    )


# docs/model.md §10: F / (sigma_y R^2) at a wall, R = R_p0, TN and Hertz with nu = 0.3, E/sigma_y = 100;
# "Frenning-A" is the rigid volume-conserving Model A (R_eq = R_p0), i.e. alpha A_bar(rho).
COMPARISON = [
    (0.99, 0.191, 0.270, 0.188, 0.089),
    (0.95, 1.001, 1.348, 0.919, 0.466),
    (0.90, 2.193, 2.696, 1.791, 0.937),
    (0.86, 3.455, 3.774, 2.454, 1.314),
    (0.84, 4.334, 4.313, 2.775, 1.502),
    (0.82, 5.732, 4.852, 3.088, 1.691),
]


@pytest.mark.parametrize("row", COMPARISON, ids=[str(r[0]) for r in COMPARISON])
def test_local_laws_match_the_model_note_comparison_table(row):
    rho, frenning_a, storakers, truncated, thornton_ning = row
    wall, scale = rho * RADIUS, SIGMA * RADIUS**2
    assert float(3 * hydrostatic.contact_area(rho)) == pytest.approx(frenning_a, abs=1.5e-3)
    assert float(StorakersLaw(SIGMA, RADIUS).wall_force(wall)) / scale == pytest.approx(storakers, abs=1.5e-3)
    assert float(TruncatedGeometryLaw(SIGMA, RADIUS).wall_force(wall)) / scale == pytest.approx(
        truncated, abs=1.5e-3
    )
    assert float(_thornton_ning().wall_force(wall)) / scale == pytest.approx(thornton_ning, abs=1.5e-3)


@pytest.mark.parametrize(
    "build, message",
    [
        (lambda: HertzLaw(-1.0, NU, RADIUS), "E must be in"),
        (lambda: ThorntonNingLaw(E, 0.7, SIGMA, RADIUS), r"nu must be in \(-1, 0.5\)"),
        (lambda: ThorntonNingLaw(E, NU, SIGMA, RADIUS, alpha=-3.0), "alpha must be in"),
        (lambda: StorakersLaw(SIGMA, RADIUS, c_squared=0.0), "c_squared must be in"),
        (lambda: TruncatedGeometryLaw(0.0, RADIUS), "yield_stress must be in"),
        (lambda: StorakersLaw(SIGMA, float("inf")), "radius must be a finite real number"),
    ],
)
def test_bad_parameters_raise_value_error_naming_them(build, message):
    with pytest.raises(ValueError, match=message):
        build()


def test_negative_overlap_gives_zero_force_and_stiffness():
    for law in (
        HertzLaw(E, NU, RADIUS),
        _thornton_ning(),
        StorakersLaw(SIGMA, RADIUS),
        TruncatedGeometryLaw(SIGMA, RADIUS),
    ):
        assert law.force(-1e-6) == 0.0 and law.stiffness(-1e-6) == 0.0
        assert law.wall_force(1.1 * RADIUS) == 0.0 and law.wall_stiffness(1.1 * RADIUS) == 0.0
        np.testing.assert_array_equal(law.equivalent_radius([0.9 * RADIUS]), [RADIUS])
