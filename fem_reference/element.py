"""One-point mean-strain hexahedra with physical hourglass stabilisation, and the solid they form.

:class:`ElementReference` holds what the total-Lagrangian element needs from the reference
configuration, computed once (docs/fem.md §1.2–1.6):

- B0_I = (1/V0) ∫ ∂N_I/∂X dV, the Flanagan–Belytschko mean gradient (exact by 2×2×2 Gauss), and V0;
- the stabilisation vectors, either FB's γ_α = ⅛ [h_α − Σ_j (h_α·X_j) B0_j] (``"gamma"``, passes
  the patch test on any hexahedron) or Reese's h_α/8 (``"h"``, the paper's variant, exact only on
  parallelepipeds), with H_α = Σ_I γ_αI X_I (zero for ``"gamma"``);
- the element frame E0, the rotation nearest to the normalised centre-Jacobian columns j_k/a_k,
  with j_k = ⅛ Σ_I ξ_kI X_I and half-lengths a_k = |j_k|.

:class:`Solid` joins a mesh, a material and the element into nodal internal forces, lumped masses
and a per-element plastic state.
"""

import numpy as np

from densecontact import checks

from . import _element_kernels as kernels
from .material import MaterialState
from .mesh import PARENT_COORDINATES, gauss_jacobians, gauss_shape_derivatives

STABILISATIONS = ("gamma", "h")

# Hourglass base vectors h_α (ηζ, ξζ, ξη, ξηζ) at the eight nodes, shape (4, 8).
HOURGLASS_VECTORS = np.stack(
    [
        PARENT_COORDINATES[:, 1] * PARENT_COORDINATES[:, 2],
        PARENT_COORDINATES[:, 0] * PARENT_COORDINATES[:, 2],
        PARENT_COORDINATES[:, 0] * PARENT_COORDINATES[:, 1],
        PARENT_COORDINATES.prod(axis=1),
    ]
)


class ElementReference:
    """Reference-configuration data of one-point hexahedra (module docstring).

    Parameters
    ----------
    points : ndarray, shape (n_nodes, 3)
        Reference node coordinates [m].
    cells : ndarray, shape (n_elements, 8)
        Hexahedra in VTK order; every Gauss-point Jacobian must be positive.
    stabilisation : {"gamma", "h"}
        Stabilisation vectors: Flanagan–Belytschko γ_α or Reese's h_α/8.
    """

    def __init__(self, points, cells, stabilisation="gamma"):
        self.stabilisation = checks.choice("stabilisation", stabilisation, STABILISATIONS)
        self.cells = np.ascontiguousarray(cells, dtype=np.int64)
        corners = points[self.cells]
        jacobians = gauss_jacobians(points, self.cells)
        determinants = np.linalg.det(jacobians)
        if np.any(determinants <= 0.0):
            bad = np.flatnonzero((determinants <= 0.0).any(axis=1))
            raise ValueError(
                f"cells must be right-handed hexahedra in VTK order; {len(bad)} have det J ≤ 0 "
                f"at a Gauss point (first: element {bad[0]})"
            )
        self.volumes = determinants.sum(axis=1)
        physical = np.einsum("pIk,epka->epIa", gauss_shape_derivatives(), np.linalg.inv(jacobians))
        self.gradients = np.ascontiguousarray(
            np.einsum("ep,epIa->eIa", determinants, physical) / self.volumes[:, None, None]
        )
        centre_jacobian = np.einsum("Ik,eIa->eak", PARENT_COORDINATES, corners) / 8.0
        self.half_lengths = np.linalg.norm(centre_jacobian, axis=1)
        left, _, right = np.linalg.svd(centre_jacobian / self.half_lengths[:, None, :])
        self.frames = np.ascontiguousarray(left @ right)
        if stabilisation == "gamma":
            projections = np.einsum("aI,eIj->eaj", HOURGLASS_VECTORS, corners)
            vectors = HOURGLASS_VECTORS[None] - np.einsum("eaj,eIj->eaI", projections, self.gradients)
        else:
            vectors = np.broadcast_to(HOURGLASS_VECTORS, (len(self.cells), 4, 8))
        self.stabilisation_vectors = np.ascontiguousarray(vectors / 8.0)
        self.offsets = np.ascontiguousarray(
            np.einsum("eaI,eIj->eaj", self.stabilisation_vectors, corners)
        )
        if stabilisation == "gamma":
            self.offsets[:] = 0.0  # γ_α · X_j = 0 exactly; the computed residue is round-off
        # what the element kernel reads: nothing where H_α = 0 (it then skips the offset terms)
        self.kernel_offsets = self.offsets if stabilisation == "h" else np.zeros((0, 4, 3))
        self.geometry = np.ascontiguousarray(
            np.column_stack([self.volumes, 1.0 / self.half_lengths])
        )


def hourglass_moduli(material):
    """(M_b, M_c, μ, M_4) = (2μ/(1−ν), 2μν/(1−ν), μ, 4μ/3) [Pa] of the EAS-derived stiffness."""
    mu, nu = material.shear_modulus, material.nu
    return np.array([2.0 * mu / (1.0 - nu), 2.0 * mu * nu / (1.0 - nu), mu, 4.0 * mu / 3.0])


class Solid:
    """A meshed body of one material: internal forces, energies, lumped masses, plastic state.

    Parameters
    ----------
    mesh : HexMesh
        The mesh (any object with ``points`` (n, 3) and ``cells`` (m, 8)).
    material : Material
        The material of every element.
    stabilisation : {"gamma", "h"}
        Hourglass stabilisation vectors (see :class:`ElementReference`).
    hourglass_scale : float
        Factor on the hourglass moduli, in (0, 1] (1: the EAS-derived stiffness). The moduli are
        elastic, so where elements flow plastically they resist the non-uniform deformation more
        than the material would; softening them measures how much of a result that is.
    """

    def __init__(self, mesh, material, stabilisation="gamma", hourglass_scale=1.0):
        self.mesh = mesh
        self.material = material
        self.reference = ElementReference(mesh.points, mesh.cells, stabilisation)
        self.state = MaterialState.virgin(mesh.n_elements)
        self._material_parameters = np.array(
            [material.shear_modulus, material.bulk_modulus, material.kernel_yield_stress]
        )
        self.hourglass_scale = checks.in_range("hourglass_scale", hourglass_scale, 0.0, 1.0, high_open=False)
        self._hourglass_moduli = self.hourglass_scale * hourglass_moduli(material)
        self.element_forces = np.zeros((mesh.n_elements, 8, 3))
        self.element_energies = np.zeros((mesh.n_elements, 3))
        self.node_offsets, self.node_slots = _node_to_slots(self.reference.cells, mesh.n_nodes)

    @property
    def stabilisation(self):
        return self.reference.stabilisation

    def lumped_masses(self):
        """Row-sum lumped nodal masses m_I = Σ_e ρ0 V0_e / 8 [kg], shape (n_nodes,)."""
        masses = np.zeros(self.mesh.n_nodes)
        share = np.repeat(self.material.density * self.reference.volumes / 8.0, 8)
        np.add.at(masses, self.reference.cells.ravel(), share)
        return masses

    def kernel_arguments(self):
        """Reference points, element arrays and parameters in the order ``element_pass`` takes them
        after the displacement."""
        r = self.reference
        return (
            self.mesh.points, r.cells, r.gradients, r.stabilisation_vectors, r.frames, r.kernel_offsets, r.geometry,
            self.state.plastic_metric, self.state.plastic_strain,
            self._material_parameters, self._hourglass_moduli, self.material.volumetric_code,
        )

    def internal_forces(self, displacement, commit=False):
        """Nodal internal forces f_int = ∂(stored energy)/∂x [N] at a displacement, shape (n_nodes, 3).

        The element forces and energies (``element_forces``; ``element_energies``: elastic and
        hourglass energy [J] and the displaced volume [m³]) are kept. With ``commit`` the plastic state advances to this displacement
        (one return-map step from the current state); otherwise it is left as it was.
        """
        u = checks.finite_array("displacement", displacement, shape=self.mesh.points.shape)
        bad = kernels.element_pass(
            *self.element_pass_arguments(u), commit, self.element_forces, self.element_energies, True
        )
        if bad:
            raise ValueError(f"displacement inverts {bad} elements (det F ≤ 0)")
        return self.assemble(self.element_forces)

    def element_pass_arguments(self, displacement):
        """The arguments of ``_element_kernels.element_pass`` up to ``commit``, at a displacement."""
        arguments = self.kernel_arguments()
        return (arguments[0], displacement) + arguments[1:]

    def assemble(self, element_forces):
        """Sum per-element nodal forces (n_elements, 8, 3) into nodes (n_nodes, 3)."""
        out = np.empty((self.mesh.n_nodes, 3))
        kernels.assemble(element_forces.reshape(-1, 3), self.node_offsets, self.node_slots, out)
        return out

    def deformation_gradients(self, displacement):
        """Mean deformation gradients F = 𝟙 + Σ_I u_I ⊗ B0_I, shape (n_elements, 3, 3)."""
        u = np.asarray(displacement, dtype=np.float64)[self.reference.cells]
        return np.eye(3) + np.einsum("eIa,eIb->eab", u, self.reference.gradients)

    def plastic_dissipation(self):
        """Σ_e V0 σy ε̄p [J]: the plastic work of a perfectly plastic Kirchhoff-yield material."""
        if self.material.is_elastic:
            return 0.0
        return float(self.material.yield_stress * self.reference.volumes @ self.state.plastic_strain)


def _node_to_slots(cells, n_nodes):
    """CSR map node → slots e·8 + local of the element nodal forces that act on it."""
    flat = cells.ravel()
    order = np.argsort(flat, kind="stable")
    counts = np.bincount(flat, minlength=n_nodes)
    offsets = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    return offsets, order.astype(np.int64)
