"""numba kernels of the one-point hexahedron: mean-strain force plus physical hourglass force.

Per element (docs/fem.md §1.4–1.6), total Lagrangian with B0, V0 precomputed:

- F = 𝟙 + Σ_I u_I ⊗ B0_I, J = det F;
- τ from the material kernel; f_I = V0 τ F⁻ᵀ B0_I (= V0 P B0_I with P = τ F⁻ᵀ);
- R = polar rotation of F (Newton iteration R ← ½(R + R⁻ᵀ));
- hourglass displacements q_α = E0ᵀ(Rᵀ s_α − H_α) with s_α = Σ_I γ_αI u_I + H_α and
  H_α = Σ_I γ_αI X_I (zero for the FB vectors γ, nonzero for h/8 on non-parallelepipeds);
- generalised hourglass forces Q_α = ∂W_hg/∂q_α (closed form below), f_I += R E0 Σ_α γ_αI Q_α,
  plus the part through R(F): f_I += R [c]× B0_I (:func:`rotation_gradient`), so that the force is
  the exact gradient of W_hg(q(x)). For γ that part is of second order in the hourglass amplitude;
  for h it is of first order (H_α ≠ 0), and without it the h element gains energy.

The hourglass energy (docs/fem.md §1.5, V = V0, a_k = centre-Jacobian half-lengths, b_k = 1/a_k):

    W_hg = V/6 Σ_pairs [M_b (u1² + u2²) + 2 M_c u1 u2]
         + μV/6 [(q11 b2 + q22 b1)² + (q11 b3 + q33 b1)² + (q22 b3 + q33 b2)²]
         + V/18 M_4 Σ_k (q4k b_k)²
    pairs: (q32 b2, q23 b3), (q31 b1, q13 b3), (q21 b1, q12 b2)
    M_b = 2μ/(1 − ν), M_c = 2μν/(1 − ν), M_4 = 4μ/3

with q_αk the local component k of mode α (1 = ηζ, 2 = ξζ, 3 = ξη, 4 = ξηζ). For a rectangular box
it equals the 2×2×2 enhanced-assumed-strain element with 18 modes (tested).
"""

import math

import numba

from densecontact.numba_options import NUMBA_OPTIONS, PARALLEL_OPTIONS

from ._geometry_kernels import hexahedron_volume
from ._material_kernels import cofactor, kirchhoff_update, store_point, volumetric_energy

BLOCK = 512  # elements per work item of the threads


@numba.njit(**NUMBA_OPTIONS)
def polar_rotation(
    f00, f01, f02, f10, f11, f12, f20, f21, f22, c00, c01, c02, c10, c11, c12, c20, c21, c22, det,
):
    """Rotation R of the polar decomposition F = R U, by Newton's iteration R ← ½(R + R⁻ᵀ), given
    F, its cofactor c = cof F = det(F) F⁻ᵀ and det F (the element has them: the first step reuses them)."""
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = f00, f01, f02, f10, f11, f12, f20, f21, f22
    for _ in range(40):
        half_inv_det = 0.5 / det
        n00, n01, n02 = 0.5 * r00 + half_inv_det * c00, 0.5 * r01 + half_inv_det * c01, 0.5 * r02 + half_inv_det * c02
        n10, n11, n12 = 0.5 * r10 + half_inv_det * c10, 0.5 * r11 + half_inv_det * c11, 0.5 * r12 + half_inv_det * c12
        n20, n21, n22 = 0.5 * r20 + half_inv_det * c20, 0.5 * r21 + half_inv_det * c21, 0.5 * r22 + half_inv_det * c22
        change = max(
            abs(n00 - r00), abs(n01 - r01), abs(n02 - r02),
            abs(n10 - r10), abs(n11 - r11), abs(n12 - r12),
            abs(n20 - r20), abs(n21 - r21), abs(n22 - r22),
        )
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = n00, n01, n02, n10, n11, n12, n20, n21, n22
        if not change > 1e-13:  # also stops on NaN
            break
        c00, c01, c02, c10, c11, c12, c20, c21, c22, det = cofactor(
            r00, r01, r02, r10, r11, r12, r20, r21, r22
        )
    return r00, r01, r02, r10, r11, r12, r20, r21, r22


@numba.njit(**NUMBA_OPTIONS)
def rotation_gradient(
    r00, r01, r02, r10, r11, r12, r20, r21, r22,
    f00, f01, f02, f10, f11, f12, f20, f21, f22,
    m00, m01, m02, m10, m11, m12, m20, m21, m22,
):
    """c with ∂(R : M)/∂F = R [c]× for R the polar rotation of F (F = R U).

    δR = R [ω]× with ω = (tr U 𝟙 − U)⁻¹ vec(Rᵀ δF), vec(B) = (B32 − B23, B13 − B31, B21 − B12),
    so δR : M = vec(Rᵀ M) · ω and c = (tr U 𝟙 − U)⁻¹ vec(Rᵀ M).
    """
    # U = Rᵀ F (symmetric part is enough: R is the exact polar rotation)
    u00 = r00 * f00 + r10 * f10 + r20 * f20
    u11 = r01 * f01 + r11 * f11 + r21 * f21
    u22 = r02 * f02 + r12 * f12 + r22 * f22
    u01 = 0.5 * (r00 * f01 + r10 * f11 + r20 * f21 + r01 * f00 + r11 * f10 + r21 * f20)
    u12 = 0.5 * (r01 * f02 + r11 * f12 + r21 * f22 + r02 * f01 + r12 * f11 + r22 * f21)
    u02 = 0.5 * (r00 * f02 + r10 * f12 + r20 * f22 + r02 * f00 + r12 * f10 + r22 * f20)
    # a = vec(Rᵀ M)
    a0 = (r02 * m01 + r12 * m11 + r22 * m21) - (r01 * m02 + r11 * m12 + r21 * m22)
    a1 = (r00 * m02 + r10 * m12 + r20 * m22) - (r02 * m00 + r12 * m10 + r22 * m20)
    a2 = (r01 * m00 + r11 * m10 + r21 * m20) - (r00 * m01 + r10 * m11 + r20 * m21)
    # solve (tr U 𝟙 − U) c = a, a symmetric positive definite system
    trace = u00 + u11 + u22
    g00, g11, g22 = trace - u00, trace - u11, trace - u22
    i00, i01, i02, _, i11, i12, _, _, i22, det = cofactor(
        g00, -u01, -u02, -u01, g11, -u12, -u02, -u12, g22
    )
    inv = 1.0 / det
    return (
        inv * (i00 * a0 + i01 * a1 + i02 * a2),
        inv * (i01 * a0 + i11 * a1 + i12 * a2),
        inv * (i02 * a0 + i12 * a1 + i22 * a2),
    )


@numba.njit(**NUMBA_OPTIONS)
def hourglass_forces(
    q11, q12, q13, q21, q22, q23, q31, q32, q33, q41, q42, q43,
    volume, b1, b2, b3, bending_modulus, coupling_modulus, shear_modulus, mode4_modulus,
):
    """Generalised hourglass forces Q = ∂W_hg/∂q (local frame) and W_hg [J] (module formula)."""
    third = volume / 3.0
    u1, u2 = q32 * b2, q23 * b3
    m1 = third * (bending_modulus * u1 + coupling_modulus * u2)
    m2 = third * (bending_modulus * u2 + coupling_modulus * u1)
    Q32, Q23 = m1 * b2, m2 * b3
    u1, u2 = q31 * b1, q13 * b3
    m1 = third * (bending_modulus * u1 + coupling_modulus * u2)
    m2 = third * (bending_modulus * u2 + coupling_modulus * u1)
    Q31, Q13 = m1 * b1, m2 * b3
    u1, u2 = q21 * b1, q12 * b2
    m1 = third * (bending_modulus * u1 + coupling_modulus * u2)
    m2 = third * (bending_modulus * u2 + coupling_modulus * u1)
    Q21, Q12 = m1 * b1, m2 * b2
    t3 = q11 * b2 + q22 * b1
    t2 = q11 * b3 + q33 * b1
    t1 = q22 * b3 + q33 * b2
    k = shear_modulus * third
    Q11 = k * (t3 * b2 + t2 * b3)
    Q22 = k * (t3 * b1 + t1 * b3)
    Q33 = k * (t2 * b1 + t1 * b2)
    k4 = mode4_modulus * volume / 9.0
    Q41, Q42, Q43 = k4 * b1 * b1 * q41, k4 * b2 * b2 * q42, k4 * b3 * b3 * q43
    energy = 0.5 * (
        Q11 * q11 + Q12 * q12 + Q13 * q13 + Q21 * q21 + Q22 * q22 + Q23 * q23
        + Q31 * q31 + Q32 * q32 + Q33 * q33 + Q41 * q41 + Q42 * q42 + Q43 * q43
    )
    return Q11, Q12, Q13, Q21, Q22, Q23, Q31, Q32, Q33, Q41, Q42, Q43, energy


@numba.njit(**NUMBA_OPTIONS)
def element_block(
    start, stop, points, displacement, connectivity, gradients, stabilisation_vectors, frames, offsets,
    geometry, plastic_metric, plastic_strain, material, hourglass_moduli, volumetric, commit,
    forces, energies, with_energy,
):
    """Nodal internal forces of elements start … stop − 1 into ``forces[e]`` (8, 3); returns the
    number of them with J = det F ≤ 0 or not finite (nothing is written for those).

    ``material`` = (μ, κ, σy); ``hourglass_moduli`` = (M_b, M_c, μ, M_4); ``geometry[e]`` =
    (V0, 1/a1, 1/a2, 1/a3); ``offsets[e]`` = H_α (4, 3), or an empty array where every H_α = 0
    (the γ vectors). With ``with_energy``, ``energies[e]`` = (elastic energy [J],
    hourglass energy [J], exact volume of the displaced element [m³]).

    The loop over the elements is inside this function and what it calls per element takes
    scalars only: numba counts the references of every array argument at each call, which cost
    more than the element's arithmetic when the kernel was one call per element.
    """
    mu, kappa, yield_stress = material[0], material[1], material[2]
    with_offsets = offsets.shape[0] > 0  # H_α = 0 (the γ vectors): an empty array, nothing to add
    bending, coupling, hourglass_shear, mode4 = (
        hourglass_moduli[0], hourglass_moduli[1], hourglass_moduli[2], hourglass_moduli[3]
    )
    bad = 0
    for e in range(start, stop):
        f00 = f11 = f22 = 1.0
        f01 = f02 = f10 = f12 = f20 = f21 = 0.0
        s1x = s1y = s1z = s2x = s2y = s2z = s3x = s3y = s3z = s4x = s4y = s4z = 0.0
        if with_offsets:
            s1x, s1y, s1z = offsets[e, 0, 0], offsets[e, 0, 1], offsets[e, 0, 2]
            s2x, s2y, s2z = offsets[e, 1, 0], offsets[e, 1, 1], offsets[e, 1, 2]
            s3x, s3y, s3z = offsets[e, 2, 0], offsets[e, 2, 1], offsets[e, 2, 2]
            s4x, s4y, s4z = offsets[e, 3, 0], offsets[e, 3, 1], offsets[e, 3, 2]
        for i in range(8):
            node = connectivity[e, i]
            ux, uy, uz = displacement[node, 0], displacement[node, 1], displacement[node, 2]
            bx, by, bz = gradients[e, i, 0], gradients[e, i, 1], gradients[e, i, 2]
            f00 += ux * bx
            f01 += ux * by
            f02 += ux * bz
            f10 += uy * bx
            f11 += uy * by
            f12 += uy * bz
            f20 += uz * bx
            f21 += uz * by
            f22 += uz * bz
            g1, g2 = stabilisation_vectors[e, 0, i], stabilisation_vectors[e, 1, i]
            g3, g4 = stabilisation_vectors[e, 2, i], stabilisation_vectors[e, 3, i]
            s1x += g1 * ux
            s1y += g1 * uy
            s1z += g1 * uz
            s2x += g2 * ux
            s2y += g2 * uy
            s2z += g2 * uz
            s3x += g3 * ux
            s3y += g3 * uy
            s3z += g3 * uz
            s4x += g4 * ux
            s4y += g4 * uy
            s4z += g4 * uz
        c00, c01, c02, c10, c11, c12, c20, c21, c22, J = cofactor(
            f00, f01, f02, f10, f11, f12, f20, f21, f22
        )
        if not (J > 0.0 and J < math.inf):
            bad += 1
            continue
        pm = plastic_metric
        t00, t11, t22, t01, t12, t02, trace_be, changed, increment, n00, n11, n22, n01, n12, n02 = (
            kirchhoff_update(
                f00, f01, f02, f10, f11, f12, f20, f21, f22, J,
                pm[e, 0], pm[e, 1], pm[e, 2], pm[e, 3], pm[e, 4], pm[e, 5],
                mu, kappa, yield_stress, volumetric, commit,
            )
        )
        if changed:
            store_point(plastic_metric, plastic_strain, e, changed, increment, n00, n11, n22, n01, n12, n02)
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = polar_rotation(
            f00, f01, f02, f10, f11, f12, f20, f21, f22, c00, c01, c02, c10, c11, c12, c20, c21, c22, J,
        )
        # T = R E0: local hourglass components q = Tᵀ s − E0ᵀ H
        e00, e01, e02 = frames[e, 0, 0], frames[e, 0, 1], frames[e, 0, 2]
        e10, e11, e12 = frames[e, 1, 0], frames[e, 1, 1], frames[e, 1, 2]
        e20, e21, e22 = frames[e, 2, 0], frames[e, 2, 1], frames[e, 2, 2]
        T00 = r00 * e00 + r01 * e10 + r02 * e20
        T01 = r00 * e01 + r01 * e11 + r02 * e21
        T02 = r00 * e02 + r01 * e12 + r02 * e22
        T10 = r10 * e00 + r11 * e10 + r12 * e20
        T11 = r10 * e01 + r11 * e11 + r12 * e21
        T12 = r10 * e02 + r11 * e12 + r12 * e22
        T20 = r20 * e00 + r21 * e10 + r22 * e20
        T21 = r20 * e01 + r21 * e11 + r22 * e21
        T22 = r20 * e02 + r21 * e12 + r22 * e22
        q11 = T00 * s1x + T10 * s1y + T20 * s1z
        q12 = T01 * s1x + T11 * s1y + T21 * s1z
        q13 = T02 * s1x + T12 * s1y + T22 * s1z
        q21 = T00 * s2x + T10 * s2y + T20 * s2z
        q22 = T01 * s2x + T11 * s2y + T21 * s2z
        q23 = T02 * s2x + T12 * s2y + T22 * s2z
        q31 = T00 * s3x + T10 * s3y + T20 * s3z
        q32 = T01 * s3x + T11 * s3y + T21 * s3z
        q33 = T02 * s3x + T12 * s3y + T22 * s3z
        q41 = T00 * s4x + T10 * s4y + T20 * s4z
        q42 = T01 * s4x + T11 * s4y + T21 * s4z
        q43 = T02 * s4x + T12 * s4y + T22 * s4z
        if with_offsets:
            h1x, h1y, h1z = offsets[e, 0, 0], offsets[e, 0, 1], offsets[e, 0, 2]
            h2x, h2y, h2z = offsets[e, 1, 0], offsets[e, 1, 1], offsets[e, 1, 2]
            h3x, h3y, h3z = offsets[e, 2, 0], offsets[e, 2, 1], offsets[e, 2, 2]
            h4x, h4y, h4z = offsets[e, 3, 0], offsets[e, 3, 1], offsets[e, 3, 2]
            q11 -= e00 * h1x + e10 * h1y + e20 * h1z
            q12 -= e01 * h1x + e11 * h1y + e21 * h1z
            q13 -= e02 * h1x + e12 * h1y + e22 * h1z
            q21 -= e00 * h2x + e10 * h2y + e20 * h2z
            q22 -= e01 * h2x + e11 * h2y + e21 * h2z
            q23 -= e02 * h2x + e12 * h2y + e22 * h2z
            q31 -= e00 * h3x + e10 * h3y + e20 * h3z
            q32 -= e01 * h3x + e11 * h3y + e21 * h3z
            q33 -= e02 * h3x + e12 * h3y + e22 * h3z
            q41 -= e00 * h4x + e10 * h4y + e20 * h4z
            q42 -= e01 * h4x + e11 * h4y + e21 * h4z
            q43 -= e02 * h4x + e12 * h4y + e22 * h4z
        volume = geometry[e, 0]
        Q11, Q12, Q13, Q21, Q22, Q23, Q31, Q32, Q33, Q41, Q42, Q43, hourglass_energy = hourglass_forces(
            q11, q12, q13, q21, q22, q23, q31, q32, q33, q41, q42, q43,
            volume, geometry[e, 1], geometry[e, 2], geometry[e, 3],
            bending, coupling, hourglass_shear, mode4,
        )
        # global generalised forces P_α = T Q_α
        p1x = T00 * Q11 + T01 * Q12 + T02 * Q13
        p1y = T10 * Q11 + T11 * Q12 + T12 * Q13
        p1z = T20 * Q11 + T21 * Q12 + T22 * Q13
        p2x = T00 * Q21 + T01 * Q22 + T02 * Q23
        p2y = T10 * Q21 + T11 * Q22 + T12 * Q23
        p2z = T20 * Q21 + T21 * Q22 + T22 * Q23
        p3x = T00 * Q31 + T01 * Q32 + T02 * Q33
        p3y = T10 * Q31 + T11 * Q32 + T12 * Q33
        p3z = T20 * Q31 + T21 * Q32 + T22 * Q33
        p4x = T00 * Q41 + T01 * Q42 + T02 * Q43
        p4y = T10 * Q41 + T11 * Q42 + T12 * Q43
        p4z = T20 * Q41 + T21 * Q42 + T22 * Q43
        # ∂W_hg/∂F through R: dW = δR : M with M = Σ_α s_α ⊗ E0 Q_α (s_α = Σ_I γ_αI x_I)
        k1x = e00 * Q11 + e01 * Q12 + e02 * Q13
        k1y = e10 * Q11 + e11 * Q12 + e12 * Q13
        k1z = e20 * Q11 + e21 * Q12 + e22 * Q13
        k2x = e00 * Q21 + e01 * Q22 + e02 * Q23
        k2y = e10 * Q21 + e11 * Q22 + e12 * Q23
        k2z = e20 * Q21 + e21 * Q22 + e22 * Q23
        k3x = e00 * Q31 + e01 * Q32 + e02 * Q33
        k3y = e10 * Q31 + e11 * Q32 + e12 * Q33
        k3z = e20 * Q31 + e21 * Q32 + e22 * Q33
        k4x = e00 * Q41 + e01 * Q42 + e02 * Q43
        k4y = e10 * Q41 + e11 * Q42 + e12 * Q43
        k4z = e20 * Q41 + e21 * Q42 + e22 * Q43
        M00 = s1x * k1x + s2x * k2x + s3x * k3x + s4x * k4x
        M01 = s1x * k1y + s2x * k2y + s3x * k3y + s4x * k4y
        M02 = s1x * k1z + s2x * k2z + s3x * k3z + s4x * k4z
        M10 = s1y * k1x + s2y * k2x + s3y * k3x + s4y * k4x
        M11 = s1y * k1y + s2y * k2y + s3y * k3y + s4y * k4y
        M12 = s1y * k1z + s2y * k2z + s3y * k3z + s4y * k4z
        M20 = s1z * k1x + s2z * k2x + s3z * k3x + s4z * k4x
        M21 = s1z * k1y + s2z * k2y + s3z * k3y + s4z * k4y
        M22 = s1z * k1z + s2z * k2z + s3z * k3z + s4z * k4z
        rx, ry, rz = rotation_gradient(
            r00, r01, r02, r10, r11, r12, r20, r21, r22,
            f00, f01, f02, f10, f11, f12, f20, f21, f22,
            M00, M01, M02, M10, M11, M12, M20, M21, M22,
        )
        # first Piola-type stress A = (V0/J) τ cof(F) + R [c]×, then f_I = A B0_I + Σ_α γ_αI P_α
        w = volume / J
        A00 = w * (t00 * c00 + t01 * c10 + t02 * c20) + (r01 * rz - r02 * ry)
        A01 = w * (t00 * c01 + t01 * c11 + t02 * c21) + (r02 * rx - r00 * rz)
        A02 = w * (t00 * c02 + t01 * c12 + t02 * c22) + (r00 * ry - r01 * rx)
        A10 = w * (t01 * c00 + t11 * c10 + t12 * c20) + (r11 * rz - r12 * ry)
        A11 = w * (t01 * c01 + t11 * c11 + t12 * c21) + (r12 * rx - r10 * rz)
        A12 = w * (t01 * c02 + t11 * c12 + t12 * c22) + (r10 * ry - r11 * rx)
        A20 = w * (t02 * c00 + t12 * c10 + t22 * c20) + (r21 * rz - r22 * ry)
        A21 = w * (t02 * c01 + t12 * c11 + t22 * c21) + (r22 * rx - r20 * rz)
        A22 = w * (t02 * c02 + t12 * c12 + t22 * c22) + (r20 * ry - r21 * rx)
        for i in range(8):
            bx, by, bz = gradients[e, i, 0], gradients[e, i, 1], gradients[e, i, 2]
            g1, g2 = stabilisation_vectors[e, 0, i], stabilisation_vectors[e, 1, i]
            g3, g4 = stabilisation_vectors[e, 2, i], stabilisation_vectors[e, 3, i]
            forces[e, i, 0] = A00 * bx + A01 * by + A02 * bz + g1 * p1x + g2 * p2x + g3 * p3x + g4 * p4x
            forces[e, i, 1] = A10 * bx + A11 * by + A12 * bz + g1 * p1y + g2 * p2y + g3 * p3y + g4 * p4y
            forces[e, i, 2] = A20 * bx + A21 * by + A22 * bz + g1 * p1z + g2 * p2z + g3 * p3z + g4 * p4z
        if with_energy:
            stored = volumetric_energy(J, kappa, volumetric) + 0.5 * mu * (trace_be - 3.0)
            energies[e, 0] = volume * stored
            energies[e, 1] = hourglass_energy
            energies[e, 2] = hexahedron_volume(points, displacement, connectivity, e)
    return bad


@numba.njit(**PARALLEL_OPTIONS)
def element_pass(
    points, displacement, connectivity, gradients, stabilisation_vectors, frames, offsets,
    geometry, plastic_metric, plastic_strain, material, hourglass_moduli, volumetric, commit,
    forces, energies, with_energy,
):
    """Forces of all elements, the threads over blocks of :data:`BLOCK` elements in a spread order
    (:func:`element_block`); returns the number of elements with J ≤ 0 or non-finite J."""
    n = connectivity.shape[0]
    blocks = (n + BLOCK - 1) // BLOCK
    stride = _spread_stride(blocks)
    bad = 0
    # prange gives each thread a contiguous range of i; block i·stride mod blocks spreads every
    # such range over the mesh (the plastic elements, which cost more, lie together near the walls)
    for i in numba.prange(blocks):
        block = (i * stride) % blocks
        bad += element_block(
            block * BLOCK, min(n, (block + 1) * BLOCK), points, displacement, connectivity, gradients,
            stabilisation_vectors, frames, offsets, geometry, plastic_metric, plastic_strain, material,
            hourglass_moduli, volumetric, commit, forces, energies, with_energy,
        )
    return bad


@numba.njit(**NUMBA_OPTIONS)
def _spread_stride(count):
    """The integer nearest to count/φ (φ the golden ratio) that is coprime to ``count``: i ↦ i·stride
    mod count is then a permutation that spreads any run of consecutive i evenly over 0 … count − 1."""
    stride = max(1, int(round(count * 0.6180339887498949)))
    while math.gcd(stride, count) != 1:
        stride += 1
    return stride


@numba.njit(**NUMBA_OPTIONS)
def node_force(element_forces, node_offsets, node_slots, node):
    """Σ of the element nodal forces (n_elements·8, 3) acting on ``node``, through a CSR gather."""
    fx = fy = fz = 0.0
    for k in range(node_offsets[node], node_offsets[node + 1]):
        slot = node_slots[k]
        fx += element_forces[slot, 0]
        fy += element_forces[slot, 1]
        fz += element_forces[slot, 2]
    return fx, fy, fz


@numba.njit(**PARALLEL_OPTIONS)
def assemble(element_forces, node_offsets, node_slots, out):
    """Sum element nodal forces (n_elements·8, 3) into nodes (n_nodes, 3), race-free (a gather)."""
    for node in numba.prange(out.shape[0]):
        out[node, 0], out[node, 1], out[node, 2] = node_force(element_forces, node_offsets, node_slots, node)
