"""Cubic lattices of equal spheres as wall dies: the Voronoi cell of one particle and its walls.

Under isotropic compression of a lattice packing every contact plane between two particles is a
mirror plane of the packing, so it acts on each particle as a rigid frictionless wall, and one
particle in its Voronoi cell is the exact problem (issue 21). The cubic lattices keep the mirror
planes x, y, z = 0, so the octant mesh and its rollers stay valid; in the positive octant the cell
is bounded by the walls below, each the bisector plane n·x = d of a neighbour at 2d along n.

With a the edge of the cubic unit cell and d_nn the distance of the nearest-neighbour walls:

- **sc** (simple cubic, coordination 6): neighbours at a(±1, 0, 0) …; walls x, y, z at d = a/2;
  cell a cube of volume a³ = 8 d_nn³; V_p/V_cell = π/6 = 0.5236 at d_nn = R.
- **bcc** (body-centred cubic, coordination 8 → 14): first neighbours at (a/2)(±1, ±1, ±1),
  |·| = √3a/2, bisected at d_111 = √3a/4; second neighbours at a(±1, 0, 0), |·| = a, bisected at
  d_100 = a/2. So d_111 : d_100 = √3/2 : 1, and the {100} walls start free at 2/√3 = 1.1547
  d_nn and are reached later. Cell: the truncated octahedron |x| + |y| + |z| ≤ 3a/4, |x_i| ≤ a/2
  (8 hexagonal {111} faces, 6 square {100} faces; the third neighbours' bisectors x + y = a lie
  beyond its vertices (0, a/4, a/2)), of volume a³/2 (2 particles per unit cell) = 32 d_nn³/(3√3);
  V_p/V_cell = π√3/8 = 0.6802 at d_nn = R. In the octant: the (1, 1, 1) wall, whose hexagon lies
  wholly in it, and the walls x, y, z, of which it holds a quarter each.
- **fcc** (face-centred cubic, coordination 12): neighbours at (a/2)(±1, ±1, 0) and permutations,
  |·| = a/√2, bisected at d_110 = a/(2√2) = √2a/4. Cell: the rhombic dodecahedron
  |x_i| + |x_j| ≤ a/2 (12 rhombic {110} faces; the second neighbours' bisectors x = a/2 only touch
  its vertices (a/2, 0, 0)), of volume a³/4 (4 per unit cell) = 4√2 d_nn³; V_p/V_cell =
  π/(3√2) = 0.7405 at d_nn = R. In the octant: the walls (1, 1, 0), (1, 0, 1), (0, 1, 1), of
  which it holds half each (the mirror plane through the normal cuts the rhombus).

The particle's relative density in its cell is D = V/V_cell; nominally, with V = V_p0 = 4πR_p0³/3,
D0 = (V_p/V_cell at d_nn = R)/ρ³ with ρ = d_nn/R_p0, which :meth:`Lattice.position_for_density`
inverts.
"""

import math
from dataclasses import dataclass

import numpy as np

from densecontact import checks


@dataclass(frozen=True)
class Lattice:
    """The walls of one cubic lattice's Voronoi cell in the positive octant (module docstring).

    Attributes
    ----------
    name : str
        ``"sc"``, ``"bcc"`` or ``"fcc"``.
    wall_names : tuple of str
        History column suffix of each wall, the nearest-neighbour walls first.
    normals : ndarray (n_walls, 3)
        Unit outward normals.
    distance_ratios : ndarray (n_walls,)
        d_k / d_nn of each wall (1 for the nearest-neighbour walls).
    cell_factor : float
        V_cell / d_nn³ of the full cell.
    """

    name: str
    wall_names: tuple
    normals: np.ndarray
    distance_ratios: np.ndarray
    cell_factor: float

    def cell_volume(self, nearest):
        """Volume of the full Voronoi cell [m³] with the nearest-neighbour walls at ``nearest`` [m]."""
        return self.cell_factor * checks.positive("nearest", nearest) ** 3

    @property
    def packing_fraction(self):
        """V_p/V_cell of touching spheres, d_nn = R: π/6, π√3/8, π/(3√2)."""
        return (4.0 * math.pi / 3.0) / self.cell_factor

    def nominal_density(self, rho):
        """D0 = V_p0/V_cell with the nearest-neighbour walls at ρ = d_nn/R_p0."""
        return self.packing_fraction / checks.positive("rho", rho) ** 3

    def position_for_density(self, density):
        """ρ = d_nn/R_p0 at which the nominal relative density is ``density`` (> 0)."""
        return (self.packing_fraction / checks.positive("density", density)) ** (1.0 / 3.0)


def _unit(vectors):
    vectors = np.array(vectors, dtype=np.float64)
    return vectors / np.linalg.norm(vectors, axis=1)[:, None]


LATTICES = {
    "sc": Lattice("sc", ("x", "y", "z"), np.eye(3), np.ones(3), 8.0),
    "bcc": Lattice("bcc", ("111", "x", "y", "z"), _unit([(1, 1, 1), (1, 0, 0), (0, 1, 0), (0, 0, 1)]),
                   np.array([1.0] + [2.0 / math.sqrt(3.0)] * 3), 32.0 / (3.0 * math.sqrt(3.0))),
    "fcc": Lattice("fcc", ("110", "101", "011"), _unit([(1, 1, 0), (1, 0, 1), (0, 1, 1)]),
                   np.ones(3), 4.0 * math.sqrt(2.0)),
}
"""The cubic lattices by name."""


def octant_cell_volume(normals, distances):
    """Volume [m³] of the polytope {x ≥ 0, n_k·x ≤ d_k}: the octant of a cell bounded by walls.

    The product of the distances for the three axis walls; otherwise the convex hull of the
    vertices of the halfspace intersection (scipy.spatial), inf where the walls leave it unbounded.
    """
    normals = np.asarray(normals, dtype=np.float64)
    distances = np.asarray(distances, dtype=np.float64)
    if normals.shape == (3, 3) and np.array_equal(normals, np.eye(3)):
        return float(distances.prod())
    from scipy.optimize import linprog
    from scipy.spatial import ConvexHull, HalfspaceIntersection

    # halfspaces A x + b ≤ 0: the walls and −x_i ≤ 0, inside a box far beyond them (unbounded test)
    box = 1e3 * float(np.max(distances))
    A = np.vstack([normals, -np.eye(3), np.eye(3)])
    b = np.concatenate([-distances, np.zeros(3), np.full(3, -box)])
    # Chebyshev centre: the interior point deepest inside, by a linear program
    norms = np.linalg.norm(A, axis=1)
    centre = linprog(np.r_[0.0, 0.0, 0.0, -1.0], A_ub=np.c_[A, norms], b_ub=-b, bounds=[(None, None)] * 3 + [(0, None)])
    if not centre.success or not centre.x[3] > 0.0:
        raise ValueError(f"the walls leave no room in the octant (distances {distances.tolist()})")
    vertices = HalfspaceIntersection(np.c_[A, b], centre.x[:3]).intersections
    if np.any(np.abs(vertices) >= 0.5 * box):
        return math.inf
    return float(ConvexHull(vertices).volume)
