"""numba kernels of hexahedron geometry: exact volumes and characteristic lengths.

Node coordinates are x = X + u (reference points plus displacement), so the same kernels serve the
reference and every deformed configuration.
"""

import math

import numba
import numpy as np

from densecontact.numba_options import NUMBA_OPTIONS, PARALLEL_OPTIONS

_G = 1.0 / math.sqrt(3.0)
_XI = np.array([-1.0, 1.0, 1.0, -1.0, -1.0, 1.0, 1.0, -1.0])
_ETA = np.array([-1.0, -1.0, 1.0, 1.0, -1.0, -1.0, 1.0, 1.0])
_ZETA = np.array([-1.0, -1.0, -1.0, -1.0, 1.0, 1.0, 1.0, 1.0])
# For each corner, its three edge neighbours in right-handed order (Verdict's scaled Jacobian).
_CORNER_NEIGHBOURS = np.array(
    [[1, 3, 4], [2, 0, 5], [3, 1, 6], [0, 2, 7], [7, 5, 0], [4, 6, 1], [5, 7, 2], [6, 4, 3]]
)
# Faces as node quadruples (counter-clockwise from outside).
_FACES = np.array(
    [[0, 3, 2, 1], [4, 5, 6, 7], [0, 1, 5, 4], [1, 2, 6, 5], [2, 3, 7, 6], [3, 0, 4, 7]]
)


@numba.njit(**NUMBA_OPTIONS)
def hexahedron_volume(points, displacement, cells, e):
    """Exact volume of trilinear hexahedron ``e``: Σ of det J at the 2×2×2 Gauss points [m³]."""
    volume = 0.0
    for p in range(8):
        gx, gy, gz = _G * _XI[p], _G * _ETA[p], _G * _ZETA[p]
        j00 = j01 = j02 = j10 = j11 = j12 = j20 = j21 = j22 = 0.0
        for i in range(8):
            xi, eta, zeta = _XI[i], _ETA[i], _ZETA[i]
            a, b, c = 1.0 + xi * gx, 1.0 + eta * gy, 1.0 + zeta * gz
            dx, dy, dz = 0.125 * xi * b * c, 0.125 * eta * a * c, 0.125 * zeta * a * b
            node = cells[e, i]
            x = points[node, 0] + displacement[node, 0]
            y = points[node, 1] + displacement[node, 1]
            z = points[node, 2] + displacement[node, 2]
            j00 += x * dx
            j01 += x * dy
            j02 += x * dz
            j10 += y * dx
            j11 += y * dy
            j12 += y * dz
            j20 += z * dx
            j21 += z * dy
            j22 += z * dz
        volume += (
            j00 * (j11 * j22 - j12 * j21)
            - j01 * (j10 * j22 - j12 * j20)
            + j02 * (j10 * j21 - j11 * j20)
        )
    return volume


@numba.njit(**PARALLEL_OPTIONS)
def hexahedron_volumes(points, displacement, cells, out):
    """Exact volume of every hexahedron into ``out`` (n_elements,)."""
    for e in numba.prange(cells.shape[0]):
        out[e] = hexahedron_volume(points, displacement, cells, e)


@numba.njit(**NUMBA_OPTIONS)
def largest_face_area(points, displacement, cells, e):
    """Largest face area of hexahedron ``e``: ½|d1 × d2| with d1, d2 the face diagonals [m²]."""
    largest = 0.0
    for f in range(6):
        a, b = cells[e, _FACES[f, 0]], cells[e, _FACES[f, 1]]
        c, d = cells[e, _FACES[f, 2]], cells[e, _FACES[f, 3]]
        p0 = points[c, 0] + displacement[c, 0] - points[a, 0] - displacement[a, 0]
        p1 = points[c, 1] + displacement[c, 1] - points[a, 1] - displacement[a, 1]
        p2 = points[c, 2] + displacement[c, 2] - points[a, 2] - displacement[a, 2]
        q0 = points[d, 0] + displacement[d, 0] - points[b, 0] - displacement[b, 0]
        q1 = points[d, 1] + displacement[d, 1] - points[b, 1] - displacement[b, 1]
        q2 = points[d, 2] + displacement[d, 2] - points[b, 2] - displacement[b, 2]
        n0, n1, n2 = p1 * q2 - p2 * q1, p2 * q0 - p0 * q2, p0 * q1 - p1 * q0
        largest = max(largest, 0.5 * math.sqrt(n0 * n0 + n1 * n1 + n2 * n2))
    return largest


@numba.njit(**NUMBA_OPTIONS)
def scaled_jacobian(points, displacement, cells, e):
    """Minimum over the corners of hexahedron ``e`` of the triple product of its unit edges.

    1 for a cube, ≤ 0 if a corner is inverted (which the one-point det F does not see when the
    inversion is an hourglass shape).
    """
    worst = math.inf
    for corner in range(8):
        o = cells[e, corner]
        ox = points[o, 0] + displacement[o, 0]
        oy = points[o, 1] + displacement[o, 1]
        oz = points[o, 2] + displacement[o, 2]
        a = cells[e, _CORNER_NEIGHBOURS[corner, 0]]
        b = cells[e, _CORNER_NEIGHBOURS[corner, 1]]
        c = cells[e, _CORNER_NEIGHBOURS[corner, 2]]
        ax = points[a, 0] + displacement[a, 0] - ox
        ay = points[a, 1] + displacement[a, 1] - oy
        az = points[a, 2] + displacement[a, 2] - oz
        bx = points[b, 0] + displacement[b, 0] - ox
        by = points[b, 1] + displacement[b, 1] - oy
        bz = points[b, 2] + displacement[b, 2] - oz
        cx = points[c, 0] + displacement[c, 0] - ox
        cy = points[c, 1] + displacement[c, 1] - oy
        cz = points[c, 2] + displacement[c, 2] - oz
        triple = ax * (by * cz - bz * cy) - ay * (bx * cz - bz * cx) + az * (bx * cy - by * cx)
        lengths = (ax * ax + ay * ay + az * az) * (bx * bx + by * by + bz * bz) * (cx * cx + cy * cy + cz * cz)
        worst = min(worst, triple / math.sqrt(lengths))
    return worst


@numba.njit(**PARALLEL_OPTIONS)
def scaled_jacobians(points, displacement, cells, out):
    """Minimum scaled Jacobian of every hexahedron into ``out`` (n_elements,)."""
    for e in numba.prange(cells.shape[0]):
        out[e] = scaled_jacobian(points, displacement, cells, e)


@numba.njit(**PARALLEL_OPTIONS)
def inspect_elements(points, displacement, cells, quality):
    """One pass for the solver: scaled Jacobians into ``quality``; returns min_e V_e/A_max,e [m].

    The length is that of the stable time step (docs/fem.md §3).
    """
    shortest = math.inf
    for e in numba.prange(cells.shape[0]):
        quality[e] = scaled_jacobian(points, displacement, cells, e)
        volume = hexahedron_volume(points, displacement, cells, e)
        shortest = min(shortest, volume / largest_face_area(points, displacement, cells, e))
    return shortest
