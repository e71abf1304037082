"""Volumetric energies (dem_contact.bulk): pressure = -dU/dJ, explicit roots, kernel twins."""

import numba
import numpy as np
import pytest

from dem_contact import _bulk_kernels as kernels
from dem_contact import bulk

KAPPA = 8.333e9
J = np.linspace(0.55, 1.3, 151)


@numba.njit(cache=True)
def _kernel_sweep(volumetric, kappa, J):
    out = np.empty((J.size, 4))
    for k in range(J.size):
        out[k, 0] = kernels.cauchy_pressure(volumetric, kappa, J[k])
        out[k, 1] = kernels.cauchy_pressure_slope(volumetric, kappa, J[k])
        out[k, 2] = kernels.kirchhoff_pressure(volumetric, kappa, J[k])
        out[k, 3] = kernels.kirchhoff_pressure_slope(volumetric, kappa, J[k])
    return out


@pytest.mark.parametrize("name", bulk.VOLUMETRIC_FUNCTIONS)
def test_pressure_is_minus_energy_derivative_and_slopes_are_derivatives(name):
    h = 1e-6
    energy = lambda x: bulk.volumetric_energy(x, KAPPA, name)  # noqa: E731
    pressure = bulk.cauchy_pressure(J, KAPPA, name)
    np.testing.assert_allclose(
        pressure, -(energy(J + h) - energy(J - h)) / (2 * h), rtol=1e-6, atol=1e-6 * KAPPA
    )
    numeric = (bulk.cauchy_pressure(J + h, KAPPA, name) - bulk.cauchy_pressure(J - h, KAPPA, name)) / (2 * h)
    np.testing.assert_allclose(bulk.cauchy_pressure_slope(J, KAPPA, name), numeric, rtol=1e-7)
    assert bulk.volumetric_energy(1.0, KAPPA, name) == 0.0
    assert bulk.cauchy_pressure(1.0, KAPPA, name) == 0.0
    assert bulk.cauchy_pressure_slope(1.0, KAPPA, name) == pytest.approx(-KAPPA)  # small-strain kappa


@pytest.mark.parametrize("name", bulk.VOLUMETRIC_FUNCTIONS)
def test_numba_kernels_equal_numpy_twins(name):
    out = _kernel_sweep(bulk.volumetric_id(name), KAPPA, J)
    np.testing.assert_allclose(out[:, 0], bulk.cauchy_pressure(J, KAPPA, name), rtol=1e-14, atol=1e-6)
    np.testing.assert_allclose(out[:, 1], bulk.cauchy_pressure_slope(J, KAPPA, name), rtol=1e-14)
    np.testing.assert_allclose(out[:, 2], bulk.kirchhoff_pressure(J, KAPPA, name), rtol=1e-14, atol=1e-6)
    h = 1e-6
    numeric = (bulk.kirchhoff_pressure(J + h, KAPPA, name) - bulk.kirchhoff_pressure(J - h, KAPPA, name)) / (
        2 * h
    )
    np.testing.assert_allclose(out[:, 3], numeric, rtol=1e-6, atol=1e-6 * KAPPA)


def test_values_quoted_in_the_model_note():
    """docs/model.md §7.3: at J = 0.95 the three pressures are 0.0500, 0.0540 and 0.0513 kappa."""
    values = [bulk.cauchy_pressure(0.95, 1.0, name) for name in ("quadratic", "logarithmic", "simo_hughes")]
    np.testing.assert_allclose(values, [0.0500, 0.0540, 0.0513], atol=5e-5)
    assert bulk.bulk_modulus(10e9, 0.3) == pytest.approx(8.333e9, rel=1e-4)
    assert bulk.bulk_modulus(10e9, 0.49) == pytest.approx(166.7e9, rel=1e-3)


@pytest.mark.parametrize("name", bulk.VOLUMETRIC_FUNCTIONS)
def test_explicit_roots_invert_the_kirchhoff_and_cauchy_pressures(name):
    J_physical = np.linspace(0.55, 1.2, 66)
    tau = bulk.kirchhoff_pressure(J_physical, KAPPA, name)
    np.testing.assert_allclose(bulk.volume_ratio_from_kirchhoff(tau, KAPPA, name), J_physical, rtol=1e-12)
    pressure = bulk.cauchy_pressure(J_physical, KAPPA, name)
    np.testing.assert_allclose(bulk.volume_ratio_from_pressure(pressure, KAPPA, name), J_physical, rtol=1e-12)


def test_quadratic_kirchhoff_root_is_model_note_m36():
    s = np.linspace(0.0, 0.2, 11) * KAPPA
    m36 = 0.5 * (1 + np.sqrt(1 - 4 * s / KAPPA))
    np.testing.assert_allclose(bulk.volume_ratio_from_kirchhoff(s, KAPPA), m36, rtol=1e-15)


def test_bad_input_names_the_parameter_and_its_range():
    with pytest.raises(ValueError, match="volumetric must be one of"):
        bulk.cauchy_pressure(0.9, KAPPA, "neo_hooke")
    with pytest.raises(ValueError, match=r"J must be in \(0, inf\)"):
        bulk.cauchy_pressure(0.0, KAPPA)
    with pytest.raises(ValueError, match="bulk_modulus must be in"):
        bulk.cauchy_pressure(0.9, -1.0)
    with pytest.raises(ValueError, match="kirchhoff must be in"):
        bulk.volume_ratio_from_kirchhoff(0.3 * KAPPA, KAPPA)
    with pytest.raises(ValueError, match=r"nu must be in \(-1, 0.5\)"):
        bulk.bulk_modulus(1e9, 0.5)
    with pytest.raises(ValueError, match="J must contain only finite"):
        bulk.kirchhoff_pressure(np.inf, KAPPA)
