"""Tabulated fast path of the hydrostatic Frenning law: one table per material, any particle size.

:func:`tabulate` samples the exact scaled force Phi(rho) = F / (sigma_y R_p0^2) and its slope and
stores a piecewise cubic Hermite interpolant in t = sqrt(1 - rho) (layout in ``_table_kernels``).

Error bound. Phi is smooth between its kinks (contact onset, the cavity-model transitions,
impingement, the onset of geometrical hardening, the bulk switch, the volume floor), and every kink
is a segment end. On an interval of width h the cubic Hermite error is
h^4 Phi''''(xi) s^2 (1 - s)^2 / 24 (s in [0, 1]), largest at the midpoint. Each segment's uniform
grid is refined (doubling) until the error at the midpoint and quarter points of every interval is
below a quarter of the bound, and until every interval passes the Fritsch-Carlson monotonicity test
(m0^2 + m1^2 <= 9 Delta^2), so the tabulated force is monotone in overlap.

Stated bound, for every overlap:

    |F_tab - F| <= rtol (|F| + PHI_FLOOR sigma_y R_p0^2),    PHI_FLOOR = 1e-3,

i.e. relative to the force, except at the contact onset (wall overlap below about 5e-5 R_p0 for
alpha = 3), where it is absolute. (There the exact solution is itself accurate only in absolute
terms, ~1e-16 sigma_y R_p0^2.) Below the volume floor both are the same linear continuation.
``tests/test_dem_contact_tabulated.py`` checks the bound at random points.
"""

import numpy as np
from scipy.optimize import brentq

from densecontact import checks

from . import _frenning_kernels as kernels
from . import _frenning_layout as layout
from . import _table_kernels, bulk, engine, hydrostatic
from ._arrays import finite as _finite
from ._geometry_kernels import CORNER_COEFFICIENT, R_BAR_FULL_DENSITY, R_BAR_IMPINGEMENT, porosity
from ._master_curve_kernels import FIRST_YIELD_PRESSURE
from .frenning import FrenningLaw
from .laws import ScaledForceLaw

_MAX_INTERVALS = 128
_N_CELLS = 512
PHI_FLOOR = 1e-3


class TabulatedLaw(ScaledForceLaw):
    """A :class:`FrenningLaw` (hydrostatic variant) evaluated from its table; build with :func:`tabulate`.

    Attributes
    ----------
    source : FrenningLaw
        The exact law.
    rtol : float
        Stated error bound of the force: |F_tab - F| <= rtol (|F| + PHI_FLOOR sigma_y R_p0^2).
    n_nodes : int
        Number of table nodes.
    """

    law_id = engine.FRENNING_TABULATED

    def __init__(self, source, table, rtol):
        self.source = source
        self.radius, self.yield_stress = source.radius, source.yield_stress
        self.rtol = rtol
        self.max_stiffness = source.max_stiffness
        super().__init__(source.params, table)
        n_cells, n_segments = int(table[4]), int(table[0])
        self.n_nodes = (
            table.size - _table_kernels.HEADER - n_cells - _table_kernels.SEGMENT * n_segments
        ) // 2

    def _scaled(self, rho):
        rho = np.asarray(rho, dtype=np.float64)
        scaled, slope = _table_kernels.tabulated_scaled_forces(self.table, np.ascontiguousarray(rho.ravel()))
        return scaled.reshape(rho.shape), slope.reshape(rho.shape)

    def scaled_force(self, rho):
        """Phi(rho) and dPhi/drho from the table (arrays shaped like ``rho``)."""
        return self._scaled(_finite("rho", rho))

    def equivalent_radius(self, wall_distance):
        """R_eq [m] of the exact law (the table holds forces only)."""
        return self.source.equivalent_radius(wall_distance)


def tabulate(law, rtol=1e-8):
    """Tabulate a :class:`FrenningLaw` as a :class:`TabulatedLaw` within the bound of the module docstring.

    Parameters
    ----------
    law : FrenningLaw
        The exact law (either variant; the table holds its hydrostatic solution).
    rtol : float
        Relative error bound of the force, in [1e-12, 1e-2]; the table grows like rtol^(-1/4).
        The default 1e-8 gives a few thousand nodes (a few tens of kB).
    """
    if not isinstance(law, FrenningLaw):
        raise ValueError(f"law must be a FrenningLaw, got {type(law).__name__}")
    rtol = checks.in_range("rtol", rtol, 1e-12, 1e-2, low_open=False, high_open=False)
    p = law.params
    ends = _segment_ends(law)
    segments = [piece for a, b in zip(ends[:-1], ends[1:]) for piece in _segments(p, a, b, rtol)]
    starts = np.array([segment[0] for segment in segments])
    t_floor = ends[-1]
    cells = np.searchsorted(starts, np.arange(_N_CELLS) * (t_floor / _N_CELLS), side="right") - 1
    header = [
        len(segments),
        p[layout.FLOOR_DISTANCE],
        p[layout.FLOOR_FORCE],
        p[layout.FLOOR_SLOPE],
        _N_CELLS,
        _N_CELLS / t_floor,
        p[layout.YIELD_STRESS],
    ]
    offset = _table_kernels.HEADER + _N_CELLS + _table_kernels.SEGMENT * len(segments)
    rows, nodes = [], []
    for a, b, values, slopes in segments:
        n = values.size - 1
        rows.append([a, b, n / (b - a), n, offset])
        nodes.append(np.column_stack([values, slopes * (b - a) / n]).ravel())
        offset += 2 * values.size
    table = np.concatenate([np.array(header, dtype=np.float64), cells, np.ravel(rows), *nodes])
    return TabulatedLaw(law, table, rtol)


def _segment_ends(law):
    """Kinks of Phi in t = sqrt(1 - rho), ascending from the contact onset to the volume floor."""
    p = law.params
    kinks = [R_BAR_IMPINGEMENT] + _hardening_onsets(law) + _cavity_transitions(law)
    rho = [_hydrostatic_distance(law, r) for r in kinks if p[layout.SWITCH_RADIUS] < r < 1.0]
    rho = np.array([1.0, *rho, p[layout.SWITCH_DISTANCE], p[layout.FLOOR_DISTANCE]])
    t = np.unique(np.sqrt(1.0 - np.clip(rho, None, 1.0)))
    return t[np.concatenate([[True], np.diff(t) > 1e-9])]


def _hydrostatic_distance(law, r_bar):
    """rho at which the hydrostatic solution has r / R_eq = r_bar: rho = r_bar J^(1/3), p(J) = P(r_bar)."""
    phi = porosity(r_bar)
    force = kernels.master_curves(law.params, np.array([r_bar]), np.array([phi]))[0][0]
    pressure = 1.5 / np.pi * r_bar * force
    return r_bar * np.cbrt(
        bulk.volume_ratio_from_pressure(pressure, law.params[layout.BULK_RATIO], law.volumetric)
    )


def _pressure_branch_excess(law, r_bar):
    """(pressure branch - hardening branch) of the master curve after impingement (numpy twins)."""
    p = law.params
    modulus_ratio = p[layout.MODULUS_RATIO] if p[layout.PRESSURE_MODEL] == layout.CAVITY else None
    pressure = hydrostatic.contact_pressure(r_bar, p[layout.ALPHA], law.pressure, modulus_ratio)
    hardening = hydrostatic._hardening_branch(r_bar, p[layout.BETA]) - p[layout.HARDENING_OFFSET]
    return pressure * hydrostatic.contact_area(r_bar) - hardening


def _hardening_onsets(law):
    """r_bar where the master curve switches between its pressure and hardening branches (M-29)."""
    p = law.params
    if p[layout.BETA] == 0.0:
        return []
    phi = np.exp(np.linspace(np.log(law.full_density_porosity), np.log(CORNER_COEFFICIENT), 4001))
    r_bar = R_BAR_FULL_DENSITY / np.cbrt(1.0 - phi)
    excess = _pressure_branch_excess(law, r_bar)
    changes = np.nonzero(np.sign(excess[:-1]) != np.sign(excess[1:]))[0]
    return [
        brentq(lambda r: _pressure_branch_excess(law, r), r_bar[k], r_bar[k + 1], xtol=1e-15) for k in changes
    ]


def _cavity_transitions(law):
    """r_bar at which the cavity-model pressure changes branch (x = E*/sigma_y sqrt(A/pi))."""
    p = law.params
    if p[layout.PRESSURE_MODEL] != layout.CAVITY:
        return []
    alpha = p[layout.ALPHA]
    numbers = [
        3.0 * np.pi * min(alpha, FIRST_YIELD_PRESSURE) / 4.0,
        3.0 * np.exp(1.5 * FIRST_YIELD_PRESSURE - 1.0),
    ]
    numbers.append(3.0 * np.exp(1.5 * alpha - 1.0))
    low, r_bars = p[layout.SWITCH_RADIUS], []
    for x in numbers:
        area = np.pi * (x / p[layout.MODULUS_RATIO]) ** 2

        def excess(r, area=area):
            return hydrostatic.contact_area(r) - area

        if excess(low) > 0.0 > excess(1.0 - 1e-15):
            r_bars.append(brentq(excess, low, 1.0 - 1e-15, xtol=1e-15))
    return r_bars


def _exact(params, t):
    _, scaled, slope = kernels.hydrostatic_states(params, np.ascontiguousarray(1.0 - t * t))
    return scaled, -2.0 * t * slope  # Phi and dPhi/dt


def _segments(params, a, b, rtol):
    """Uniform grids (t_start, t_end, Phi, dPhi/dt) covering [a, b] in t, split in halves where needed.

    A piece whose uniform grid needs more than _MAX_INTERVALS intervals is halved, so the grid is
    graded towards the places where Phi varies fast (impingement, full density).
    """
    n = 8
    while n <= _MAX_INTERVALS:
        t = np.linspace(a, b, n + 1)
        values, slopes = _exact(params, t)
        inward = 1e-7 * (b - a) / n
        slopes[[0, -1]] = _exact(params, np.array([a + inward, b - inward]))[1]
        if _accurate(params, t, values, slopes, rtol) and _monotone(values, slopes * (b - a) / n):
            return [(a, b, values, slopes)]
        n *= 2
    if b - a < 1e-9:
        raise ValueError(f"rtol={rtol:g} cannot be met near t = {a:g} (rho = {1 - a * a:g})")
    middle = 0.5 * (a + b)
    return _segments(params, a, middle, rtol) + _segments(params, middle, b, rtol)


def _accurate(params, t, values, slopes, rtol):
    h = t[1] - t[0]
    for s in (0.25, 0.5, 0.75):
        exact = _exact(params, t[:-1] + s * h)[0]
        h00, h10, h01, h11 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s, 3 * s**2 - 2 * s**3, s**3 - s**2
        interpolated = h00 * values[:-1] + h10 * h * slopes[:-1] + h01 * values[1:] + h11 * h * slopes[1:]
        if np.any(np.abs(interpolated - exact) > 0.25 * rtol * (np.abs(exact) + PHI_FLOOR)):
            return False
    return True


def _monotone(values, scaled_slopes):
    """Fritsch-Carlson: increasing data, non-negative slopes, m0^2 + m1^2 <= 9 Delta^2 per interval."""
    delta = np.diff(values)
    m0, m1 = scaled_slopes[:-1], scaled_slopes[1:]
    return bool(
        np.all(delta > 0.0) and np.all(scaled_slopes >= 0.0) and np.all(m0**2 + m1**2 <= 9.0 * delta**2)
    )
