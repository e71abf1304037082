"""FrenningLaw: the self-consistent hydrostatic solution (M-31/M-33) against independent numbers.

The independent twin is a scipy ``brentq`` solve of (M-31) on the numpy closed forms of
:mod:`dem_contact.hydrostatic` and :mod:`dem_contact.bulk`, in r_bar itself (the kernel solves by
safeguarded Newton in ln(1 - D)). Reference values are the note's §8.2 tables.
"""

import functools

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.optimize import brentq

from dem_contact import FrenningLaw, bulk, hydrostatic
from dem_contact.frenning import calibrated_parameters

E, RADIUS = 10e9, 0.5e-3
CASES = [(nu, sigma) for nu in (0.3, 0.4, 0.45, 0.49) for sigma in (100e6, 200e6)]
RD = hydrostatic.R_BAR_FULL_DENSITY


@functools.lru_cache(maxsize=None)
def law(nu=0.3, sigma=100e6, **options):
    """Model A+G of the paper unless ``pressure`` says otherwise (the default law is tested below)."""
    return FrenningLaw(E, nu, sigma, RADIUS, **({"pressure": "hardness"} | options))


def options_law(options):
    options = dict(options)
    return law(options.pop("nu", 0.3), options.pop("sigma", 100e6), **options)


# docs/model.md §8.2: wall force per face [N], Model A+G (alpha = 3, beta = 1)
RHO = [0.95, 0.90, 0.85, 0.82, 0.81, 0.805, 0.80, 0.795, 0.79, 0.78, 0.77]
FORCE_TABLE = {
    (0.30, 100e6): [24.05, 52.25, 90.06, 126.5, 146.8, 159.5, 184.6, 232.2, 306.5, 475.0, 632.9],
    (0.30, 200e6): [46.27, 99.78, 169.0, 229.9, 258.5, 276.2, 297.9, 319.4, 362.0, 485.3, 634.1],
    (0.40, 100e6): [24.53, 53.51, 93.16, 134.0, 159.1, 185.2, 259.5, 425.7, 607.1, 949.8, 1266],
    (0.40, 200e6): [48.09, 104.5, 180.1, 253.1, 293.7, 319.0, 369.2, 464.3, 612.9, 949.9, 1266],
    (0.45, 100e6): [24.78, 54.17, 94.80, 138.3, 166.1, 217.8, 472.9, 850.5, 1214, 1900, 2531],
    (0.45, 200e6): [49.06, 107.0, 186.3, 267.9, 318.1, 370.5, 519.0, 851.3, 1214, 1900, 2531],
    (0.49, 100e6): [24.98, 54.70, 96.17, 142.2, 179.8, 408.3, 2363, 4253, 6071, 9498, 12657],
    (0.49, 200e6): [49.85, 109.1, 191.7, 282.4, 351.5, 561.3, 2363, 4253, 6071, 9498, 12657],
}


@pytest.mark.parametrize("case", CASES, ids=[f"nu{nu}-{s / 1e6:.0f}MPa" for nu, s in CASES])
def test_wall_force_matches_the_model_note_table(case):
    """Agreement to 4 significant digits (largest deviation 4e-4 relative, at (0.4, 100 MPa), 0.82)."""
    ours = law(*case).wall_force(np.array(RHO) * RADIUS)
    np.testing.assert_allclose(ours, FORCE_TABLE[case], rtol=5e-4)


def test_model_a_and_equivalent_radii_quoted_in_the_note():
    assert law(hardening=False).wall_force(0.80 * RADIUS) == pytest.approx(173.1, abs=0.05)
    np.testing.assert_allclose(
        law(0.3, 200e6).equivalent_radius(np.array([0.95, 0.80]) * RADIUS) / RADIUS,
        [0.9966, 0.9803],
        atol=5e-5,
    )
    np.testing.assert_allclose(
        law(0.49, 200e6).equivalent_radius(np.array([0.95, 0.80]) * RADIUS) / RADIUS,
        [0.9998, 0.9926],
        atol=5e-5,
    )


@pytest.mark.parametrize("case", CASES, ids=[f"nu{nu}-{s / 1e6:.0f}MPa" for nu, s in CASES])
def test_solution_satisfies_s5_to_1e10(case):
    """(S-5): R_eq = R_p0 (1 - 3 r_bar F_bar / (2 pi kappa))^(1/3), rho = 0.99 ... 0.77."""
    the_law = law(*case)
    wall = np.linspace(0.99, 0.77, 221) * RADIUS
    req = the_law.equivalent_radius(wall)
    r_bar, f_bar = wall / req, the_law.wall_force(wall) / req**2
    s5 = RADIUS * np.cbrt(1 - 3 * r_bar * f_bar / (2 * np.pi * the_law.bulk_modulus))
    assert np.max(np.abs(req - s5) / RADIUS) <= 1e-10


def test_pairs_with_equal_bulk_to_yield_ratio_collapse():
    """§8.2: F / (sigma_y R^2) depends on kappa / sigma_y only: F(0.4, 200) = 2 F(0.3, 100)."""
    wall = np.linspace(0.99, 0.60, 391) * RADIUS
    np.testing.assert_allclose(
        law(0.4, 200e6).wall_force(wall), 2 * law(0.3, 100e6).wall_force(wall), rtol=1e-12
    )
    np.testing.assert_allclose(
        law(0.45, 200e6).wall_force(wall), 2 * law(0.4, 100e6).wall_force(wall), rtol=1e-12
    )


def _twin_solution(the_law, rho):
    """(M-31) with brentq in r_bar on the numpy closed forms; fully dense per (M-33) at r_bar_sw."""
    kappa = the_law.bulk_modulus / the_law.yield_stress
    f = lambda r: hydrostatic.scaled_force(r, **the_law.pressure_options)  # noqa: E731
    h = lambda r: bulk.cauchy_pressure((rho / r) ** 3, kappa, the_law.volumetric) - 1.5 / np.pi * r * f(r)  # noqa: E731
    r_switch = RD / np.cbrt(1 - the_law.full_density_porosity)
    low = max(rho, r_switch)
    if h(low) >= 0:
        pressure = bulk.cauchy_pressure((rho / r_switch) ** 3, kappa, the_law.volumetric)
        return (rho / r_switch) ** 2 * 2 * np.pi * pressure / (3 * r_switch)
    r = brentq(h, low, 1.0, xtol=1e-15, rtol=1e-15)
    return (rho / r) ** 2 * f(r)


@pytest.mark.parametrize(
    "options",
    [
        (),
        (("hardening", False),),
        (("volumetric", "simo_hughes"),),
        (("volumetric", "logarithmic"),),
        (("pressure", "cavity"),),
        (("nu", 0.49),),
        (("alpha", 2.4), ("beta", 0.5)),
        (("pressure", "state"),),
        (("pressure", "state"), ("nu", 0.49), ("sigma", 200e6)),
        (("pressure", "state"), ("onset_density", 0.8), ("exponent", 1.1)),
        (("alpha", 2.4), ("onset_density", 0.7)),
    ],
    ids=["A+G", "A", "simo_hughes", "logarithmic", "cavity", "nu0.49", "offset", "state", "state-stiff",
         "state-onset", "A+G-onset"],
)
def test_numba_solution_equals_independent_brentq_twin(options):
    the_law = options_law(options)
    rho = np.concatenate([np.linspace(0.999, 0.70, 120), [0.8156, 0.8076, 0.806]])
    ours = the_law.hydrostatic_state(rho).scaled_force
    twin = np.array([_twin_solution(the_law, r) for r in rho])
    np.testing.assert_allclose(ours, twin, rtol=1e-9)


def test_small_strain_limit():
    """F -> 2 pi alpha sigma_y R delta / (1 + alpha sigma_y / kappa) as the wall overlap delta -> 0
    (A_bar ~ 2 pi (1 - r_bar), P ~ 3 alpha sigma_y (1 - r_bar), and R_eq takes its share)."""
    the_law = law(0.3, 200e6)
    delta = 1e-7 * RADIUS
    limit = 2 * np.pi * 3.0 * 200e6 * RADIUS * delta / (1 + 3.0 * 200e6 / the_law.bulk_modulus)
    assert the_law.wall_force(RADIUS - delta) == pytest.approx(limit, rel=1e-5)
    assert the_law.wall_stiffness(RADIUS - delta) == pytest.approx(limit / delta, rel=1e-5)


WALL_OPTIONS = st.sampled_from(
    [
        (),
        (("hardening", False),),
        (("volumetric", "logarithmic"),),
        (("pressure", "cavity"),),
        (("nu", 0.49),),
        (("volumetric", "simo_hughes"), ("nu", 0.45)),
        (("alpha", 2.0), ("beta", 1.5)),
        (("pressure", "state"),),
        (("pressure", "state"), ("nu", 0.49), ("sigma", 200e6)),
    ]
)


@given(WALL_OPTIONS, st.floats(-2.0, 1.2), st.floats(0.0, 1.0))
def test_wall_force_is_finite_non_negative_and_monotone_for_any_overlap(options, rho, fraction):
    the_law = options_law(options)
    closer = rho - fraction * (rho + 2.0)  # in [-2, rho]
    forces = the_law.wall_force(np.array([closer, rho]) * RADIUS)
    assert np.all(np.isfinite(forces)) and np.all(forces >= 0.0)
    assert forces[0] >= forces[1] * (1 - 1e-12) - 1e-12
    assert np.all(np.isfinite(the_law.wall_stiffness(np.array([closer, rho]) * RADIUS)))


@pytest.mark.parametrize(
    "options",
    [(), (("hardening", False),), (("pressure", "cavity"),), (("nu", 0.49),), (("pressure", "state"),),
     (("pressure", "state"), ("nu", 0.49), ("sigma", 200e6))],
    ids=["A+G", "A", "cavity", "nu0.49", "state", "state-stiff"],
)
def test_force_is_continuous_and_monotone_on_a_dense_grid_through_every_branch(options):
    the_law = options_law(options)
    rho = np.linspace(1.0, -0.5, 600001)
    force = the_law.hydrostatic_state(rho).scaled_force
    steps = np.diff(force)
    assert np.all(steps >= -1e-13)
    assert np.max(steps) < 0.02 * np.max(
        force
    )  # no jump: the largest step is one grid step of the steepest branch
    switch = the_law.full_density_distance / RADIUS
    gap = 1e-12 * switch
    near = the_law.hydrostatic_state(switch + np.array([-gap, gap])).scaled_force
    largest_slope = the_law.max_stiffness / (the_law.yield_stress * RADIUS)
    assert 0.0 <= near[0] - near[1] <= 2.0 * gap * largest_slope + 1e-12 * near[0]


def test_stiffness_is_the_derivative_of_the_force_and_bounded_by_max_stiffness():
    for the_law in (law(), law(hardening=False), law(0.49, 200e6), law(volumetric="logarithmic"),
                    law(pressure="state"), law(0.49, 200e6, pressure="state")):
        wall = np.linspace(0.999, 0.3, 2000) * RADIUS
        h = 1e-9 * RADIUS
        numeric = (the_law.wall_force(wall - h) - the_law.wall_force(wall + h)) / (2 * h)
        stiffness = the_law.wall_stiffness(wall)
        smooth = np.abs(numeric - stiffness) <= 1e-4 * np.abs(stiffness) + 1e-3 * the_law.max_stiffness
        assert smooth.mean() > 0.99  # all but the few points within h of a kink
        dense = np.linspace(1.0, -1.0, 400001) * RADIUS
        assert np.max(the_law.wall_stiffness(dense)) <= the_law.max_stiffness * (1 + 1e-9)
        assert np.max(the_law.stiffness(2 * (RADIUS - dense))) <= the_law.max_stiffness


def test_pair_force_is_the_wall_force_at_the_half_overlap():
    the_law = law()
    overlap = np.linspace(0.0, 0.5, 51) * RADIUS
    np.testing.assert_allclose(the_law.force(overlap), the_law.wall_force(RADIUS - overlap / 2), rtol=1e-13)
    np.testing.assert_allclose(
        the_law.stiffness(overlap), 0.5 * the_law.wall_stiffness(RADIUS - overlap / 2), rtol=1e-13
    )
    assert the_law.force(-1e-6) == 0.0 and the_law.wall_force(2 * RADIUS) == 0.0


def test_full_density_switch_is_where_the_note_puts_the_steep_rise():
    """§8.2: the wall position at which D reaches 0.999 (the switch at 1 - D = 1e-6 comes just after)."""
    reached = {(0.3, 100e6): 0.7911, (0.3, 200e6): 0.7754, (0.49, 100e6): 0.8055, (0.49, 200e6): 0.8048}
    target = (np.pi / (6 * 0.999)) ** (1 / 3)
    for case, rho_note in reached.items():
        the_law = law(*case)
        rho = brentq(
            lambda x: the_law.hydrostatic_state(x).r_bar - target,
            0.78 if case[1] < 2e8 or case[0] > 0.4 else 0.76,
            0.83,
        )
        assert rho == pytest.approx(rho_note, abs=1.5e-4)
        assert the_law.full_density_distance / RADIUS < rho


def test_bulk_branch_is_the_fully_dense_cube_under_the_volumetric_pressure():
    """(M-33): F = 4 r^2 kappa (1 - 8 r^3 / V_p0), within the switch's documented 4 r^2 kappa epsilon."""
    for the_law in (law(0.49, 200e6), law(0.3, 200e6), law(0.49, 200e6, full_density_porosity=1e-3)):
        wall = the_law.full_density_distance * np.array([0.999, 0.95, 0.90])
        kappa, epsilon = the_law.bulk_modulus, the_law.full_density_porosity
        m33 = 4 * wall**2 * kappa * (1 - 8 * wall**3 / (4 * np.pi * RADIUS**3 / 3))
        assert np.all(np.abs(the_law.wall_force(wall) - m33) <= 4 * wall**2 * kappa * epsilon)


def test_per_particle_side_at_the_hydrostatic_equivalent_radius_is_the_hydrostatic_force():
    for the_law in (
        law(variant="particle"),
        law(0.49, 200e6, variant="particle"),
        law(pressure="cavity", variant="particle"),
        law(pressure="state", variant="particle"),
    ):
        wall = np.linspace(0.999, 0.65, 300) * RADIUS  # above the volume floor, where R_eq is clamped
        force, dforce_dr, dforce_dreq = the_law.local_force(wall, the_law.equivalent_radius(wall))
        np.testing.assert_allclose(force, the_law.wall_force(wall), rtol=1e-9)


def test_per_particle_side_derivatives_are_finite_differences():
    the_law = law(variant="particle")
    r = np.linspace(0.999, 0.82, 200) * RADIUS
    req = 0.985 * RADIUS
    force, dforce_dr, dforce_dreq = the_law.local_force(r, req)
    h = 1e-10 * RADIUS
    np.testing.assert_allclose(
        dforce_dr,
        (the_law.local_force(r + h, req)[0] - the_law.local_force(r - h, req)[0]) / (2 * h),
        rtol=1e-5,
    )
    np.testing.assert_allclose(
        dforce_dreq,
        (the_law.local_force(r, req + h)[0] - the_law.local_force(r, req - h)[0]) / (2 * h),
        rtol=1e-5,
    )


@given(
    st.floats(-0.5, 1.1),
    st.floats(0.0, 1.0),
    st.floats(0.80, 1.0),
    st.sampled_from([(), (("nu", 0.49),), (("hardening", False),), (("pressure", "state"),)]),
)
def test_per_particle_side_force_is_monotone_in_the_plane_distance(rho, fraction, req_ratio, options):
    the_law = options_law(options + (("variant", "particle"),))
    closer = rho - fraction * (rho + 0.5)
    force = the_law.local_force(np.array([closer, rho]) * RADIUS, req_ratio * RADIUS)[0]
    assert np.all(np.isfinite(force)) and force[0] >= force[1] * (1 - 1e-12) - 1e-12


def test_max_stiffness_of_the_particle_variant_is_set_by_the_switch_porosity():
    """At fixed R_eq the hardening branch's stiffness grows like 1/(1 - D); the switch caps it."""
    stiff = law(variant="particle").max_stiffness
    soft = law(variant="particle", full_density_porosity=1e-3).max_stiffness
    assert stiff / soft == pytest.approx(1e3, rel=0.05)
    assert law().max_stiffness < stiff


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"E": 0.0}, "E must be in"),
        ({"nu": 0.5}, r"nu must be in \(-1, 0.5\)"),
        ({"nu": -1.0}, r"nu must be in \(-1, 0.5\)"),
        ({"yield_stress": -1.0}, "yield_stress must be in"),
        ({"radius": 0.0}, "radius must be in"),
        ({"alpha": 0.0, "pressure": "hardness"}, "alpha must be in"),
        ({"alpha": 3.0}, "alpha applies to pressure='hardness' or 'cavity'"),
        ({"hardness": 3.0, "pressure": "cavity"}, "hardness apply to pressure='state' only"),
        ({"hardness": 0.0}, "hardness must be in"),
        ({"softening": -1.0}, "softening must be in"),
        ({"exponent": float("inf")}, "exponent must be a finite real number"),
        ({"onset_density": 0.5}, r"onset_density must be in \[0.523599, 1\)"),
        ({"onset_density": 1.0, "pressure": "hardness"}, r"onset_density must be in \[0.523599, 1\)"),
        ({"beta": -0.1}, r"beta must be in \[0, inf\)"),
        ({"E": float("nan")}, "E must be a finite real number"),
        ({"hardening": "yes"}, "hardening must be True or False"),
        ({"volumetric": "neo_hooke"}, "volumetric must be one of"),
        ({"pressure": "vickers"}, "pressure must be one of"),
        ({"variant": "local"}, "variant must be one of"),
        ({"full_density_porosity": 0.0}, r"full_density_porosity must be in \(0, 0.01\]"),
        ({"yield_stress": 3e9}, "yield_stress must be small against the bulk modulus"),
    ],
)
def test_bad_parameters_raise_value_error_naming_them(kwargs, message):
    arguments = {"E": E, "nu": 0.3, "yield_stress": 100e6, "radius": RADIUS} | kwargs
    with pytest.raises(ValueError, match=message):
        FrenningLaw(**arguments)


def test_bad_arrays_raise_value_error_naming_them():
    with pytest.raises(ValueError, match="wall_distance must contain only finite"):
        law().wall_force(np.array([1e-4, np.nan]))
    with pytest.raises(ValueError, match="overlap must contain only finite"):
        law().force(np.inf)
    with pytest.raises(ValueError, match="equivalent_radius must be in"):
        law().local_force(1e-4, 0.0)
    with pytest.raises(AttributeError):
        law().alpha = 2.0


def test_default_law_is_the_shipped_state_pressure_calibration():
    """FrenningLaw(E, nu, sigma_y, R) is pressure='state' with the parameters of the defaults file."""
    default = FrenningLaw(E, 0.3, 100e6, RADIUS)
    shipped = calibrated_parameters()
    explicit = FrenningLaw(E, 0.3, 100e6, RADIUS, pressure="state", **shipped)
    assert default.pressure == "state" and default.alpha is None
    assert {name: getattr(default, name) for name in shipped} == shipped
    np.testing.assert_array_equal(default.params, explicit.params)
    assert set(shipped) == {"hardness", "softening", "exponent", "beta", "onset_density"}
    assert all(np.isfinite(value) and value > 0 for value in shipped.values())


def test_state_pressure_is_the_lesser_of_cavity_and_softened_hardness():
    """(P-1): p = min(p_c(x), p_s(a_bar)) on the pressure branch, from the closed forms."""
    the_law = law(pressure="state", beta=0.0)
    r_bar = np.linspace(0.807, 0.9999, 500)
    area = hydrostatic.contact_area(r_bar)
    a_bar = np.sqrt(area / np.pi)
    x = the_law.params[6] * a_bar
    cavity = np.maximum((2 / 3) * (1 + np.log(x / 3)), np.minimum(4 * x / (3 * np.pi), 1.1))
    softened = the_law.hardness * (1 - np.exp(-the_law.softening * a_bar ** -the_law.exponent))
    np.testing.assert_allclose(hydrostatic.scaled_force(r_bar, **the_law.pressure_options),
                               np.minimum(cavity, softened) * area, rtol=1e-13)
    assert np.any(cavity < softened) and np.any(softened < cavity)  # both arguments of the min occur


def test_onset_density_starts_the_confinement_branch_at_zero():
    """With D_0 the branch beta (8/3) r_bar^2 ln[(1 - D_0)/(1 - D)] is 0 at D = D_0 and the force continuous."""
    the_law = law(pressure="state", onset_density=0.9, beta=2.0)
    r_bar = np.cbrt(np.pi / (6 * np.array([0.9 - 1e-9, 0.9 + 1e-9])))
    below, above = hydrostatic.scaled_force(r_bar, **the_law.pressure_options)
    assert above == pytest.approx(below, rel=1e-6)
    dense = np.cbrt(np.pi / (6 * 0.999))
    expected = 2.0 * (8 / 3) * dense**2 * np.log(0.1 / 0.001)
    assert hydrostatic.scaled_force(dense, **the_law.pressure_options) == pytest.approx(expected, rel=1e-12)
