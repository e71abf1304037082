"""The DEM step under the particle-state law (docs/model.md §9.5): a per-particle pass, then pairs.

A pair law gives each contact's force from the pair alone; the particle-state law gives all the
forces on one particle's contact planes together (``dem_contact.engine.particle_state_forces``).
So a step here is, after the drift of :mod:`dem_mini._step_kernels`,

1. **per particle** (threads over blocks of particles, each with its own work arrays): its
   planes are the radical planes (M-38) of every listed neighbour, unit normals towards the
   neighbour; the law fills the force of each plane and the particle's free radius; the virial
   sum F r drives the R_eq update (M-36) with dS/dR_eq from a finite difference refreshed every
   ``slope_interval`` steps (a Newton step on the particle's equilibrium, which does not cycle
   near full density as the fixed point does);
2. **per pair** (threads over row blocks of the half list, as the pair laws): the contact force
   is the mean of its two sides; the stiffness for the Gershgorin time step is that of the two
   sides in series, each side the elastic stiffness of its contact, 2 E* a (a flat punch of the
   contact radius a = sqrt(A/pi)), plus the particle's bulk stiffness kappa A^2/V_p0 through it;
3. damping and the second half kick, as for every law (``_step_kernels.kick``).

**Multi-rate** (``state_interval`` k > 1): step 1 runs only every k steps (and on the first step
after a list rebuild); each adjacency slot q keeps the side force F_q,ref, plane distance
r_q,ref and a stiffness k_q of that pass, and in between the pair pass takes each side to
first order, F_q = max(F_q,ref - k_q (r_q - r_q,ref), 0), from the pair's current distance
(:func:`slot_force`, :func:`slot_stiffness`); the free radii, R_eq and areas stay those of the
last full pass. k = 1 is the exact scheme above, bit for bit.

The neighbour list is built with radii inflated by ``inflation`` (the free radius of a dense
particle exceeds R_p0, so it reaches neighbours farther than R_i + R_j); :func:`advance` stops
with ``WIDER_LIST`` when a particle's free radius nears its listed radius.
"""

import math

import numba
import numpy as np

from dem_contact import engine
from densecontact.numba_options import INLINE_OPTIONS, NUMBA_OPTIONS, PARALLEL_OPTIONS

from . import _step_kernels as step
from ._step_kernels import DT_TOO_LARGE, NON_FINITE, OK, REBUILD, STEP_TOO_LARGE

WIDER_LIST = 5
"""Status of :func:`advance`: a free radius reached ``LIST_MARGIN`` of its listed radius."""
LIST_MARGIN = 0.98
_SLOPE_STEP = 1e-7
"""Relative R_eq step of the finite difference dS/dR_eq."""


def adjacency(start, neighbours, n):
    """Both directions of the half list: (adj_start (n+1), adj_other, adj_pair) and the slots
    ``pair_slots`` (m, 2) of each pair in its row particle's and its column particle's rows."""
    m = neighbours.shape[0]
    rows = np.repeat(np.arange(n, dtype=np.int64), np.diff(start))
    counts = np.bincount(rows, minlength=n) + np.bincount(neighbours, minlength=n)
    adj_start = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    adj_other = np.empty(2 * m, dtype=np.int64)
    adj_pair = np.empty(2 * m, dtype=np.int64)
    pair_slots = np.empty((m, 2), dtype=np.int64)
    _fill_adjacency(start, neighbours, rows, adj_start, adj_other, adj_pair, pair_slots)
    return adj_start, adj_other, adj_pair, pair_slots


@numba.njit(**NUMBA_OPTIONS)
def _fill_adjacency(start, neighbours, rows, adj_start, adj_other, adj_pair, pair_slots):
    fill = adj_start[:-1].copy()
    for p in range(neighbours.shape[0]):
        i, j = rows[p], neighbours[p]
        adj_other[fill[i]], adj_pair[fill[i]], pair_slots[p, 0] = j, p, fill[i]
        fill[i] += 1
        adj_other[fill[j]], adj_pair[fill[j]], pair_slots[p, 1] = i, p, fill[j]
        fill[j] += 1


@numba.njit(**NUMBA_OPTIONS)
def _planes(s, radius, lengths, adj_start, adj_other, i, normals, distances):
    """Planes of particle i: unit normals towards its listed neighbours, radical-plane distances."""
    count = 0
    r_i = radius[i]
    sx, sy, sz = s[i, 0], s[i, 1], s[i, 2]
    lx, ly, lz = lengths[0], lengths[1], lengths[2]
    for q in range(adj_start[i], adj_start[i + 1]):
        j = adj_other[q]
        dx, dy, dz = step._separation_from(s, j, sx, sy, sz, lx, ly, lz)
        d = max(math.sqrt(dx * dx + dy * dy + dz * dz), 1e-12 * (r_i + radius[j]))
        normals[count, 0], normals[count, 1], normals[count, 2] = dx / d, dy / d, dz / d
        distances[count] = engine.radical_plane_distance(d, r_i, radius[j])
        count += 1
    return count


@numba.njit(**NUMBA_OPTIONS)
def _virial(forces, distances, count):
    total = 0.0
    for c in range(count):
        total += forces[c] * distances[c]
    return total


@numba.njit(**PARALLEL_OPTIONS)
def particle_pass(params, table, s, radius, req, free, slope, cell_volume, cell_open, lengths, adj_start, adj_other,
                  facet_slot, reference_slot, particle_blocks, refresh_cell, refresh_slope, max_planes, side_force,
                  side_area, pass_distance, side_stiffness, stiffness_scale, bulk_scale):
    """Step 1 of the module docstring: side forces, areas, plane distances and first-order
    stiffnesses (:func:`slot_stiffness`) per adjacency slot, free radii, the R_eq update. With
    ``refresh_cell`` the cells are rebuilt (their volumes, open flags, facet areas and the plane
    distances they were built at); otherwise each volume is carried forward to first order.
    Returns the largest free radius over its R_p0."""
    largest = 0.0
    for b in numba.prange(particle_blocks.shape[0] - 1):
        polygons, counts, scratch, bases, inner, areas, omegas, facets, strain = engine.particle_state_work(
            max_planes)
        normals = np.empty((max_planes, 3))
        distances = np.empty(max_planes)
        forces = np.empty(max_planes)
        for i in range(particle_blocks[b], particle_blocks[b + 1]):
            r_i = radius[i]
            first = adj_start[i]
            count = _planes(s, radius, lengths, adj_start, adj_other, i, normals, distances)
            if count == 0:
                free[i] = r_i
                continue
            if refresh_cell:
                volume, is_open = engine.particle_state_cell(normals, distances, count, polygons, counts, scratch,
                                                             bases, inner, facets)
                cell_volume[i], cell_open[i] = volume, is_open
                for c in range(count):
                    facet_slot[first + c], reference_slot[first + c] = facets[c], distances[c]
            volume = cell_volume[i]
            for c in range(count):
                facets[c] = facet_slot[first + c]
                volume += facets[c] * (distances[c] - reference_slot[first + c])
            radius_now, _, _ = engine.particle_state_forces(params, table, normals, distances, count, r_i, req[i],
                                                             free[i], volume, cell_open[i], facets, polygons, counts,
                                                             scratch, bases, inner, areas, omegas, strain, forces)
            virial = _virial(forces, distances, count)
            for c in range(count):
                side_force[first + c] = forces[c]
                side_area[first + c] = areas[c]
                pass_distance[first + c] = distances[c]
                side_stiffness[first + c] = slot_stiffness(forces[c], areas[c], distances[c], r_i, stiffness_scale,
                                                           bulk_scale)
            if refresh_slope and virial > 0.0:
                shifted = req[i] * (1.0 + _SLOPE_STEP)
                engine.particle_state_forces(params, table, normals, distances, count, r_i, shifted, radius_now,
                                             volume, cell_open[i], facets, polygons, counts, scratch, bases, inner,
                                             areas, omegas, strain, forces)
                slope[i] = max((_virial(forces, distances, count) - virial) / (shifted - req[i]), 0.0)
            if math.isfinite(radius_now):
                free[i] = radius_now
                largest = max(largest, radius_now / r_i)
            req[i] = engine.particle_state_radius_update(params, r_i, req[i], virial, slope[i] if virial > 0 else 0.0)
    return largest


@numba.njit(**INLINE_OPTIONS)
def slot_force(force, stiffness, distance, reference):
    """Side force [N] of a slot between full passes: F_ref - k (r - r_ref), floored at 0.

    ``force`` F_ref [N], ``stiffness`` k [N/m] and ``reference`` r_ref [m] are those of the last
    full pass; ``distance`` r [m] is the current radical-plane distance (M-38). A side without
    force at the pass stays without (the first-order model knows no new contact).
    """
    if force <= 0.0:
        return 0.0
    return max(force - stiffness * (distance - reference), 0.0)


@numba.njit(**INLINE_OPTIONS)
def slot_stiffness(force, area, distance, radius, stiffness_scale, bulk_scale):
    """First-order stiffness -dF/dr [N/m] of one side: 2 pi r F / A, at most :func:`_side_stiffness`.

    A contact of mean pressure p = F / A on the cap of a ball of fixed radius R has
    A = pi (R^2 - r^2), so dF/dr = -2 pi r p at fixed p; capped by the side's elastic stiffness
    2 E* a + kappa A^2 / V_p0, so that the time-step bookkeeping of :func:`_pair_rows` bounds it.
    0 without force or area.
    """
    if force <= 0.0 or area <= 0.0:
        return 0.0
    return min(2.0 * math.pi * distance * force / area, _side_stiffness(area, radius, stiffness_scale, bulk_scale))


@numba.njit(**INLINE_OPTIONS)
def _slot_pair(d, r_i, r_j, q_i, q_j, side_force, side_stiffness, pass_distance):
    """(F_n, dF_n/dd) of a pair at centre distance ``d`` from its two slots' first-order models."""
    plane_i = engine.radical_plane_distance(d, r_i, r_j)
    plane_j = engine.radical_plane_distance(d, r_j, r_i)
    f_i = slot_force(side_force[q_i], side_stiffness[q_i], plane_i, pass_distance[q_i])
    f_j = slot_force(side_force[q_j], side_stiffness[q_j], plane_j, pass_distance[q_j])
    lever = 0.5 * (r_i * r_i - r_j * r_j) / (d * d)  # d r_i / dd = 1/2 - lever, d r_j / dd = 1/2 + lever
    tangent = 0.5 * (side_stiffness[q_i] * abs(0.5 - lever) + side_stiffness[q_j] * abs(0.5 + lever))
    return 0.5 * (f_i + f_j), tangent


@numba.njit(**NUMBA_OPTIONS)
def _pair_rows(s, radius, lengths, start, neighbours, pair_slots, side_force, side_area, pass_distance,
               side_stiffness, multirate, carried, stiffness_scale, bulk_scale, lo, hi, contact_force, forces,
               stiffness):
    """Rows lo..hi of step 2. With ``carried`` the sides come from :func:`_slot_pair`; with
    ``multirate`` the stiffness of a contact is the larger of the two sides' in series and the
    tangent of their first-order models (which the steps between full passes integrate)."""
    lx, ly, lz = lengths[0], lengths[1], lengths[2]
    for i in range(lo, hi):
        fx = fy = fz = 0.0
        k_sum = 0.0
        sx, sy, sz = s[i, 0], s[i, 1], s[i, 2]
        for p in range(start[i], start[i + 1]):
            q_i, q_j = pair_slots[p, 0], pair_slots[p, 1]
            j = neighbours[p]
            tangent = 0.0
            if carried:
                dx, dy, dz = step._separation_from(s, j, sx, sy, sz, lx, ly, lz)
                d = max(math.sqrt(dx * dx + dy * dy + dz * dz), 1e-12 * (radius[i] + radius[j]))  # as _planes
                f_n, tangent = _slot_pair(d, radius[i], radius[j], q_i, q_j, side_force, side_stiffness,
                                          pass_distance)
            else:
                f_n = 0.5 * (side_force[q_i] + side_force[q_j])
            contact_force[p] = f_n
            if f_n <= 0.0:
                continue
            if not carried:
                dx, dy, dz = step._separation_from(s, j, sx, sy, sz, lx, ly, lz)
                d = math.sqrt(dx * dx + dy * dy + dz * dz)
                if multirate:
                    tangent = _slot_pair(d, radius[i], radius[j], q_i, q_j, side_force, side_stiffness,
                                         pass_distance)[1]
            gx, gy, gz = f_n * dx / d, f_n * dy / d, f_n * dz / d
            fx -= gx
            fy -= gy
            fz -= gz
            forces[j, 0] += gx
            forces[j, 1] += gy
            forces[j, 2] += gz
            k_i = _side_stiffness(side_area[q_i], radius[i], stiffness_scale, bulk_scale)
            k_j = _side_stiffness(side_area[q_j], radius[j], stiffness_scale, bulk_scale)
            k_c = k_i * k_j / (k_i + k_j) if k_i > 0.0 and k_j > 0.0 else max(k_i, k_j)
            if multirate:
                k_c = max(k_c, tangent)
            k_sum += k_c
            stiffness[j] += k_c
        forces[i, 0] += fx
        forces[i, 1] += fy
        forces[i, 2] += fz
        stiffness[i] += k_sum


@numba.njit(**NUMBA_OPTIONS)
def _side_stiffness(area, radius, stiffness_scale, bulk_scale):
    """2 E* a + kappa A^2 / V_p0 of one contact side (``stiffness_scale`` = 2 E*, ``bulk_scale`` = kappa)."""
    return stiffness_scale * math.sqrt(area / math.pi) + bulk_scale * area * area / (4.0 * math.pi * radius**3 / 3.0)


@numba.njit(**PARALLEL_OPTIONS)
def pair_pass(s, radius, lengths, start, neighbours, blocks, pair_slots, side_force, side_area, pass_distance,
              side_stiffness, multirate, carried, stiffness_scale, bulk_scale, contact_force, force_parts,
              stiffness_parts):
    """Step 2 of the module docstring, per row block into its own force and stiffness parts
    (``multirate``, ``carried``: :func:`_pair_rows`)."""
    for b in numba.prange(blocks.shape[0] - 1):
        _pair_rows(s, radius, lengths, start, neighbours, pair_slots, side_force, side_area, pass_distance,
                   side_stiffness, multirate, carried, stiffness_scale, bulk_scale, blocks[b], blocks[b + 1],
                   contact_force, force_parts[b], stiffness_parts[b])


@numba.njit(**NUMBA_OPTIONS)
def advance(n_steps, forces_pending, params, table, s, u, acc, radius, req, free, slope, cell_volume, cell_open,
            mass, lengths, rates, start, neighbours, blocks, adj_start, adj_other, pair_slots, facet_slot,
            reference_slot, particle_blocks, max_planes, side_force, side_area, pass_distance, side_stiffness,
            contact_force, stiffness_scale, bulk_scale, local_damping, force, force_parts, stiffness_parts, s_build,
            lengths_build, skin, list_reach, inflation, state_interval, slope_interval, cell_interval, step_count,
            cell_fresh, largest, dt, dt_max, dt_safety, adaptive):
    """:func:`dem_mini._step_kernels.advance` for the particle-state law (frictionless, no dashpot).

    The per-particle pass runs on the steps that are multiples of ``state_interval`` and whenever
    ``cell_fresh`` is False (after a list rebuild); the steps between carry the sides to first
    order (module docstring). A pass rebuilds the cells on the first pass of every
    ``cell_interval`` steps (step % cell_interval < state_interval: every ``cell_interval`` steps
    for ``state_interval`` = 1, every pass once ``state_interval`` >= ``cell_interval``) and
    whenever ``cell_fresh`` is False; the dS/dR_eq refresh likewise every ``slope_interval``
    steps. ``largest`` is the largest free radius / R_p0 of the last pass. Returns (steps,
    status, dt, elapsed, max_i K_i/m_i, largest free radius / R_p0); the status ``WIDER_LIST``
    asks for a list with a larger ``inflation``.
    """
    steps = 0
    elapsed = 0.0
    max_km = 0.0
    pending = forces_pending
    max_step2 = (0.5 * skin) ** 2
    empty_vectors = np.zeros((0, 3))
    empty = np.zeros(0)
    empty_parts = np.zeros((force_parts.shape[0], 0, 3))
    multirate = state_interval > 1
    while True:
        if pending:
            now = step_count + steps
            full = not cell_fresh or now % state_interval == 0
            if full:
                refresh = now % slope_interval < state_interval
                rebuild_cells = not cell_fresh or now % cell_interval < state_interval
                cell_fresh = True
                largest = particle_pass(params, table, s, radius, req, free, slope, cell_volume, cell_open, lengths,
                                        adj_start, adj_other, facet_slot, reference_slot, particle_blocks,
                                        rebuild_cells, refresh, max_planes, side_force, side_area, pass_distance,
                                        side_stiffness, stiffness_scale, bulk_scale)
            pair_pass(s, radius, lengths, start, neighbours, blocks, pair_slots, side_force, side_area, pass_distance,
                      side_stiffness, multirate, not full, stiffness_scale, bulk_scale, contact_force, force_parts,
                      stiffness_parts)
            max_km, bad = step.kick(u, acc, force, force_parts, stiffness_parts, mass, empty_vectors, empty_vectors,
                                    empty_vectors, empty_parts, empty, local_damping, dt, steps == n_steps)
            pending = False
            if bad > 0:
                return steps, NON_FINITE, dt, elapsed, max_km, largest
            bound = math.sqrt(2.0 / max_km) if max_km > 0.0 else math.inf
            if adaptive:
                dt = min(dt_max, dt_safety * bound)
            elif dt > bound:
                return steps, DT_TOO_LARGE, dt, elapsed, max_km, largest
            if largest > LIST_MARGIN * inflation:
                return steps, WIDER_LIST, dt, elapsed, max_km, largest
        if steps == n_steps:
            return steps, OK, dt, elapsed, max_km, largest
        shrink = 1.0
        for k in range(3):
            lengths[k] *= math.exp(-rates[k] * dt)
            shrink = min(shrink, lengths[k] / lengths_build[k])
        max_disp2, step2 = step.kick_drift(s, u, acc, empty_vectors, empty_vectors, lengths, s_build, dt)
        steps += 1
        elapsed += dt
        pending = True
        if step2 > max_step2:
            return steps, STEP_TOO_LARGE, dt, elapsed, max_km, largest
        if 2.0 * math.sqrt(max_disp2) + max(0.0, 1.0 - shrink) * list_reach > skin:
            return steps, REBUILD, dt, elapsed, max_km, largest
