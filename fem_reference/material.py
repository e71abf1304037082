"""The particle material: compressible neo-Hookean elasticity with von Mises plasticity, no hardening.

Free energy per reference volume (docs/fem.md §2): W = U(J) + ½ μ (tr b̄e − 3), with b̄e the isochoric
elastic left Cauchy–Green tensor and J = det F (plastic flow is isochoric). Kirchhoff stress
τ = J U'(J) 𝟙 + μ dev b̄e. Moduli from (E, ν): μ = E / (2(1 + ν)), κ = E / (3(1 − 2ν)).

The volumetric function U(J) is chosen by name, the same names as ``dem_contact``'s bulk branch:

============== ========================== ===================== ===========================
name           U(J)                       Kirchhoff J·U'(J)     Cauchy pressure p = −U'(J)
============== ========================== ===================== ===========================
quadratic      κ/2 (J − 1)²               κ J (J − 1)           κ (1 − J)  — docs/model.md (S-4)
simo_hughes    κ/2 [½ (J² − 1) − ln J]    κ/2 (J² − 1)          κ/2 (1/J − J)
logarithmic    κ/2 (ln J)²                κ ln J                −κ ln J / J
============== ========================== ===================== ===========================

Yield is on the Kirchhoff stress, ‖dev τ‖ ≤ √(2/3) σy (Simo & Hughes 1998, Box 9.1), so the
Cauchy flow stress is σy / J: e.g. 201.6 MPa for σy = 200 MPa at J = 0.992. After each return
det b̄e = 1 is restored through the trace of b̄e, which keeps the returned stress exactly on the
yield surface, and ε̄p is accumulated from the dissipated energy, so that V0 σy ε̄p is the plastic
work (details and measured alternatives in ``_material_kernels.kirchhoff_update``).
"""

import math
from dataclasses import dataclass

import numpy as np

from densecontact import checks

from . import _material_kernels as kernels

VOLUMETRIC_FUNCTIONS = ("quadratic", "simo_hughes", "logarithmic")
_VOLUMETRIC_CODES = {
    "quadratic": kernels.QUADRATIC,
    "simo_hughes": kernels.SIMO_HUGHES,
    "logarithmic": kernels.LOGARITHMIC,
}
# Lowest spheroidal (n = 2) mode of an elastic sphere, ω₁ R / c_s ≈ 2.64 (a planning value, docs/fem.md §3).
_FUNDAMENTAL_MODE_EIGENVALUE = 2.64


def volumetric_pressure(J, bulk_modulus, volumetric="quadratic"):
    """Cauchy pressure p(J) = −U'(J) [Pa] of the volumetric function ``volumetric``.

    Parameters
    ----------
    J : array_like
        Volume ratio V/V0 = det F (> 0).
    bulk_modulus : float
        κ [Pa].
    volumetric : {"quadratic", "simo_hughes", "logarithmic"}
        ``quadratic``: p = κ(1 − J) (Eq. S-4); ``simo_hughes``: p = κ/2 (1/J − J);
        ``logarithmic``: p = −κ ln J / J.
    """
    checks.choice("volumetric", volumetric, VOLUMETRIC_FUNCTIONS)
    J = np.asarray(J, dtype=np.float64)
    if np.any(~(J > 0.0)):
        raise ValueError("J must be > 0 (an inverted volume has no pressure)")
    if volumetric == "quadratic":
        return bulk_modulus * (1.0 - J)
    if volumetric == "simo_hughes":
        return 0.5 * bulk_modulus * (1.0 / J - J)
    return -bulk_modulus * np.log(J) / J


@dataclass(frozen=True)
class Material:
    """Compressible neo-Hookean, perfectly plastic von Mises material.

    Parameters
    ----------
    E : float
        Young's modulus [Pa].
    nu : float
        Poisson's ratio, in (−1, 0.5).
    yield_stress : float or None
        Kirchhoff yield stress σy [Pa]; ``None`` for a purely elastic material.
    density : float
        Reference density ρ0 [kg/m³]. The material is rate-independent, so ρ0 only scales time
        (uniform mass scaling); 1000 is a convenient default.
    volumetric : {"quadratic", "simo_hughes", "logarithmic"}
        Volumetric function U(J) (module table); ``quadratic`` is the paper's (S-4).
    """

    E: float
    nu: float
    yield_stress: float = None
    density: float = 1000.0
    volumetric: str = "quadratic"

    def __post_init__(self):
        object.__setattr__(self, "E", checks.positive("E", self.E))
        object.__setattr__(self, "nu", checks.in_range("nu", self.nu, -1.0, 0.5))
        if self.yield_stress is not None:
            object.__setattr__(self, "yield_stress", checks.positive("yield_stress", self.yield_stress))
        object.__setattr__(self, "density", checks.positive("density", self.density))
        checks.choice("volumetric", self.volumetric, VOLUMETRIC_FUNCTIONS)

    @property
    def shear_modulus(self):
        """μ = E / (2(1 + ν)) [Pa]."""
        return self.E / (2.0 * (1.0 + self.nu))

    @property
    def bulk_modulus(self):
        """κ = E / (3(1 − 2ν)) [Pa]."""
        return self.E / (3.0 * (1.0 - 2.0 * self.nu))

    @property
    def lame_lambda(self):
        """λ = κ − 2μ/3 [Pa]."""
        return self.bulk_modulus - 2.0 * self.shear_modulus / 3.0

    @property
    def dilatational_wave_speed(self):
        """c_d = √((κ + 4μ/3)/ρ0) [m/s]."""
        return math.sqrt((self.bulk_modulus + 4.0 * self.shear_modulus / 3.0) / self.density)

    @property
    def shear_wave_speed(self):
        """c_s = √(μ/ρ0) [m/s]."""
        return math.sqrt(self.shear_modulus / self.density)

    @property
    def is_elastic(self):
        return self.yield_stress is None

    @property
    def volumetric_code(self):
        """Integer id of the volumetric function, as the kernels take it."""
        return _VOLUMETRIC_CODES[self.volumetric]

    @property
    def kernel_yield_stress(self):
        """σy as the kernels take it (inf for an elastic material)."""
        return math.inf if self.yield_stress is None else self.yield_stress

    def fundamental_period(self, radius):
        """Planning estimate of a sphere's fundamental period T₁ = 2πR / (2.64 c_s) [s] (docs/fem.md §3)."""
        return 2.0 * math.pi * radius / (_FUNDAMENTAL_MODE_EIGENVALUE * self.shear_wave_speed)

    def pressure(self, J):
        """Cauchy pressure p(J) [Pa] of an elastic volume change (see :func:`volumetric_pressure`)."""
        return volumetric_pressure(J, self.bulk_modulus, self.volumetric)

    def kirchhoff_stress(self, deformation_gradient, state=None):
        """Kirchhoff stress and updated state of material points (one Box 9.1 step from ``state``).

        Parameters
        ----------
        deformation_gradient : array_like, shape (3, 3) or (n, 3, 3)
            F at the end of the step.
        state : MaterialState, optional
            State at the start of the step (virgin material if omitted); it is not modified.

        Returns
        -------
        tau : ndarray, shape (..., 3, 3)
            Kirchhoff stress [Pa].
        state : MaterialState
            State at the end of the step.
        """
        F = checks.finite_array("deformation_gradient", deformation_gradient)
        if F.shape[-2:] != (3, 3):
            raise ValueError(f"deformation_gradient must have shape (..., 3, 3), got {F.shape}")
        flat = np.ascontiguousarray(F.reshape(-1, 3, 3))
        new = (state or MaterialState.virgin(len(flat))).copy()
        if len(new.plastic_strain) != len(flat):
            raise ValueError(f"state has {len(new.plastic_strain)} points, F has {len(flat)}")
        stress = np.empty((len(flat), 6))
        bad = kernels.material_points(
            flat, new.plastic_metric, new.plastic_strain, stress,
            self.shear_modulus, self.bulk_modulus, self.kernel_yield_stress,
            self.volumetric_code, True,
        )
        if bad:
            raise ValueError(f"deformation_gradient must have det F > 0 ({bad} points do not)")
        return symmetric_matrices(stress).reshape(F.shape), new


class MaterialState:
    """Plastic state of material points: C̄p⁻¹ (n, 6) in (xx, yy, zz, xy, yz, xz) order and ε̄p (n,).

    C̄p⁻¹ = F̄⁻¹ b̄e F̄⁻ᵀ is the isochoric inverse plastic right Cauchy–Green tensor (det = 1);
    the elastic left Cauchy–Green tensor at any F is then b̄e = F̄ C̄p⁻¹ F̄ᵀ with F̄ = J^(−1/3) F.
    """

    def __init__(self, plastic_metric, plastic_strain):
        self.plastic_metric = np.ascontiguousarray(plastic_metric, dtype=np.float64)
        self.plastic_strain = np.ascontiguousarray(plastic_strain, dtype=np.float64)

    @classmethod
    def virgin(cls, n):
        metric = np.zeros((n, 6))
        metric[:, :3] = 1.0
        return cls(metric, np.zeros(n))

    def copy(self):
        return MaterialState(self.plastic_metric.copy(), self.plastic_strain.copy())

    def elastic_left_cauchy_green(self, deformation_gradient):
        """b̄e = F̄ C̄p⁻¹ F̄ᵀ at the given F (n, 3, 3), shape (n, 3, 3)."""
        F = np.asarray(deformation_gradient, dtype=np.float64).reshape(-1, 3, 3)
        Fbar = F * np.linalg.det(F)[:, None, None] ** (-1.0 / 3.0)
        return Fbar @ symmetric_matrices(self.plastic_metric) @ np.swapaxes(Fbar, 1, 2)


def symmetric_matrices(components):
    """(n, 6) components in (xx, yy, zz, xy, yz, xz) order → (n, 3, 3) symmetric matrices."""
    c = np.asarray(components)
    index = np.array([[0, 3, 5], [3, 1, 4], [5, 4, 2]])
    return c[..., index]
