"""Kernels of the multi-particle FEM: penalty node-to-surface contact in a periodic cell.

Contact (docs/fem.md §7.3). Every surface node s (a *slave*) of particle p is tested against the
surface quadrilaterals (*master faces*) of every particle q and of its periodic images, q = p
included for images other than the cell itself: two passes, since every surface node is a slave
and every surface face a master. A face is the bilinear patch

    x(ξ, η) = c + ξ e1 + η e2 + ξη e3,   (ξ, η) ∈ [−1, 1]²,

with c, e1, e2, e3 from its four nodes (outward-ordered: e1 × e2 points out). The nearest point
x* = x(ξ*, η*) of the face to the slave position y is the closest point of the patch clipped to
the square (:func:`nearest_point`): Newton's method on r·x_ξ = r·x_η = 0 (r = y − x) inside, the
four straight edges otherwise. Its signed distance is g = ±|r|, negative where r·n < 0 for the
face's unit outward normal n = x_ξ × x_η / |x_ξ × x_η| at (ξ*, η*); the contact normal is r/g (n
itself inside the face). Per slave and per master particle image only the nearest face counts,
or the t faces that tie with it (the slave equally close to the faces around a vertex or an
edge: each then acts with weight w = 1/t); the slave penetrates that master if every such face
has −d < g < 0 (d the search depth). So a slave behind a concave edge of the master, whose
projection falls on neither face, still touches it at the edge, and the contact energy is
continuous as the slave slides across edges. The penalty energy and forces of a hit are

    E_c = ½ w k_s g²,   F_s = −w k_s g n (on the slave),   −N_a(ξ*, η*) F_s (on master node a),

the exact gradient of E_c at the nearest point (|r|² is stationary in ξ, η there, or ξ*, η* sit
on the fixed bounds of the square). F_s and the master forces lie on one line, so the pair
conserves linear and angular momentum.

Search: the face centroids, wrapped into the cell, are sorted into bins no smaller than the reach
(largest face circumradius + 2d); a slave looks into its own and the 26 neighbouring bins (fewer
where the cell has fewer than three bins along an axis), and takes each face at the periodic image
nearest to it. That is exact while every cell length exceeds twice the reach (checked by the
caller).

Hits (``hit_face`` ≥ 0) are stored per slave, at most :data:`MAX_HITS`; the caller turns them into
nodal forces (:func:`contact_forces`), the cell-stress virial (:func:`contact_virial`) and the work
of the affine remap (:func:`remap_work`).
"""

import math

import numba
import numpy as np

from densecontact.numba_options import NUMBA_OPTIONS, PARALLEL_OPTIONS

MAX_HITS = 12  # nearest faces one slave node keeps at once (ties around a vertex included)
_NEWTON_ITERATIONS = 30
_NEWTON_TOLERANCE = 1e-12  # on the change of (ξ, η)
_DEFINITE = 1e-6  # det/(x_ξ² x_η²) below which a 2×2 Hessian counts as singular
TIE_TOLERANCE = 1e-9  # relative difference of two gaps that counts as a tie (a shared edge or vertex)

# Layout of the status array of :func:`find_contacts`.
OVERFLOW, DEEP = 0, 1


@numba.njit(**NUMBA_OPTIONS)
def face_geometry(points, displacement, faces, patches, radii):
    """Patch vectors (c, e1, e2, e3) of every face into ``patches`` (n_faces, 12) and the face
    circumradii max_a |x_a − c| into ``radii``; returns the largest circumradius [m]."""
    largest = 0.0
    for f in range(faces.shape[0]):
        a, b, c, d = faces[f, 0], faces[f, 1], faces[f, 2], faces[f, 3]
        for k in range(3):
            xa = points[a, k] + displacement[a, k]
            xb = points[b, k] + displacement[b, k]
            xc = points[c, k] + displacement[c, k]
            xd = points[d, k] + displacement[d, k]
            patches[f, k] = 0.25 * (xa + xb + xc + xd)
            patches[f, 3 + k] = 0.25 * (-xa + xb + xc - xd)
            patches[f, 6 + k] = 0.25 * (-xa - xb + xc + xd)
            patches[f, 9 + k] = 0.25 * (xa - xb + xc - xd)
        radius = 0.0
        for a in range(4):
            node = faces[f, a]
            d0 = points[node, 0] + displacement[node, 0] - patches[f, 0]
            d1 = points[node, 1] + displacement[node, 1] - patches[f, 1]
            d2 = points[node, 2] + displacement[node, 2] - patches[f, 2]
            radius = max(radius, math.sqrt(d0 * d0 + d1 * d1 + d2 * d2))
        radii[f] = radius
        largest = max(largest, radius)
    return largest


@numba.njit(**NUMBA_OPTIONS)
def _bin_index(value, length, count):
    """Bin of a coordinate wrapped into [0, length), of ``count`` bins."""
    wrapped = value - math.floor(value / length) * length
    return min(int(wrapped / length * count), count - 1)


@numba.njit(**NUMBA_OPTIONS)
def bin_faces(patches, lengths, counts):
    """CSR of faces per bin (``counts`` bins per axis, bin id (i·n1 + j)·n2 + k) by their wrapped
    centroid: (starts (n_bins + 1,), faces in bin order)."""
    n_bins = counts[0] * counts[1] * counts[2]
    owner = np.empty(patches.shape[0], dtype=np.int64)
    starts = np.zeros(n_bins + 1, dtype=np.int64)
    for f in range(patches.shape[0]):
        i = _bin_index(patches[f, 0], lengths[0], counts[0])
        j = _bin_index(patches[f, 1], lengths[1], counts[1])
        k = _bin_index(patches[f, 2], lengths[2], counts[2])
        owner[f] = (i * counts[1] + j) * counts[2] + k
        starts[owner[f] + 1] += 1
    for b in range(n_bins):
        starts[b + 1] += starts[b]
    filled = starts[:-1].copy()
    members = np.empty(patches.shape[0], dtype=np.int64)
    for f in range(patches.shape[0]):
        members[filled[owner[f]]] = f
        filled[owner[f]] += 1
    return starts, members


@numba.njit(**NUMBA_OPTIONS)
def closest_point(patches, f, y0, y1, y2):
    """Closest point of face f's bilinear patch to y: (ξ, η, g, n0, n1, n2), g = (y − x(ξ, η))·n
    the signed gap along the unit outward normal n at (ξ, η).

    Newton's method on the stationarity of ½|r|², r = y − x(ξ, η), from the centre (0, 0): its
    Hessian [[x_ξ·x_ξ, x_ξ·x_η − r·e3], [·, x_η·x_η]] where that is positive definite, otherwise
    the Gauss–Newton one (r·e3 dropped, positive definite for a regular patch), so every step
    descends; (ξ, η) are kept in [−2, 2]² (far outside the face is outside it). Without
    convergence in :data:`_NEWTON_ITERATIONS` steps, or on a singular patch, g = nan: no interior
    point, and :func:`nearest_point` takes the nearest edge (docs/fem.md §7.3)."""
    c0, c1, c2 = patches[f, 0], patches[f, 1], patches[f, 2]
    a0, a1, a2 = patches[f, 3], patches[f, 4], patches[f, 5]
    b0, b1, b2 = patches[f, 6], patches[f, 7], patches[f, 8]
    t0, t1, t2 = patches[f, 9], patches[f, 10], patches[f, 11]
    xi = eta = 0.0
    converged = False
    for _ in range(_NEWTON_ITERATIONS):
        u0, u1, u2 = a0 + eta * t0, a1 + eta * t1, a2 + eta * t2  # x_ξ
        v0, v1, v2 = b0 + xi * t0, b1 + xi * t1, b2 + xi * t2  # x_η
        r0 = y0 - (c0 + xi * a0 + eta * b0 + xi * eta * t0)
        r1 = y1 - (c1 + xi * a1 + eta * b1 + xi * eta * t1)
        r2 = y2 - (c2 + xi * a2 + eta * b2 + xi * eta * t2)
        g0 = r0 * u0 + r1 * u1 + r2 * u2
        g1 = r0 * v0 + r1 * v1 + r2 * v2
        j00 = u0 * u0 + u1 * u1 + u2 * u2
        j11 = v0 * v0 + v1 * v1 + v2 * v2
        metric = u0 * v0 + u1 * v1 + u2 * v2
        j01 = metric - (r0 * t0 + r1 * t1 + r2 * t2)
        det = j00 * j11 - j01 * j01
        if not det > _DEFINITE * j00 * j11:  # indefinite: the Gauss–Newton Hessian
            j01 = metric
            det = j00 * j11 - j01 * j01
            if not det > _DEFINITE * j00 * j11:
                break
        dxi = (j11 * g0 - j01 * g1) / det
        deta = (j00 * g1 - j01 * g0) / det
        xi = min(max(xi + dxi, -2.0), 2.0)
        eta = min(max(eta + deta, -2.0), 2.0)
        if not abs(dxi) + abs(deta) > _NEWTON_TOLERANCE:
            converged = True
            break
    if not converged:
        return xi, eta, math.nan, 0.0, 0.0, 0.0
    u0, u1, u2 = a0 + eta * t0, a1 + eta * t1, a2 + eta * t2
    v0, v1, v2 = b0 + xi * t0, b1 + xi * t1, b2 + xi * t2
    n0, n1, n2 = u1 * v2 - u2 * v1, u2 * v0 - u0 * v2, u0 * v1 - u1 * v0
    size = math.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
    if not size > 0.0:
        return xi, eta, math.nan, 0.0, 0.0, 0.0
    n0, n1, n2 = n0 / size, n1 / size, n2 / size
    r0 = y0 - (c0 + xi * a0 + eta * b0 + xi * eta * t0)
    r1 = y1 - (c1 + xi * a1 + eta * b1 + xi * eta * t1)
    r2 = y2 - (c2 + xi * a2 + eta * b2 + xi * eta * t2)
    return xi, eta, r0 * n0 + r1 * n1 + r2 * n2, n0, n1, n2


@numba.njit(**NUMBA_OPTIONS)
def _edge_point(p0, p1, p2, d0, d1, d2, y0, y1, y2):
    """Parameter s ∈ [−1, 1] of the point P + s D of an edge nearest to y, and its squared distance."""
    length = d0 * d0 + d1 * d1 + d2 * d2
    s = ((y0 - p0) * d0 + (y1 - p1) * d1 + (y2 - p2) * d2) / length if length > 0.0 else 0.0
    s = min(max(s, -1.0), 1.0)
    r0, r1, r2 = y0 - p0 - s * d0, y1 - p1 - s * d1, y2 - p2 - s * d2
    return s, r0 * r0 + r1 * r1 + r2 * r2


@numba.njit(**NUMBA_OPTIONS)
def nearest_point(patches, f, y0, y1, y2):
    """Nearest point of face f, the patch clipped to (ξ, η) ∈ [−1, 1]², to y: (ξ*, η*, g, m0, m1,
    m2) with g = ±|r| (r = y − x(ξ*, η*)), negative where r·n < 0 for the face's unit outward
    normal n at (ξ*, η*), and m = r/g the contact normal (n where the nearest point is inside the
    face). The interior point is :func:`closest_point`'s; the edges x(s, ∓1) = c ∓ e2 + s(e1 ∓ e3)
    and x(∓1, s) = c ∓ e1 + s(e2 ∓ e3) are straight, so their nearest points are closed-form.
    g = nan on a singular patch or a slave on the face (g = 0: no contact either way)."""
    xi, eta, gap, n0, n1, n2 = closest_point(patches, f, y0, y1, y2)
    inside = abs(xi) <= 1.0 and abs(eta) <= 1.0 and gap == gap
    best = gap * gap if inside else math.inf
    c0, c1, c2 = patches[f, 0], patches[f, 1], patches[f, 2]
    a0, a1, a2 = patches[f, 3], patches[f, 4], patches[f, 5]
    b0, b1, b2 = patches[f, 6], patches[f, 7], patches[f, 8]
    t0, t1, t2 = patches[f, 9], patches[f, 10], patches[f, 11]
    edge_xi = edge_eta = 0.0
    on_edge = False
    for side in (-1.0, 1.0):
        s, squared = _edge_point(c0 + side * b0, c1 + side * b1, c2 + side * b2,
                                 a0 + side * t0, a1 + side * t1, a2 + side * t2, y0, y1, y2)
        if squared < best:
            best, edge_xi, edge_eta, on_edge = squared, s, side, True
        s, squared = _edge_point(c0 + side * a0, c1 + side * a1, c2 + side * a2,
                                 b0 + side * t0, b1 + side * t1, b2 + side * t2, y0, y1, y2)
        if squared < best:
            best, edge_xi, edge_eta, on_edge = squared, side, s, True
    if not on_edge:
        return xi, eta, gap, n0, n1, n2
    xi, eta = edge_xi, edge_eta
    r0 = y0 - (c0 + xi * a0 + eta * b0 + xi * eta * t0)
    r1 = y1 - (c1 + xi * a1 + eta * b1 + xi * eta * t1)
    r2 = y2 - (c2 + xi * a2 + eta * b2 + xi * eta * t2)
    u0, u1, u2 = a0 + eta * t0, a1 + eta * t1, a2 + eta * t2
    v0, v1, v2 = b0 + xi * t0, b1 + xi * t1, b2 + xi * t2
    side = r0 * (u1 * v2 - u2 * v1) + r1 * (u2 * v0 - u0 * v2) + r2 * (u0 * v1 - u1 * v0)
    distance = math.sqrt(r0 * r0 + r1 * r1 + r2 * r2)
    if not (distance > 0.0 and side == side):
        return xi, eta, math.nan, 0.0, 0.0, 0.0
    gap = -distance if side < 0.0 else distance
    return xi, eta, gap, r0 / gap, r1 / gap, r2 / gap


@numba.njit(**NUMBA_OPTIONS)
def _same_key(s, h, q, i0, i1, i2, face_particle, hit_face, hit_image):
    """Hit h of slave s is on master particle q at image i."""
    return (face_particle[hit_face[s, h]] == q and hit_image[s, h, 0] == i0 and hit_image[s, h, 1] == i1
            and hit_image[s, h, 2] == i2)


@numba.njit(**NUMBA_OPTIONS)
def _drop_hit(s, h, hit_face, hit_image, hit_coordinates, hit_gap, hit_normal):
    """Remove hit h of slave s, moving the later ones up."""
    for k in range(h, MAX_HITS - 1):
        hit_face[s, k] = hit_face[s, k + 1]
        hit_gap[s, k] = hit_gap[s, k + 1]
        for a in range(3):
            hit_image[s, k, a] = hit_image[s, k + 1, a]
            hit_normal[s, k, a] = hit_normal[s, k + 1, a]
        for a in range(2):
            hit_coordinates[s, k, a] = hit_coordinates[s, k + 1, a]
    hit_face[s, MAX_HITS - 1] = -1


@numba.njit(**NUMBA_OPTIONS)
def _store_hit(s, face, q, i0, i1, i2, xi, eta, gap, n0, n1, n2, face_particle,
               hit_face, hit_image, hit_coordinates, hit_gap, hit_normal):
    """Keep ``face`` in slave s's list if master particle q at image i has none yet, or only
    farther ones (which it replaces), or ones as near to :data:`TIE_TOLERANCE` in |g| (faces
    around a vertex or an edge that the slave is equally close to: all are kept and share the
    contact, :func:`_tie_weights`). Returns False when the list is full."""
    h = 0
    while h < MAX_HITS and hit_face[s, h] >= 0:
        if _same_key(s, h, q, i0, i1, i2, face_particle, hit_face, hit_image):
            kept = abs(hit_gap[s, h])
            if abs(gap) > kept * (1.0 + TIE_TOLERANCE):
                return True
            if abs(gap) < kept * (1.0 - TIE_TOLERANCE):
                _drop_hit(s, h, hit_face, hit_image, hit_coordinates, hit_gap, hit_normal)
                continue
        h += 1
    if h == MAX_HITS:
        return False
    hit_face[s, h] = face
    hit_image[s, h, 0], hit_image[s, h, 1], hit_image[s, h, 2] = i0, i1, i2
    hit_coordinates[s, h, 0], hit_coordinates[s, h, 1] = xi, eta
    hit_gap[s, h] = gap
    hit_normal[s, h, 0], hit_normal[s, h, 1], hit_normal[s, h, 2] = n0, n1, n2
    return True


@numba.njit(**NUMBA_OPTIONS)
def _keep_penetrations(s, depth, face_particle, hit_face, hit_image, hit_coordinates, hit_gap, hit_normal):
    """Keep, of slave s's nearest faces, the master particle images it penetrates: all their
    faces with g < 0, the nearest with |g| < d. Returns how many it is behind by d or more."""
    deep = 0
    h = 0
    while h < MAX_HITS and hit_face[s, h] >= 0:
        q = face_particle[hit_face[s, h]]
        i0, i1, i2 = hit_image[s, h, 0], hit_image[s, h, 1], hit_image[s, h, 2]
        behind, nearest = True, math.inf
        for k in range(MAX_HITS):
            if hit_face[s, k] >= 0 and _same_key(s, k, q, i0, i1, i2, face_particle, hit_face, hit_image):
                behind = behind and hit_gap[s, k] < 0.0
                nearest = min(nearest, abs(hit_gap[s, k]))
        if behind and nearest < depth:
            h += 1
            continue
        if behind:
            deep += 1
        k = h
        while k < MAX_HITS and hit_face[s, k] >= 0:  # drop the key's faces (h is its first)
            if _same_key(s, k, q, i0, i1, i2, face_particle, hit_face, hit_image):
                _drop_hit(s, k, hit_face, hit_image, hit_coordinates, hit_gap, hit_normal)
            else:
                k += 1
    return deep


@numba.njit(**NUMBA_OPTIONS)
def _tie_weights(s, face_particle, hit_face, hit_image, hit_weight):
    """1/t for each of slave s's hits, t the number of its hits on the same master particle image."""
    for h in range(MAX_HITS):
        hit_weight[s, h] = 0.0
        if hit_face[s, h] < 0:
            continue
        q = face_particle[hit_face[s, h]]
        ties = 0
        for k in range(MAX_HITS):
            if hit_face[s, k] >= 0 and _same_key(s, k, q, hit_image[s, h, 0], hit_image[s, h, 1],
                                                 hit_image[s, h, 2], face_particle, hit_face, hit_image):
                ties += 1
        hit_weight[s, h] = 1.0 / ties


@numba.njit(**NUMBA_OPTIONS)
def _bin_range(count):
    """First and last (inclusive) neighbour offsets of a bin along one axis: −1 … 1, fewer where
    the axis has fewer than three bins (so that no bin is visited twice)."""
    if count >= 3:
        return -1, 1
    if count == 2:
        return 0, 1
    return 0, 0


@numba.njit(**PARALLEL_OPTIONS)
def find_contacts(
    points, displacement, faces, face_particle, slaves, slave_particle, lengths, depth,
    patches, radii, counts, hit_face, hit_image, hit_coordinates, hit_gap, hit_normal, hit_weight, status,
):
    """Every slave's penetrations (module docstring) into the ``hit_*`` arrays (n_slaves,
    :data:`MAX_HITS`, …; ``hit_face`` −1 where unused; ``hit_weight`` the tie weights w).
    ``patches``, ``radii`` must hold the current :func:`face_geometry`; ``counts`` are the bins per
    axis, each at least the reach (largest circumradius + 2d) wide. ``status[OVERFLOW]`` counts
    slaves with more nearest faces than fit, ``status[DEEP]`` slaves behind a master by between d
    and 2d (a penetration the contact misses: the time step or the penalty is too small)."""
    starts, members = bin_faces(patches, lengths, counts)
    overflow = deep = 0
    for s in numba.prange(slaves.shape[0]):
        for h in range(MAX_HITS):
            hit_face[s, h] = -1
        node, p = slaves[s], slave_particle[s]
        y0 = points[node, 0] + displacement[node, 0]
        y1 = points[node, 1] + displacement[node, 1]
        y2 = points[node, 2] + displacement[node, 2]
        b0 = _bin_index(y0, lengths[0], counts[0])
        b1 = _bin_index(y1, lengths[1], counts[1])
        b2 = _bin_index(y2, lengths[2], counts[2])
        lo0, hi0 = _bin_range(counts[0])
        lo1, hi1 = _bin_range(counts[1])
        lo2, hi2 = _bin_range(counts[2])
        for d0 in range(lo0, hi0 + 1):
            for d1 in range(lo1, hi1 + 1):
                for d2 in range(lo2, hi2 + 1):
                    row = ((b0 + d0) % counts[0]) * counts[1] + (b1 + d1) % counts[1]
                    cell = row * counts[2] + (b2 + d2) % counts[2]
                    for member in range(starts[cell], starts[cell + 1]):
                        f = members[member]
                        q = face_particle[f]
                        i0 = int(np.rint((y0 - patches[f, 0]) / lengths[0]))
                        i1 = int(np.rint((y1 - patches[f, 1]) / lengths[1]))
                        i2 = int(np.rint((y2 - patches[f, 2]) / lengths[2]))
                        if q == p and i0 == 0 and i1 == 0 and i2 == 0:
                            continue
                        z0, z1, z2 = y0 - i0 * lengths[0], y1 - i1 * lengths[1], y2 - i2 * lengths[2]
                        r0, r1, r2 = z0 - patches[f, 0], z1 - patches[f, 1], z2 - patches[f, 2]
                        reach = radii[f] + 2.0 * depth
                        if r0 * r0 + r1 * r1 + r2 * r2 > reach * reach:
                            continue
                        xi, eta, gap, n0, n1, n2 = nearest_point(patches, f, z0, z1, z2)
                        if not abs(gap) < 2.0 * depth:
                            continue
                        if not _store_hit(s, f, q, i0, i1, i2, xi, eta, gap, n0, n1, n2, face_particle,
                                          hit_face, hit_image, hit_coordinates, hit_gap, hit_normal):
                            overflow += 1
        deep += _keep_penetrations(s, depth, face_particle, hit_face, hit_image, hit_coordinates, hit_gap,
                                   hit_normal)
        _tie_weights(s, face_particle, hit_face, hit_image, hit_weight)
    status[OVERFLOW] = overflow
    status[DEEP] = deep


@numba.njit(**NUMBA_OPTIONS)
def _weights(xi, eta):
    """Bilinear weights N_a(ξ, η) of the four face nodes, (ξ, η) clipped to the face."""
    xi, eta = min(max(xi, -1.0), 1.0), min(max(eta, -1.0), 1.0)
    return (0.25 * (1.0 - xi) * (1.0 - eta), 0.25 * (1.0 + xi) * (1.0 - eta),
            0.25 * (1.0 + xi) * (1.0 + eta), 0.25 * (1.0 - xi) * (1.0 + eta))


@numba.njit(**NUMBA_OPTIONS)
def contact_forces(faces, slaves, stiffness, surface_row, hit_face, hit_coordinates, hit_gap, hit_normal,
                   hit_weight, rows):
    """Energy gradient ∂E_c/∂x of the hits into ``rows`` (n_slaves, 3), row r acting on node
    ``slaves[r]`` (``surface_row[node]`` is the row of a surface node): w k g n on the slave,
    −N_a w k g n on master node a. Returns E_c = ½ Σ w k_s g² [J]."""
    rows[:] = 0.0
    energy = 0.0
    for s in range(slaves.shape[0]):
        for h in range(MAX_HITS):
            f = hit_face[s, h]
            if f < 0:
                break
            gap = hit_gap[s, h]
            scale = hit_weight[s, h] * stiffness[s] * gap
            energy += 0.5 * scale * gap
            g0, g1, g2 = scale * hit_normal[s, h, 0], scale * hit_normal[s, h, 1], scale * hit_normal[s, h, 2]
            rows[s, 0] += g0
            rows[s, 1] += g1
            rows[s, 2] += g2
            w = _weights(hit_coordinates[s, h, 0], hit_coordinates[s, h, 1])
            for a in range(4):
                r = surface_row[faces[f, a]]
                rows[r, 0] -= w[a] * g0
                rows[r, 1] -= w[a] * g1
                rows[r, 2] -= w[a] * g2
    return energy


@numba.njit(**NUMBA_OPTIONS)
def contact_virial(stiffness, lengths, hit_face, hit_image, hit_gap, hit_normal, hit_weight, out):
    """Σ_hits F ⊗ (i·L + g n) into ``out`` (3, 3), F = −w k g n the force on the slave: the virial
    Σ_I f_I ⊗ x_I of the contact forces with each particle's nodes unwrapped [N m] (its symmetric
    part over the cell volume is the cell's Cauchy stress at equilibrium, docs/fem.md §7.4)."""
    out[:] = 0.0
    for s in range(hit_face.shape[0]):
        for h in range(MAX_HITS):
            if hit_face[s, h] < 0:
                break
            gap = hit_gap[s, h]
            for a in range(3):
                force = -hit_weight[s, h] * stiffness[s] * gap * hit_normal[s, h, a]
                for b in range(3):
                    out[a, b] += force * (hit_image[s, h, b] * lengths[b] + gap * hit_normal[s, h, b])


@numba.njit(**NUMBA_OPTIONS)
def particle_centres(points, displacement, masses, node_particle, particle_masses, out):
    """Mass centres Σ m x / Σ m of every particle into ``out`` (n_particles, 3) [m]."""
    out[:] = 0.0
    for node in range(points.shape[0]):
        p = node_particle[node]
        for k in range(3):
            out[p, k] += masses[node] * (points[node, k] + displacement[node, k])
    for p in range(out.shape[0]):
        for k in range(3):
            out[p, k] /= particle_masses[p]


@numba.njit(**NUMBA_OPTIONS)
def remap_work(stiffness, slave_particle, face_particle, lengths, centres, strain, hit_face, hit_image,
               hit_gap, hit_normal, hit_weight):
    """Work [J] of the affine remap x_p → x_p + ε c_p, i L → (1 + ε) i L on the contact energy, to
    first order: Σ_hits w k g n · ε (c_p − c_q − i L) (ε = ``strain``, diagonal)."""
    work = 0.0
    for s in range(hit_face.shape[0]):
        p = slave_particle[s]
        for h in range(MAX_HITS):
            f = hit_face[s, h]
            if f < 0:
                break
            q = face_particle[f]
            scale = hit_weight[s, h] * stiffness[s] * hit_gap[s, h]
            for a in range(3):
                branch = centres[p, a] - centres[q, a] - hit_image[s, h, a] * lengths[a]
                work += scale * hit_normal[s, h, a] * strain[a] * branch
    return work


@numba.njit(**PARALLEL_OPTIONS)
def remap(displacement, node_particle, centres, strain):
    """Translate every particle by ε c_p (its share of the cell's affine deformation, ε diagonal)
    and its centre with it."""
    for node in numba.prange(displacement.shape[0]):
        p = node_particle[node]
        for k in range(3):
            displacement[node, k] += strain[k] * centres[p, k]
    for p in range(centres.shape[0]):
        for k in range(3):
            centres[p, k] *= 1.0 + strain[k]
