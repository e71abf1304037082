"""Scalar numba kernels of the volumetric (bulk) response, selected by an integer id.

Private twins of :mod:`dem_contact.bulk` (which documents the formulas). Pressures are Cauchy
pressures, positive in compression, in the units of ``bulk_modulus``; ``J`` = V/V0 > 0.
The ids equal those of ``fem_reference`` (0 quadratic, 1 Simo-Hughes, 2 logarithmic).
"""

import math

import numba

from densecontact.numba_options import INLINE_OPTIONS

QUADRATIC, SIMO_HUGHES, LOGARITHMIC = 0, 1, 2


@numba.njit(**INLINE_OPTIONS)
def cauchy_pressure(volumetric, bulk_modulus, J):
    """p(J) = -U'(J): kappa (1 - J), (kappa/2)(1/J - J) or -kappa ln(J)/J."""
    if volumetric == QUADRATIC:
        return bulk_modulus * (1.0 - J)
    if volumetric == SIMO_HUGHES:
        return 0.5 * bulk_modulus * (1.0 / J - J)
    return -bulk_modulus * math.log(J) / J


@numba.njit(**INLINE_OPTIONS)
def cauchy_pressure_slope(volumetric, bulk_modulus, J):
    """dp/dJ: -kappa, -(kappa/2)(1/J^2 + 1) or -kappa (1 - ln J)/J^2."""
    if volumetric == QUADRATIC:
        return -bulk_modulus
    if volumetric == SIMO_HUGHES:
        return -0.5 * bulk_modulus * (1.0 / (J * J) + 1.0)
    return -bulk_modulus * (1.0 - math.log(J)) / (J * J)


@numba.njit(**INLINE_OPTIONS)
def kirchhoff_pressure(volumetric, bulk_modulus, J):
    """tau(J) = J p(J): kappa J (1 - J), (kappa/2)(1 - J^2) or -kappa ln J."""
    if volumetric == QUADRATIC:
        return bulk_modulus * J * (1.0 - J)
    if volumetric == SIMO_HUGHES:
        return 0.5 * bulk_modulus * (1.0 - J * J)
    return -bulk_modulus * math.log(J)


@numba.njit(**INLINE_OPTIONS)
def kirchhoff_pressure_slope(volumetric, bulk_modulus, J):
    """dtau/dJ: kappa (1 - 2J), -kappa J or -kappa/J."""
    if volumetric == QUADRATIC:
        return bulk_modulus * (1.0 - 2.0 * J)
    if volumetric == SIMO_HUGHES:
        return -bulk_modulus * J
    return -bulk_modulus / J
