"""Tabulated fast paths of the Frenning law: one table per material, any particle size.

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

Per-particle variant. :func:`tabulate_master_curve` tables, with the same layout and error
control, the rigid-plastic master curve f(r_bar) = F_bar / sigma_y on [r_bar_sw, 1] in
t = sqrt(1 - r_bar), which is all that the per-particle law (``variant="particle"``) evaluates per
contact side besides the closed-form bulk branch. Its stated bound, for every r_bar,

    |f_tab - f| <= rtol (|f| + PHI_FLOOR),

carries over to the side force F = max(sigma_y R_eq^2 f(r / R_eq), bulk) (max is 1-Lipschitz, the
bulk branch is exact): |F_tab - F| <= rtol (|F| + PHI_FLOOR sigma_y R_eq^2), and to the pair
force, the mean of the two sides. Below r_bar_sw both continue f by the same tangent.
"""

import numpy as np
from scipy.optimize import brentq

from densecontact import checks

from . import _frenning_kernels as kernels
from . import _frenning_layout as layout
from . import _table_kernels, bulk, engine, hydrostatic
from ._arrays import finite as _finite
from ._arrays import side_arguments
from ._geometry_kernels import R_BAR_FULL_DENSITY, R_BAR_IMPINGEMENT, porosity
from .laws import ContactLaw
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
    floor = (p[layout.FLOOR_DISTANCE], p[layout.FLOOR_FORCE], p[layout.FLOOR_SLOPE])
    return TabulatedLaw(law, _table(lambda t: _exact(p, t), ends, floor, p, rtol), rtol)


def _table(exact, ends, floor, params, rtol):
    """The table of ``_table_kernels`` for the function ``exact(t) -> (value, d value / dt)``.

    ``ends`` are the kinks in t (ascending; the last is the floor), ``floor`` the triple
    (rho_floor, value, d value / d rho) of the linear continuation.
    """
    segments = [piece for a, b in zip(ends[:-1], ends[1:]) for piece in _segments(exact, a, b, rtol)]
    starts = np.array([segment[0] for segment in segments])
    t_floor = ends[-1]
    cells = np.searchsorted(starts, np.arange(_N_CELLS) * (t_floor / _N_CELLS), side="right") - 1
    header = [len(segments), *floor, _N_CELLS, _N_CELLS / t_floor, params[layout.YIELD_STRESS]]
    offset = _table_kernels.HEADER + _N_CELLS + _table_kernels.SEGMENT * len(segments)
    rows, nodes = [], []
    for a, b, values, slopes in segments:
        n = values.size - 1
        rows.append([a, b, n / (b - a), n, offset])
        nodes.append(np.column_stack([values, slopes * (b - a) / n]).ravel())
        offset += 2 * values.size
    return np.concatenate([np.array(header, dtype=np.float64), cells, np.ravel(rows), *nodes])


def _segment_ends(law):
    """Kinks of Phi in t = sqrt(1 - rho), ascending from the contact onset to the volume floor."""
    p = law.params
    rho = [_hydrostatic_distance(law, r) for r in _master_curve_kinks(law)]
    return _ends_in_t([1.0, *rho, p[layout.SWITCH_DISTANCE], p[layout.FLOOR_DISTANCE]])


def _master_curve_kinks(law):
    """r_bar of the master curve's kinks strictly between the bulk switch and the contact onset."""
    kinks = [R_BAR_IMPINGEMENT] + _hardening_onsets(law) + _cavity_transitions(law)
    return [r for r in kinks if law.params[layout.SWITCH_RADIUS] < r < 1.0]


def _ends_in_t(rho):
    t = np.unique(np.sqrt(1.0 - np.clip(np.array(rho), None, 1.0)))
    return t[np.concatenate([[True], np.diff(t) > 1e-9])]


def _hydrostatic_distance(law, r_bar):
    """rho at which the hydrostatic solution has r / R_eq = r_bar: rho = r_bar J^(1/3), p(J) = P(r_bar)."""
    phi = porosity(r_bar)
    force = kernels.master_curves(law.params, np.array([r_bar]), np.array([phi]))[0][0]
    pressure = 1.5 / np.pi * r_bar * force
    return r_bar * np.cbrt(
        bulk.volume_ratio_from_pressure(pressure, law.params[layout.BULK_RATIO], law.volumetric)
    )


def _pressure_options(law):
    """The keywords of :func:`dem_contact.hydrostatic.contact_pressure` for ``law``."""
    options = law.pressure_options
    return {name: options[name] for name in ("alpha", "pressure", "modulus_ratio")} | (
        {name: options[name] for name in ("hardness", "softening", "exponent")} if law.pressure == "state" else {})


def _pressure_branch_excess(law, r_bar):
    """(pressure branch - confinement branch) of the master curve (numpy twins)."""
    p = law.params
    pressure = hydrostatic.contact_pressure(r_bar, **_pressure_options(law))
    hardening = hydrostatic._hardening_branch(r_bar, p[layout.BETA], law.onset_density) - p[layout.HARDENING_OFFSET]
    return pressure * hydrostatic.contact_area(r_bar) - hardening


def _sign_changes(function, r_bar):
    """Roots of ``function`` between the sign changes on the ascending-in-phi grid ``r_bar``."""
    values = function(r_bar)
    changes = np.nonzero(np.sign(values[:-1]) != np.sign(values[1:]))[0]
    return [brentq(function, r_bar[k], r_bar[k + 1], xtol=1e-15) for k in changes]


def _hardening_onsets(law):
    """r_bar where the master curve switches between its pressure and confinement branches (M-29, P-1)."""
    p = law.params
    if p[layout.BETA] == 0.0:
        return []
    top = min(p[layout.ONSET_POROSITY], (1.0 - 1e-9) * (1.0 - np.pi / 6.0))
    phi = np.exp(np.linspace(np.log(law.full_density_porosity), np.log(top), 4001))
    return _sign_changes(lambda r: _pressure_branch_excess(law, r), R_BAR_FULL_DENSITY / np.cbrt(1.0 - phi))


def _cavity_transitions(law):
    """r_bar at which the cavity-model pressure changes branch (x = E*/sigma_y sqrt(A/pi)), and for
    the state model where it meets the softened hardness (P-1)."""
    p = law.params
    if p[layout.PRESSURE_MODEL] == layout.CONSTANT:
        return []
    numbers = [3.0 * np.pi * FIRST_YIELD_PRESSURE / 4.0, 3.0 * np.exp(1.5 * FIRST_YIELD_PRESSURE - 1.0)]
    if p[layout.PRESSURE_MODEL] == layout.CAVITY:
        alpha = p[layout.ALPHA]
        numbers = [3.0 * np.pi * min(alpha, FIRST_YIELD_PRESSURE) / 4.0, numbers[1], 3.0 * np.exp(1.5 * alpha - 1.0)]
    low, r_bars = p[layout.SWITCH_RADIUS], []
    for x in numbers:
        area = np.pi * (x / p[layout.MODULUS_RATIO]) ** 2

        def excess(r, area=area):
            return hydrostatic.contact_area(r) - area

        if excess(low) > 0.0 > excess(1.0 - 1e-15):
            r_bars.append(brentq(excess, low, 1.0 - 1e-15, xtol=1e-15))
    if p[layout.PRESSURE_MODEL] == layout.STATE:
        r_bars += _sign_changes(lambda r: _local_pressure_excess(law, r), np.linspace(low, 1.0 - 1e-12, 4001))
    return r_bars


def _local_pressure_excess(law, r_bar):
    """p_c(x) - p_s(a_bar) of the state model (the two arguments of its min, P-1)."""
    root = np.sqrt(hydrostatic.contact_area(r_bar) / np.pi)
    local = hydrostatic._uncapped_cavity_pressure(law.params[layout.MODULUS_RATIO] * root)
    return local - hydrostatic.softened_hardness(root, law.hardness, law.softening, law.exponent)


def _exact(params, t):
    _, scaled, slope = kernels.hydrostatic_states(params, np.ascontiguousarray(1.0 - t * t))
    return scaled, -2.0 * t * slope  # Phi and dPhi/dt


def _master_curve_exact(params, t):
    """f and df/dt at r_bar = 1 - t^2; both vanish at the contact onset (r_bar = 1 in floating point)."""
    r_bar = np.minimum(1.0 - t * t, 1.0)
    touching = r_bar < 1.0
    force, slope = np.zeros(t.size), np.zeros(t.size)
    inside = np.ascontiguousarray(r_bar[touching])
    force[touching], slope[touching] = kernels.master_curves(params, inside, porosity_of(inside))
    return force, -2.0 * t * slope


def porosity_of(r_bar):
    """phi = 1 - pi/(6 r_bar^3) in the factored form of the kernel ``porosity`` (numpy)."""
    rd = R_BAR_FULL_DENSITY
    return (r_bar - rd) * (r_bar * r_bar + r_bar * rd + rd * rd) / (r_bar * r_bar * r_bar)


def _segments(exact, a, b, rtol):
    """Uniform grids (t_start, t_end, Phi, dPhi/dt) covering [a, b] in t, split in halves where needed.

    A piece whose uniform grid needs more than _MAX_INTERVALS intervals is halved, so the grid is
    graded towards the places where Phi varies fast (impingement, full density).
    """
    n = 8
    while n <= _MAX_INTERVALS:
        t = np.linspace(a, b, n + 1)
        values, slopes = exact(t)
        inward = 1e-7 * (b - a) / n
        slopes[[0, -1]] = exact(np.array([a + inward, b - inward]))[1]
        if _accurate(exact, t, values, slopes, rtol) and _monotone(values, slopes * (b - a) / n):
            return [(a, b, values, slopes)]
        n *= 2
    if b - a < 1e-9:
        raise ValueError(f"rtol={rtol:g} cannot be met near t = {a:g} (rho = {1 - a * a:g})")
    middle = 0.5 * (a + b)
    return _segments(exact, a, middle, rtol) + _segments(exact, middle, b, rtol)


def _accurate(exact_function, t, values, slopes, rtol):
    h = t[1] - t[0]
    for s in (0.25, 0.5, 0.75):
        exact = exact_function(t[:-1] + s * h)[0]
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


class TabulatedParticleLaw(ContactLaw):
    """The per-particle Frenning law with its master curve from a table; build with :func:`tabulate_master_curve`.

    The engine law (``FRENNING_PARTICLE_TABULATED``) is that of ``FrenningLaw(...,
    variant="particle")`` with f(r_bar) interpolated within the bound of the module docstring, and
    the same R_eq update. The numpy methods ``force``, ``stiffness``, ``wall_force``,
    ``wall_stiffness`` and ``equivalent_radius`` return the exact hydrostatic solution, as those
    of the particle variant do; :meth:`local_force` is the tabulated side kernel.

    Cost: one table look-up per side instead of the exact master curve. With the default pressure
    model the exact side (a square root, a division and two short Horner chains, see
    ``dem_contact._geometry_kernels.stage_one_area``) is as cheap as the look-up, so this law pays
    off only where the exact curve is expensive: the cavity pressure model (a logarithm and a
    square root per side) and states after impingement (a cube root, a logarithm).
    ``validation/benchmarks/bench_dem_contact.py`` prints both.

    Attributes
    ----------
    source : FrenningLaw
        The exact law.
    rtol : float
        Stated error bound: |f_tab - f| <= rtol (|f| + PHI_FLOOR).
    n_nodes : int
        Number of table nodes.
    max_stiffness : float
        Largest wall stiffness [N/m] the engine kernel gives a particle of radius ``radius``.
    """

    law_id = engine.FRENNING_PARTICLE_TABULATED
    uses_equivalent_radius = True

    def __init__(self, source, table, rtol):
        self.source = source
        self.radius, self.yield_stress = source.radius, source.yield_stress
        self.rtol = rtol
        super().__init__(source.params, table)
        n_cells, n_segments = int(table[4]), int(table[0])
        self.n_nodes = (
            table.size - layout.N_PARAMS - _table_kernels.HEADER - n_cells - _table_kernels.SEGMENT * n_segments
        ) // 2
        self.max_stiffness = self.yield_stress * self.radius * self._max_scaled_stiffness()

    def _max_scaled_stiffness(self):
        """max |dF/dr| / (sigma_y R_p0) over the tabulated master curve and the bulk branch."""
        p = self.params
        bulk_rho = np.linspace(p[layout.FLOOR_DISTANCE], p[layout.SWITCH_RADIUS], 2001)
        largest = max(np.abs(kernels.bulk_scaled_forces(p, bulk_rho)[1]).max(), abs(p[layout.FLOOR_SLOPE]))
        t = np.linspace(0.0, np.sqrt(1.0 - p[layout.SWITCH_RADIUS]), 16001)
        return max(largest, np.abs(self.master_curve(1.0 - t * t)[1]).max())

    def master_curve(self, r_bar):
        """Tabulated f(r_bar) = F_bar / sigma_y and df/dr_bar (arrays shaped like ``r_bar``)."""
        r_bar = np.asarray(_finite("r_bar", r_bar), dtype=np.float64)
        f, slope = _table_kernels.tabulated_scaled_forces(self.table, np.ascontiguousarray(r_bar.ravel()))
        return f.reshape(r_bar.shape), slope.reshape(r_bar.shape)

    def _pair(self, overlap):
        return self.source._pair(overlap)

    def _wall(self, overlap):
        return self.source._wall(overlap)

    def equivalent_radius(self, wall_distance):
        """R_eq [m] of the exact hydrostatic solution at ``wall_distance``."""
        return self.source.equivalent_radius(wall_distance)

    def local_force(self, plane_distance, equivalent_radius, radius=None):
        """One contact side from the table: (F, dF/dr, dF/dR_eq) arrays [N, N/m, N/m].

        The tabulated twin of :meth:`dem_contact.FrenningLaw.local_force` (same arguments).
        """
        flat, shape = side_arguments(plane_distance, equivalent_radius, self.radius if radius is None else radius)
        return tuple(out.reshape(shape) for out in _table_kernels.tabulated_particle_sides(self.table, *flat))

    def update_equivalent_radius(self, virial, equivalent_radius, dvirial_dreq=0.0, radius=None):
        """New R_eq [m] from the contact virial: the exact law's update (see :class:`FrenningLaw`)."""
        return self.source.update_equivalent_radius(virial, equivalent_radius, dvirial_dreq, radius)


def tabulate_master_curve(law, rtol=1e-8):
    """Tabulate the master curve of a :class:`FrenningLaw` as a :class:`TabulatedParticleLaw`.

    Parameters
    ----------
    law : FrenningLaw
        The exact law (either variant: the result is always the per-particle law).
    rtol : float
        Relative error bound of f, in [1e-12, 1e-2] (module docstring).
    """
    if not isinstance(law, FrenningLaw):
        raise ValueError(f"law must be a FrenningLaw, got {type(law).__name__}")
    rtol = checks.in_range("rtol", rtol, 1e-12, 1e-2, low_open=False, high_open=False)
    p = law.params
    ends = _ends_in_t([1.0, *_master_curve_kinks(law), p[layout.SWITCH_RADIUS]])
    floor = (p[layout.SWITCH_RADIUS], p[layout.SWITCH_FORCE], p[layout.SWITCH_SLOPE])
    table = _table(lambda t: _master_curve_exact(p, t), ends, floor, p, rtol)
    return TabulatedParticleLaw(law, np.concatenate([table, p]), rtol)
