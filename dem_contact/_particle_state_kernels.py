"""Numba kernels of the particle-state law (docs/model.md §9.5; twin: :mod:`dem_contact.particle_state`).

One particle of initial radius R_p0 and equivalent radius R_eq with k contact planes
n_j . x = r_j. ``params`` is laid out as in :mod:`dem_contact._particle_state_layout`, ``table``
holds the simple-cubic reference curves (s_hyd, chi_h). Work arrays come from
:func:`work_arrays` so that nothing is allocated per call.
"""

import math

import numba
import numpy as np

from densecontact.numba_options import INLINE_OPTIONS, NUMBA_OPTIONS

from . import _cell_kernels as cell
from ._bulk_kernels import cauchy_pressure, kirchhoff_pressure
from ._frenning_kernels import volume_balance_radius
from ._geometry_kernels import CORNER_COEFFICIENT, R_BAR_FULL_DENSITY, R_BAR_IMPINGEMENT, porosity, stage_one_area
from ._master_curve_kernels import cavity_pressure, softened_hardness
from ._particle_state_layout import (
    BETA,
    BULGE_PRESSURE,
    BULK_RATIO,
    EXPONENT,
    FREE_FABRIC,
    FREE_RAMP,
    HARDNESS,
    LOG_REFERENCE,
    MODULUS_RATIO,
    SHARE_ONSET,
    SOFTENING,
    SWITCH_POROSITY,
    VOLUMETRIC,
    YIELD_STRESS,
)

FLOOR_VOLUME_RATIO = 0.5
"""J below which no particle is compressed (as for the Frenning laws: the quadratic energy's
Kirchhoff pressure peaks there)."""
COVERAGE_TOLERANCE = 1e-6
"""The reference coverage is chi_h (1 - 1e-6): a simple-cubic facet then counts as fully covered
whatever the stage-2 table's interpolation error (below 2e-8), and the weight stays continuous."""
_ITERATIONS = 200


@numba.njit(**NUMBA_OPTIONS)
def work_arrays(planes):
    """Work arrays of :func:`side_forces`/:func:`solve_cell` for up to ``planes`` planes: the cell
    kernels' ``polygons``, ``counts``, ``scratch``, ``bases``, ``inner``, then ``areas``, ``omegas``,
    ``facet_areas`` (planes,) and ``strain`` (54,: the cell strain and its work space)."""
    return (np.empty((planes, cell.MAX_VERTICES, 2)), np.zeros(planes, np.int64), np.empty((cell.MAX_VERTICES, 2)),
            np.empty((planes, 2, 3)), np.zeros(planes), np.empty(planes), np.empty(planes), np.empty(planes),
            np.empty(54))


@numba.njit(**INLINE_OPTIONS)
def _stage_two(table, phi, column):
    """Column 0 (chi_h) or 1 (s_hyd) of the stage-2 table at porosity phi < c, linear in
    v = sqrt(1 - (phi / c)^(1/3)) (smooth through impingement, v = 0, and full density, v = 1)."""
    n = int(table.size // 2)
    v = math.sqrt(max(1.0 - (max(phi, 0.0) / CORNER_COEFFICIENT) ** (1.0 / 3.0), 0.0))
    s = v * (n - 1)
    i = min(max(int(s), 0), n - 2)
    t = s - i
    base = column * n
    return table[base + i] + t * (table[base + i + 1] - table[base + i])


@numba.njit(**INLINE_OPTIONS)
def reference_share(table, r_bar):
    """s_hyd(r_bar) = (1 - r_bar)/(R_bar - r_bar) of the simple-cubic cell with the clipped sphere (M-50).

    Before impingement (r_bar >= r_bar_1) from the exact stage-1 area, R_bar^2 - r_bar^2 = A_bar/pi;
    after it from ``table``; 1 for r_bar >= 1.
    """
    if r_bar >= 1.0:
        return 1.0
    if r_bar >= R_BAR_IMPINGEMENT:
        chord = stage_one_area(1.0 - r_bar)[0] / math.pi  # R_bar^2 - r_bar^2
        return (1.0 - r_bar) * (math.sqrt(chord + r_bar * r_bar) + r_bar) / chord
    return _stage_two(table, porosity(max(r_bar, R_BAR_FULL_DENSITY)), 1)


@numba.njit(**INLINE_OPTIONS)
def reference_coverage(table, phi):
    """chi_h(phi) = A_bar / (4 r_bar^2) of the simple-cubic cell of porosity phi (M-53); 0 beyond contact."""
    if phi >= 1.0 - math.pi / 6.0:
        return 0.0
    if phi >= CORNER_COEFFICIENT:
        r_bar = R_BAR_FULL_DENSITY / (1.0 - phi) ** (1.0 / 3.0)
        return stage_one_area(1.0 - r_bar)[0] / (4.0 * r_bar * r_bar)
    return _stage_two(table, phi, 0)


@numba.njit(**NUMBA_OPTIONS)
def strain_measures(normals, distances, count, radius, areas, strain):
    """Cell strain E fitted to the contacts, n_j . E . n_j = ln(R_p0 / r_j) in least squares (M-48).

    Only planes in contact (``areas`` > 0) count: a listed neighbour the particle does not touch
    says nothing about how it was deformed.

    Fills ``strain[:6]`` with (E_xx, E_yy, E_zz, E_xy, E_xz, E_yz) and returns (eps_v = tr E,
    eps_eq = sqrt(2/3 e:e) of the deviator e); ``strain`` (54,) also holds the work space of the
    6x6 normal equations, which carry a Tikhonov term of 1e-10 of their mean diagonal, so that
    directions no contact constrains stay at zero.
    """
    # the normal equations live in ``strain`` behind the result: matrix [6:42], rhs [42:48], row [48:54]
    for a in range(6, 48):
        strain[a] = 0.0
    for j in range(count):
        if areas[j] <= 0.0:
            continue
        nx, ny, nz = normals[j, 0], normals[j, 1], normals[j, 2]
        strain[48], strain[49], strain[50] = nx * nx, ny * ny, nz * nz
        strain[51], strain[52], strain[53] = 2.0 * nx * ny, 2.0 * nx * nz, 2.0 * ny * nz
        e = math.log(radius / distances[j])
        for a in range(6):
            strain[42 + a] += strain[48 + a] * e
            for b in range(a, 6):
                strain[6 + 6 * a + b] += strain[48 + a] * strain[48 + b]
    for a in range(6):
        for b in range(a):
            strain[6 + 6 * a + b] = strain[6 + 6 * b + a]
    diagonal = 0.0
    for a in range(6):
        diagonal += strain[6 + 7 * a]
    for a in range(6):
        strain[6 + 7 * a] += 1e-10 * diagonal / 6.0 + 1e-300
    # Gaussian elimination with partial pivoting (6 x 6)
    for c in range(6):
        pivot = c
        for r in range(c + 1, 6):
            if abs(strain[6 + 6 * r + c]) > abs(strain[6 + 6 * pivot + c]):
                pivot = r
        if pivot != c:
            for b in range(6):
                strain[6 + 6 * c + b], strain[6 + 6 * pivot + b] = strain[6 + 6 * pivot + b], strain[6 + 6 * c + b]
            strain[42 + c], strain[42 + pivot] = strain[42 + pivot], strain[42 + c]
        for r in range(c + 1, 6):
            factor = strain[6 + 6 * r + c] / strain[6 + 7 * c]
            for b in range(c, 6):
                strain[6 + 6 * r + b] -= factor * strain[6 + 6 * c + b]
            strain[42 + r] -= factor * strain[42 + c]
    for c in range(5, -1, -1):
        value = strain[42 + c]
        for b in range(c + 1, 6):
            value -= strain[6 + 6 * c + b] * strain[b]
        strain[c] = value / strain[6 + 7 * c]
    volumetric = strain[0] + strain[1] + strain[2]
    mean = volumetric / 3.0
    dxx, dyy, dzz = strain[0] - mean, strain[1] - mean, strain[2] - mean
    norm = dxx * dxx + dyy * dyy + dzz * dzz + 2.0 * (strain[3] ** 2 + strain[4] ** 2 + strain[5] ** 2)
    return volumetric, math.sqrt(2.0 / 3.0 * norm)


@numba.njit(**INLINE_OPTIONS)
def gurson_point(f, ratio):
    """The point of Gurson's yield surface that normality picks for the strain ratio xi (M-49).

    Surface (Sigma_eq/Y)^2 + 2 f cosh(3 Sigma_m/(2Y)) - 1 - f^2 = 0; normality makes
    eps_eq/eps_v = 2 Sigma_eq / (3 f Y sinh x), x = 3 Sigma_m/(2Y), so x solves
    G(x) = (1.5 xi f sinh x)^2 + 2 f cosh x - 1 - f^2 = 0 on [0, ln(1/f)] (G increases; xi = 0 gives
    x = ln(1/f), the hollow sphere (M-27)). Returns (Sigma_m / Y, Sigma_eq / Y).
    """
    top = -math.log(f)
    if ratio <= 0.0:
        return (2.0 / 3.0) * top, 0.0
    c = 1.5 * ratio * f
    low, high = 0.0, top
    x = top
    for _ in range(_ITERATIONS):
        sinh, cosh = _sinh_cosh(x)
        g = (c * sinh) ** 2 + 2.0 * f * cosh - 1.0 - f * f
        if g > 0.0:
            high = x
        else:
            low = x
        slope = 2.0 * c * c * sinh * cosh + 2.0 * f * sinh
        trial = x - g / slope if slope > 0.0 else 0.5 * (low + high)
        if abs(trial - x) <= 1e-15 * max(x, 1e-300):  # converged (before the bracket test: trial may be x)
            x = trial
            break
        if not (low < trial < high):
            trial = 0.5 * (low + high)
        if high - low <= 1e-15 * max(top, 1e-300):
            x = trial
            break
        x = trial
    return (2.0 / 3.0) * x, c * _sinh_cosh(x)[0]


@numba.njit(**INLINE_OPTIONS)
def _sinh_cosh(x):
    """(sinh x, cosh x) from one expm1, accurate to round-off for every x >= 0: with m = e^x - 1,
    sinh x = m (m + 2) / (2 (m + 1)) and cosh x = 1 + m^2 / (2 (m + 1))."""
    m = math.expm1(x)
    half = 0.5 / (m + 1.0)
    return m * (m + 2.0) * half, 1.0 + m * m * half


@numba.njit(**INLINE_OPTIONS)
def _facet_stress(normals, j, strain, mean, deviator_scale):
    """n_j . Sigma . n_j = Sigma_m + scale n_j . e . n_j with e the deviator of ``strain`` (M-49)."""
    nx, ny, nz = normals[j, 0], normals[j, 1], normals[j, 2]
    trace = (strain[0] + strain[1] + strain[2]) / 3.0
    normal_strain = (nx * nx * (strain[0] - trace) + ny * ny * (strain[1] - trace) + nz * nz * (strain[2] - trace)
                     + 2.0 * (nx * ny * strain[3] + nx * nz * strain[4] + ny * nz * strain[5]))
    return mean + deviator_scale * normal_strain


@numba.njit(**NUMBA_OPTIONS)
def cell_stress(params, normals, distances, count, radius, porosity, areas, strain):
    """(Sigma_m / sigma_y, deviator scale / sigma_y) of the porous cell (M-48, M-49); ``strain`` filled.

    Y = beta sigma_y, f = phi / phi_0 (phi_0 = 1 - D_0); zero where the cell does not compact
    (eps_v <= 0) or is looser than its reference (f >= 1). The facet stress is
    Sigma_m + scale (n . e . n) with scale = (2/3) Sigma_eq / eps_eq.
    """
    volumetric, equivalent = strain_measures(normals, distances, count, radius, areas, strain)
    f = max(porosity, 1e-300) / math.exp(params[LOG_REFERENCE])
    if volumetric <= 0.0 or f >= 1.0:
        return 0.0, 0.0
    ratio = equivalent / volumetric
    mean, deviator = gurson_point(f, ratio)
    flow = params[BETA]
    scale = (2.0 / 3.0) * deviator / equivalent if equivalent > 0.0 else 0.0
    return flow * mean, flow * scale


@numba.njit(**INLINE_OPTIONS)
def _smallest_eigenvalue(xx, yy, zz, xy, xz, yz):
    """Smallest eigenvalue of the symmetric 3 x 3 matrix (trigonometric closed form; exact for a
    diagonal matrix, within about 1e-8 of the largest where two eigenvalues coincide)."""
    off = xy * xy + xz * xz + yz * yz
    if off == 0.0:
        return min(xx, yy, zz)
    mean = (xx + yy + zz) / 3.0
    scale = math.sqrt(((xx - mean) ** 2 + (yy - mean) ** 2 + (zz - mean) ** 2 + 2.0 * off) / 6.0)
    bxx, byy, bzz = (xx - mean) / scale, (yy - mean) / scale, (zz - mean) / scale
    bxy, bxz, byz = xy / scale, xz / scale, yz / scale
    half_det = 0.5 * (bxx * (byy * bzz - byz * byz) - bxy * (bxy * bzz - byz * bxz) + bxz * (bxy * byz - byy * bxz))
    angle = math.acos(min(1.0, max(-1.0, half_det))) / 3.0
    return mean + 2.0 * scale * math.cos(angle + 2.0 * math.pi / 3.0)


@numba.njit(**INLINE_OPTIONS)
def free_direction(params, normals, areas, count, req):
    """Freedom eta in [0, 1] of the particle's contacts to leave a direction open, and their fabric (M-54).

    The contact fabric N = sum_j w_j n_j n_j / sum_j w_j over the contacts (``areas`` > 0), each
    weighted by w_j = min(1, a_bar_j / a_0), a_bar_j = sqrt(A_j / pi) / R_eq; eta =
    max(0, 1 - lambda_min(N) / lambda_c). Isotropic contacts (six equal walls, the cubic
    lattices) give lambda_min = 1/3 and eta = 0; contacts all normal to one direction give eta = 1.
    Returns (eta, N_xx, N_yy, N_zz, N_xy, N_xz, N_yz).
    """
    xx = yy = zz = xy = xz = yz = total = 0.0
    for j in range(count):
        if areas[j] <= 0.0:
            continue
        w = min(1.0, math.sqrt(areas[j] / math.pi) / (req * params[FREE_RAMP]))
        nx, ny, nz = normals[j, 0], normals[j, 1], normals[j, 2]
        xx += w * nx * nx
        yy += w * ny * ny
        zz += w * nz * nz
        xy += w * nx * ny
        xz += w * nx * nz
        yz += w * ny * nz
        total += w
    if total <= 0.0:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    xx, yy, zz, xy, xz, yz = xx / total, yy / total, zz / total, xy / total, xz / total, yz / total
    smallest = _smallest_eigenvalue(xx, yy, zz, xy, xz, yz)
    return min(1.0, max(0.0, 1.0 - smallest / params[FREE_FABRIC])), xx, yy, zz, xy, xz, yz


@numba.njit(**INLINE_OPTIONS)
def free_flow_radius(normals, j, free, req, fabric):
    """R_j = R - eta c_j (R - R_eq), c_j = min(1, 3 n_j . N . n_j): the radius of the ball whose
    section is contact j's area when the particle can extrude along a free direction (M-56)."""
    eta, xx, yy, zz, xy, xz, yz = fabric
    nx, ny, nz = normals[j, 0], normals[j, 1], normals[j, 2]
    load = nx * nx * xx + ny * ny * yy + nz * nz * zz + 2.0 * (nx * ny * xy + nx * nz * xz + ny * nz * yz)
    return free - eta * min(1.0, 3.0 * load) * (free - req)


@numba.njit(**INLINE_OPTIONS)
def contact_pressure(params, table, area, distance, req, free, facet_stress, freedom):
    """Mean pressure / sigma_y of one contact: indentation (P-1) blended with bulging (M-50, M-51).

    p_ind = min(p_c(x), p_s(a_bar)) as in (P-1), taken towards the free-flow pressure sigma_y where
    the particle has a free direction (``freedom`` eta of (M-54)): p_ind + eta min(a_bar^2, 1) (1 - p_ind)
    (M-55); p_b = min(p_c(x), c_b) + max(Sigma_nn, 0);
    g = min(1, sigma / sigma_c) with sigma = s / s_hyd(r / R_eq) the contact's indentation share
    s = max(R_eq - r, 0) / (R - r) against that of the simple-cubic cell at the same r / R_eq.
    """
    a_bar = math.sqrt(area / math.pi) / req
    local, _ = cavity_pressure(math.inf, params[MODULUS_RATIO] * a_bar)
    softened, _ = softened_hardness(params[HARDNESS], params[SOFTENING], params[EXPONENT], a_bar)
    indentation = min(local, softened)
    if freedom > 0.0:
        indentation += freedom * min(a_bar * a_bar, 1.0) * (1.0 - indentation)
    share = max(req - distance, 0.0) / (free - distance)
    weight = min(1.0, share / (reference_share(table, distance / req) * params[SHARE_ONSET]))
    if weight >= 1.0:
        return indentation
    bulge = min(local, params[BULGE_PRESSURE]) + max(facet_stress, 0.0)
    return weight * indentation + (1.0 - weight) * bulge


TOUCH_MARGIN = 1.05
"""The contact geometry takes the planes within 1.05 times the previous free radius (and grows the
reach if the new free radius passes it)."""


@numba.njit(**NUMBA_OPTIONS)
def cell_measures(normals, distances, count, polygons, counts, scratch, bases, inner, facet_areas):
    """The cell's own facets: (cell volume [m^3], open flag); fills ``facet_areas``."""
    open_cell = cell.build_facets(normals, distances, count, polygons, counts, scratch, bases, inner)
    return cell.cell_volume(polygons, counts, distances, count, facet_areas), open_cell


@numba.njit(**NUMBA_OPTIONS)
def state_forces(params, table, normals, distances, count, radius, req, guess, cell_volume, open_cell, facet_areas,
                 polygons, counts, scratch, bases, inner, areas, omegas, strain, forces):
    """Contact forces [N] of one particle at a given R_eq, its cell measures given (M-47 to M-56).

    ``cell_volume``, ``open_cell`` and ``facet_areas`` are those of :func:`cell_measures` (a DEM
    engine may refresh them less often than every step). The contact geometry uses the planes
    within :data:`TOUCH_MARGIN` of ``guess`` (the previous free radius) by :func:`cell.contact_facets`,
    widened if the free radius passes that reach. Returns (free radius R [m], cell porosity phi,
    fully dense flag); fills ``forces`` and ``areas`` (where the contacts leave a direction free,
    the areas of (M-56)). An open cell has no confinement (phi = 1).
    """
    sigma = params[YIELD_STRESS]
    volume = 4.0 * math.pi * req**3 / 3.0
    epsilon = params[SWITCH_POROSITY]
    if not open_cell and cell_volume * (1.0 - epsilon) <= volume:
        _dense_forces(params, normals, distances, count, radius, cell_volume, facet_areas, strain, forces, areas)
        return math.inf, 0.0, True
    ball = (3.0 * volume / (4.0 * math.pi)) ** (1.0 / 3.0)
    reach = TOUCH_MARGIN * max(guess, ball) if guess < math.inf else TOUCH_MARGIN * ball
    free = math.inf
    for _ in range(64):
        cell.contact_facets(normals, distances, count, reach, polygons, counts, scratch, bases, inner)
        free = cell.free_radius(polygons, counts, inner, distances, count, volume, min(guess, reach), areas, omegas)
        if free <= reach:
            break
        reach = TOUCH_MARGIN * free if free < math.inf else 2.0 * reach
    porosity = 1.0 if open_cell else 1.0 - volume / cell_volume
    mean, scale = cell_stress(params, normals, distances, count, radius, porosity, areas, strain)
    coverage = reference_coverage(table, porosity)
    fabric = free_direction(params, normals, areas, count, req)
    freedom = fabric[0] if free < math.inf else 0.0
    if freedom > 0.0:  # (M-56): each contact's area from its own free-flow radius (in omegas)
        for j in range(count):
            omegas[j] = free_flow_radius(normals, j, free, req, fabric) if areas[j] > 0.0 else 0.0
        cell.patch_areas(polygons, counts, inner, distances, count, omegas, areas, omegas)
    for j in range(count):
        forces[j] = 0.0
        if areas[j] <= 0.0:
            continue
        normal_stress = _facet_stress(normals, j, strain, mean, scale) if mean > 0.0 else 0.0
        pressure = contact_pressure(params, table, areas[j], distances[j], req, free, normal_stress, freedom)
        force = pressure * areas[j]
        if normal_stress > 0.0:
            carried = facet_areas[j]
            if coverage > 0.0:
                carried = min(carried, areas[j] / (coverage * (1.0 - COVERAGE_TOLERANCE)))
            force = max(force, normal_stress * carried)
        forces[j] = sigma * force
    return free, porosity, False


@numba.njit(**NUMBA_OPTIONS)
def side_forces(params, table, normals, distances, count, radius, req, guess, polygons, counts, scratch, bases,
                inner, areas, omegas, facet_areas, strain, forces):
    """:func:`cell_measures` then :func:`state_forces`: returns (free radius, porosity, cell volume, dense)."""
    cell_volume, open_cell = cell_measures(normals, distances, count, polygons, counts, scratch, bases, inner,
                                           facet_areas)
    free, porosity, dense = state_forces(params, table, normals, distances, count, radius, req, guess, cell_volume,
                                         open_cell, facet_areas, polygons, counts, scratch, bases, inner, areas,
                                         omegas, strain, forces)
    return free, porosity, cell_volume, dense


@numba.njit(**NUMBA_OPTIONS)
def _dense_forces(params, normals, distances, count, radius, cell_volume, facet_areas, strain, forces, areas):
    """Fully dense cell (M-52): F_j = (1 - eps) |facet_j| (p(J) + deviator), J = (1 - eps) V_cell / V_p0.

    The factor 1 - eps is the hydrostatic law's switch convention (M-33): the particle fills the
    cell of porosity eps, so that six equal walls give the default FrenningLaw's bulk branch.
    """
    sigma = params[YIELD_STRESS]
    epsilon = params[SWITCH_POROSITY]
    J = max((1.0 - epsilon) * cell_volume / (4.0 * math.pi * radius**3 / 3.0), FLOOR_VOLUME_RATIO)
    pressure = cauchy_pressure(int(params[VOLUMETRIC]), params[BULK_RATIO], J)
    mean, scale = cell_stress(params, normals, distances, count, radius, epsilon, facet_areas, strain)
    for j in range(count):
        deviator = _facet_stress(normals, j, strain, 0.0, scale) if mean > 0.0 else 0.0
        forces[j] = sigma * (1.0 - epsilon) * facet_areas[j] * max(pressure + deviator, 0.0)
        areas[j] = facet_areas[j]
    return math.inf, 0.0, cell_volume, True


@numba.njit(**NUMBA_OPTIONS)
def solve_cell(params, table, normals, distances, count, radius, polygons, counts, scratch, bases, inner, areas, omegas,
               facet_areas, strain, forces):
    """The self-consistent state of one particle: R_eq with 4 pi R_p0^3 J p(J) = sum_j F_j r_j (S-4, M-35).

    The Kirchhoff side falls and the virial rises with J = (R_eq/R_p0)^3, so the root is unique;
    it is bracketed by J_floor and the smaller of 1 and the cell's (1 - eps) V_cell/V_p0, and found
    by the Illinois variant of regula falsi. A cell too small for any such root is fully dense
    (M-52). Returns (R_eq [m], free radius [m], porosity, fully dense flag); fills ``forces``.
    """
    kind, ratio, sigma = int(params[VOLUMETRIC]), params[BULK_RATIO], params[YIELD_STRESS]
    volume0 = 4.0 * math.pi * radius**3 / 3.0
    cell_volume, open_cell = cell_measures(normals, distances, count, polygons, counts, scratch, bases, inner,
                                           facet_areas)
    top = 1.0
    if not open_cell:
        top = min(1.0, (1.0 - params[SWITCH_POROSITY]) * cell_volume / volume0)

    def excess(J, guess):
        req = radius * J ** (1.0 / 3.0)
        free, _, _ = state_forces(params, table, normals, distances, count, radius, req, guess, cell_volume,
                                  open_cell, facet_areas, polygons, counts, scratch, bases, inner, areas, omegas,
                                  strain, forces)
        virial = 0.0
        for j in range(count):
            virial += forces[j] * distances[j]
        return 3.0 * volume0 * sigma * kirchhoff_pressure(kind, ratio, J) - virial, free if free < math.inf else guess

    guess = radius
    high = top * (1.0 - 1e-12) if top < 1.0 else top  # the plastic branch at porosity eps (+1e-12)
    f_high, guess = excess(high, guess)
    if f_high >= 0.0:
        if top < 1.0:  # the particle would need a porosity below eps: fully dense
            _dense_forces(params, normals, distances, count, radius, cell_volume, facet_areas, strain, forces, areas)
            return radius * top ** (1.0 / 3.0), math.inf, 0.0, True
        return radius, guess, 1.0 if open_cell else 1.0 - volume0 / cell_volume, False
    low = FLOOR_VOLUME_RATIO
    f_low, guess = excess(low, guess)
    J = low
    if f_low > 0.0:
        side = 0
        for _ in range(_ITERATIONS):
            J = (low * f_high - high * f_low) / (f_high - f_low)
            value, guess = excess(J, guess)
            if value == 0.0 or high - low <= 1e-15:
                break
            if value > 0.0:
                low, f_low = J, value
                if side == 1:
                    f_high *= 0.5
                side = 1
            else:
                high, f_high = J, value
                if side == -1:
                    f_low *= 0.5
                side = -1
    req = radius * J ** (1.0 / 3.0)
    free, porosity, dense = state_forces(params, table, normals, distances, count, radius, req, guess, cell_volume,
                                         open_cell, facet_areas, polygons, counts, scratch, bases, inner, areas,
                                         omegas, strain, forces)
    return req, free, porosity, dense


@numba.njit(**NUMBA_OPTIONS)
def equivalent_radius_update(params, radius, req, virial):
    """The DEM engine's per-step R_eq of one particle from its contact virial (M-36), lagged one step."""
    return volume_balance_radius(int(params[VOLUMETRIC]), params[BULK_RATIO], params[YIELD_STRESS], radius, req,
                                 virial, 0.0)
