"""The one-point hexahedron: numba kernel against numpy twins, EAS equivalence, patch tests."""

import numpy as np
import pytest
import scipy.spatial.transform as transform
import test_fem_reference_twins as twins

from validation.studies.study_fem_element import patch_test_error

from fem_reference import HexMesh, Material, Solid, hourglass_moduli
from fem_reference.element import HOURGLASS_VECTORS

ELASTIC = Material(E=10e9, nu=0.3)
PLASTIC = Material(E=10e9, nu=0.3, yield_stress=100e6)


def distorted_element(seed, amplitude=0.15, size=1e-4):
    rng = np.random.default_rng(seed)
    return size * (0.5 * (twins.NODES + 1.0) + amplitude * rng.uniform(-1, 1, (8, 3)))


def single(X, material=ELASTIC, stabilisation="gamma"):
    return Solid(HexMesh(X, np.arange(8)[None, :]), material, stabilisation)


def tangent(solid, step):
    """Central-difference stiffness ∂f/∂u at u = 0, (3n, 3n)."""
    n = solid.mesh.n_nodes * 3
    K = np.empty((n, n))
    for j in range(n):
        du = np.zeros(n)
        du[j] = step
        plus = solid.internal_forces(du.reshape(-1, 3))
        minus = solid.internal_forces(-du.reshape(-1, 3))
        K[:, j] = ((plus - minus) / (2 * step)).ravel()
    return K


@pytest.mark.parametrize("stabilisation", ["gamma", "h"])
@pytest.mark.parametrize("material", [ELASTIC, PLASTIC, Material(E=10e9, nu=0.49, yield_stress=50e6, volumetric="logarithmic")])
def test_kernel_matches_numpy_twin_along_a_plastic_path(stabilisation, material):
    X = distorted_element(seed=3)
    solid = single(X, material, stabilisation)
    rng = np.random.default_rng(4)
    rotation = transform.Rotation.from_rotvec([0.3, -0.5, 0.8]).as_matrix()
    twin_state = twins.virgin_state()
    for step in range(1, 6):
        F = rotation @ (np.eye(3) + step * np.array([[-0.02, 0.01, 0.0], [0.004, 0.01, 0.006], [0.0, 0.003, 0.015]]))
        u = X @ F.T - X + 2e-6 * rng.standard_normal((8, 3))  # plus a non-affine part
        forces = solid.internal_forces(u, commit=True)
        expected, energies, twin_state = twins.element_force(X, u, material, twin_state, stabilisation)
        scale = np.abs(expected).max()
        assert np.abs(forces - expected).max() < 1e-8 * scale  # the twin's hourglass part is a difference quotient
        assert solid.element_energies[0, :2] == pytest.approx(energies, rel=1e-10, abs=1e-14 * energies[0])
        assert solid.element_energies[0, 2] == pytest.approx(solid.mesh.volume(u), rel=1e-14)
        assert solid.state.plastic_strain[0] == pytest.approx(twin_state[2], rel=1e-10, abs=1e-15)
    if material.yield_stress is not None:
        assert solid.state.plastic_strain[0] > 0.0  # the path did reach the plastic branch


@pytest.mark.parametrize("nu", [0.3, 0.49])
def test_kernel_tangent_equals_eas18_on_a_rotated_box(nu):
    """docs/fem.md §6 test 2e on the kernel: K0 + K_hg of a 1 × 0.7 × 0.4 box is the EAS-18 stiffness."""
    material = Material(E=10e9, nu=nu)
    half = 1e-4 * np.array([0.5, 0.35, 0.2])
    rotation = transform.Rotation.from_rotvec([0.4, 0.2, -0.7]).as_matrix()
    X = (twins.NODES * half) @ rotation.T + 1e-4
    K = tangent(single(X, material), step=1e-11)
    eas = twins.eas18_stiffness(half, material.lame_lambda, material.shear_modulus)
    block = np.kron(np.eye(8), rotation)
    expected = block @ eas @ block.T
    assert np.abs(K - expected).max() < 2e-6 * np.abs(expected).max()


@pytest.mark.parametrize("stabilisation", ["gamma", "h"])
@pytest.mark.parametrize("seed", [None, 5])
def test_exactly_six_zero_eigenvalues(stabilisation, seed):
    X = twins.NODES * 5e-5 + 5e-5 if seed is None else distorted_element(seed, amplitude=0.25)
    K = tangent(single(X, ELASTIC, stabilisation), 1e-11)
    relative = np.sort(np.abs(np.linalg.eigvalsh(0.5 * (K + K.T)))) / np.abs(K).max()
    assert np.all(relative[:6] < 1e-7)
    assert relative[6] > 1e-3
    # the force is the exact gradient of an energy, R(F) included: for h on a non-parallelepiped
    # the tangent is 2 % unsymmetric without the R [c]× term of the kernel
    assert np.abs(K - K.T).max() < 1e-8 * np.abs(K).max()


def test_hourglass_stiffness_stays_bounded_as_nu_tends_to_one_half():
    """No λ in the stabilisation: its moduli tend to (4μ, 2μ, μ, 4μ/3), so no volumetric locking."""
    E = 10e9
    for nu in (0.49, 0.4999, 0.499999):
        material = Material(E=E, nu=nu)
        mu = material.shear_modulus
        assert hourglass_moduli(material) / mu == pytest.approx([2 / (1 - nu), 2 * nu / (1 - nu), 1, 4 / 3])
        assert np.all(hourglass_moduli(material) <= 4.0 * mu)
    X = distorted_element(seed=6)
    stiff = [np.linalg.eigvalsh(twins.hourglass_stiffness(X, Material(E=E, nu=nu).shear_modulus, nu)).max() for nu in (0.3, 0.4999)]
    assert stiff[1] / stiff[0] < 1.5


def test_rigid_rotation_of_a_prestressed_element_rotates_the_stress_and_keeps_no_hourglass():
    X = distorted_element(seed=7)
    solid = single(X, PLASTIC)
    F = np.diag([0.97, 1.01, 1.02])
    solid.internal_forces(X @ F.T - X, commit=True)  # a plastic prestress
    forces = solid.internal_forces(X @ F.T - X)
    energies = solid.element_energies[0, :2].copy()
    Q = transform.Rotation.from_rotvec([0.0, 0.0, np.pi / 2]).as_matrix()
    rotated = solid.internal_forces(X @ (Q @ F).T - X)
    assert np.abs(rotated - forces @ Q.T).max() < 1e-12 * np.abs(forces).max()
    assert solid.element_energies[0, :2] == pytest.approx(energies, rel=1e-12)
    assert energies[1] < 1e-25  # no hourglass energy in a homogeneous deformation


def test_hourglass_mode_energy_is_orthogonal_to_rigid_and_linear_fields():
    """Nodal pattern u = c h_α ê_k: energy = W_hg(q), force ⟂ rigid and linear modes (docs/fem.md §6 test 2e)."""
    half = 1e-4 * np.array([0.5, 0.35, 0.2])
    X = twins.NODES * half
    solid = single(X, ELASTIC)
    mu, nu = ELASTIC.shear_modulus, ELASTIC.nu
    for alpha in range(4):
        for k in range(3):
            u = np.zeros((8, 3))
            u[:, k] = 1e-9 * HOURGLASS_VECTORS[alpha]
            forces = solid.internal_forces(u)
            q = np.zeros((4, 3))
            q[alpha, k] = 1e-9
            assert solid.element_energies[0, 1] == pytest.approx(twins.hourglass_energy(q, 8 * half.prod(), half, mu, nu), rel=1e-6)
            for field in (np.ones(8), X[:, 0], X[:, 1], X[:, 2]):
                assert abs(field @ forces[:, k]) < 1e-6 * np.abs(forces).max() * np.abs(field).max()


def test_patch_test_gamma_is_exact_and_h_deviates_on_distorted_elements():
    """docs/fem.md §6 test 1a: a linear field is reproduced to round-off with γ, not with h."""
    errors = {s: patch_test_error(ELASTIC, s, perturbation=0.2, seed=8) for s in ("gamma", "h")}
    assert errors["gamma"] < 1e-10
    assert 1e-5 < errors["h"] < 0.1  # O(|h·X|): present, measured (see validation/studies/study_fem_element.py)


def test_homogeneous_deformation_gives_equal_stress_and_no_hourglass_energy_on_the_octant():
    """docs/fem.md §6 test 1b on the real mesh: every element holds the same energy density."""
    from fem_reference import octant_mesh

    mesh = octant_mesh(n=3, m=2)
    solid = Solid(mesh, ELASTIC)
    F = np.array([[0.99, 0.002, 0.0], [0.0, 1.004, 0.001], [0.003, 0.0, 0.997]])
    solid.internal_forces(mesh.points @ F.T - mesh.points)
    density = solid.element_energies[:, 0] / solid.reference.volumes
    assert np.ptp(density) < 1e-10 * density.mean()
    assert solid.element_energies[:, 1].max() < 1e-12 * solid.element_energies[:, 0].max()


def test_hourglass_scale_scales_the_hourglass_energy_and_leaves_the_mean_strain_part():
    """Solid(hourglass_scale=s): an hourglass pattern's energy times s, a homogeneous field's unchanged;
    s outside (0, 1] is refused."""
    X = distorted_element(5)
    hourglass = np.zeros((8, 3))
    hourglass[:, 1] = 1e-9 * HOURGLASS_VECTORS[2]
    linear = 1e-3 * X @ np.array([[1.0, 0.2, 0.0], [0.0, -0.5, 0.1], [0.3, 0.0, 0.4]])
    full, soft = single(X, PLASTIC), Solid(HexMesh(X, np.arange(8)[None, :]), PLASTIC, hourglass_scale=0.25)
    for u in (hourglass, linear):
        full.internal_forces(u)
        soft.internal_forces(u)
        assert soft.element_energies[0, 0] == pytest.approx(full.element_energies[0, 0], rel=1e-12)
        assert soft.element_energies[0, 1] == pytest.approx(0.25 * full.element_energies[0, 1], rel=1e-12, abs=1e-30)
        if u is hourglass:
            assert full.element_energies[0, 1] > 1e3 * abs(full.element_energies[0, 0])
    for bad in (0.0, 1.5, float("nan")):
        with pytest.raises(ValueError, match="hourglass_scale"):
            Solid(HexMesh(X, np.arange(8)[None, :]), PLASTIC, hourglass_scale=bad)
