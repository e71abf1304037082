"""numba kernels of the material: compressible neo-Hookean elasticity with J2 plasticity (Simo).

Symmetric tensors are stored as six components in the order (xx, yy, zz, xy, yz, xz). The plastic
state of a material point is the isochoric inverse plastic right Cauchy–Green tensor
C̄p⁻¹ = F̄⁻¹ b̄e F̄⁻ᵀ (six components, det = 1) and the equivalent plastic strain ε̄p. Storing C̄p⁻¹
instead of (F_n, b̄e_n) gives the same elastic trial state as Simo & Hughes (1998) Box 9.1,
b̄e_tr = f̄ b̄e_n f̄ᵀ = F̄_{n+1} C̄p_n⁻¹ F̄_{n+1}ᵀ, and leaves the state untouched in elastic steps.
"""

import math

import numba

from densecontact.numba_options import NUMBA_OPTIONS

QUADRATIC, SIMO_HUGHES, LOGARITHMIC = 0, 1, 2
_SQRT_2_3 = math.sqrt(2.0 / 3.0)


@numba.njit(**NUMBA_OPTIONS)
def volumetric_kirchhoff_pressure(J, bulk_modulus, volumetric):
    """J·U'(J) [Pa], the volumetric Kirchhoff stress (τ = J U'(J) 𝟙 + μ dev b̄e).

    quadratic: κ J (J − 1); simo_hughes: (κ/2)(J² − 1); logarithmic: κ ln J.
    """
    if volumetric == QUADRATIC:
        return bulk_modulus * J * (J - 1.0)
    if volumetric == SIMO_HUGHES:
        return 0.5 * bulk_modulus * (J * J - 1.0)
    return bulk_modulus * math.log(J)


@numba.njit(**NUMBA_OPTIONS)
def volumetric_energy(J, bulk_modulus, volumetric):
    """U(J) [J/m³ of reference volume]: κ/2 (J−1)², κ/2 [½(J²−1) − ln J] or κ/2 (ln J)²."""
    if volumetric == QUADRATIC:
        return 0.5 * bulk_modulus * (J - 1.0) ** 2
    if volumetric == SIMO_HUGHES:
        return 0.5 * bulk_modulus * (0.5 * (J * J - 1.0) - math.log(J))
    return 0.5 * bulk_modulus * math.log(J) ** 2


@numba.njit(**NUMBA_OPTIONS)
def kirchhoff_update(
    f00, f01, f02, f10, f11, f12, f20, f21, f22, J,
    c00, c11, c22, c01, c12, c02,
    shear_modulus, bulk_modulus, yield_stress, volumetric, commit,
):
    """Kirchhoff stress of one material point at deformation gradient F (J = det F > 0) and plastic
    state C̄p⁻¹ = (c00, c11, c22, c01, c12, c02) (scalars in and out: no array crosses the call).

    Simo & Hughes (1998) Box 9.1 with no hardening, yield on the Kirchhoff stress:

    - trial state b̄e = F̄ C̄p⁻¹ F̄ᵀ with F̄ = J^(−1/3) F, s = μ dev b̄e;
    - if ‖s‖ > √(2/3) σy: Δγ = (‖s‖ − √(2/3) σy)/(2 μ̄) with μ̄ = μ tr(b̄e)/3, s ← s (1 − 2μ̄Δγ/‖s‖),
      b̄e = s/μ + Ī 𝟙 with Ī the root of det b̄e = 1 next to Ī_tr = tr(b̄e_tr)/3;
    - ε̄p += ΔD / σy with ΔD = (3/2) μ (Ī_tr − Ī) − (‖s_tr‖ − √(2/3) σy)² / (4 μ̄): the stored
      energy the return releases at fixed F, less the trial's overshoot above the yield surface
      (the ½ E Δε² of a 1-D return); Σ ΔD then converges to the plastic work at first order in the
      step with a small constant (0.5 % error at 500 steps to a plastic strain of 0.5);
    - τ = J U'(J) 𝟙 + μ dev b̄e.

    Box 9.1 takes Ī = tr(b̄e_tr)/3, which lets det b̄e drift (≈3 % after a plastic shear of 0.5,
    docs/fem.md §2). Restoring det b̄e = 1 through the trace, not by scaling all of b̄e, keeps the
    returned deviator: ‖s‖ = √(2/3) σy holds exactly (a scaling leaves it ~2e-4 off, step-size
    dependent). Box 9.1's ε̄p += √(2/3) Δγ runs ~2 % below the plastic log strain (its additive
    b̄e update) and does not converge; ε̄p from the dissipated energy makes V0 σy ε̄p the plastic work, as
    τ : d_p = σy dε̄p/dt for perfect plasticity on the Kirchhoff stress.

    With ``commit``, a plastic step also returns the point's new state C̄p⁻¹ = F̄⁻¹ b̄e F̄⁻ᵀ and the
    increment of ε̄p (:func:`store_point` writes them).

    Returns
    -------
    (τ_xx, τ_yy, τ_zz, τ_xy, τ_yz, τ_xz, tr b̄e, changed, Δε̄p, n00, n11, n22, n01, n12, n02)
        Kirchhoff stress [Pa], the trace of the (returned) isochoric elastic left Cauchy–Green
        tensor, used for the stored energy ½μ(tr b̄e − 3), and whether the state changed (with
        ``commit``, a plastic step), then Δε̄p and the new C̄p⁻¹ (else 0 and the state given).
    """
    scale = J ** (-1.0 / 3.0)
    a00, a01, a02 = scale * f00, scale * f01, scale * f02
    a10, a11, a12 = scale * f10, scale * f11, scale * f12
    a20, a21, a22 = scale * f20, scale * f21, scale * f22
    # m = F̄ C̄p⁻¹, then b = m F̄ᵀ (symmetric)
    m00 = a00 * c00 + a01 * c01 + a02 * c02
    m01 = a00 * c01 + a01 * c11 + a02 * c12
    m02 = a00 * c02 + a01 * c12 + a02 * c22
    m10 = a10 * c00 + a11 * c01 + a12 * c02
    m11 = a10 * c01 + a11 * c11 + a12 * c12
    m12 = a10 * c02 + a11 * c12 + a12 * c22
    m20 = a20 * c00 + a21 * c01 + a22 * c02
    m21 = a20 * c01 + a21 * c11 + a22 * c12
    m22 = a20 * c02 + a21 * c12 + a22 * c22
    b00 = m00 * a00 + m01 * a01 + m02 * a02
    b11 = m10 * a10 + m11 * a11 + m12 * a12
    b22 = m20 * a20 + m21 * a21 + m22 * a22
    b01 = m00 * a10 + m01 * a11 + m02 * a12
    b12 = m10 * a20 + m11 * a21 + m12 * a22
    b02 = m00 * a20 + m01 * a21 + m02 * a22
    mean = (b00 + b11 + b22) / 3.0
    d00, d11, d22 = b00 - mean, b11 - mean, b22 - mean
    norm = shear_modulus * math.sqrt(
        d00 * d00 + d11 * d11 + d22 * d22 + 2.0 * (b01 * b01 + b12 * b12 + b02 * b02)
    )
    excess = norm - _SQRT_2_3 * yield_stress
    changed = False
    increment = 0.0
    n00, n11, n22, n01, n12, n02 = c00, c11, c22, c01, c12, c02
    if excess > 0.0:
        mu_bar = shear_modulus * mean
        gamma = excess / (2.0 * mu_bar)
        factor = 1.0 - 2.0 * mu_bar * gamma / norm
        d00, d11, d22 = factor * d00, factor * d11, factor * d22
        b01, b12, b02 = factor * b01, factor * b12, factor * b02
        trial_mean = mean
        mean = unit_determinant_trace(d00, d11, d22, b01, b12, b02, trial_mean)
        b00, b11, b22 = d00 + mean, d11 + mean, d22 + mean
        if commit:
            n00, n11, n22, n01, n12, n02 = _plastic_metric(
                a00, a01, a02, a10, a11, a12, a20, a21, a22, b00, b11, b22, b01, b12, b02,
            )
            released = 1.5 * shear_modulus * (trial_mean - mean) - excess * excess / (4.0 * mu_bar)
            increment = released / yield_stress
            changed = True
    p = volumetric_kirchhoff_pressure(J, bulk_modulus, volumetric)
    mu = shear_modulus
    return (
        p + mu * d00, p + mu * d11, p + mu * d22, mu * b01, mu * b12, mu * b02, 3.0 * mean,
        changed, increment, n00, n11, n22, n01, n12, n02,
    )


@numba.njit(**NUMBA_OPTIONS)
def store_point(plastic_metric, plastic_strain, point, changed, increment, n00, n11, n22, n01, n12, n02):
    """Write a committed plastic step of :func:`kirchhoff_update` (``changed``) into the state arrays
    (call it only where the state changed: an array argument costs a reference count per call)."""
    if changed:
        plastic_metric[point, 0], plastic_metric[point, 1], plastic_metric[point, 2] = n00, n11, n22
        plastic_metric[point, 3], plastic_metric[point, 4], plastic_metric[point, 5] = n01, n12, n02
        plastic_strain[point] += increment


@numba.njit(**NUMBA_OPTIONS)
def unit_determinant_trace(d00, d11, d22, d01, d12, d02, guess):
    """Ī with det(D + Ī 𝟙) = 1 for a deviatoric D: Newton on Ī³ − ½ tr(D²) Ī + det D − 1 = 0."""
    half_square = 0.5 * (d00 * d00 + d11 * d11 + d22 * d22) + d01 * d01 + d12 * d12 + d02 * d02
    det = d00 * (d11 * d22 - d12 * d12) - d01 * (d01 * d22 - d12 * d02) + d02 * (d01 * d12 - d11 * d02)
    x = guess
    for _ in range(20):
        step = (x * (x * x - half_square) + det - 1.0) / (3.0 * x * x - half_square)
        x -= step
        if not abs(step) > 1e-15 * x:
            break
    return x


@numba.njit(**NUMBA_OPTIONS)
def cofactor(a00, a01, a02, a10, a11, a12, a20, a21, a22):
    """Cofactor matrix of A, cof A = det(A) A⁻ᵀ, as nine components, and det A."""
    c00 = a11 * a22 - a12 * a21
    c01 = a12 * a20 - a10 * a22
    c02 = a10 * a21 - a11 * a20
    c10 = a02 * a21 - a01 * a22
    c11 = a00 * a22 - a02 * a20
    c12 = a01 * a20 - a00 * a21
    c20 = a01 * a12 - a02 * a11
    c21 = a02 * a10 - a00 * a12
    c22 = a00 * a11 - a01 * a10
    return c00, c01, c02, c10, c11, c12, c20, c21, c22, a00 * c00 + a01 * c01 + a02 * c02


@numba.njit(**NUMBA_OPTIONS)
def _plastic_metric(a00, a01, a02, a10, a11, a12, a20, a21, a22, b00, b11, b22, b01, b12, b02):
    """C̄p⁻¹ = F̄⁻¹ b̄e F̄⁻ᵀ (six components) for F̄ given by its nine components a_ij (det F̄ = 1)."""
    c00, c01, c02, c10, c11, c12, c20, c21, c22, det = cofactor(a00, a01, a02, a10, a11, a12, a20, a21, a22)
    inv = 1.0 / det  # F̄⁻¹ = (cof F̄)ᵀ / det F̄
    i00, i01, i02 = c00 * inv, c10 * inv, c20 * inv
    i10, i11, i12 = c01 * inv, c11 * inv, c21 * inv
    i20, i21, i22 = c02 * inv, c12 * inv, c22 * inv
    n00 = i00 * b00 + i01 * b01 + i02 * b02
    n01 = i00 * b01 + i01 * b11 + i02 * b12
    n02 = i00 * b02 + i01 * b12 + i02 * b22
    n10 = i10 * b00 + i11 * b01 + i12 * b02
    n11 = i10 * b01 + i11 * b11 + i12 * b12
    n12 = i10 * b02 + i11 * b12 + i12 * b22
    n20 = i20 * b00 + i21 * b01 + i22 * b02
    n21 = i20 * b01 + i21 * b11 + i22 * b12
    n22 = i20 * b02 + i21 * b12 + i22 * b22
    return (
        n00 * i00 + n01 * i01 + n02 * i02,
        n10 * i10 + n11 * i11 + n12 * i12,
        n20 * i20 + n21 * i21 + n22 * i22,
        n00 * i10 + n01 * i11 + n02 * i12,
        n10 * i20 + n11 * i21 + n12 * i22,
        n00 * i20 + n01 * i21 + n02 * i22,
    )


@numba.njit(**NUMBA_OPTIONS)
def material_points(
    deformation_gradients, plastic_metric, plastic_strain, stress,
    shear_modulus, bulk_modulus, yield_stress, volumetric, commit,
):
    """Kirchhoff stress of many points, ``deformation_gradients`` (n, 3, 3) → ``stress`` (n, 6).

    Returns the number of points with det F ≤ 0 (their stress is left unset).
    """
    bad = 0
    for i in range(deformation_gradients.shape[0]):
        f = deformation_gradients[i]
        J = cofactor(f[0, 0], f[0, 1], f[0, 2], f[1, 0], f[1, 1], f[1, 2], f[2, 0], f[2, 1], f[2, 2])[9]
        if not J > 0.0:
            bad += 1
            continue
        c = plastic_metric
        t00, t11, t22, t01, t12, t02, _, changed, increment, n00, n11, n22, n01, n12, n02 = kirchhoff_update(
            f[0, 0], f[0, 1], f[0, 2], f[1, 0], f[1, 1], f[1, 2], f[2, 0], f[2, 1], f[2, 2], J,
            c[i, 0], c[i, 1], c[i, 2], c[i, 3], c[i, 4], c[i, 5],
            shear_modulus, bulk_modulus, yield_stress, volumetric, commit,
        )
        stress[i, 0], stress[i, 1], stress[i, 2] = t00, t11, t22
        stress[i, 3], stress[i, 4], stress[i, 5] = t01, t12, t02
        if changed:
            store_point(plastic_metric, plastic_strain, i, changed, increment, n00, n11, n22, n01, n12, n02)
    return bad
