"""Exact geometry of a sphere clipped by planes: the particle of the particle-state law (numpy).

A particle's contacts are planes n_k · x = r_k (unit outward normals n_k, distances r_k > 0 from its
centre); they bound the **cell** P = {x : n_k · x <= r_k for all k} (Laguerre-cell-like). The
particle is the ball of free radius R clipped by the cell, B(R) ∩ P (docs/model.md §9.5). Every
quantity here is exact (closed forms, no quadrature):

- the **facets** of the cell: facet k is the polygon of plane k inside every other half-space
  (empty for a redundant plane, unbounded for an open cell);
- per facet, the **contact** B(R) ∩ facet: the facet polygon cut by the disk of radius
  a_k = sqrt(R^2 - r_k^2) about the foot point r_k n_k (a rounded polygon once the disk reaches the
  facet's edges), its area A_k and the solid angle Omega_k it subtends from the centre;
- the **volume** by the divergence theorem (M-47),

      V(R) = (1/3) sum_k r_k A_k + (R^3/3) (4 pi - sum_k Omega_k),   dV/dR = R^2 (4 pi - sum_k Omega_k),

  and, before any disk meets a facet edge (no impingement), the truncated sphere (M-40);
- the **free radius** R with V(R) = V_p (volume conservation), by safeguarded Newton;
- the cell volume and facet areas (the porosity 1 - V_p / V_cell).

Area and solid angle of a polygon ∩ disk are sums over the polygon's edges of signed triangles
(foot point, edge start, edge end) cut by the disk: the parts inside the disk are flat triangles
(area by the cross product, solid angle by Van Oosterom & Strackee's formula), the parts beyond
it circular sectors (area a^2 dtheta / 2, solid angle dtheta (1 - r/R)). This module is the
independent numpy twin of the numba kernels in ``dem_contact._cell_kernels``.
"""

import numpy as np

from densecontact import checks

BOUND_FACTOR = 8.0
"""Half-width of the bounding cube, in units of the largest plane distance: facets are clipped to
it, and a facet that reaches it marks the cell as open (unbounded)."""


def _tangent_basis(normal):
    """Two unit vectors completing ``normal`` to a right-handed orthonormal basis (t1, t2, n)."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(normal[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    t1 = np.cross(normal, helper)
    t1 /= np.linalg.norm(t1)
    return t1, np.cross(normal, t1)


def _clip(polygon, a, b, c):
    """Sutherland–Hodgman: the part of the 2-D convex ``polygon`` (m, 2) with a x + b y <= c."""
    if len(polygon) == 0:
        return polygon
    out = []
    for k in range(len(polygon)):
        p, q = polygon[k], polygon[(k + 1) % len(polygon)]
        fp, fq = a * p[0] + b * p[1] - c, a * q[0] + b * q[1] - c
        if fp <= 0.0:
            out.append(p)
        if (fp < 0.0 < fq) or (fq < 0.0 < fp):
            out.append(p + (q - p) * (fp / (fp - fq)))
    return np.array(out).reshape(-1, 2)


def facets(normals, distances):
    """Facet polygons of the cell, in each plane's own 2-D frame about its foot point.

    Returns ``(polygons, bases, open_cell)``: ``polygons[k]`` is an (m, 2) array of counter-clockwise
    vertices (seen from outside; m = 0 for a redundant plane) in the coordinates (u, v) of
    x = r_k n_k + u t1 + v t2, ``bases[k] = (t1, t2)``, and ``open_cell`` is True when a facet
    reaches the bounding cube (the planes do not enclose a bounded cell).
    """
    normals, distances = np.asarray(normals, float), np.asarray(distances, float)
    half = BOUND_FACTOR * distances.max()
    polygons, bases, open_cell = [], [], False
    for k, (n, r) in enumerate(zip(normals, distances)):
        t1, t2 = _tangent_basis(n)
        polygon = 4.0 * half * np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
        foot = r * n
        for j, (m, s) in enumerate(zip(normals, distances)):
            if j != k:  # m . (foot + u t1 + v t2) <= s
                polygon = _clip(polygon, m @ t1, m @ t2, s - m @ foot)
        for axis in range(3):  # the bounding cube |x_axis| <= half
            for sign in (1.0, -1.0):
                polygon = _clip(polygon, sign * t1[axis], sign * t2[axis], half - sign * foot[axis])
        if len(polygon):
            points = foot + polygon[:, :1] * t1 + polygon[:, 1:] * t2
            open_cell |= bool(np.any(np.abs(points) >= half * (1.0 - 1e-12)))
        polygons.append(polygon)
        bases.append((t1, t2))
    return polygons, bases, open_cell


def cell_volume(normals, distances):
    """Volume of the cell and the area of each facet: (V_cell, areas); V_cell = inf for an open cell.

    V_cell = (1/3) sum_k r_k |facet_k| (pyramids from the centre, which lies inside the cell).
    """
    polygons, _, open_cell = facets(normals, distances)
    areas = np.array([_polygon_area(p) for p in polygons])
    volume = np.inf if open_cell else float(np.sum(np.asarray(distances) * areas) / 3.0)
    return volume, areas


def _polygon_area(polygon):
    if len(polygon) < 3:
        return 0.0
    x, y = polygon[:, 0], polygon[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def _triangle_solid_angle(r, p, q):
    """Signed solid angle, seen from (0, 0, -r), of the flat triangle (0, p, q) in the plane z = 0.

    Van Oosterom & Strackee (1983): tan(Omega/2) = F.(P x Q) / (|F||P||Q| + (F.P)|Q| + (F.Q)|P| + (P.Q)|F|)
    with the vertices F, P, Q as vectors from the viewpoint.
    """
    f = np.array([0.0, 0.0, r])
    pv, qv = np.array([p[0], p[1], r]), np.array([q[0], q[1], r])
    lf, lp, lq = r, np.linalg.norm(pv), np.linalg.norm(qv)
    numerator = f @ np.cross(pv, qv)
    denominator = lf * lp * lq + (f @ pv) * lq + (f @ qv) * lp + (pv @ qv) * lf
    return 2.0 * np.arctan2(numerator, denominator)


def _edge_piece(p, q, a, r, big):
    """Signed (area, solid angle) of the triangle (0, p, q) cut by the disk |x| <= a.

    Viewed from the particle centre at height r below the plane, on a sphere of radius ``big``
    (cos theta = r / R for the sector parts).
    """
    d = q - p
    # |p + t d| = a: t^2 |d|^2 + 2 t p.d + |p|^2 - a^2 = 0
    dd, pd, pp = d @ d, p @ d, p @ p - a * a
    cuts = [0.0]
    if dd > 0.0:
        disc = pd * pd - dd * pp
        if disc > 0.0:
            root = np.sqrt(disc)
            for t in ((-pd - root) / dd, (-pd + root) / dd):
                if 0.0 < t < 1.0:
                    cuts.append(t)
    cuts.append(1.0)
    area = omega = 0.0
    for t0, t1 in zip(cuts[:-1], cuts[1:]):
        u, v = p + t0 * d, p + t1 * d
        middle = p + 0.5 * (t0 + t1) * d
        if middle @ middle <= a * a:  # this piece of the edge is inside the disk: a flat triangle
            area += 0.5 * (u[0] * v[1] - u[1] * v[0])
            omega += _triangle_solid_angle(r, u, v)
        else:  # beyond the disk: the circular sector between the directions of u and v
            sweep = np.arctan2(u[0] * v[1] - u[1] * v[0], u @ v)
            area += 0.5 * a * a * sweep
            omega += sweep * (1.0 - r / big)
    return area, omega


def contact_patch(polygon, distance, free_radius):
    """Area and solid angle (from the centre) of facet ∩ disk of radius sqrt(R^2 - r^2) (exact).

    ``polygon`` is the facet in its plane's frame about the foot point, ``distance`` r its plane's
    distance, ``free_radius`` R. Zero when R <= r or the facet is empty.
    """
    if free_radius <= distance or len(polygon) < 3:
        return 0.0, 0.0
    a = np.sqrt(free_radius * free_radius - distance * distance)
    area = omega = 0.0
    for k in range(len(polygon)):
        piece = _edge_piece(polygon[k], polygon[(k + 1) % len(polygon)], a, distance, free_radius)
        area += piece[0]
        omega += piece[1]
    return area, omega


def clipped_volume(polygons, distances, free_radius):
    """V(R) of the ball clipped by the cell, dV/dR, and the contact areas and solid angles (M-47)."""
    patches = np.array([contact_patch(p, r, free_radius) for p, r in zip(polygons, distances)]).reshape(-1, 2)
    areas, omegas = patches[:, 0], patches[:, 1]
    free = 4.0 * np.pi - omegas.sum()
    volume = np.sum(np.asarray(distances) * areas) / 3.0 + free_radius**3 * free / 3.0
    return volume, free_radius**2 * free, areas, omegas


def truncated_volume(distances, free_radius):
    """(M-40): 4 pi R^3 / 3 - sum_k (pi/3) h_k^2 (2R + r_k), h_k = max(R - r_k, 0); exact while no
    two caps overlap."""
    h = np.maximum(free_radius - np.asarray(distances, float), 0.0)
    return 4.0 * np.pi * free_radius**3 / 3.0 - np.sum(np.pi / 3.0 * h * h * (2.0 * free_radius + np.asarray(distances)))


def free_radius(normals, distances, volume, tolerance=1e-14):
    """Free radius R of the clipped ball of ``volume`` V_p: V(R) = V_p by safeguarded Newton.

    Returns ``(R, state)`` with the contact areas, solid angles, the facets and the cell volume in
    ``state``; R = inf when the cell holds less than V_p (the particle cannot fit: fully dense).
    """
    normals = checks.finite_array("normals", normals).reshape(-1, 3)
    distances = checks.finite_array("distances", distances).ravel()
    polygons, _, open_cell = facets(normals, distances)
    facet_areas = np.array([_polygon_area(p) for p in polygons])
    cell = np.inf if open_cell else float(np.sum(distances * facet_areas) / 3.0)
    state = {"facets": polygons, "facet_areas": facet_areas, "cell_volume": cell}
    low = np.cbrt(3.0 * volume / (4.0 * np.pi))
    if cell <= volume:
        return np.inf, state
    high = low
    while clipped_volume(polygons, distances, high)[0] < volume:
        high *= 1.5
        if high > 4.0 * BOUND_FACTOR * distances.max():
            raise ValueError("the cell holds the particle's volume only beyond the bounding cube")
    radius = high
    value, slope, _, _ = clipped_volume(polygons, distances, radius)
    for _ in range(200):
        if value < volume:
            low = radius
        else:
            high = radius
        step = (value - volume) / slope if slope > 0.0 else 0.5 * (radius - low)
        trial = radius - step
        if slope > 0.0 and abs(step) <= tolerance * radius and low <= trial <= high:
            radius = trial
            break
        if not low < trial < high or slope <= 0.0:
            trial = 0.5 * (low + high)
        if high - low <= tolerance * radius:
            break
        radius = trial
        value, slope, _, _ = clipped_volume(polygons, distances, radius)
    _, _, areas, omegas = clipped_volume(polygons, distances, radius)
    state.update(areas=areas, solid_angles=omegas)
    return radius, state
