"""The material: neo-Hookean closed forms, J2 return map (Simo Box 9.1), volumetric functions."""

import math

import numpy as np
import pytest
import test_fem_reference_twins as twins

from fem_reference import VOLUMETRIC_FUNCTIONS, HexMesh, Material, Solid, volumetric_pressure

SIGMA_Y = 200e6


def deviatoric_norm(tau):
    s = tau - np.trace(tau) / 3.0 * np.eye(3)
    return np.linalg.norm(s)


@pytest.mark.parametrize("volumetric", VOLUMETRIC_FUNCTIONS)
def test_hydrostatic_stress_and_pressure_equal_the_closed_forms(volumetric):
    material = Material(E=10e9, nu=0.3, yield_stress=SIGMA_Y, volumetric=volumetric)
    kappa = material.bulk_modulus
    J = np.array([0.8, 0.9, 0.95, 1.0, 1.05])
    tau, state = material.kirchhoff_stress(J[:, None, None] ** (1 / 3) * np.eye(3))
    closed = {
        "quadratic": kappa * (1 - J),
        "simo_hughes": 0.5 * kappa * (1 / J - J),
        "logarithmic": -kappa * np.log(J) / J,
    }[volumetric]
    assert np.allclose(-tau[:, 0, 0] / J, closed, rtol=1e-12, atol=1e-6)
    assert np.allclose(tau - tau[:, :1, :1] * np.eye(3), 0.0, atol=1e-6)
    assert np.allclose(volumetric_pressure(J, kappa, volumetric), closed, rtol=1e-14)
    assert np.all(state.plastic_strain == 0.0)  # a volume change never yields


def test_hydrostatic_element_face_force_is_cauchy_stress_times_current_area():
    material = Material(E=10e9, nu=0.45, yield_stress=SIGMA_Y)
    side, stretch = 1e-4, 0.93
    solid = Solid(HexMesh(side * 0.5 * (twins.NODES + 1), np.arange(8)[None]), material)
    X = solid.mesh.points
    forces = solid.internal_forces((stretch - 1.0) * X)
    face = X[:, 0] > 0
    cauchy = -material.pressure(stretch**3)
    assert forces[face, 0].sum() == pytest.approx(cauchy * (stretch * side) ** 2, rel=1e-12)


def solve_uniaxial(material, axial, state, lateral=1.0):
    """Lateral stretch with τ22 = τ33 = 0 at axial stretch ``axial`` (1-D Newton); returns τ, state, F."""
    def stress(lam):
        F = np.diag([axial, lam, lam])
        tau, new = material.kirchhoff_stress(F, state)
        return tau, new, F

    for _ in range(50):
        tau, new, F = stress(lateral)
        h = 1e-7 * lateral
        slope = (stress(lateral + h)[0][1, 1] - stress(lateral - h)[0][1, 1]) / (2 * h)
        step = tau[1, 1] / slope
        lateral -= step
        if abs(step) < 1e-15:
            break
    return stress(lateral)


@pytest.mark.parametrize("volumetric", VOLUMETRIC_FUNCTIONS)
def test_uniaxial_elastic_stress_equals_the_neo_hookean_closed_form(volumetric):
    material = Material(E=10e9, nu=0.3, volumetric=volumetric)
    for axial in (0.9, 1.05):
        tau, _, F = solve_uniaxial(material, axial, None)
        J = np.linalg.det(F)
        lateral = F[1, 1]
        assert tau[0, 0] == pytest.approx(material.shear_modulus * J ** (-2 / 3) * (axial**2 - lateral**2), rel=1e-10)
        # and the lateral balance J U'(J) = −μ J^(−2/3)(λ2² − I1/3) with U from the table
        first_invariant = (axial**2 + 2 * lateral**2) / 3
        balance = twins.kirchhoff_pressure(J, material.bulk_modulus, volumetric)
        assert balance == pytest.approx(-material.shear_modulus * J ** (-2 / 3) * (lateral**2 - first_invariant), rel=1e-8)


def test_uniaxial_plastic_compression_flows_at_sigma_y_for_any_step_size():
    """docs/fem.md §6 test 2b: Kirchhoff axial stress = −σy exactly, Cauchy = −σy/J, at any step size;
    ε̄p converges at first order to the plastic log strain (Box 9.1's √(2/3)Δγ stays 2 % off)."""
    material = Material(E=10e9, nu=0.3, yield_stress=SIGMA_Y)
    errors = []
    for steps in (50, 500):
        state, lateral = None, 1.0
        for axial in np.exp(np.linspace(0.0, -0.5, steps + 1)[1:]):
            tau, state, F = solve_uniaxial(material, axial, state, lateral)
            lateral = F[1, 1]
        J = np.linalg.det(F)
        assert tau[0, 0] == pytest.approx(-SIGMA_Y, rel=1e-12)
        assert tau[0, 0] / J == pytest.approx(-SIGMA_Y / J, rel=1e-12)
        assert 0.98 < J < 1.0  # the pressure σy/3 compresses the volume elastically
        # |plastic axial log strain| = |deviatoric total − elastic (½ ln b̄e_11)|
        elastic = 0.5 * np.log(state.elastic_left_cauchy_green(F)[0, 0, 0])
        errors.append(abs(state.plastic_strain[0] / (0.5 + np.log(J) / 3 + elastic) - 1.0))
    assert errors[0] < 1e-2
    assert errors[1] < 1e-3
    assert errors[0] / errors[1] > 8  # first order: ×10 for ten times smaller steps


def shear_path(material, amount, steps):
    """Isochoric simple shear F = 𝟙 + γ e1⊗e2 in ``steps`` equal steps; per-step τ and state."""
    state, records = None, []
    for gamma in np.linspace(0.0, amount, steps + 1)[1:]:
        F = np.eye(3)
        F[0, 1] = gamma
        tau, state = material.kirchhoff_stress(F, state)
        records.append((F, tau, state))
    return records


def test_simple_shear_elastic_equals_closed_form():
    material = Material(E=10e9, nu=0.3, yield_stress=SIGMA_Y)
    mu = material.shear_modulus
    for F, tau, state in shear_path(material, 0.02, 4):
        gamma = F[0, 1]
        assert tau[0, 1] == pytest.approx(mu * gamma, rel=1e-12)
        assert tau[0, 0] - tau[1, 1] == pytest.approx(mu * gamma**2, rel=1e-9)
        assert state.plastic_strain[0] == 0.0


def test_simple_shear_plastic_stays_on_the_yield_surface_with_unit_det_be():
    """docs/fem.md §6 test 2c: plateau σy/√3, |det b̄e − 1| < 1e-12, step-size independent."""
    material = Material(E=10e9, nu=0.3, yield_stress=SIGMA_Y)
    finals = []
    for steps in (50, 500):
        records = shear_path(material, 0.5, steps)
        for F, tau, state in records:
            if state.plastic_strain[0] > 0.0:
                assert math.sqrt(1.5) * deviatoric_norm(tau) == pytest.approx(SIGMA_Y, rel=1e-9)
            be = state.elastic_left_cauchy_green(F)[0]
            assert abs(np.linalg.det(be) - 1.0) < 1e-12
        finals.append(records[-1][1][0, 1])
    assert finals[0] == pytest.approx(SIGMA_Y / math.sqrt(3.0), rel=2e-3)
    assert finals[0] == pytest.approx(finals[1], rel=1e-3)


def test_return_map_matches_box91_twin_on_a_random_path():
    material = Material(E=10e9, nu=0.4, yield_stress=100e6, volumetric="simo_hughes")
    rng = np.random.default_rng(9)
    F, state, twin = np.eye(3), None, twins.virgin_state()
    for _ in range(40):
        F = F @ (np.eye(3) + 0.004 * rng.standard_normal((3, 3)))
        tau, state = material.kirchhoff_stress(F, state)
        expected, twin = twins.box91_step(F, twin, material.shear_modulus, material.bulk_modulus, 100e6, "simo_hughes")
        assert np.abs(tau - expected).max() < 1e-9 * np.abs(expected).max()
    assert state.plastic_strain[0] == pytest.approx(twin[2], rel=1e-9)
    assert state.plastic_strain[0] > 0.0


def test_moduli_and_wave_speeds():
    material = Material(E=10e9, nu=0.3)
    assert material.shear_modulus == pytest.approx(3.846e9, rel=1e-3)
    assert material.bulk_modulus == pytest.approx(8.333e9, rel=1e-3)
    assert material.dilatational_wave_speed == pytest.approx(3669, rel=1e-3)  # docs/fem.md §2 table
    assert material.shear_wave_speed == pytest.approx(1961, rel=1e-3)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(E=-1.0, nu=0.3), "E must be in"),
        (dict(E=1e9, nu=0.5), "nu must be in"),
        (dict(E=1e9, nu=0.3, yield_stress=0.0), "yield_stress must be in"),
        (dict(E=1e9, nu=0.3, volumetric="cubic"), "volumetric must be one of"),
        (dict(E=1e9, nu=0.3, density=math.nan), "density must be a finite"),
    ],
)
def test_bad_material_parameters_are_refused(kwargs, message):
    with pytest.raises(ValueError, match=message):
        Material(**kwargs)


def test_bad_deformation_gradients_are_refused():
    material = Material(E=1e9, nu=0.3)
    with pytest.raises(ValueError, match="det F > 0"):
        material.kirchhoff_stress(np.diag([1.0, 1.0, -1.0]))
    with pytest.raises(ValueError, match="finite"):
        material.kirchhoff_stress(np.full((3, 3), np.nan))
    with pytest.raises(ValueError, match="J must be > 0"):
        volumetric_pressure([0.9, 0.0], 1e9)
