"""Scalar numba kernels of the Frenning law: hydrostatic solve, bulk branch, per-particle side force.

Private: engines reach them through :mod:`dem_contact.engine`, users through
:class:`dem_contact.FrenningLaw`. ``params`` is laid out as in :mod:`dem_contact._frenning_layout`;
rho = r / R_p0 is a contact-plane distance over the particle's initial radius, and the scaled force
Phi(rho) = F / (sigma_y R_p0^2) depends on the material only (one table for every particle size).

The scalar kernels take ``params`` as the tuple of :func:`parameter_tuple`, not as the array: a
tuple is a value, which numba passes to an out-of-line kernel without reference counting (an
array argument costs atomic reference-count updates on every call that numba cannot prune; see
the performance notes of :mod:`dem_contact.engine`). The vectorised wrappers convert once.
"""

import math

import numba
import numpy as np

from densecontact.numba_options import INLINE_OPTIONS, NUMBA_OPTIONS

from ._bulk_kernels import (
    cauchy_pressure,
    cauchy_pressure_slope,
    kirchhoff_pressure,
    kirchhoff_pressure_slope,
)
from ._frenning_layout import (
    BULK_RATIO,
    FLOOR_DISTANCE,
    FLOOR_FORCE,
    FLOOR_SLOPE,
    FLOOR_VOLUME_RATIO,
    SWITCH_DISTANCE,
    SWITCH_FORCE,
    SWITCH_POROSITY,
    SWITCH_RADIUS,
    SWITCH_SLOPE,
    VOLUMETRIC,
    YIELD_STRESS,
)
from ._geometry_kernels import porosity, radius_from_porosity
from ._master_curve_kernels import master_curve

_THREE_OVER_TWO_PI = 1.5 / math.pi
_LOG_POROSITY_AT_CONTACT = math.log(1.0 - math.pi / 6.0)  # u at r_bar = 1
_CBRT_FLOOR = FLOOR_VOLUME_RATIO ** (1.0 / 3.0)
_MAX_ITERATIONS = 100
_NEWTON_TOLERANCE = 1e-10  # a Newton step this small leaves an error ~ its square: one more evaluation


@numba.njit(**INLINE_OPTIONS)
def parameter_tuple(values, offset):
    """The N_PARAMS = 21 parameters ``values[offset:offset + 21]`` as a tuple of floats."""
    k = offset
    return (
        values[k], values[k + 1], values[k + 2], values[k + 3], values[k + 4], values[k + 5],
        values[k + 6], values[k + 7], values[k + 8], values[k + 9], values[k + 10], values[k + 11],
        values[k + 12], values[k + 13], values[k + 14], values[k + 15], values[k + 16],
        values[k + 17], values[k + 18], values[k + 19], values[k + 20],
    )


@numba.njit(**INLINE_OPTIONS)
def bulk_scaled_force(params, rho):
    """Fully dense branch Phi(rho) and dPhi/drho (M-33), linear below rho_floor.

    With J = (rho / r_bar_sw)^3 and p the volumetric Cauchy pressure / sigma_y, the face force
    follows from (S-3) at r_bar = r_bar_sw: Phi = (2 pi / 3) rho^2 p(J) / r_bar_sw^3 (= 4 rho^2 p at
    full density), so dPhi/drho = (2 pi / 3)(rho / r_bar_sw^3)(2 p + 3 J p'(J)).
    """
    floor = params[FLOOR_DISTANCE]
    if rho < floor:
        return params[FLOOR_FORCE] + params[FLOOR_SLOPE] * (rho - floor), params[FLOOR_SLOPE]
    r_sw = params[SWITCH_RADIUS]
    kind, ratio = int(params[VOLUMETRIC]), params[BULK_RATIO]
    cube = r_sw * r_sw * r_sw
    J = rho * rho * rho / cube
    pressure = cauchy_pressure(kind, ratio, J)
    slope = 2.0 * pressure + 3.0 * J * cauchy_pressure_slope(kind, ratio, J)
    factor = (2.0 * math.pi / 3.0) * rho / cube
    return factor * rho * pressure, factor * slope


@numba.njit(**INLINE_OPTIONS)
def _residual(params, rho, log_porosity):
    """h(u) of (M-31) in u = ln(phi), its slope dh/du, and the state (r_bar, f, df/dr_bar, p')."""
    phi = math.exp(log_porosity)
    r_bar = radius_from_porosity(phi)
    force, slope = master_curve(params, r_bar, phi)
    kind, ratio = int(params[VOLUMETRIC]), params[BULK_RATIO]
    J = (rho / r_bar) ** 3
    dp_dJ = cauchy_pressure_slope(kind, ratio, J)
    h = cauchy_pressure(kind, ratio, J) - _THREE_OVER_TWO_PI * r_bar * force
    dh_dr = -3.0 * J * dp_dJ / r_bar - _THREE_OVER_TWO_PI * (force + r_bar * slope)
    dr_du = r_bar * phi / (3.0 * (1.0 - phi))
    return h, dh_dr * dr_du, r_bar, force, slope, dp_dJ, dh_dr


@numba.njit(**NUMBA_OPTIONS)
def hydrostatic_state(params, rho):
    """Self-consistent hydrostatic solution at rho = r / R_p0: (R_eq / R_p0, Phi, dPhi/drho).

    Solves h = p((rho/r_bar)^3) - (3/(2 pi)) r_bar f(r_bar) = 0 (M-31 with the chosen volumetric
    energy) for u = ln(phi) by Newton's method safeguarded by bisection on the bracket
    [ln phi(rho), ln(1 - pi/6)] (h is strictly increasing, h <= 0 at the rigid solution r_bar = rho,
    h > 0 at r_bar = 1): it cannot leave the bracket and cannot cycle. Once a Newton step is below
    1e-10 |u| it is taken and the state evaluated there (typically 5 evaluations). Then Phi = (rho/r_bar)^2 f
    and, by implicit differentiation of h = 0, dPhi/drho = 2 rho f / r_bar^2
    + (rho/r_bar)^2 (f' - 2 f / r_bar) dr_bar/drho with dr_bar/drho = -h_rho / h_r.
    Fully dense (rho <= rho_sw): the bulk branch (M-33), R_eq = r / r_bar_sw (at least R_p0 J_floor^(1/3)).
    """
    if rho >= 1.0:
        return 1.0, 0.0, 0.0
    if rho <= params[SWITCH_DISTANCE]:
        force, slope = bulk_scaled_force(params, rho)
        return max(_CBRT_FLOOR, rho / params[SWITCH_RADIUS]), force, slope
    low = math.log(params[SWITCH_POROSITY])
    if rho > params[SWITCH_RADIUS]:
        low = max(low, math.log(porosity(rho)))
    high = _LOG_POROSITY_AT_CONTACT
    u = low
    converged = False
    for _ in range(_MAX_ITERATIONS):
        h, dh, r_bar, force, slope, dp_dJ, dh_dr = _residual(params, rho, u)
        if converged:
            break
        if h < 0.0:
            low = u
        else:
            high = u
        if h == 0.0 or high - low <= 4e-16 * abs(u):
            break
        trial = u - h / dh
        if low < trial < high:
            converged = abs(trial - u) <= _NEWTON_TOLERANCE * abs(u)
        else:
            trial = 0.5 * (low + high)
        u = trial
    ratio = rho / r_bar
    dr_drho = -(3.0 * ratio**3 * dp_dJ / rho) / dh_dr
    scaled_slope = 2.0 * ratio * force / r_bar + ratio * ratio * (slope - 2.0 * force / r_bar) * dr_drho
    return ratio, ratio * ratio * force, scaled_slope


@numba.njit(**INLINE_OPTIONS)
def particle_side(params, plane_distance, radius, req):
    """One side of a contact under the per-particle law: (F, dF/dr, dF/dR_eq) in N, N/m, N/m.

    F = max(R_eq^2 sigma_y f(r / R_eq), sigma_y R_p0^2 Phi_bulk(r / R_p0)): the master curve at the
    particle's current R_eq, continued by its tangent below r_bar_sw (a lagging R_eq meets a stiff,
    not a vanishing, resistance, and the virial stays convex in R_eq, which the R_eq update needs),
    and the fully dense bulk branch of the plane distance, which takes over where the particle cannot
    fit (so that R_eq -> r / r_bar_sw there, M-33). dF/dr < 0; dF/dR_eq = sigma_y (2 R_eq f - r f').
    """
    r_bar = plane_distance / req
    f = 0.0
    df = 0.0
    if r_bar < 1.0:
        if r_bar > params[SWITCH_RADIUS]:
            f, df = master_curve(params, r_bar, porosity(r_bar))
        else:
            df = params[SWITCH_SLOPE]
            f = params[SWITCH_FORCE] + df * (r_bar - params[SWITCH_RADIUS])
    return side_from_master_curve(params, f, df, plane_distance, radius, req)


@numba.njit(**INLINE_OPTIONS)
def side_from_master_curve(params, f, df, plane_distance, radius, req):
    """:func:`particle_side` from the master curve value f = f(r / R_eq) and df/dr_bar there.

    Shared by the exact and the tabulated per-particle kernels (the latter looks f up in a table).
    """
    sigma = params[YIELD_STRESS]
    force = sigma * req * req * f
    force_slope = sigma * req * df
    req_slope = sigma * (2.0 * req * f - plane_distance * df)
    if plane_distance < params[SWITCH_RADIUS] * radius:  # rho = r / R_p0 below r_bar_sw
        bulk, bulk_slope = bulk_scaled_force(params, plane_distance / radius)
        if sigma * radius * radius * bulk > force:
            return sigma * radius * radius * bulk, sigma * radius * bulk_slope, 0.0
    return force, force_slope, req_slope


@numba.njit(**NUMBA_OPTIONS)
def equivalent_radius_update(params, radius, req, virial, dvirial_dreq):
    """New R_eq from the contact virial: the root x of 4 pi R_p0^3 J p(J) = S + S' (x - R_eq,old).

    J = (x / R_p0)^3, S = sum_c F_c r_c, S' = max(dS/dR_eq, 0). The left side falls and the right
    side rises with x, so the root is unique; it is found by Newton's method safeguarded by
    bisection on [R_p0 J_floor^(1/3), R_p0] and clamped to that range. With S' = 0 and the
    quadratic energy this is (M-36); with S' it is a Newton step on the particle's equilibrium,
    which does not fall into the 2-cycle of the fixed-point iteration near full density (§7.1).
    """
    return volume_balance_radius(int(params[VOLUMETRIC]), params[BULK_RATIO], params[YIELD_STRESS], radius, req,
                                 virial, dvirial_dreq)


@numba.njit(**NUMBA_OPTIONS)
def volume_balance_radius(kind, ratio, sigma, radius, req, virial, dvirial_dreq):
    """:func:`equivalent_radius_update` for the volumetric energy ``kind`` and kappa/sigma_y = ``ratio``
    (shared with the particle-state law, whose parameters are laid out differently)."""
    scale = 4.0 * math.pi * radius**3 * sigma
    s = virial / scale
    s_slope = max(dvirial_dreq, 0.0) * radius / scale
    w_old = req / radius
    low, high = _CBRT_FLOOR, 1.0
    if kirchhoff_pressure(kind, ratio, 1.0) - s - s_slope * (1.0 - w_old) >= 0.0:
        return radius
    J = FLOOR_VOLUME_RATIO
    if kirchhoff_pressure(kind, ratio, J) - s - s_slope * (low - w_old) <= 0.0:
        return low * radius
    w = min(max(w_old, low), high)
    for _ in range(_MAX_ITERATIONS):
        J = w * w * w
        g = kirchhoff_pressure(kind, ratio, J) - s - s_slope * (w - w_old)
        if g > 0.0:
            low = w
        else:
            high = w
        if g == 0.0 or high - low <= 4e-16:
            break
        trial = w - g / (3.0 * w * w * kirchhoff_pressure_slope(kind, ratio, J) - s_slope)
        if not (low < trial < high):
            trial = 0.5 * (low + high)
        if abs(trial - w) <= 2e-16:
            break
        w = trial
    return w * radius


@numba.njit(**NUMBA_OPTIONS)
def hydrostatic_states(params, rho):
    """Vectorised :func:`hydrostatic_state`: arrays R_eq/R_p0, Phi, dPhi/drho for the array rho."""
    n = rho.size
    frozen = parameter_tuple(params, 0)
    radius_ratio, scaled, slope = np.empty(n), np.empty(n), np.empty(n)
    for k in range(n):
        radius_ratio[k], scaled[k], slope[k] = hydrostatic_state(frozen, rho[k])
    return radius_ratio, scaled, slope


@numba.njit(**NUMBA_OPTIONS)
def bulk_scaled_forces(params, rho):
    """Vectorised :func:`bulk_scaled_force` (for law construction and tests)."""
    n = rho.size
    frozen = parameter_tuple(params, 0)
    scaled, slope = np.empty(n), np.empty(n)
    for k in range(n):
        scaled[k], slope[k] = bulk_scaled_force(frozen, rho[k])
    return scaled, slope


@numba.njit(**NUMBA_OPTIONS)
def equivalent_radius_updates(params, radius, req, virial, dvirial_dreq):
    """Vectorised :func:`equivalent_radius_update` over equal-length arrays."""
    out = np.empty(radius.size)
    frozen = parameter_tuple(params, 0)
    for k in range(radius.size):
        out[k] = equivalent_radius_update(frozen, radius[k], req[k], virial[k], dvirial_dreq[k])
    return out


@numba.njit(**NUMBA_OPTIONS)
def particle_sides(params, plane_distance, radius, req):
    """Vectorised :func:`particle_side` over equal-length arrays."""
    n = plane_distance.size
    frozen = parameter_tuple(params, 0)
    force, force_slope, req_slope = np.empty(n), np.empty(n), np.empty(n)
    for k in range(n):
        force[k], force_slope[k], req_slope[k] = particle_side(frozen, plane_distance[k], radius[k], req[k])
    return force, force_slope, req_slope


@numba.njit(**NUMBA_OPTIONS)
def master_curves(params, r_bar, phi):
    """Vectorised master curve f and df/dr_bar (for law construction and tests)."""
    n = r_bar.size
    frozen = parameter_tuple(params, 0)
    force, slope = np.empty(n), np.empty(n)
    for k in range(n):
        force[k], slope[k] = master_curve(frozen, r_bar[k], phi[k])
    return force, slope
