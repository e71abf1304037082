"""Scalar numba kernel of a tabulated scaled force Phi(rho): graded piecewise cubic Hermite.

Private: built by :func:`dem_contact.tabulate`, evaluated through :mod:`dem_contact.engine`.
The table is a flat float64 array::

    [n_segments, rho_floor, Phi(rho_floor), dPhi/drho(rho_floor), n_cells, n_cells / t_floor, sigma_y,
     first segment overlapping each of n_cells equal cells of [0, t_floor],
     (t_start, t_end, 1/h, n_intervals, node_offset) per segment, in increasing t,
     (Phi, h dPhi/dt) per node of each segment]

in the coordinate t = sqrt(1 - rho), which resolves the contact onset at rho = 1 (where Phi may
grow like t^3). Each segment is a uniform grid on which Phi is smooth; segments are shorter where
Phi varies fast, and the cell index finds a segment in O(1). Below rho_floor the force continues
linearly, as in the exact law. The table holds sigma_y too, so that a force needs no other array
(see the performance notes of :mod:`dem_contact.engine`).

The same layout tabulates the master curve f(r_bar) = F_bar / sigma_y of the per-particle law
(:func:`dem_contact.tabulate_master_curve`), with rho read as r_bar = r / R_eq and rho_floor =
r_bar_sw; that table carries the 16 Frenning ``params`` after its nodes (its last 16 entries),
for the fully dense bulk branch, and is evaluated by :func:`tabulated_particle_side`.
"""

import math

import numba
import numpy as np

from densecontact.numba_options import INLINE_OPTIONS, NUMBA_OPTIONS

from ._frenning_kernels import parameter_tuple, side_from_master_curve
from ._frenning_layout import N_PARAMS

HEADER = 7
YIELD_STRESS = 6
SEGMENT = 5
T_START, T_END, INVERSE_STEP, N_INTERVALS, NODE_OFFSET = 0, 1, 2, 3, 4


@numba.njit(**INLINE_OPTIONS)
def tabulated_scaled_force(table, rho):
    """Phi(rho) and dPhi/drho from the table (cubic Hermite in t = sqrt(1 - rho))."""
    value, numerator, denominator = tabulated_scaled_force_parts(table, rho)
    return value, numerator / denominator


@numba.njit(**INLINE_OPTIONS)
def tabulated_scaled_force_parts(table, rho):
    """``(Phi, n, e)`` with dPhi/drho = n / e: :func:`tabulated_scaled_force` without its division,
    so that an engine combining two sides divides once (``e = 2 t`` on the table, 1 elsewhere)."""
    return scaled_force_parts(table, table_header(table), rho)


@numba.njit(**INLINE_OPTIONS)
def table_header(table):
    """The table's header as a tuple of scalars ``(rho_floor, Phi_floor, slope_floor, n_cells,
    n_cells / t_floor, first segment offset, last segment offset, sigma_y)``.

    An engine reads it once before its pair loop and passes it to :func:`scaled_force_parts`: in a
    loop that stores forces, numba cannot prove the table distinct from the force arrays and would
    otherwise reload and convert the header for every contact side. ``table`` must be a table.
    """
    n_cells = max(int(table[4]), 1)
    first = HEADER + n_cells
    return (table[1], table[2], table[3], n_cells, table[5], first, first + SEGMENT * (int(table[0]) - 1),
            table[YIELD_STRESS])


@numba.njit(**INLINE_OPTIONS)
def empty_header():
    """A :func:`table_header` of the same types for an engine whose law has no table (never read)."""
    return (0.0, 0.0, 0.0, 1, 0.0, HEADER, HEADER, 0.0)


@numba.njit(**INLINE_OPTIONS)
def scaled_force_parts(table, header, rho):
    """:func:`tabulated_scaled_force_parts` with the header from :func:`table_header`."""
    rho_floor, phi_floor, slope_floor, n_cells, cell_scale, first, last, _ = header
    if rho >= 1.0:
        return 0.0, 0.0, 1.0
    if rho <= rho_floor:
        return phi_floor + slope_floor * (rho - rho_floor), slope_floor, 1.0
    t = math.sqrt(1.0 - rho)
    # every index below is clamped at 0: numba then drops its negative-index wrap-around code
    cell = max(min(int(t * cell_scale), n_cells - 1), 0)
    segment = first + SEGMENT * max(int(table[HEADER + cell]), 0)
    while segment < last and t > table[segment + T_END]:
        segment += SEGMENT
    inverse_step = table[segment + INVERSE_STEP]
    s = (t - table[segment + T_START]) * inverse_step
    index = max(min(int(s), int(table[segment + N_INTERVALS]) - 1), 0)
    s -= index
    node = max(int(table[segment + NODE_OFFSET]), 0) + 2 * index
    value0, slope0, value1, slope1 = table[node], table[node + 1], table[node + 2], table[node + 3]
    difference = value1 - value0
    quadratic = 3.0 * difference - 2.0 * slope0 - slope1
    cubic = slope0 + slope1 - 2.0 * difference
    value = value0 + s * (slope0 + s * (quadratic + s * cubic))
    dvalue_ds = slope0 + s * (2.0 * quadratic + 3.0 * s * cubic)
    return value, -dvalue_ds * inverse_step, 2.0 * t


@numba.njit(**INLINE_OPTIONS)
def tabulated_side(table, plane_distance, radius):
    """One contact side from the table: F = sigma_y R^2 Phi(r / R) [N] and dF/dr [N/m]."""
    scaled, slope = tabulated_scaled_force(table, plane_distance / radius)
    sigma = table[YIELD_STRESS]
    return sigma * radius * radius * scaled, sigma * radius * slope


@numba.njit(**INLINE_OPTIONS)
def particle_parameters(table):
    """The Frenning ``params`` a per-particle table carries after its nodes, as a tuple."""
    return parameter_tuple(table, max(table.size - N_PARAMS, 0))  # >= 0: no wrap-around code


@numba.njit(**INLINE_OPTIONS)
def tabulated_particle_side(table, plane_distance, radius, req):
    """One contact side of the tabulated per-particle law: (F, dF/dr, dF/dR_eq) [N, N/m, N/m].

    ``_frenning_kernels.particle_side`` with f(r / R_eq) and df/dr_bar looked up in the table:
    F = max(sigma_y R_eq^2 f, sigma_y R_p0^2 Phi_bulk(r / R_p0)), dF/dR_eq = sigma_y (2 R_eq f - r f')
    on the master-curve branch, 0 on the bulk branch.
    """
    params = particle_parameters(table)
    f, df = tabulated_scaled_force(table, plane_distance / req)
    return side_from_master_curve(params, f, df, plane_distance, radius, req)


@numba.njit(**NUMBA_OPTIONS)
def tabulated_particle_sides(table, plane_distance, radius, req):
    """Vectorised :func:`tabulated_particle_side` over equal-length arrays."""
    n = plane_distance.size
    force, force_slope, req_slope = np.empty(n), np.empty(n), np.empty(n)
    for k in range(n):
        force[k], force_slope[k], req_slope[k] = tabulated_particle_side(table, plane_distance[k], radius[k], req[k])
    return force, force_slope, req_slope


@numba.njit(**NUMBA_OPTIONS)
def tabulated_scaled_forces(table, rho):
    """Vectorised :func:`tabulated_scaled_force` over the array rho."""
    scaled, slope = np.empty(rho.size), np.empty(rho.size)
    for k in range(rho.size):
        scaled[k], slope[k] = tabulated_scaled_force(table, rho[k])
    return scaled, slope
