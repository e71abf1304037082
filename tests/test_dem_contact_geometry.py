"""Hydrostatic cell geometry and master curve (docs/model.md §3-§6) against closed forms.

The numba kernels are checked against the numpy closed forms of :mod:`dem_contact.hydrostatic`,
which use the trigonometric root (M-8) where the kernels take a Halley step on (M-7).
"""

import decimal
import math

import numba
import numpy as np
import pytest
from scipy.integrate import quad

from dem_contact import FrenningLaw, hydrostatic
from dem_contact import _frenning_kernels as kernels
from dem_contact._frenning_layout import ALPHA, BETA, PRESSURE_MODEL
from dem_contact import _geometry_kernels as geometry
from dem_contact._geometry_kernels import stage_one_area

R1 = hydrostatic.R_BAR_IMPINGEMENT
RD = hydrostatic.R_BAR_FULL_DENSITY
C = hydrostatic.CORNER_COEFFICIENT


def test_constants_have_their_closed_form_values():
    assert R1 == pytest.approx(0.815605, abs=5e-7)
    assert R1 == pytest.approx((7.5 - 4 * math.sqrt(2)) ** (-1 / 3), rel=1e-15)
    assert C == pytest.approx(0.0349311, abs=5e-8)
    assert RD == pytest.approx((math.pi / 6) ** (1 / 3), rel=1e-15)
    assert hydrostatic.truncated_radius(1.0) == pytest.approx(1.0, abs=1e-15)
    assert hydrostatic.truncated_radius(R1) == pytest.approx(math.sqrt(2) * R1, rel=1e-13)
    assert hydrostatic.FREE_SURFACE_COEFFICIENT == pytest.approx(0.381139, abs=5e-7)


def test_corner_coefficient_is_the_volume_of_the_unit_cube_outside_the_corner_ball():
    """c = volume of [0,1]^3 outside the ball of radius sqrt(2) at a vertex (M-12), by quadrature."""

    def column(x, y):
        return 1.0 - math.sqrt(max(2.0 - x * x - y * y, 0.0)) if x * x + y * y > 1.0 else 0.0

    inner = lambda x: quad(lambda y: max(column(x, y), 0.0), math.sqrt(max(1 - x * x, 0)), 1.0, epsabs=1e-13)[
        0
    ]  # noqa: E731
    assert quad(inner, 0.0, 1.0, epsabs=1e-13)[0] == pytest.approx(C, abs=1e-10)


def test_truncated_radius_solves_the_cubic_on_stage_one():
    r = np.linspace(R1, 1.0, 2001)
    big = hydrostatic.truncated_radius(r)
    residual = big**3 - 9 * r / 4 * big**2 + 3 * r**3 / 4 + 0.5
    assert np.max(np.abs(residual)) <= 1e-12
    assert np.all(np.diff(big) < 0)  # the radius grows as the walls close in


def _fifty_digit_excess(strain):
    """Independent reference: Newton's method on (M-7) in y = R_bar - 1 with 50 decimal digits."""
    with decimal.localcontext() as context:
        context.prec = 50
        e = decimal.Decimal(strain)
        b2, b1, b0 = decimal.Decimal("0.75") + 9 * e / 4, 9 * e / 2 - decimal.Decimal("1.5"), e * e * (9 - 3 * e) / 4
        y = 3 * e * e / 2
        for _ in range(100):
            step = (((y + b2) * y + b1) * y + b0) / ((3 * y + 2 * b2) * y + b1)
            y -= step
            if abs(step) <= decimal.Decimal("1e-45") * y:
                break
        return y


def _fifty_digit_area(strain):
    """A_bar and dA_bar/dr_bar of stage 1 from the 50-digit y: (M-10) and the slope of (M-7)."""
    with decimal.localcontext() as context:
        context.prec = 50
        e, y = decimal.Decimal(strain), _fifty_digit_excess(strain)
        pi = decimal.Decimal("3.14159265358979323846264338327950288419716939937511")
        big, r_bar = 1 + y, 1 - e
        chord = (y + e) * (2 + y - e)
        radius_slope = decimal.Decimal("0.75") * chord / (big * (big - decimal.Decimal("1.5") * r_bar))
        return pi * chord, 2 * pi * (big * radius_slope - r_bar)


@numba.njit(cache=True)
def _stage_one_areas(strain):
    out = np.empty((strain.size, 2))
    for k in range(strain.size):
        out[k, 0], out[k, 1] = stage_one_area(strain[k])
    return out


def test_stage_one_area_kernel_is_exact_to_round_off():
    """The piecewise polynomials in w = sqrt(e_f - e) leave only round-off (a few ulp) in A_bar and
    dA_bar/dr_bar, down to tiny strains (relative precision kept) and up to impingement (next to
    the fold, where the slope grows like 1/w), including every interval edge."""
    edges = geometry._FOLD_STRAIN - (geometry._W_IMPINGEMENT + np.arange(17) / geometry._INVERSE_WIDTH) ** 2
    strain = np.concatenate([
        np.geomspace(1e-14, 1e-2, 25), np.linspace(0.0, 1.0, 301)[1:] * (1.0 - R1), np.clip(edges[1:-1], 0, None),
    ])
    out = _stage_one_areas(strain)
    for column in (0, 1):
        reference = [_fifty_digit_area(e)[column] for e in strain]
        error = [abs(float((decimal.Decimal(v) - ref) / ref)) for v, ref in zip(out[:, column], reference)]
        assert max(error) <= 8 * np.finfo(float).eps, (column, max(error))
    assert _stage_one_areas(np.zeros(1))[0, 0] == 0.0


def test_volume_of_the_truncated_sphere_is_the_particle_volume():
    """(S-6): sphere minus six caps equals 4 pi/3 in scaled units, on stage 1."""
    r = np.linspace(R1, 1.0, 101)
    big = hydrostatic.truncated_radius(r)
    volume = 4 * np.pi * big**3 / 3 - 6 * np.pi / 3 * (2 * big**3 - 3 * big**2 * r + r**3)
    np.testing.assert_allclose(volume, 4 * np.pi / 3, rtol=1e-13)


def test_stage_two_volume_and_full_density():
    """(M-13): 8 r^3 - 8 c (r - s)^3 = 4 pi / 3, s = r at full density (M-15)."""
    r = np.linspace(RD, R1, 101)
    s = hydrostatic.corner_half_segment(r)
    np.testing.assert_allclose(8 * r**3 - 8 * C * (r - s) ** 3, 4 * np.pi / 3, rtol=1e-13)
    assert hydrostatic.corner_half_segment(RD) == pytest.approx(RD, rel=1e-12)
    assert hydrostatic.corner_half_segment(R1) == pytest.approx(0.0, abs=1e-14)


def test_density_area_and_free_surface_are_continuous_at_impingement():
    assert hydrostatic.relative_density(R1) == pytest.approx(1 - C, rel=1e-14)
    assert hydrostatic.relative_density(RD) == pytest.approx(1.0, rel=1e-14)
    below, above = np.nextafter(R1, 0.0), np.nextafter(R1, 1.0)
    assert hydrostatic.contact_area(below) == pytest.approx(np.pi * R1**2, rel=1e-12)
    assert hydrostatic.contact_area(above) == pytest.approx(np.pi * R1**2, rel=1e-12)
    assert hydrostatic.free_surface_fraction(below) == pytest.approx(
        hydrostatic.free_surface_fraction(above), rel=1e-12
    )
    assert hydrostatic.free_surface_fraction(R1) == pytest.approx(0.13924, abs=5e-6)
    assert hydrostatic.contact_area(RD) == pytest.approx(4 * RD**2, rel=1e-12)


def test_small_strain_area_is_two_pi_strain():
    """(M-11): A_bar ~ 2 pi (1 - r_bar) and R_bar - 1 ~ 3/2 (1 - r_bar)^2."""
    strain = 1e-4
    assert hydrostatic.contact_area(1 - strain) / (2 * np.pi * strain) == pytest.approx(1.0, abs=2 * strain)
    assert (hydrostatic.truncated_radius(1 - strain) - 1) / (1.5 * strain**2) == pytest.approx(1.0, abs=1e-2)


# docs/model.md §6.3: r_bar, R_bar (stage 1) or s_bar (stage 2), A_bar, D, psi, F_bar/sigma_y for
# Model A and A+G, p/sigma_y (A+G), P/sigma_y. Each entry is compared within one unit of its last
# printed digit; three entries of the note are one unit off (see test below).
MASTER_TABLE = [
    (0.99, 1.00015, 0.0635, 0.5396, 0.970, 0.1905, 0.1905, 3.000, 0.090),
    (0.95, 1.00435, 0.3337, 0.6107, 0.841, 1.0011, 1.0011, 3.000, 0.454),
    (0.90, 1.02114, 0.7311, 0.7182, 0.658, 2.1934, 2.1934, 3.000, 0.943),
    (0.86, 1.05176, 1.1517, 0.8232, 0.477, 3.4552, 3.4552, 3.000, 1.419),
    (0.84, 1.07956, 1.4447, 0.8834, 0.361, 4.3340, 4.3340, 3.000, 1.738),
    (0.82, 1.13161, 1.9106, 0.9496, 0.196, 5.7316, 5.7316, 3.000, 2.244),
    (0.812, 0.1158, 2.2213, 0.9780, 0.100, 6.6638, 6.7092, 3.020, 2.601),
    (0.810, 0.2022, 2.3073, 0.9852, 0.075, 6.9219, 7.3764, 3.197, 2.853),
    (0.808, 0.3259, 2.4119, 0.9926, 0.047, 7.2357, 8.5365, 3.539, 3.293),
    (0.8065, 0.5023, 2.5224, 0.9981, 0.018, 7.5671, 10.893, 4.318, 4.194),
    (0.8061, 0.6264, 2.5715, 0.9996, 0.006, 7.7144, 13.614, 5.294, 5.240),
]


def _last_digit(value):
    text = repr(value)
    return 10.0 ** -(len(text.split(".")[1]) if "." in text else 0)


@pytest.mark.parametrize("row", MASTER_TABLE, ids=[str(row[0]) for row in MASTER_TABLE])
def test_master_curve_matches_model_note_table(row):
    r, shape, area, density, psi, force_a, force_ag, pressure_ag, mean_pressure = row
    ours_shape = hydrostatic.truncated_radius(r) if r > R1 else hydrostatic.corner_half_segment(r)
    ours_ag = hydrostatic.scaled_force(r)
    ours = [
        ours_shape,
        hydrostatic.contact_area(r),
        hydrostatic.relative_density(r),
        hydrostatic.free_surface_fraction(r),
        hydrostatic.scaled_force(r, hardening=False),
        ours_ag,
        ours_ag / hydrostatic.contact_area(r),
        1.5 / np.pi * r * ours_ag,
    ]
    for theirs, mine in zip(row[1:], ours):
        assert abs(mine - theirs) <= 1.01 * _last_digit(theirs), (r, theirs, mine)


def test_the_three_last_digit_differences_with_the_note_are_rounding_of_the_note():
    """The note prints A(0.82) = 1.9106, s(0.808) = 0.3259 and P(r_1) = 2.442; the exact values
    round to 1.9105, 0.3258, 2.441 (same r_bar, same closed forms, residuals checked above)."""
    assert round(float(hydrostatic.contact_area(0.82)), 4) == 1.9105
    assert round(float(hydrostatic.corner_half_segment(0.808)), 4) == 0.3258
    p_impingement = 1.5 / np.pi * R1 * hydrostatic.scaled_force(R1)
    assert round(float(p_impingement), 3) == 2.441


def test_hardening_branch_takes_over_where_the_note_says():
    """With alpha = 3, beta = 1 the G-branch takes over below r_bar = 0.81231 (D = 0.9769)."""
    r = np.linspace(0.8110, 0.8140, 30001)
    model_a = hydrostatic.scaled_force(r, hardening=False)
    onset = r[np.argmax(hydrostatic.scaled_force(r) <= model_a)]
    assert onset == pytest.approx(0.81231, abs=1e-5)
    assert hydrostatic.relative_density(onset) == pytest.approx(0.9769, abs=1e-4)


def test_hardening_offset_is_zero_for_the_defaults_and_keeps_the_force_continuous_otherwise():
    assert hydrostatic.hardening_offset() == 0.0
    assert hydrostatic.hardening_offset(alpha=2.8, beta=1.0) > 0.0
    for alpha in (2.0, 2.847, 3.0):
        below, above = np.nextafter(R1, 0.0), np.nextafter(R1, 1.0)
        assert hydrostatic.scaled_force(below, alpha=alpha) == pytest.approx(
            hydrostatic.scaled_force(above, alpha=alpha), rel=1e-11
        )


def _kernel_master_curve(r_bar, **options):
    law = FrenningLaw(10e9, 0.3, 100e6, 0.5e-3, **({"pressure": "hardness"} | options))
    phi = 1.0 - np.pi / (6.0 * r_bar**3)
    return law, kernels.master_curves(law.params, r_bar, phi)


@pytest.mark.parametrize(
    "options",
    [{}, {"hardening": False}, {"pressure": "cavity"}, {"alpha": 2.2, "beta": 1.5}, {"pressure": "state"},
     {"pressure": "state", "onset_density": 0.8, "beta": 1.5}],
    ids=["A+G", "A", "cavity", "offset", "state", "state-onset"],
)
def test_numba_master_curve_equals_numpy_twin(options):
    r_bar = np.concatenate([np.linspace(0.8061, 0.9999, 3001), [R1 - 1e-9, R1 + 1e-9]])
    law, (force, slope) = _kernel_master_curve(r_bar, **options)
    twin = hydrostatic.scaled_force(r_bar, **law.pressure_options)
    np.testing.assert_allclose(force, twin, rtol=2e-12, atol=1e-14)  # (M-8) is exact only absolutely
    h = 1e-7
    curve = lambda r: hydrostatic.scaled_force(r, **law.pressure_options)  # noqa: E731
    forward, backward = (curve(r_bar + h) - twin) / h, (twin - curve(r_bar - h)) / h
    smooth = np.abs(forward - backward) <= 1e-3 * np.abs(forward)  # away from kinks
    assert smooth.mean() > 0.99
    np.testing.assert_allclose(slope[smooth], 0.5 * (forward + backward)[smooth], rtol=2e-5, atol=1e-6)


def test_numba_contact_area_keeps_relative_precision_at_tiny_strain():
    """The kernel's strain form of (M-7) resolves A_bar ~ 2 pi e where 1 - r_bar loses digits."""
    law = FrenningLaw(10e9, 0.3, 100e6, 0.5e-3, hardening=False, alpha=1.0, pressure="hardness")
    assert law.params[ALPHA] == 1.0 and law.params[BETA] == 0.0 and law.params[PRESSURE_MODEL] == 0
    r_bar = 1.0 - np.array([1e-12, 1e-9, 1e-6])
    strain = 1.0 - r_bar  # exact: the strain the kernel sees
    area, _ = kernels.master_curves(law.params, r_bar, np.full(3, 0.4764))
    # A = pi (y + e)(2 + y - e) with y = 3e^2/2 + ..., i.e. 2 pi e (1 + e + O(e^2))
    np.testing.assert_allclose(area, 2 * np.pi * strain * (1 + strain), rtol=1e-11)


def test_geometry_rejects_states_beyond_full_density_and_non_finite_input():
    with pytest.raises(ValueError, match="r_bar must be in"):
        hydrostatic.contact_area(0.80)
    with pytest.raises(ValueError, match="r_bar must be in"):
        hydrostatic.truncated_radius(0.81)
    with pytest.raises(ValueError, match="r_bar must contain only finite"):
        hydrostatic.relative_density(np.nan)
    with pytest.raises(ValueError, match="alpha must be in"):
        hydrostatic.scaled_force(0.9, alpha=0.0)
    with pytest.raises(ValueError, match="pressure must be one of"):
        hydrostatic.contact_pressure(0.9, pressure="vickers")
    with pytest.raises(ValueError, match="modulus_ratio"):
        hydrostatic.contact_pressure(0.9, pressure="cavity")
    assert hydrostatic.scaled_force(RD) == np.inf
    assert hydrostatic.contact_area(1.2) == 0.0
