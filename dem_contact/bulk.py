"""Volumetric (bulk) response of a particle: three volumetric energies, shared by name with the FEM.

The elastic volume change of a particle enters the contact law through its equivalent radius R_eq,
V = 4 pi R_eq^3 / 3 and J = V / V0 = (R_eq / R_p0)^3 (Eqs. S-1, S-4 of ``docs/model.md``). The paper's
(S-4), P = kappa (1 - J), is the ``"quadratic"`` energy below; ``fem_reference`` implements the same
three names, so the law and the FEM can be run with one and the same bulk response (docs/model.md §7.3).

===============  ==================================  ==========================  ===================
name             U(J) per reference volume           Cauchy pressure p = -U'(J)  Kirchhoff J p(J)
===============  ==================================  ==========================  ===================
``quadratic``    kappa/2 (J - 1)^2                   kappa (1 - J)               kappa J (1 - J)
``simo_hughes``  kappa/2 [(J^2 - 1)/2 - ln J]        (kappa/2)(1/J - J)          (kappa/2)(1 - J^2)
``logarithmic``  kappa/2 (ln J)^2                    -kappa ln(J) / J            -kappa ln J
===============  ==================================  ==========================  ===================

with kappa = E / (3 (1 - 2 nu)). Pressures are positive in compression, in Pa.
"""

import numpy as np
from scipy.special import lambertw

from densecontact import checks

from ._arrays import finite
from ._bulk_kernels import LOGARITHMIC, QUADRATIC, SIMO_HUGHES

VOLUMETRIC_FUNCTIONS = ("quadratic", "simo_hughes", "logarithmic")
"""Names of the volumetric energies; their integer ids (0, 1, 2) are their positions here."""


def volumetric_id(volumetric):
    """Integer id (0, 1, 2) of the volumetric energy named ``volumetric``; ``ValueError`` otherwise."""
    return VOLUMETRIC_FUNCTIONS.index(checks.choice("volumetric", volumetric, VOLUMETRIC_FUNCTIONS))


def bulk_modulus(E, nu):
    """Small-strain bulk modulus kappa = E / (3 (1 - 2 nu)) [Pa] (docs/model.md §8.1)."""
    E = checks.positive("E", E)
    nu = checks.in_range("nu", nu, -1.0, 0.5)
    return E / (3.0 * (1.0 - 2.0 * nu))


def _inputs(J, bulk_modulus, volumetric):
    """Checked (J, kappa, volumetric id)."""
    J = finite("J", J)
    if np.any(J <= 0.0):
        raise ValueError("J must be in (0, inf)")
    return J, checks.positive("bulk_modulus", bulk_modulus), volumetric_id(volumetric)


def volumetric_energy(J, bulk_modulus, volumetric="quadratic"):
    """Volumetric strain energy U(J) per reference volume [J/m^3] (table in the module docstring)."""
    J, kappa, kind = _inputs(J, bulk_modulus, volumetric)
    if kind == QUADRATIC:
        return 0.5 * kappa * (J - 1.0) ** 2
    if kind == SIMO_HUGHES:
        return 0.5 * kappa * (0.5 * (J**2 - 1.0) - np.log(J))
    return 0.5 * kappa * np.log(J) ** 2


def cauchy_pressure(J, bulk_modulus, volumetric="quadratic"):
    """Cauchy pressure p(J) = -dU/dJ [Pa], positive in compression; (S-4) for ``"quadratic"``."""
    J, kappa, kind = _inputs(J, bulk_modulus, volumetric)
    if kind == QUADRATIC:
        return kappa * (1.0 - J)
    if kind == SIMO_HUGHES:
        return 0.5 * kappa * (1.0 / J - J)
    return -kappa * np.log(J) / J


def cauchy_pressure_slope(J, bulk_modulus, volumetric="quadratic"):
    """dp/dJ [Pa]: -kappa, -(kappa/2)(1/J^2 + 1) or -kappa (1 - ln J)/J^2 (always < 0 for J < e)."""
    J, kappa, kind = _inputs(J, bulk_modulus, volumetric)
    if kind == QUADRATIC:
        return -kappa * np.ones_like(J)
    if kind == SIMO_HUGHES:
        return -0.5 * kappa * (1.0 / J**2 + 1.0)
    return -kappa * (1.0 - np.log(J)) / J**2


def kirchhoff_pressure(J, bulk_modulus, volumetric="quadratic"):
    """Kirchhoff pressure J p(J) [Pa]: the particle's virial over 3 V0 (Eq. M-35 with S-2)."""
    return np.asarray(J, dtype=np.float64) * cauchy_pressure(J, bulk_modulus, volumetric)


def volume_ratio_from_kirchhoff(kirchhoff, bulk_modulus, volumetric="quadratic"):
    """The J >= 1/2 that solves J p(J) = ``kirchhoff``: the explicit force-control roots.

    ``quadratic``: J = [1 + sqrt(1 - 4 s/kappa)]/2, i.e. (M-36); ``simo_hughes``: J = sqrt(1 - 2 s/kappa);
    ``logarithmic``: J = exp(-s/kappa). For ``quadratic`` a root exists only for s <= kappa/4 (the
    largest Kirchhoff pressure that energy can carry) and for ``simo_hughes`` only for s < kappa/2.

    Parameters
    ----------
    kirchhoff : array_like
        s = S / (4 pi R_p0^3) [Pa] with S the contact virial sum_c F_c r_c.
    bulk_modulus : float
        kappa [Pa].
    volumetric : str
        One of :data:`VOLUMETRIC_FUNCTIONS`.
    """
    s = finite("kirchhoff", kirchhoff)
    kappa, kind = checks.positive("bulk_modulus", bulk_modulus), volumetric_id(volumetric)
    if kind == LOGARITHMIC:
        return np.exp(-s / kappa)
    limit = 0.25 * kappa if kind == QUADRATIC else 0.5 * kappa
    if np.any(s > limit) or (kind == SIMO_HUGHES and np.any(s >= limit)):
        closing = "]" if kind == QUADRATIC else ")"
        raise ValueError(
            f"kirchhoff must be in (-inf, {limit:g}{closing} for the {volumetric} energy "
            f"(no volume ratio carries more), got max {s.max():g}"
        )
    if kind == QUADRATIC:
        return 0.5 * (1.0 + np.sqrt(1.0 - 4.0 * s / kappa))
    return np.sqrt(1.0 - 2.0 * s / kappa)


def volume_ratio_from_pressure(pressure, bulk_modulus, volumetric="quadratic"):
    """The J > 0 with p(J) = ``pressure``: 1 - P/kappa, 1/(q + sqrt(1 + q^2)), or exp(-W0(q)), q = P/kappa.

    W0 is Lambert's function (principal branch). Raises ``ValueError`` where no such J exists
    (P >= kappa for ``quadratic``, P < -kappa/e for ``logarithmic``).
    """
    P = finite("pressure", pressure)
    kappa, kind = checks.positive("bulk_modulus", bulk_modulus), volumetric_id(volumetric)
    q = P / kappa
    if kind == QUADRATIC:
        if np.any(q >= 1.0):
            raise ValueError(f"pressure must be in (-inf, {kappa:g}) for the quadratic energy")
        return 1.0 - q
    if kind == SIMO_HUGHES:
        return 1.0 / (q + np.sqrt(1.0 + q * q))
    if np.any(q < -1.0 / np.e):
        raise ValueError(f"pressure must be in [{-kappa / np.e:g}, inf) for the logarithmic energy")
    return np.exp(-lambertw(q).real)
