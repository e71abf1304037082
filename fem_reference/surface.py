"""Contact areas on the rigid walls, from the deformed outer surface of the octant (docs/fem.md §3).

The outer surface is the set of element faces whose four nodes lie on the sphere |X| = R in the
reference configuration. For wall k (the plane n_k·x = d_k; an axis wall x_k = w_k) a node is in
contact when the solver's kinematic constraint held it in the last step (``Simulation.contact[:, k]``).
Two areas are measured in the current configuration, projected onto the wall plane:

- **nodal tributary area** A_trib = Σ_f A_f n_c,f / 4: each outer face f contributes a quarter of
  its projected area A_f per contact node (docs/fem.md §3, item 1; equal to the face-fraction form);
- **interpolated boundary** A_int: the contact region of a face whose nodes are partly in contact
  is the polygon through its contact nodes and one point on each mixed edge (contact node C, free
  node F). The point lies at the distance d = g_F / tan θ_F from F toward C (clipped to the edge),
  with g_F = d_k − n_k·x_F the gap of F and θ_F the angle between the wall and the free surface at F
  (mean normal of F's faces that have no contact node): the free surface continued straight from F
  meets the wall there. Where F has no such face the point is the edge midpoint. This places the
  contact boundary to within a fraction of an element (docs/fem.md §3, item 3).

On a discrete truncated sphere (nodes beyond the plane moved onto it) the two bracket the exact
quarter disc: at n = 24 the interpolated area is 0.6–1.9 % high (the free surface steepens away
from the boundary, so the straight continuation falls short) and the tributary area 0.7–1.4 % low,
for w/R = 0.95 … 0.8 (``tests/test_fem_reference_scenes.py``).

Both are the octant's areas; a full particle's face has ``PlaneWall.multiplicity`` × (4× for an
axis wall, 2× for a (1, 1, 0) wall, 1× for a (1, 1, 1) wall).
"""

import numpy as np

# Faces of a VTK hexahedron as node quadruples in cyclic order.
_FACES = np.array(
    [[0, 3, 2, 1], [4, 5, 6, 7], [0, 1, 5, 4], [1, 2, 6, 5], [2, 3, 7, 6], [3, 0, 4, 7]]
)


def outer_faces(points, cells, radius, tolerance=1e-9):
    """Faces (n_faces, 4) of the hexahedra whose four nodes lie on the sphere of ``radius``, in cyclic order."""
    on_sphere = np.abs(np.linalg.norm(points, axis=1) - radius) <= tolerance * radius
    faces = cells[:, _FACES].reshape(-1, 4)
    return np.ascontiguousarray(faces[on_sphere[faces].all(axis=1)])


class ContactSurface:
    """Measures the contact areas of plane walls on a deformed octant (module docstring).

    Parameters
    ----------
    points : ndarray (n_nodes, 3)
        Reference coordinates [m].
    cells : ndarray (n_elements, 8)
        Hexahedra in VTK order.
    radius : float
        Radius of the meshed sphere [m].
    """

    def __init__(self, points, cells, radius):
        self.points = points
        self.faces = outer_faces(points, cells, radius)
        if len(self.faces) == 0:
            raise ValueError(f"the mesh has no faces on the sphere of radius {radius:g}")

    def areas(self, displacement, contact, walls, normals=None):
        """(interpolated-boundary areas (n_walls,), tributary areas (n_walls,)) of the octant [m²].

        Parameters
        ----------
        displacement : ndarray (n_nodes, 3)
            Current displacement [m].
        contact : ndarray (n_nodes, n_walls) of int
            1 where wall k holds the node.
        walls : ndarray (n_walls,)
            Current wall distances d_k [m].
        normals : ndarray (n_walls, 3), optional
            Unit wall normals (default: the axis walls x, y, z).
        """
        normals = np.eye(3) if normals is None else np.asarray(normals, dtype=np.float64)
        x = self.points + displacement
        corners = x[self.faces]  # (f, 4, 3)
        faces = np.cross(corners[:, 2] - corners[:, 0], corners[:, 3] - corners[:, 1])
        outward = np.einsum("fa,fa->f", faces, corners.mean(axis=1)) >= 0.0
        faces[~outward] *= -1.0
        interpolated, tributary = np.zeros(len(normals)), np.zeros(len(normals))
        for k, normal in enumerate(normals):
            flags = contact[self.faces, k] != 0  # (f, 4)
            count = flags.sum(axis=1)
            projected = 0.5 * np.abs(faces @ normal)  # ½|d1 × d2|·n: projected face area
            tributary[k] = float(projected @ count) / 4.0
            full = count == 4
            interpolated[k] = float(projected[full].sum())
            mixed = (count > 0) & ~full
            if mixed.any():
                slopes = self._free_surface_cosines(faces, flags, normal, x.shape[0])
                gaps = walls[k] - x @ normal
                interpolated[k] += _mixed_face_area(
                    self.faces[mixed], flags[mixed], x @ plane_basis(normal).T, gaps, slopes
                )
        return interpolated, tributary

    def _free_surface_cosines(self, faces, flags, normal, n_nodes):
        """(cos θ, sin θ) per node of the free surface's mean normal against the wall normal (NaN: none)."""
        free = ~flags.any(axis=1)
        summed = np.zeros((n_nodes, 3))
        for corner in range(4):
            np.add.at(summed, self.faces[free, corner], faces[free])
        length = np.linalg.norm(summed, axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            cosine = np.abs(summed @ normal) / length
        return cosine, np.sqrt(np.clip(1.0 - cosine**2, 0.0, 1.0))


def plane_basis(normal):
    """Two orthonormal vectors (2, 3) spanning the plane normal to the unit vector ``normal``; for
    an axis normal e_k the other two axes in order (so that coordinates are copied exactly)."""
    normal = np.asarray(normal, dtype=np.float64)
    for k in range(3):
        if normal[k] == 1.0:
            return np.eye(3)[[a for a in range(3) if a != k]]
    helper = np.eye(3)[int(np.argmin(np.abs(normal)))]
    first = np.cross(normal, helper)
    first /= np.linalg.norm(first)
    return np.array([first, np.cross(normal, first)])


def _mixed_face_area(faces, flags, planar, gaps, slopes):
    """Total area of the contact polygons of faces with some nodes in contact (module docstring).

    Each face yields the cyclic sequence (node 0, edge 01, node 1, edge 12, ...): a node where it is
    in contact, an edge point where the edge is mixed. Left-out entries repeat the previous kept
    point, which adds nothing to the shoelace sum.
    """
    cosine, sine = slopes
    n_faces = len(faces)
    polygon = np.empty((n_faces, 8, 2))
    keep = np.zeros((n_faces, 8), dtype=bool)
    for corner in range(4):
        nxt = (corner + 1) % 4
        a, b = faces[:, corner], faces[:, nxt]
        polygon[:, 2 * corner] = planar[a]
        keep[:, 2 * corner] = flags[:, corner]
        mixed = flags[:, corner] != flags[:, nxt]
        contact_node = np.where(flags[:, corner], a, b)
        free_node = np.where(flags[:, corner], b, a)
        edge = planar[contact_node] - planar[free_node]
        length = np.linalg.norm(edge, axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            reach = gaps[free_node] * cosine[free_node] / sine[free_node] / length
        fraction = np.where(np.isfinite(reach), np.clip(reach, 0.0, 1.0), 0.5)
        fraction = np.where(np.isnan(cosine[free_node]), 0.5, fraction)
        polygon[:, 2 * corner + 1] = planar[free_node] + fraction[:, None] * edge
        keep[:, 2 * corner + 1] = mixed
    for _ in range(2):  # forward-fill left-out entries cyclically (every face keeps ≥ 1 point)
        for j in range(8):
            left_out = ~keep[:, j]
            polygon[left_out, j] = polygon[left_out, j - 1]
            keep[left_out, j] = keep[left_out, j - 1]
    following = np.roll(polygon, -1, axis=1)
    cross = polygon[..., 0] * following[..., 1] - polygon[..., 1] * following[..., 0]
    return float(np.abs(0.5 * cross.sum(axis=1)).sum())
