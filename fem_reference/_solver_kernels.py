"""Kernels of the explicit solver: central differences, rollers, rigid plane walls, energies.

One step n (docs/fem.md §3), given u^n, v^(n−½) and the element forces at u^n:

    v_free = [(1 − c Δt̄/2) v^(n−½) − Δt̄ f_int/m] / (1 + c Δt̄/2),   Δt̄ = ½(Δt^(n−½) + Δt^(n+½))
    roller dof (X_k = 0):   v = 0
    walls k (n_k·x = d_k):  v^(n+½) = the velocity closest to v_free (in the node's free dofs) with
                            n_k·(x^n + Δt v) ≤ d_k(t^(n+1)) for every wall (contact: the equality)
    u^(n+1) = u^n + Δt v^(n+½)

An axis wall (n = e_a) that a node reaches sets that one component, v_a = (d − X_a − u_a)/Δt; a
node that reaches only axis walls is done there (the walls are orthogonal). Where a wall with
another normal is involved, the velocity is the Euclidean projection of v_free onto the polyhedron
of the walls in the node's free dofs (:func:`project_onto_walls`: lumped masses make the mass
metric Euclidean). :func:`node_pass` is the step where every wall is an axis wall (the
simple-cubic scenes: the arithmetic of the code before other normals existed, so their histories
are unchanged bit for bit), :func:`node_pass_oblique` the general one; ``advance`` picks one per
run. The constraint force on a node is f_c = m (v − v_free)(1/Δt̄ + c/2), and every
energy increment uses the mean velocity v̄ = ½(v^(n−½) + v^(n+½)): ΔW_ext = Δt̄ f_c·v̄,
ΔW_int = Δt̄ f_int·v̄, ΔD = Δt̄ c m v̄², so that ½ m v² at the half steps closes exactly.

Wall forces and symmetry-plane reactions are needed at outputs only: :func:`wall_totals` computes
them after a chunk from the last step's element forces and contact flags.
"""

import math

import numba
import numpy as np

from densecontact.numba_options import NUMBA_OPTIONS, PARALLEL_OPTIONS

from ._element_kernels import element_pass, node_force
from .walls import body_damping, wall_distances

OK, INVERTED, NON_FINITE = 0, 1, 2

# Layout of the ``totals`` array filled by every node pass (values of the last step).
KINETIC_CROSS, KINETIC_HALF = 0, 1
LAST_WORK = 2  # the last step's increments of the three running sums below
N_TOTALS = 5
# Layout of the running ``work`` sums.
EXTERNAL_WORK, INTERNAL_WORK, DAMPING_WORK = 0, 1, 2

_MAX_ACTIVE = 3  # walls a node can be held by at once (three independent planes fix a point)
_TOLERANCE = 1e-12  # relative, on the velocity scale of a node's constraints
_FALLBACK_SWEEPS = 64


@numba.njit(**NUMBA_OPTIONS)
def _masked_dot(normals, i, j, f0, f1, f2):
    """(P n_i)·(P n_j) with P the projection onto the free dofs (f_a = 1: dof a on a roller)."""
    total = 0.0
    if not f0:
        total += normals[i, 0] * normals[j, 0]
    if not f1:
        total += normals[i, 1] * normals[j, 1]
    if not f2:
        total += normals[i, 2] * normals[j, 2]
    return total


@numba.njit(**NUMBA_OPTIONS)
def _solve_small(size, g00, g01, g02, g11, g12, g22, r0, r1, r2):
    """Solve the symmetric system G λ = r of ``size`` 1, 2 or 3 by Cramer's rule; (ok, λ0, λ1, λ2),
    ok False where G is singular to round-off (dependent constraints)."""
    if size == 1:
        if not g00 > 0.0:
            return False, 0.0, 0.0, 0.0
        return True, r0 / g00, 0.0, 0.0
    if size == 2:
        det = g00 * g11 - g01 * g01
        if not det > 1e-12 * g00 * g11:
            return False, 0.0, 0.0, 0.0
        return True, (r0 * g11 - g01 * r1) / det, (g00 * r1 - g01 * r0) / det, 0.0
    c00 = g11 * g22 - g12 * g12
    c01 = g02 * g12 - g01 * g22
    c02 = g01 * g12 - g02 * g11
    det = g00 * c00 + g01 * c01 + g02 * c02
    if not det > 1e-12 * g00 * g11 * g22:
        return False, 0.0, 0.0, 0.0
    c11 = g00 * g22 - g02 * g02
    c12 = g01 * g02 - g00 * g12
    c22 = g00 * g11 - g01 * g01
    return (True, (c00 * r0 + c01 * r1 + c02 * r2) / det, (c01 * r0 + c11 * r1 + c12 * r2) / det,
            (c02 * r0 + c12 * r1 + c22 * r2) / det)


@numba.njit(**NUMBA_OPTIONS)
def _subset_walls(subset, n_walls):
    """The (up to three) wall indices of the bit mask ``subset`` and their count."""
    i0 = i1 = i2 = -1
    count = 0
    for k in range(n_walls):
        if subset >> k & 1:
            if count == 0:
                i0 = k
            elif count == 1:
                i1 = k
            elif count == 2:
                i2 = k
            count += 1
    return count, i0, i1, i2


@numba.njit(**NUMBA_OPTIONS)
def _gram(normals, count, i0, i1, i2, f0, f1, f2):
    """Upper triangle (g00, g01, g02, g11, g12, g22) of the Gram matrix of the masked normals of
    walls i0, i1, i2 (the first ``count`` of them; unused entries 0)."""
    g00 = _masked_dot(normals, i0, i0, f0, f1, f2)
    g01 = g02 = g11 = g12 = g22 = 0.0
    if count >= 2:
        g01 = _masked_dot(normals, i0, i1, f0, f1, f2)
        g11 = _masked_dot(normals, i1, i1, f0, f1, f2)
    if count == 3:
        g02 = _masked_dot(normals, i0, i2, f0, f1, f2)
        g12 = _masked_dot(normals, i1, i2, f0, f1, f2)
        g22 = _masked_dot(normals, i2, i2, f0, f1, f2)
    return g00, g01, g02, g11, g12, g22


@numba.njit(**NUMBA_OPTIONS)
def _dot(normals, k, y0, y1, y2):
    """n_k·y."""
    return normals[k, 0] * y0 + normals[k, 1] * y1 + normals[k, 2] * y2


@numba.njit(**NUMBA_OPTIONS)
def split_onto_normals(normals, subset, f0, f1, f2, y0, y1, y2):
    """Coefficients μ (per wall of ``subset``, in wall order) of the least-squares split of the
    vector y (free dofs only) onto the walls' masked normals: (P N)ᵀ(P N) μ = (P N)ᵀ y; (ok, μ0, μ1, μ2)."""
    count, i0, i1, i2 = _subset_walls(subset, normals.shape[0])
    if count == 0 or count > _MAX_ACTIVE:
        return False, 0.0, 0.0, 0.0
    y0 = 0.0 if f0 else y0
    y1 = 0.0 if f1 else y1
    y2 = 0.0 if f2 else y2
    r0 = _dot(normals, i0, y0, y1, y2)
    r1 = _dot(normals, i1, y0, y1, y2) if count >= 2 else 0.0
    r2 = _dot(normals, i2, y0, y1, y2) if count == 3 else 0.0
    g00, g01, g02, g11, g12, g22 = _gram(normals, count, i0, i1, i2, f0, f1, f2)
    return _solve_small(count, g00, g01, g02, g11, g12, g22, r0, r1, r2)


@numba.njit(**NUMBA_OPTIONS)
def _violated(normals, k, x0, x1, x2, v0, v1, v2, dt, distance, tolerance):
    """n_k·(x + Δt v) > d_k (beyond the tolerance, a velocity)."""
    return _dot(normals, k, x0, x1, x2) + dt * (_dot(normals, k, v0, v1, v2) - tolerance) > distance


@numba.njit(**NUMBA_OPTIONS)
def _excess(normals, distances, k, dt, x0, x1, x2, y0, y1, y2):
    """(n_k·(x + Δt y) − d_k)/Δt: the normal velocity wall k must take off y."""
    return (_dot(normals, k, x0, x1, x2) - distances[k]) / dt + _dot(normals, k, y0, y1, y2)


@numba.njit(**NUMBA_OPTIONS)
def _active_set_velocity(normals, distances, dt, x0, x1, x2, y0, y1, y2, f0, f1, f2, subset, tolerance):
    """v = y − Σ λ_k P n_k with the walls of ``subset`` as equalities; (ok, v0, v1, v2), ok False
    where their normals are dependent or a λ < 0 (a wall would pull)."""
    count, i0, i1, i2 = _subset_walls(subset, normals.shape[0])
    r0 = _excess(normals, distances, i0, dt, x0, x1, x2, y0, y1, y2)
    r1 = _excess(normals, distances, i1, dt, x0, x1, x2, y0, y1, y2) if count >= 2 else 0.0
    r2 = _excess(normals, distances, i2, dt, x0, x1, x2, y0, y1, y2) if count == 3 else 0.0
    g00, g01, g02, g11, g12, g22 = _gram(normals, count, i0, i1, i2, f0, f1, f2)
    ok, l0, l1, l2 = _solve_small(count, g00, g01, g02, g11, g12, g22, r0, r1, r2)
    if not (ok and l0 >= -tolerance and l1 >= -tolerance and l2 >= -tolerance):
        return False, y0, y1, y2
    v0, v1, v2 = y0, y1, y2
    for a in range(count):
        k = i0 if a == 0 else (i1 if a == 1 else i2)
        lam = l0 if a == 0 else (l1 if a == 1 else l2)
        if not f0:
            v0 -= lam * normals[k, 0]
        if not f1:
            v1 -= lam * normals[k, 1]
        if not f2:
            v2 -= lam * normals[k, 2]
    return True, v0, v1, v2


@numba.njit(**NUMBA_OPTIONS)
def project_onto_walls(normals, distances, dt, x0, x1, x2, w0, w1, w2, f0, f1, f2, candidates):
    """The velocity closest to w = v_free (free dofs only; f_a = 1 fixes dof a at 0) with
    n_k·(x + Δt v) ≤ d_k for every wall k, and the bit mask of the walls that hold it.

    Exact active-set solution of the small quadratic program: for the walls ``candidates`` (those
    w violates), every subset of up to three walls is tried as the active set — v = w − Σ λ_k P n_k
    with the active constraints as equalities — and the first with λ ≥ 0 that satisfies the other
    candidates is the projection onto their polyhedron (KKT conditions of a convex problem); walls
    it then violates join the candidates and the search repeats (at most once per wall). Degenerate
    geometry (no subset qualifies to round-off) falls back to cyclic projections onto the violated
    walls.
    """
    n_walls = normals.shape[0]
    y0 = 0.0 if f0 else w0
    y1 = 0.0 if f1 else w1
    y2 = 0.0 if f2 else w2
    scale = abs(y0) + abs(y1) + abs(y2)
    for k in range(n_walls):
        if candidates >> k & 1:
            scale += abs(_excess(normals, distances, k, dt, x0, x1, x2, 0.0, 0.0, 0.0))
    tolerance = _TOLERANCE * scale
    v0, v1, v2, held = y0, y1, y2, 0
    for _ in range(n_walls):
        found = False
        for size in range(1, _MAX_ACTIVE + 1):
            subset = candidates
            while subset > 0 and not found:
                if _subset_walls(subset, n_walls)[0] == size:
                    ok, u0, u1, u2 = _active_set_velocity(normals, distances, dt, x0, x1, x2, y0, y1, y2,
                                                          f0, f1, f2, subset, tolerance)
                    if ok:
                        feasible = True
                        for k in range(n_walls):
                            if (candidates >> k & 1 and not subset >> k & 1
                                    and _violated(normals, k, x0, x1, x2, u0, u1, u2, dt, distances[k], tolerance)):
                                feasible = False
                        if feasible:
                            found, v0, v1, v2, held = True, u0, u1, u2, subset
                subset = (subset - 1) & candidates
            if found:
                break
        if not found:
            return _cyclic_projection(normals, distances, dt, x0, x1, x2, y0, y1, y2, f0, f1, f2)
        newly = 0
        for k in range(n_walls):
            if not candidates >> k & 1 and _violated(normals, k, x0, x1, x2, v0, v1, v2, dt, distances[k], tolerance):
                newly |= 1 << k
        if newly == 0:
            return v0, v1, v2, held
        candidates |= newly
    return v0, v1, v2, held


@numba.njit(**NUMBA_OPTIONS)
def _cyclic_projection(normals, distances, dt, x0, x1, x2, v0, v1, v2, f0, f1, f2):
    """Fallback of :func:`project_onto_walls`: project onto each violated wall in turn."""
    held = 0
    for _ in range(_FALLBACK_SWEEPS):
        moved = False
        for k in range(normals.shape[0]):
            if _violated(normals, k, x0, x1, x2, v0, v1, v2, dt, distances[k], 0.0):
                size = _masked_dot(normals, k, k, f0, f1, f2)
                if size > 0.0:
                    step = _excess(normals, distances, k, dt, x0, x1, x2, v0, v1, v2) / size
                    v0 -= 0.0 if f0 else step * normals[k, 0]
                    v1 -= 0.0 if f1 else step * normals[k, 1]
                    v2 -= 0.0 if f2 else step * normals[k, 2]
                    held |= 1 << k
                    moved = True
        if not moved:
            break
    return v0, v1, v2, held


@numba.njit(**PARALLEL_OPTIONS)
def node_pass(
    element_forces, node_offsets, node_slots, masses, fixed, reference, displacement, velocity,
    contact, axis_walls, distances, damping, dt, dt_mean, totals, work,
):
    """Advance all nodes by one step where every wall is an axis wall (module docstring); returns
    the number of non-finite dofs.

    ``axis_walls[a]`` is the index of the wall with normal e_a (−1: none); ``contact[node, k]`` is
    set to 1 where wall k holds the node in this step, else 0. ``totals`` receives
    ½ Σ m v^(n−½)·v^(n+½), ½ Σ m (v^(n+½))² and this step's work increments; ``work`` accumulates
    W_ext, W_int and the damping dissipation. An increment covers t^(n−½) … t^(n+½).
    """
    kinetic_cross = kinetic_half = 0.0
    external = internal = dissipated = 0.0
    bad = 0
    shrink = 1.0 - 0.5 * damping * dt_mean
    grow = 1.0 / (1.0 + 0.5 * damping * dt_mean)
    impulse = 1.0 / dt_mean + 0.5 * damping
    for node in numba.prange(masses.shape[0]):
        m = masses[node]
        fx = fy = fz = 0.0
        for slot in node_slots[node_offsets[node]:node_offsets[node + 1]]:  # node_force inline: no call per node
            fx += element_forces[slot, 0]
            fy += element_forces[slot, 1]
            fz += element_forces[slot, 2]
        for axis in range(3):  # the per-dof update as in node_pass_oblique, inline: this is the hot loop
            f = fx if axis == 0 else (fy if axis == 1 else fz)
            old = velocity[node, axis]
            if fixed[node, axis]:
                new = 0.0
            else:
                free = (shrink * old - dt_mean * f / m) * grow
                new = free
                k = axis_walls[axis]
                if k >= 0:
                    u = displacement[node, axis]
                    if reference[node, axis] + u + dt * free > distances[k]:
                        new = (distances[k] - reference[node, axis] - u) / dt
                        contact[node, k] = 1
                        external += dt_mean * m * (new - free) * impulse * 0.5 * (old + new)
                    else:
                        contact[node, k] = 0
            mean = 0.5 * (old + new)
            internal += dt_mean * f * mean
            dissipated += dt_mean * damping * m * mean * mean
            kinetic_cross += 0.5 * m * old * new
            kinetic_half += 0.5 * m * new * new
            velocity[node, axis] = new
            displacement[node, axis] += dt * new
            if not abs(displacement[node, axis]) < math.inf or not abs(new) < math.inf:
                bad += 1
    _store_totals(totals, work, kinetic_cross, kinetic_half, external, internal, dissipated)
    return bad


@numba.njit(**PARALLEL_OPTIONS)
def node_pass_oblique(
    element_forces, node_offsets, node_slots, masses, fixed, reference, displacement, velocity,
    contact, normals, axes, distances, damping, dt, dt_mean, totals, work,
):
    """:func:`node_pass` with walls of any normal (``axes[k]``: the axis of an axis wall, −1 for
    another normal). A node whose predicted position x + Δt v lies closer to the centre than the
    nearest wall (of the oblique ones) cannot reach any wall (any oblique wall): n·p ≤ |p|."""
    n_walls = normals.shape[0]
    kinetic_cross = kinetic_half = 0.0
    external = internal = dissipated = 0.0
    bad = 0
    shrink = 1.0 - 0.5 * damping * dt_mean
    grow = 1.0 / (1.0 + 0.5 * damping * dt_mean)
    impulse = 1.0 / dt_mean + 0.5 * damping
    closest = oblique = math.inf
    for k in range(n_walls):
        closest = min(closest, distances[k])
        if axes[k] < 0:
            oblique = min(oblique, distances[k])
    closest, oblique = (1.0 - 1e-9) * closest * closest, (1.0 - 1e-9) * oblique * oblique  # squared, safe
    for node in numba.prange(masses.shape[0]):
        m = masses[node]
        fx = fy = fz = 0.0
        for slot in node_slots[node_offsets[node]:node_offsets[node + 1]]:  # node_force inline: no call per node
            fx += element_forces[slot, 0]
            fy += element_forces[slot, 1]
            fz += element_forces[slot, 2]
        f0, f1, f2 = fixed[node, 0], fixed[node, 1], fixed[node, 2]
        w0 = 0.0 if f0 else (shrink * velocity[node, 0] - dt_mean * fx / m) * grow
        w1 = 0.0 if f1 else (shrink * velocity[node, 1] - dt_mean * fy / m) * grow
        w2 = 0.0 if f2 else (shrink * velocity[node, 2] - dt_mean * fz / m) * grow
        x0 = reference[node, 0] + displacement[node, 0]
        x1 = reference[node, 1] + displacement[node, 1]
        x2 = reference[node, 2] + displacement[node, 2]
        v0, v1, v2 = w0, w1, w2
        q0, q1, q2 = x0 + dt * w0, x1 + dt * w1, x2 + dt * w2
        if q0 * q0 + q1 * q1 + q2 * q2 < closest:
            for k in range(n_walls):
                if contact[node, k]:
                    contact[node, k] = 0
        else:
            for k in range(n_walls):  # axis walls: one component each
                a = axes[k]
                if a < 0:
                    contact[node, k] = 0
                elif not fixed[node, a]:
                    predicted = w0 if a == 0 else (w1 if a == 1 else w2)
                    u = displacement[node, a]
                    if reference[node, a] + u + dt * predicted > distances[k]:
                        on_wall = (distances[k] - reference[node, a] - u) / dt
                        contact[node, k] = 1
                        if a == 0:
                            v0 = on_wall
                        elif a == 1:
                            v1 = on_wall
                        else:
                            v2 = on_wall
                    else:
                        contact[node, k] = 0
            p0, p1, p2 = x0 + dt * v0, x1 + dt * v1, x2 + dt * v2
            if p0 * p0 + p1 * p1 + p2 * p2 >= oblique:
                reached = 0
                for k in range(n_walls):
                    if axes[k] < 0 and _violated(normals, k, x0, x1, x2, v0, v1, v2, dt, distances[k], 0.0):
                        reached |= 1 << k
                if reached:  # the walls the node reaches, axis walls included: the joint projection
                    for k in range(n_walls):
                        if contact[node, k] or (axes[k] < 0 and _violated(
                                normals, k, x0, x1, x2, w0, w1, w2, dt, distances[k], 0.0)):
                            reached |= 1 << k
                    v0, v1, v2, holding = project_onto_walls(normals, distances, dt, x0, x1, x2, w0, w1, w2,
                                                             f0, f1, f2, reached)
                    for k in range(n_walls):
                        contact[node, k] = holding >> k & 1
        for axis in range(3):
            f = fx if axis == 0 else (fy if axis == 1 else fz)
            old = velocity[node, axis]
            free = w0 if axis == 0 else (w1 if axis == 1 else w2)
            new = v0 if axis == 0 else (v1 if axis == 1 else v2)
            if new != free:
                external += dt_mean * m * (new - free) * impulse * 0.5 * (old + new)
            mean = 0.5 * (old + new)
            internal += dt_mean * f * mean
            dissipated += dt_mean * damping * m * mean * mean
            kinetic_cross += 0.5 * m * old * new
            kinetic_half += 0.5 * m * new * new
            velocity[node, axis] = new
            displacement[node, axis] += dt * new
            if not abs(displacement[node, axis]) < math.inf or not abs(new) < math.inf:
                bad += 1
    _store_totals(totals, work, kinetic_cross, kinetic_half, external, internal, dissipated)
    return bad


@numba.njit(**NUMBA_OPTIONS)
def _store_totals(totals, work, kinetic_cross, kinetic_half, external, internal, dissipated):
    totals[KINETIC_CROSS], totals[KINETIC_HALF] = kinetic_cross, kinetic_half
    totals[LAST_WORK + EXTERNAL_WORK] = external
    totals[LAST_WORK + INTERNAL_WORK] = internal
    totals[LAST_WORK + DAMPING_WORK] = dissipated
    work[EXTERNAL_WORK] += external
    work[INTERNAL_WORK] += internal
    work[DAMPING_WORK] += dissipated


@numba.njit(**NUMBA_OPTIONS)
def wall_totals(element_forces, node_offsets, node_slots, fixed, contact, normals, axes, force, reaction, count):
    """Wall forces, symmetry-plane reactions and contact counts of the last node pass.

    For a node held by walls S, the wall force of each is its share μ_k of the node's internal
    force f: −f = Σ_k μ_k P n_k in the free dofs (least squares; an axis wall alone: μ = −f_a), so
    that F_k = Σ μ_k is compressive > 0 and, at equilibrium, equals the constraint force. A roller
    dof a reacts with f_a + Σ_k μ_k n_k,a (the walls' share of that component), compressive > 0.
    Writes ``force`` (n_walls,), ``reaction`` (3,) and ``count`` (n_walls,).
    """
    n_walls = normals.shape[0]
    force[:] = 0.0
    count[:] = 0.0
    reaction[:] = 0.0
    for node in range(contact.shape[0]):
        f0, f1, f2 = fixed[node, 0], fixed[node, 1], fixed[node, 2]
        held = 0
        oblique = False
        for k in range(n_walls):
            if contact[node, k]:
                held |= 1 << k
                oblique = oblique or axes[k] < 0
        if held == 0 and not (f0 or f1 or f2):
            continue
        fx, fy, fz = node_force(element_forces, node_offsets, node_slots, node)
        r0 = fx if f0 else 0.0
        r1 = fy if f1 else 0.0
        r2 = fz if f2 else 0.0
        if held and not oblique:
            for k in range(n_walls):
                if held >> k & 1:
                    a = axes[k]
                    force[k] += -(fx if a == 0 else (fy if a == 1 else fz))
                    count[k] += 1.0
        elif held:
            ok, m0, m1, m2 = split_onto_normals(normals, held, f0, f1, f2, -fx, -fy, -fz)
            mu = (m0, m1, m2)
            slot = 0
            for k in range(n_walls):
                if held >> k & 1:
                    if ok:
                        share = mu[slot]
                    else:  # dependent normals: each wall its own normal component
                        size = _masked_dot(normals, k, k, f0, f1, f2)
                        share = -_dot(normals, k, 0.0 if f0 else fx, 0.0 if f1 else fy,
                                      0.0 if f2 else fz) / size if size > 0.0 else 0.0
                    force[k] += share
                    count[k] += 1.0
                    if axes[k] < 0:
                        r0 += share * normals[k, 0] if f0 else 0.0
                        r1 += share * normals[k, 1] if f1 else 0.0
                        r2 += share * normals[k, 2] if f2 else 0.0
                    slot += 1
        if f0:
            reaction[0] += r0
        if f1:
            reaction[1] += r1
        if f2:
            reaction[2] += r2


def advance(
    n_steps, clock, fundamental_frequency,
    displacement, velocity, contact, masses, fixed, node_offsets, node_slots,
    reference, connectivity, gradients, stabilisation_vectors, frames, offsets, geometry,
    plastic_metric, plastic_strain, material, hourglass_moduli, volumetric,
    element_forces, element_energies,
    normals, axes, axis_walls, n_oblique, schedule_offsets, schedule_times, schedule_positions,
    schedule_profiles, schedule_damping, totals, work,
):
    """Run ``n_steps`` steps: element forces at u^n, then the node pass to u^(n+1).

    A Python loop over the two parallel kernels (one jitted loop around them took a minute to
    compile; the dispatch costs ~20 µs a step, against ~15 ms a step on the paper mesh).
    ``clock`` = [t^n, Δt, Δt of the previous step] is updated in place. The last step's element
    pass also fills ``element_energies``. Returns (status, steps done); on a status other than OK
    the state is that of the failing step.
    """
    flat_forces = element_forces.reshape(-1, 3)
    distances = np.empty(normals.shape[0])
    dt = clock[1]
    for step in range(n_steps):
        time = clock[0]
        bad = element_pass(
            reference, displacement, connectivity, gradients, stabilisation_vectors, frames, offsets,
            geometry, plastic_metric, plastic_strain, material, hourglass_moduli, volumetric,
            True, element_forces, element_energies, step == n_steps - 1,
        )
        if bad:
            return INVERTED, step
        wall_distances(time + dt, schedule_offsets, schedule_times, schedule_positions, schedule_profiles, distances)
        ratio = body_damping(time + 0.5 * dt, schedule_offsets, schedule_times, schedule_damping)
        dt_mean = 0.5 * (clock[2] + dt)
        if n_oblique == 0:
            bad = node_pass(
                flat_forces, node_offsets, node_slots, masses, fixed, reference, displacement,
                velocity, contact, axis_walls, distances, 2.0 * ratio * fundamental_frequency,
                dt, dt_mean, totals, work,
            )
        else:
            bad = node_pass_oblique(
                flat_forces, node_offsets, node_slots, masses, fixed, reference, displacement,
                velocity, contact, normals, axes, distances,
                2.0 * ratio * fundamental_frequency, dt, dt_mean, totals, work,
            )
        clock[0] = time + dt
        clock[2] = dt
        if bad:
            return NON_FINITE, step
    return OK, n_steps
