"""Per-particle R_eq update (engine.equivalent_radius_update): (M-36), safeguards, and the 2-cycle.

A simple-cubic cell is one particle between six walls at distance r; a DEM engine would sum the
virial S = 6 F r and S' = 6 (dF/dR_eq) r over them and update R_eq once per step.
"""

import numpy as np
import pytest

from dem_contact import FrenningLaw, equivalent_radius_from_virial, simple_cubic_updates

E, RADIUS = 10e9, 0.5e-3


def _particle_law(nu=0.3, sigma=200e6, **options):
    """The paper's Model A+G unless ``pressure`` says otherwise (the note's numbers are for it)."""
    return FrenningLaw(E, nu, sigma, RADIUS, variant="particle", **({"pressure": "hardness"} | options))


@pytest.mark.parametrize("volumetric", ["quadratic", "simo_hughes", "logarithmic"])
def test_update_without_slope_is_the_explicit_force_control_root(volumetric):
    """S' = 0: the update is the explicit root of J p(J) = S / (4 pi R^3); (M-36) for quadratic."""
    law = _particle_law(volumetric=volumetric)
    virial = np.linspace(0.0, 0.2, 41) * law.bulk_modulus * 4 * np.pi * RADIUS**3
    explicit = equivalent_radius_from_virial(virial, RADIUS, law.bulk_modulus, volumetric)
    np.testing.assert_allclose(law.update_equivalent_radius(virial, RADIUS), explicit, rtol=1e-14)
    if volumetric == "quadratic":
        m36 = np.cbrt(RADIUS**3 / 2 * (1 + np.sqrt(1 - virial / (np.pi * law.bulk_modulus * RADIUS**3))))
        np.testing.assert_allclose(explicit, m36, rtol=1e-15)


def test_update_is_clamped_to_the_physical_range():
    law = _particle_law()
    huge = law.bulk_modulus * 4 * np.pi * RADIUS**3
    assert law.update_equivalent_radius(huge, RADIUS) == pytest.approx(RADIUS * 0.5 ** (1 / 3), rel=1e-15)
    assert law.update_equivalent_radius(-1.0, RADIUS) == RADIUS
    assert law.update_equivalent_radius(0.0, 0.9 * RADIUS) == RADIUS
    assert law.update_equivalent_radius(1.0, RADIUS, dvirial_dreq=-5.0) == law.update_equivalent_radius(
        1.0, RADIUS
    )  # S' >= 0


def test_fixed_point_iteration_cycles_near_full_density_but_the_linearised_update_converges():
    """docs/model.md §7.1: nu = 0.3, sigma_y = 200 MPa, rho = 0.79; the bracketed root is r_bar = 0.809493."""
    law = _particle_law()
    wall = np.full(80, 0.79 * RADIUS)
    cycle = simple_cubic_updates(law, wall, RADIUS, False)
    newton = simple_cubic_updates(law, wall, RADIUS, True)
    r_bar_cycle, r_bar_newton = wall[-4:] / cycle[-4:], wall[-4:] / newton[-4:]
    assert abs(r_bar_cycle[-1] - r_bar_cycle[-2]) > 0.05  # a 2-cycle ...
    assert r_bar_cycle[-1] == pytest.approx(r_bar_cycle[-3], abs=1e-9)  # ... of period 2
    np.testing.assert_allclose(r_bar_newton, 0.809493, atol=5e-7)
    exact = law.equivalent_radius(0.79 * RADIUS)
    assert newton[-1] == pytest.approx(exact, rel=1e-14)


@pytest.mark.parametrize("pressure", ["hardness", "state"])
@pytest.mark.parametrize("case", [(0.3, 200e6), (0.3, 100e6), (0.49, 200e6), (0.45, 100e6)])
def test_linearised_update_tracks_a_gradual_compression_where_fixed_point_iteration_fails(case, pressure):
    """Compress the cell from rho = 1 to 0.77 in 2300 steps, one update per step."""
    law = _particle_law(*case, pressure=pressure)
    wall = np.linspace(1.0, 0.77, 2301)[1:] * RADIUS
    exact = law.equivalent_radius(wall)
    fixed_point = simple_cubic_updates(law, wall, RADIUS, False)
    linearised = simple_cubic_updates(law, wall, RADIUS, True)
    assert np.max(np.abs(fixed_point - exact)) / RADIUS > 0.05
    assert np.max(np.abs(linearised - exact)) / RADIUS < 5e-4


@pytest.mark.parametrize("rho", [0.78, 0.75, 0.70])
def test_update_reaches_the_fully_dense_radius_from_a_cold_start(rho):
    """Past the switch the side force is the bulk branch of r alone: R_eq -> r / r_bar_sw (M-33)."""
    law = _particle_law(0.49)
    out = simple_cubic_updates(law, np.full(6, rho * RADIUS), 0.999 * RADIUS, True)
    r_switch = law.params[9]
    assert out[-1] == pytest.approx(rho * RADIUS / r_switch, rel=1e-14)
    assert np.all(np.diff(out) <= 0.0)  # from one side, no overshoot


def test_laws_without_equivalent_radius_keep_the_radius():
    law = FrenningLaw(E, 0.3, 200e6, RADIUS)
    assert not law.uses_equivalent_radius
    out = simple_cubic_updates(law, np.full(3, 0.9 * RADIUS), RADIUS, True)
    np.testing.assert_array_equal(out, RADIUS)


def test_explicit_root_rejects_a_virial_no_particle_can_carry():
    kappa = 8.33e9
    with pytest.raises(ValueError, match="kirchhoff must be in"):
        equivalent_radius_from_virial(0.3 * kappa * 4 * np.pi * RADIUS**3, RADIUS, kappa)
    with pytest.raises(ValueError, match="radius must be in"):
        equivalent_radius_from_virial(1.0, -RADIUS, kappa)
