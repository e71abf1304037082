"""Slow, independent numpy twins of the fem_reference kernels, and tests of the twins themselves.

The twins follow the textbook formulas (docs/fem.md §1–2) by a different route from the kernels:

- the material stores (F_n, b̄e_n) and forms b̄e_tr = f̄ b̄e_n f̄ᵀ as in Simo & Hughes Box 9.1
  (the kernel stores C̄p⁻¹ instead);
- the element takes R from ``scipy.linalg.polar``, the hourglass displacements from
  d_I = E0ᵀ(Rᵀx_I − X_I), and the hourglass force as the central-difference gradient of the
  energy formula (the kernel differentiates the energy by hand, including R's dependence on x);
- the EAS-18 stiffness of a box is integrated directly (2×2×2 Gauss) and condensed.

Other fem_reference test files import these functions.
"""

import itertools
import math

import numpy as np
import pytest
import scipy.linalg

NODES = np.array(
    [[-1, -1, -1], [1, -1, -1], [1, 1, -1], [-1, 1, -1], [-1, -1, 1], [1, -1, 1], [1, 1, 1], [-1, 1, 1]],
    dtype=float,
)
HOURGLASS = np.stack(
    [NODES[:, 1] * NODES[:, 2], NODES[:, 0] * NODES[:, 2], NODES[:, 0] * NODES[:, 1], NODES.prod(axis=1)]
)


# ----------------------------------------------------------------------------------------- material
def kirchhoff_pressure(J, kappa, volumetric):
    """J U'(J) written from U(J) of each volumetric function."""
    return {
        "quadratic": kappa * J * (J - 1.0),
        "simo_hughes": 0.5 * kappa * (J * J - 1.0),
        "logarithmic": kappa * math.log(J),
    }[volumetric]


def box91_step(F, state, mu, kappa, yield_stress, volumetric="quadratic"):
    """One step of Simo & Hughes Box 9.1 (no hardening, det b̄e = 1 restored on the trace); state = (F_n, b̄e_n, ε̄p)."""
    F_n, be_n, eps = state
    f = F @ np.linalg.inv(F_n)
    fbar = np.linalg.det(f) ** (-1.0 / 3.0) * f
    be = fbar @ be_n @ fbar.T
    mean = np.trace(be) / 3.0
    s = mu * (be - mean * np.eye(3))
    norm = np.linalg.norm(s)
    excess = norm - math.sqrt(2.0 / 3.0) * yield_stress
    if excess > 0.0:
        mu_bar = mu * mean
        gamma = excess / (2.0 * mu_bar)
        s = s - 2.0 * mu_bar * gamma * s / norm
        # det(s/μ + Ī 𝟙) = 1: the real root of the characteristic cubic next to tr(b̄e_tr)/3
        roots = np.roots(np.poly(-s / mu) - np.array([0.0, 0.0, 0.0, 1.0]))
        real = roots[np.abs(roots.imag) < 1e-9].real
        be = s / mu + real[np.argmin(np.abs(real - mean))] * np.eye(3)
        # ε̄p from the dissipation: the energy ½ μ Δ(tr b̄e) the return releases, less the
        # trial overshoot ½ x²/(2 μ̄) of the stress excess x above the yield surface
        released = 0.5 * mu * (3.0 * mean - np.trace(be)) - excess**2 / (4.0 * mu_bar)
        eps = eps + released / yield_stress
    J = np.linalg.det(F)
    return kirchhoff_pressure(J, kappa, volumetric) * np.eye(3) + s, (F.copy(), be, eps)


def virgin_state():
    return (np.eye(3), np.eye(3), 0.0)


def volumetric_energy(J, kappa, volumetric):
    return {
        "quadratic": 0.5 * kappa * (J - 1.0) ** 2,
        "simo_hughes": 0.5 * kappa * (0.5 * (J * J - 1.0) - math.log(J)),
        "logarithmic": 0.5 * kappa * math.log(J) ** 2,
    }[volumetric]


def neo_hookean_energy(F, mu, kappa, volumetric="quadratic"):
    """W(F) = U(J) + ½ μ (J^(−2/3) tr FFᵀ − 3) of the elastic material."""
    J = np.linalg.det(F)
    return volumetric_energy(J, kappa, volumetric) + 0.5 * mu * (J ** (-2.0 / 3.0) * np.trace(F @ F.T) - 3.0)


# ------------------------------------------------------------------------------------------ element
def gauss_points():
    g = 1.0 / math.sqrt(3.0)
    return [np.array(p) * g for p in itertools.product((-1.0, 1.0), repeat=3)]


def shape_derivatives(point):
    """dN_I/dξ_k at a parent point, (8, 3)."""
    factors = 1.0 + NODES * point
    out = np.empty((8, 3))
    out[:, 0] = NODES[:, 0] * factors[:, 1] * factors[:, 2] / 8.0
    out[:, 1] = NODES[:, 1] * factors[:, 0] * factors[:, 2] / 8.0
    out[:, 2] = NODES[:, 2] * factors[:, 0] * factors[:, 1] / 8.0
    return out


def mean_gradient(X):
    """B0 (8, 3) and V0 of one hexahedron by 2×2×2 Gauss."""
    B, V = np.zeros((8, 3)), 0.0
    for point in gauss_points():
        dN = shape_derivatives(point)
        J = X.T @ dN
        det = np.linalg.det(J)
        B += det * dN @ np.linalg.inv(J)
        V += det
    return B / V, V


def hourglass_energy(q, volume, half_lengths, mu, nu):
    """W_hg(q) of docs/fem.md §1.5, q (4, 3) in the element frame."""
    b = 1.0 / np.asarray(half_lengths)
    Mb, Mc, M4 = 2 * mu / (1 - nu), 2 * mu * nu / (1 - nu), 4 * mu / 3
    pairs = [(q[2, 1] * b[1], q[1, 2] * b[2]), (q[2, 0] * b[0], q[0, 2] * b[2]), (q[1, 0] * b[0], q[0, 1] * b[1])]
    bending = sum(Mb * (u1**2 + u2**2) + 2 * Mc * u1 * u2 for u1, u2 in pairs)
    twist = (
        (q[0, 0] * b[1] + q[1, 1] * b[0]) ** 2
        + (q[0, 0] * b[2] + q[2, 2] * b[0]) ** 2
        + (q[1, 1] * b[2] + q[2, 2] * b[1]) ** 2
    )
    mode4 = sum((q[3, k] * b[k]) ** 2 for k in range(3))
    return volume / 6 * bending + mu * volume / 6 * twist + volume / 18 * M4 * mode4


def hourglass_matrix(volume, half_lengths, mu, nu):
    """K_q (12, 12) with W_hg = ½ qᵀ K_q q, by polarisation of the quadratic form."""
    def energy(v):
        return hourglass_energy(v.reshape(4, 3), volume, half_lengths, mu, nu)

    eye = np.eye(12)
    K = np.empty((12, 12))
    for i in range(12):
        for j in range(12):
            K[i, j] = energy(eye[i] + eye[j]) - energy(eye[i]) - energy(eye[j])
    return K


def element_frame(X):
    """Centre-Jacobian half-lengths a_k and the nearest rotation E0 to [j_k / a_k]."""
    j = X.T @ NODES / 8.0
    a = np.linalg.norm(j, axis=0)
    rotation, _ = scipy.linalg.polar(j / a)
    return a, rotation


def stabilisation_vectors(X, B, stabilisation):
    if stabilisation == "h":
        return HOURGLASS / 8.0
    return (HOURGLASS - (HOURGLASS @ X) @ B.T) / 8.0


def element_force(X, u, material, state, stabilisation="gamma"):
    """Nodal internal forces (8, 3), (elastic, hourglass) energies and the new material state."""
    mu, kappa = material.shear_modulus, material.bulk_modulus
    B, V = mean_gradient(X)
    F = np.eye(3) + u.T @ B
    tau, new_state = box91_step(F, state, mu, kappa, material.kernel_yield_stress, material.volumetric)
    P = tau @ np.linalg.inv(F).T
    forces = V * B @ P.T
    step = 1e-7 * np.abs(X).max()
    for i, k in itertools.product(range(8), range(3)):
        du = np.zeros((8, 3))
        du[i, k] = step
        plus = element_hourglass_energy(X, u + du, material, stabilisation)
        minus = element_hourglass_energy(X, u - du, material, stabilisation)
        forces[i, k] += (plus - minus) / (2 * step)
    U = volumetric_energy(np.linalg.det(F), kappa, material.volumetric)
    elastic = V * (U + 0.5 * mu * (np.trace(new_state[1]) - 3.0))
    return forces, (elastic, element_hourglass_energy(X, u, material, stabilisation)), new_state


def element_hourglass_energy(X, u, material, stabilisation="gamma"):
    """W_hg(q) with q_α = Σ_I γ_αI E0ᵀ(Rᵀ x_I − X_I) and R = polar(F) (docs/fem.md §1.6)."""
    B, V = mean_gradient(X)
    R, _ = scipy.linalg.polar(np.eye(3) + u.T @ B)
    a, E0 = element_frame(X)
    q = stabilisation_vectors(X, B, stabilisation) @ (((X + u) @ R - X) @ E0)
    return hourglass_energy(q, V, a, material.shear_modulus, material.nu)


def linear_one_point_stiffness(X, lam, mu):
    """K0 = V0 Bᵀ C B of the one-point element (small strain), (24, 24)."""
    B0, V = mean_gradient(X)
    return V * strain_matrix(B0).T @ elasticity_matrix(lam, mu) @ strain_matrix(B0)


def elasticity_matrix(lam, mu):
    C = np.zeros((6, 6))
    C[:3, :3] = lam
    C[:3, :3] += 2 * mu * np.eye(3)
    C[3:, 3:] = mu * np.eye(3)
    return C


def strain_matrix(dN):
    """Voigt (xx, yy, zz, xy, yz, xz; engineering shear) strain–displacement matrix (6, 24)."""
    B = np.zeros((6, 24))
    for i in range(8):
        bx, by, bz = dN[i]
        B[0, 3 * i], B[1, 3 * i + 1], B[2, 3 * i + 2] = bx, by, bz
        B[3, 3 * i], B[3, 3 * i + 1] = by, bx
        B[4, 3 * i + 1], B[4, 3 * i + 2] = bz, by
        B[5, 3 * i], B[5, 3 * i + 2] = bz, bx
    return B


def enhanced_modes(p):
    """The 18 enhanced strain modes (6, 18) at parent point p (docs/fem.md §1.5)."""
    x, y, z = p
    modes = [
        (0, x), (1, y), (2, z), (3, x), (3, y), (4, y), (4, z), (5, x), (5, z),  # Simo–Rifai 9
        (3, x * z), (3, y * z), (5, x * y), (5, y * z), (4, x * y), (4, x * z),  # bilinear shear
    ]
    M = np.zeros((6, 18))
    for column, (row, value) in enumerate(modes):
        M[row, column] = value
    for column, value in zip(range(15, 18), (y * z, x * z, x * y)):  # volumetric bilinear
        M[:3, column] = value
    return M


def eas18_stiffness(half_lengths, lam, mu):
    """Stiffness (24, 24) of the 2×2×2 EAS element with 18 modes for an axis-aligned box."""
    a = np.asarray(half_lengths)
    C = elasticity_matrix(lam, mu)
    detJ = a.prod()
    Kuu, Kua, Kaa = np.zeros((24, 24)), np.zeros((24, 18)), np.zeros((18, 18))
    for p in gauss_points():
        B = strain_matrix(shape_derivatives(p) / a)
        M = enhanced_modes(p)
        Kuu += detJ * B.T @ C @ B
        Kua += detJ * B.T @ C @ M
        Kaa += detJ * M.T @ C @ M
    return Kuu - Kua @ np.linalg.solve(Kaa, Kua.T)


def hourglass_stiffness(X, mu, nu, stabilisation="gamma"):
    """Γᵀ K_q Γ (24, 24) of the stabilisation at the reference state (global frame)."""
    B, V = mean_gradient(X)
    a, E0 = element_frame(X)
    gamma = stabilisation_vectors(X, B, stabilisation)
    # q (12) = G u (24): q_αk = Σ_I γ_αI (E0ᵀ u_I)_k
    G = np.einsum("aI,jk->akIj", gamma, E0).reshape(12, 24)
    return G.T @ hourglass_matrix(V, a, mu, nu) @ G


# ----------------------------------------------------------------------------- tests of the twins
def test_twin_energy_gradient_is_the_kirchhoff_stress():
    mu, kappa = 3.0, 7.0
    rng = np.random.default_rng(1)
    for volumetric in ("quadratic", "simo_hughes", "logarithmic"):
        F = np.eye(3) + 0.2 * rng.standard_normal((3, 3))
        tau, _ = box91_step(F, virgin_state(), mu, kappa, math.inf, volumetric)
        P = np.zeros((3, 3))
        h = 1e-6
        for i, j in itertools.product(range(3), repeat=2):
            dF = np.zeros((3, 3))
            dF[i, j] = h
            P[i, j] = (neo_hookean_energy(F + dF, mu, kappa, volumetric) - neo_hookean_energy(F - dF, mu, kappa, volumetric)) / (2 * h)
        assert np.allclose(P @ F.T, tau, rtol=1e-7, atol=1e-7)


def test_twin_one_point_plus_hourglass_equals_eas18_on_a_box():
    """docs/fem.md §6 test 2e with the twins: K0 + Γᵀ K_q Γ = EAS-18 for a 1 × 0.7 × 0.4 box."""
    lam, mu = 5.77, 3.85
    nu = lam / (2 * (lam + mu))
    half = np.array([0.5, 0.35, 0.2])
    X = NODES * half
    K = linear_one_point_stiffness(X, lam, mu) + hourglass_stiffness(X, mu, nu)
    eas = eas18_stiffness(half, lam, mu)
    assert np.abs(K - eas).max() < 1e-13 * np.abs(eas).max()


def test_twin_hourglass_matrix_reproduces_the_energy():
    rng = np.random.default_rng(2)
    q = rng.standard_normal((4, 3))
    K = hourglass_matrix(2.0, (0.3, 0.5, 0.7), 1.5, 0.3)
    assert np.allclose(K, K.T)
    assert 0.5 * q.ravel() @ K @ q.ravel() == pytest.approx(hourglass_energy(q, 2.0, (0.3, 0.5, 0.7), 1.5, 0.3), rel=1e-12)
