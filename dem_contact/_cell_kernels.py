"""Numba kernels of the clipped-sphere cell geometry (twin: :mod:`dem_contact.cell_geometry`).

One particle at the origin with k contact planes n_j . x = r_j. Work arrays are passed in so that
an engine's per-particle pass allocates nothing: ``polygons`` (k, MAX_VERTICES, 2),
``counts`` (k,) int64, ``scratch`` (MAX_VERTICES, 2) and ``bases`` (k, 2, 3). Formulas and
conventions are those of the numpy module (docs/model.md §9.5, M-40, M-47). ``inner`` (k,)
holds, per facet, the radius of the largest disk about the foot point inside it: a contact disk
no larger is a full circle (area pi a^2, solid angle 2 pi (1 - r/R)), computed without the
polygon, which is all a particle needs before its contacts impinge.
"""

import math

import numba
import numpy as np

from densecontact.numba_options import INLINE_OPTIONS, NUMBA_OPTIONS

from .cell_geometry import BOUND_FACTOR

MAX_PLANES = 64
"""Most planes per particle (a DEM particle has at most ~14 in contact and ~30 listed neighbours)."""
MAX_VERTICES = 4 + MAX_PLANES + 6
"""Most vertices of one facet: the start square, one per clipping plane, six cube faces."""
_NEWTON_ITERATIONS = 100
_TOLERANCE = 1e-12
"""Newton stops when its next step is below this fraction of R (the error of R is then about the
step squared over R, ~1e-24: R is exact to round-off)."""


def work_arrays(planes=MAX_PLANES):
    """Work arrays ``(polygons, counts, scratch, bases, inner)`` of :func:`build_facets` for up to
    ``planes`` planes (``inner`` (k,): the radius of the largest disk about the foot point inside
    each facet, 0 when the foot point is outside it)."""
    return (np.empty((planes, MAX_VERTICES, 2)), np.zeros(planes, np.int64), np.empty((MAX_VERTICES, 2)),
            np.empty((planes, 2, 3)), np.zeros(planes))


@numba.njit(**INLINE_OPTIONS)
def _tangent_basis(nx, ny, nz):
    """(t1, t2) completing the unit normal n to a right-handed orthonormal basis (t1, t2, n)."""
    if abs(nx) < 0.9:
        hx, hy, hz = 1.0, 0.0, 0.0
    else:
        hx, hy, hz = 0.0, 1.0, 0.0
    ax, ay, az = ny * hz - nz * hy, nz * hx - nx * hz, nx * hy - ny * hx
    length = math.sqrt(ax * ax + ay * ay + az * az)
    ax, ay, az = ax / length, ay / length, az / length
    return ax, ay, az, ny * az - nz * ay, nz * ax - nx * az, nx * ay - ny * ax


_MISS_MARGIN = 1.0 + 1e-9
"""A clip is skipped when its line is farther from the foot point than every vertex by this factor
(squared): the clip would keep every vertex as it is, so skipping it changes no bit."""


@numba.njit(**INLINE_OPTIONS)
def _cutting_plane(normals, distances, count, j, half):
    """Plane j of the ``count`` planes, then the six faces x_axis = +-``half`` of the bounding cube
    (j = count .. count + 5): (n_x, n_y, n_z, r)."""
    if j < count:
        return normals[j, 0], normals[j, 1], normals[j, 2], distances[j]
    axis, sign = (j - count) // 2, 1.0 - 2.0 * ((j - count) % 2)
    return sign * (axis == 0), sign * (axis == 1), sign * (axis == 2), half


@numba.njit(**NUMBA_OPTIONS)
def _clip_facets(normals, distances, count, reach, half, polygons, counts, scratch, bases, inner):
    """Facets of the planes nearer than ``reach``, each clipped by the others nearer than ``reach``
    and by the cube |x_axis| <= ``half`` (none if ``half`` is inf): ``polygons``, ``counts``,
    ``bases``, ``inner`` filled (planes at ``reach`` or beyond: no facet); True if a facet reaches
    the cube (an open cell).

    A line a u + b v <= c on facet k is skipped when it misses the disk of squared radius
    reach^2 - r_k^2 (it cuts outside the ball of radius ``reach`` only) or, for the cell's facets,
    the polygon's bounding circle (the clip could not move a vertex: the result is the same to the
    bit). One function with every loop inside: no array changes hands in the loops (an
    inlined helper taking arrays costs atomic reference counts on every call).
    """
    big = 4.0 * min(half, reach)
    limit = half * (1.0 - 1e-12)
    cube = 6 if half < math.inf else 0
    open_cell = False
    for k in range(count):
        counts[k] = 0
        inner[k] = 0.0
        r = distances[k]
        if r >= reach:
            continue
        nx, ny, nz = normals[k, 0], normals[k, 1], normals[k, 2]
        ax, ay, az, bx, by, bz = _tangent_basis(nx, ny, nz)
        bases[k, 0, 0], bases[k, 0, 1], bases[k, 0, 2] = ax, ay, az
        bases[k, 1, 0], bases[k, 1, 1], bases[k, 1, 2] = bx, by, bz
        polygons[k, 0, 0], polygons[k, 0, 1] = -big, -big
        polygons[k, 1, 0], polygons[k, 1, 1] = big, -big
        polygons[k, 2, 0], polygons[k, 2, 1] = big, big
        polygons[k, 3, 0], polygons[k, 3, 1] = -big, big
        m = 4
        extent2 = 2.0 * big * big
        disk2 = reach * reach - r * r
        fx, fy, fz = r * nx, r * ny, r * nz
        for j in range(count + cube):
            mx, my, mz, s = _cutting_plane(normals, distances, count, j, half)
            if j == k or s >= reach:
                continue
            a = mx * ax + my * ay + mz * az
            b = mx * bx + my * by + mz * bz
            c = s - (mx * fx + my * fy + mz * fz)
            length2 = a * a + b * b
            if c >= 0.0 and (c * c > _MISS_MARGIN * extent2 * length2 or c * c >= disk2 * length2):
                continue
            n = 0
            for i in range(m):  # Sutherland-Hodgman: the part with a u + b v <= c
                i1 = i + 1 if i + 1 < m else 0
                pu, pv = polygons[k, i, 0], polygons[k, i, 1]
                qu, qv = polygons[k, i1, 0], polygons[k, i1, 1]
                fp, fq = a * pu + b * pv - c, a * qu + b * qv - c
                if fp <= 0.0:
                    scratch[n, 0], scratch[n, 1] = pu, pv
                    n += 1
                if (fp < 0.0 < fq) or (fq < 0.0 < fp):
                    t = fp / (fp - fq)
                    scratch[n, 0], scratch[n, 1] = pu + (qu - pu) * t, pv + (qv - pv) * t
                    n += 1
            for i in range(n):
                polygons[k, i, 0], polygons[k, i, 1] = scratch[i, 0], scratch[i, 1]
            if cube:  # the cell's facets: track the extent (the ball's are bounded by the disk instead)
                extent2 = 0.0
                for i in range(n):
                    extent2 = max(extent2, scratch[i, 0] ** 2 + scratch[i, 1] ** 2)
            m = n
        counts[k] = m
        nearest = math.inf if m >= 3 else 0.0  # the inner radius: distance to the nearest edge line
        for i in range(m):
            i1 = i + 1 if i + 1 < m else 0
            pu, pv = polygons[k, i, 0], polygons[k, i, 1]
            du, dv = polygons[k, i1, 0] - pu, polygons[k, i1, 1] - pv
            length = math.sqrt(du * du + dv * dv)
            if length > 0.0:
                signed = (du * (-pv) - dv * (-pu)) / length  # > 0: the foot point on the inner (left) side
                nearest = min(nearest, max(signed, 0.0))
            for axis in range(cube // 2):  # the open check, with a bounding cube
                if abs(r * normals[k, axis] + pu * bases[k, 0, axis] + pv * bases[k, 1, axis]) >= limit:
                    open_cell = True
        inner[k] = nearest
    return open_cell


@numba.njit(**NUMBA_OPTIONS)
def build_facets(normals, distances, count, polygons, counts, scratch, bases, inner):
    """Facet polygons of the first ``count`` planes into ``polygons``/``counts`` and their inner
    radii into ``inner``; True if the cell is open (a facet reaches the cube of half-width
    :data:`BOUND_FACTOR` times the largest distance)."""
    largest = 0.0
    for k in range(count):
        largest = max(largest, distances[k])
    return _clip_facets(normals, distances, count, math.inf, BOUND_FACTOR * largest, polygons, counts, scratch, bases,
                        inner)


@numba.njit(**INLINE_OPTIONS)
def _triangle_solid_angle(r, pu, pv, qu, qv):
    """Signed solid angle from (0, 0, -r) of the flat triangle (0, p, q) in z = 0 (Van Oosterom–Strackee)."""
    lp = math.sqrt(pu * pu + pv * pv + r * r)
    lq = math.sqrt(qu * qu + qv * qv + r * r)
    numerator = r * (pu * qv - pv * qu)
    denominator = r * lp * lq + r * r * lq + r * r * lp + (pu * qu + pv * qv + r * r) * r
    return 2.0 * math.atan2(numerator, denominator)


@numba.njit(**INLINE_OPTIONS)
def _piece(u0, v0, u1, v1, a, r, big):
    """(area, solid angle) of the triangle (0, p0, p1), p0 and p1 on one side of the circle |x| = a."""
    mu, mv = 0.5 * (u0 + u1), 0.5 * (v0 + v1)
    if mu * mu + mv * mv <= a * a:
        return 0.5 * (u0 * v1 - v0 * u1), _triangle_solid_angle(r, u0, v0, u1, v1)
    sweep = math.atan2(u0 * v1 - v0 * u1, u0 * u1 + v0 * v1)
    return 0.5 * a * a * sweep, sweep * (1.0 - r / big)


@numba.njit(**INLINE_OPTIONS)
def _edge_piece(pu, pv, qu, qv, a, r, big):
    """Signed (area, solid angle) of the triangle (0, p, q) cut by the disk |x| <= a (up to 3 pieces)."""
    du, dv = qu - pu, qv - pv
    dd = du * du + dv * dv
    pd = pu * du + pv * dv
    pp = pu * pu + pv * pv - a * a
    t1, t2 = 1.0, 1.0
    if dd > 0.0:
        disc = pd * pd - dd * pp
        if disc > 0.0:
            root = math.sqrt(disc)
            t1, t2 = (-pd - root) / dd, (-pd + root) / dd
            t1 = min(max(t1, 0.0), 1.0)
            t2 = min(max(t2, 0.0), 1.0)
    area, omega = 0.0, 0.0
    previous = 0.0
    for t in (t1, t2, 1.0):
        if t > previous:
            piece = _piece(pu + previous * du, pv + previous * dv, pu + t * du, pv + t * dv, a, r, big)
            area += piece[0]
            omega += piece[1]
            previous = t
    return area, omega


@numba.njit(**NUMBA_OPTIONS)
def _patches(polygons, counts, inner, distances, count, free_radius, radii, areas, omegas):
    """Per facet k, the area and solid angle of facet k ∩ the disk of radius a = sqrt(R_k^2 - r_k^2)
    (twin: ``cell_geometry.contact_patch``), into ``areas`` and ``omegas``, with R_k = ``radii[k]``,
    or ``free_radius`` for every facet when ``radii`` is empty; returns (sum r_k A_k, sum Omega_k).

    pi a^2 and 2 pi (1 - r/R) when a is within the facet's inner radius, else the sum of
    :func:`_edge_piece` over its edges. Every loop is in this one function, so that no array
    changes hands per facet (see :func:`_clip_facets`). ``radii`` may be ``omegas``: each R_k is
    read before Omega_k replaces it.
    """
    contact_volume, covered = 0.0, 0.0
    for k in range(count):
        ball = radii[k] if radii.shape[0] > 0 else free_radius
        distance, m = distances[k], counts[k]
        area, omega = 0.0, 0.0
        if ball > distance and m >= 3:
            a = math.sqrt((ball - distance) * (ball + distance))
            if a <= inner[k]:  # the whole disk is in the facet
                area, omega = math.pi * a * a, 2.0 * math.pi * (1.0 - distance / ball)
            else:
                for i in range(m):
                    j = i + 1 if i + 1 < m else 0
                    piece = _edge_piece(polygons[k, i, 0], polygons[k, i, 1], polygons[k, j, 0], polygons[k, j, 1],
                                        a, distance, ball)
                    area += piece[0]
                    omega += piece[1]
        areas[k], omegas[k] = area, omega
        contact_volume += distance * area
        covered += omega
    return contact_volume, covered


@numba.njit(**NUMBA_OPTIONS)
def clipped_volume(polygons, counts, inner, distances, count, free_radius, areas, omegas):
    """V(R) and dV/dR of the clipped ball (M-47); fills ``areas`` and ``omegas`` (solid angles)."""
    contact_volume, covered = _patches(polygons, counts, inner, distances, count, free_radius, inner[:0], areas,
                                       omegas)
    free = 4.0 * math.pi - covered
    return contact_volume / 3.0 + free_radius**3 * free / 3.0, free_radius * free_radius * free


@numba.njit(**NUMBA_OPTIONS)
def patch_areas(polygons, counts, inner, distances, count, radii, areas, omegas):
    """The contact areas [m^2] of each facet k for a ball of its own radius ``radii[k]`` [m] (the
    free-flow radii of M-56) into ``areas`` (``omegas``: their solid angles; it may hold ``radii``)."""
    _patches(polygons, counts, inner, distances, count, 0.0, radii, areas, omegas)


@numba.njit(**NUMBA_OPTIONS)
def free_radius(polygons, counts, inner, distances, count, volume, guess, areas, omegas):
    """R with V(R) = ``volume`` by Newton's method from ``guess``, safeguarded by bisection.

    V(R) rises and is concave (its slope, the free surface R^2 (4 pi - sum Omega), shrinks as the
    planes cut more of the ball), so Newton's iterates from below stay below the root and one from
    above lands below it: from the previous step's R a DEM particle needs one or two. Returns inf
    when the cell holds less than ``volume`` (V reaches the cell volume with zero slope). Fills
    ``areas`` and ``omegas`` at the root.
    """
    low = (3.0 * volume / (4.0 * math.pi)) ** (1.0 / 3.0)
    high = math.inf
    radius = max(guess, low) if guess < math.inf else low
    value, slope = clipped_volume(polygons, counts, inner, distances, count, radius, areas, omegas)
    for _ in range(_NEWTON_ITERATIONS):
        if value < volume:
            low = radius
        else:
            high = radius
        if slope <= 0.0:
            if value < volume:  # the ball covers the cell and still holds too little
                return math.inf
            trial = 0.5 * (low + high)
        else:
            trial = radius - (value - volume) / slope
            if not (low <= trial <= high):
                trial = 0.5 * (low + high) if high < math.inf else 2.0 * radius
        if abs(trial - radius) <= _TOLERANCE * radius:
            return radius  # its areas and solid angles are filled; the step left is below the tolerance
        radius = trial
        value, slope = clipped_volume(polygons, counts, inner, distances, count, radius, areas, omegas)
    return radius


@numba.njit(**NUMBA_OPTIONS)
def full_disks(normals, distances, count, reach):
    """True when no two planes within ``reach`` of the centre meet inside the ball of radius ``reach``
    and each such plane's foot point is inside every other's half-space (M-43, M-44): then every
    contact of a ball of radius <= reach is a full disk, and V is the truncated sphere (M-40)."""
    reach2 = reach * reach
    for j in range(count):
        rj = distances[j]
        if rj >= reach:
            continue
        for k in range(j + 1, count):
            rk = distances[k]
            if rk >= reach:
                continue
            c = normals[j, 0] * normals[k, 0] + normals[j, 1] * normals[k, 1] + normals[j, 2] * normals[k, 2]
            if rj * c > rk or rk * c > rj:  # a foot point beyond the other plane (shadowed)
                return False
            sine2 = 1.0 - c * c
            if sine2 <= 1e-12 or rj * rj + rk * rk - 2.0 * rj * rk * c < reach2 * sine2:
                return False  # the planes' common line passes through the ball
    return True


@numba.njit(**NUMBA_OPTIONS)
def contact_facets(normals, distances, count, reach, polygons, counts, scratch, bases, inner):
    """The facets of the planes within ``reach`` as far as the ball of radius ``reach`` sees them.

    Planes at r >= reach get no facet (they cannot touch the ball); the others are clipped by one
    another only (a plane beyond the ball cuts a facet only outside it), and with
    :func:`full_disks` not even that: every facet is then a full plane about its foot point
    (``inner`` = inf). Enough for :func:`free_radius` and the contact areas at any R <= reach; the
    cell's own volume needs :func:`build_facets`. A plane whose line on facet k lies outside the
    disk the ball cuts from plane k (``c >= 0`` and ``c^2 >= (reach^2 - r_k^2)(a^2 + b^2)`` for the
    half-plane ``a u + b v <= c``) clips the facet only outside the ball and is skipped: at
    D = 0.85 that halves this kernel's cost; the facets inside the ball are the same.
    """
    if not full_disks(normals, distances, count, reach):
        _clip_facets(normals, distances, count, reach, math.inf, polygons, counts, scratch, bases, inner)
        return False
    big = 4.0 * reach
    for k in range(count):
        counts[k] = 0
        inner[k] = 0.0
        if distances[k] >= reach:
            continue
        ax, ay, az, bx, by, bz = _tangent_basis(normals[k, 0], normals[k, 1], normals[k, 2])
        bases[k, 0, 0], bases[k, 0, 1], bases[k, 0, 2] = ax, ay, az
        bases[k, 1, 0], bases[k, 1, 1], bases[k, 1, 2] = bx, by, bz
        polygons[k, 0, 0], polygons[k, 0, 1] = -big, -big
        polygons[k, 1, 0], polygons[k, 1, 1] = big, -big
        polygons[k, 2, 0], polygons[k, 2, 1] = big, big
        polygons[k, 3, 0], polygons[k, 3, 1] = -big, big
        counts[k] = 4
        inner[k] = math.inf
    return True


@numba.njit(**NUMBA_OPTIONS)
def cell_volume(polygons, counts, distances, count, facet_areas):
    """(1/3) sum_k r_k |facet_k|, and the facet areas (shoelace) into ``facet_areas``."""
    total = 0.0
    for k in range(count):
        m = counts[k]
        area = 0.0
        if m >= 3:
            for i in range(m):
                j = i + 1 if i + 1 < m else 0
                area += polygons[k, i, 0] * polygons[k, j, 1] - polygons[k, j, 0] * polygons[k, i, 1]
            area *= 0.5
        facet_areas[k] = area
        total += distances[k] * area
    return total / 3.0
