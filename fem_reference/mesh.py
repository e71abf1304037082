"""Hexahedral meshes: a generic container and the sphere-octant generator (docs/fem.md §4).

Arrays follow the meshio/pyvista layout: ``points (n_nodes, 3)`` float64 and ``cells (n_elements, 8)``
int64 in VTK hexahedron order, which is also the Flanagan–Belytschko order used by the element::

    node   0   1   2   3   4   5   6   7
    xi    -1  +1  +1  -1  -1  +1  +1  -1
    eta   -1  -1  +1  +1  -1  -1  +1  +1
    zeta  -1  -1  -1  -1  +1  +1  +1  +1

The octant mesh is an inner "bulged" cube of n³ elements plus three radial shell blocks of n²·m
elements each, so it has n³ + 3n²m elements; (n, m) = (24, 16) gives the paper's ≈41 500.
Nodes on the symmetry planes x = 0, y = 0, z = 0 have that coordinate exactly zero, and the outer
nodes lie exactly on the sphere.
"""

import math

import numpy as np

from densecontact import checks

from . import _geometry_kernels as geometry

MAX_ELEMENTS = 2_000_000
"""Largest octant mesh :func:`octant_mesh` builds: about 8 GB for a simulation at
:data:`BYTES_PER_ELEMENT` (the paper's mesh, n = 24 and m = 16, has 41 472 elements)."""
BYTES_PER_ELEMENT = 3.9e3
"""Peak memory of mesh, material state and solver per element, measured at n = 24 and 48
(3.87 and 3.78 kB)."""

# Parent coordinates of the eight nodes (VTK = FB order), shape (8, 3).
PARENT_COORDINATES = np.array(
    [[-1, -1, -1], [1, -1, -1], [1, 1, -1], [-1, 1, -1],
     [-1, -1, 1], [1, -1, 1], [1, 1, 1], [-1, 1, 1]],
    dtype=np.float64,
)

def gauss_shape_derivatives():
    """Parent-coordinate derivatives dN_I/dξ_k at the 2×2×2 Gauss points, shape (8, 8, 3)."""
    g = 1.0 / math.sqrt(3.0)
    gauss = PARENT_COORDINATES * g
    xi = PARENT_COORDINATES
    derivatives = np.empty((8, 8, 3))
    for p, point in enumerate(gauss):
        factors = 1.0 + xi * point  # (8, 3): (1 + ξ_I ξ), (1 + η_I η), (1 + ζ_I ζ)
        for k in range(3):
            others = [j for j in range(3) if j != k]
            derivatives[p, :, k] = xi[:, k] * factors[:, others[0]] * factors[:, others[1]] / 8.0
    return derivatives


def gauss_jacobians(points, cells):
    """Jacobians dX/dξ at the 2×2×2 Gauss points of every hexahedron, shape (n_elements, 8, 3, 3)."""
    corners = points[cells]  # (e, I, a)
    return np.einsum("eIa,pIk->epak", corners, gauss_shape_derivatives())


def hexahedron_volumes(points, cells, displacement=None):
    """Exact volumes of trilinear hexahedra (2×2×2 Gauss integration of det J), shape (n_elements,).

    With ``displacement`` (n_nodes, 3) the volumes of the displaced configuration.
    """
    points, cells, u = _geometry_arguments(points, cells, displacement)
    out = np.empty(len(cells))
    geometry.hexahedron_volumes(points, u, cells, out)
    return out


def scaled_jacobians(points, cells, displacement=None):
    """Minimum scaled Jacobian of every hexahedron (Verdict definition), shape (n_elements,).

    At each corner the three edges to its neighbours are normalised and their triple product taken;
    the element value is the minimum over the eight corners: 1 for a cube, ≤ 0 for an inverted corner.
    """
    points, cells, u = _geometry_arguments(points, cells, displacement)
    out = np.empty(len(cells))
    geometry.scaled_jacobians(points, u, cells, out)
    return out


def _geometry_arguments(points, cells, displacement):
    points = np.ascontiguousarray(points, dtype=np.float64)
    cells = np.ascontiguousarray(cells, dtype=np.int64)
    if displacement is None:
        return points, cells, np.zeros_like(points)
    return points, cells, np.ascontiguousarray(displacement, dtype=np.float64)


class HexMesh:
    """A mesh of trilinear hexahedra.

    Parameters
    ----------
    points : array_like, shape (n_nodes, 3)
        Node coordinates [m].
    cells : array_like, shape (n_elements, 8)
        Node indices of each hexahedron in VTK order.
    """

    def __init__(self, points, cells):
        self.points = checks.finite_array("points", points, shape=(-1, 3))
        self.cells = np.ascontiguousarray(cells, dtype=np.int64)
        if self.cells.ndim != 2 or self.cells.shape[1] != 8:
            raise ValueError(f"cells must have shape (n, 8), got {self.cells.shape}")
        if self.cells.size and (self.cells.min() < 0 or self.cells.max() >= len(self.points)):
            raise ValueError(f"cells must index points, i.e. lie in [0, {len(self.points) - 1}]")

    @property
    def n_nodes(self):
        return len(self.points)

    @property
    def n_elements(self):
        return len(self.cells)

    def element_volumes(self, displacement=None):
        """Exact element volumes [m³] in the reference or the displaced configuration."""
        if displacement is not None:
            displacement = checks.finite_array("displacement", displacement, shape=self.points.shape)
        return hexahedron_volumes(self.points, self.cells, displacement)

    def volume(self, displacement=None):
        """Total mesh volume [m³]."""
        return float(self.element_volumes(displacement).sum())

    def scaled_jacobians(self, displacement=None):
        """Minimum scaled Jacobian per element (1 is a cube)."""
        if displacement is not None:
            displacement = checks.finite_array("displacement", displacement, shape=self.points.shape)
        return scaled_jacobians(self.points, self.cells, displacement)

    def as_meshio(self, displacement=None, point_data=None, cell_data=None):
        """Return a ``meshio.Mesh`` of hexahedra, optionally displaced, with extra data fields.

        ``cell_data`` maps names to arrays of shape (n_elements, ...), as meshio's single-block
        ``{"name": [array]}`` is built here.
        """
        import meshio

        cell_blocks = {name: [np.asarray(value)] for name, value in (cell_data or {}).items()}
        return meshio.Mesh(
            self._current(displacement),
            [("hexahedron", self.cells)],
            point_data=dict(point_data or {}),
            cell_data=cell_blocks,
        )

    def _current(self, displacement):
        if displacement is None:
            return self.points
        return self.points + checks.finite_array("displacement", displacement, shape=self.points.shape)


class BallMesh(HexMesh):
    """A mesh of a sphere of radius ``radius``, or of a part of it, at mesh levels n, m (what the
    octant and the full sphere share); subclasses give ``exact_volume``."""

    def __init__(self, points, cells, radius, n, m):
        super().__init__(points, cells)
        self.radius = float(radius)
        self.n = int(n)
        self.m = int(m)

    def volume_error(self):
        """Relative error of the discrete volume against ``exact_volume`` (negative: the mesh is smaller)."""
        return self.volume() / self.exact_volume - 1.0

    def _repr_extra(self):
        return ""

    def __repr__(self):
        return (
            f"{type(self).__name__}(radius={self.radius:g}, n={self.n}, m={self.m}: "
            f"{self.n_elements} elements, {self.n_nodes} nodes{self._repr_extra()})"
        )


class OctantMesh(BallMesh):
    """Mesh of the octant x, y, z ≥ 0 of a sphere of radius ``radius`` (see :func:`octant_mesh`)."""

    @property
    def exact_volume(self):
        """Volume of the ideal sphere octant, πR³/6 [m³]."""
        return math.pi * self.radius**3 / 6.0


def octant_mesh(radius=0.5e-3, n=12, m=8, inner_fraction=0.45, bulge=0.6):
    """Mesh one octant of a sphere: an inner bulged cube plus three radial shell blocks.

    The inner block maps the logical grid ξ ∈ [0, 1]³ to p = sξ with s = ``inner_fraction``·R,
    bulged by the degree-0 homogeneous factor g(p) = (1 − w) + w √3 |p|∞ / |p|₂ (w = ``bulge``), so
    that each |p|∞ = const shell is a scaled copy of the bulged outer face. Each node S of the
    inner block's outer faces is joined to R·S/|S| on the sphere by a straight line with ``m``
    equal divisions (docs/fem.md §4).

    Parameters
    ----------
    radius : float
        Sphere radius R [m].
    n : int
        Elements along each edge of the inner cube (≥ 1).
    m : int
        Elements across the radial shell (≥ 1); n³ + 3n²m ≤ :data:`MAX_ELEMENTS`.
    inner_fraction : float
        Half-size of the inner cube over R, in (0, 1/√3).
    bulge : float
        Bulge weight w in [0, 1): 0 is a flat cube; 0.6 gives the best minimum scaled Jacobian.

    Returns
    -------
    OctantMesh
        n³ + 3n²m elements and (n+1)³ + m(3(n+1)² − 3(n+1) + 1) nodes.
    """
    radius = checks.positive("radius", radius)
    n = checks.integer("n", n, low=1)
    m = checks.integer("m", m, low=1)
    elements = n**3 + 3 * n**2 * m
    if elements > MAX_ELEMENTS:
        raise ValueError(
            f"octant_mesh(n={n}, m={m}) would have {elements:,} elements; at most {MAX_ELEMENTS:,} are "
            f"supported (a simulation needs about {BYTES_PER_ELEMENT / 1e3:.0f} kB per element: "
            f"{elements * BYTES_PER_ELEMENT / 1e9:,.0f} GB); lower n or m")
    inner_fraction = checks.in_range("inner_fraction", inner_fraction, 0.0, 1.0 / math.sqrt(3.0))
    bulge = checks.in_range("bulge", bulge, 0.0, 1.0, low_open=False)

    grid = np.linspace(0.0, 1.0, n + 1)
    logical = np.stack(np.meshgrid(grid, grid, grid, indexing="ij"), axis=-1).reshape(-1, 3)
    p = inner_fraction * radius * logical
    sup, length = p.max(axis=1), np.linalg.norm(p, axis=1)
    safe = np.where(length > 0.0, length, 1.0)
    factor = np.where(length > 0.0, (1.0 - bulge) + bulge * math.sqrt(3.0) * sup / safe, 1.0)
    inner_points = p * factor[:, None]

    inner_ids = np.arange((n + 1) ** 3).reshape(n + 1, n + 1, n + 1)
    on_surface = np.zeros((n + 1,) * 3, dtype=bool)
    on_surface[n, :, :] = on_surface[:, n, :] = on_surface[:, :, n] = True
    surface_ids = inner_ids[on_surface]  # ascending inner ids of the inner block's outer faces
    surface_rank = np.full(inner_ids.size, -1)
    surface_rank[surface_ids] = np.arange(len(surface_ids))

    start = inner_points[surface_ids]
    end = radius * start / np.linalg.norm(start, axis=1, keepdims=True)
    fractions = np.arange(1, m + 1) / m
    shell_points = start[None] * (1.0 - fractions[:, None, None]) + end[None] * fractions[:, None, None]
    points = np.concatenate([inner_points, shell_points.reshape(-1, 3)])

    blocks = [_structured_hexahedra(inner_ids)]
    for axis in range(3):
        face = np.take(inner_ids, n, axis=axis)  # (n+1, n+1) ids on the face ξ_axis = 1
        layers = [face] + [
            (inner_ids.size + layer * len(surface_ids) + surface_rank[face]) for layer in range(m)
        ]
        grid_ids = np.stack(layers, axis=axis)  # the radial layer index takes the place of ξ_axis
        blocks.append(_structured_hexahedra(grid_ids))
    points, cells = _numbered_by_first_use(points, np.concatenate(blocks))
    return OctantMesh(points, cells, radius, n, m)


def _numbered_by_first_use(points, cells):
    """Renumber nodes in the order the cells first use them, so that neighbouring elements share
    nearby nodes and a split of the element range across threads matches a split of the nodes."""
    _, first = np.unique(cells.ravel(), return_index=True)
    order = np.argsort(first, kind="stable")  # old node ids in order of first use
    new_id = np.empty(len(order), dtype=np.int64)
    new_id[order] = np.arange(len(order))
    return points[order], new_id[cells]


def _structured_hexahedra(ids):
    """Hexahedra of a structured block of node ids (a, b, c), in VTK order (right-handed if a, b, c are)."""
    lo, hi = slice(0, -1), slice(1, None)
    corners = [
        ids[lo, lo, lo], ids[hi, lo, lo], ids[hi, hi, lo], ids[lo, hi, lo],
        ids[lo, lo, hi], ids[hi, lo, hi], ids[hi, hi, hi], ids[lo, hi, hi],
    ]
    return np.stack([corner.ravel() for corner in corners], axis=1)


# Faces of a VTK hexahedron as node quadruples, each ordered so that (x1 − x0) × (x3 − x0) points
# out of the element (the first is the ζ = −1 face: 0 → 3 is +η, 0 → 1 is +ξ, η × ξ = −ζ).
HEXAHEDRON_FACES = np.array(
    [[0, 3, 2, 1], [4, 5, 6, 7], [0, 1, 5, 4], [1, 2, 6, 5], [2, 3, 7, 6], [3, 0, 4, 7]]
)
# Node permutation that reverses ξ in VTK order: the cells of a mirrored (left-handed) copy.
_REVERSE_XI = np.array([1, 0, 3, 2, 5, 4, 7, 6])


def boundary_faces(cells):
    """Element faces that belong to one hexahedron only, shape (n_faces, 4), outward-ordered
    (:data:`HEXAHEDRON_FACES`); the faces of a closed mesh's surface."""
    faces = np.asarray(cells)[:, HEXAHEDRON_FACES].reshape(-1, 4)
    _, first, counts = np.unique(np.sort(faces, axis=1), axis=0, return_index=True, return_counts=True)
    return np.ascontiguousarray(faces[np.sort(first[counts == 1])])


class SphereMesh(BallMesh):
    """Mesh of a full sphere of ``radius`` centred at the origin (see :func:`sphere_mesh`).

    Attributes
    ----------
    faces : ndarray (n_faces, 4) of int64
        The surface quadrilaterals, outward-ordered (:func:`boundary_faces`).
    surface_nodes : ndarray of int64
        Ascending ids of the nodes on the surface.
    """

    def __init__(self, points, cells, radius, n, m):
        super().__init__(points, cells, radius, n, m)
        self.faces = boundary_faces(self.cells)
        self.surface_nodes = np.unique(self.faces)

    @property
    def exact_volume(self):
        """Volume of the ideal sphere, 4πR³/3 [m³]."""
        return 4.0 * math.pi * self.radius**3 / 3.0

    def _repr_extra(self):
        return f", {len(self.faces)} surface faces"


def sphere_mesh(radius=0.5e-3, n=12, m=8, inner_fraction=0.45, bulge=0.6):
    """Mesh a full sphere: :func:`octant_mesh` mirrored into the eight octants, coincident nodes merged.

    A copy mirrored in an odd number of planes is left-handed; its cells take the ξ-reversed
    node order (0 ↔ 1, 2 ↔ 3, 4 ↔ 5, 6 ↔ 7), so every cell stays a right-handed VTK hexahedron with
    the octant's Jacobians. Nodes on the symmetry planes have a coordinate exactly 0 in the
    octant, so their mirror images coincide exactly and merge (docs/fem.md §7.1).

    Parameters are those of :func:`octant_mesh`.

    Returns
    -------
    SphereMesh
        8(n³ + 3n²m) elements; the nodes renumbered in order of first use.
    """
    octant = octant_mesh(radius, n, m, inner_fraction, bulge)
    points, cells = [], []
    for index, signs in enumerate(np.array(np.meshgrid([1, -1], [1, -1], [1, -1], indexing="ij")).reshape(3, -1).T):
        points.append(octant.points * signs + 0.0)  # + 0.0 turns −0.0 into 0.0
        copy = octant.cells + index * octant.n_nodes
        cells.append(copy[:, _REVERSE_XI] if np.prod(signs) < 0 else copy)
    unique, inverse = np.unique(np.concatenate(points), axis=0, return_inverse=True)
    merged = inverse.reshape(-1)[np.concatenate(cells)]
    points, cells = _numbered_by_first_use(unique, merged)
    return SphereMesh(points, cells, octant.radius, octant.n, octant.m)
