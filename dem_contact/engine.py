"""The interface for numba DEM engines: integer law ids and inlinable scalar kernels.

An engine never receives a jitted function as an argument (that defeats numba's ``cache=True``).
It receives a law's integer identity ``law.law_id``, its parameter array ``law.params`` and its
table ``law.table`` (empty for exact laws), and calls the dispatchers below inside its own
``@njit(cache=True)`` loops. The dispatchers are ``inline="always"``: every law is compiled into
the engine once, the choice costs one well-predicted branch, and the compiled engine loads from
the cache in the next process.

Conventions (SI units): ``distance`` is the centre-to-centre distance of a pair (or the distance
from the particle centre to a wall plane); ``radius`` is the particle's initial radius R_p0;
``req`` its equivalent radius R_eq (laws that do not use it ignore it: pass ``radius``);
``history`` is the one per-contact state scalar (the largest overlap so far for laws with
unloading; pass 0.0 when ``law.has_history`` is false). The force returned is the repulsive
normal force magnitude (>= 0) and ``stiffness`` is dF/d(overlap) at fixed equivalent radii.

Engines allocate per-contact history only if ``law.has_history`` and keep per-particle R_eq only
if ``law.uses_equivalent_radius``; for those, after each force pass, they call
:func:`equivalent_radius_update` per particle with ``virial`` = sum over the particle's contacts of
F_c r_c (r_c from :func:`radical_plane_distance`, or the wall distance) and ``dvirial_dreq`` = the
sum of (dF_c/dR_eq) r_c from the kernels' ``dforce_dreq`` outputs (Eqs. M-35, M-36 of model.md).
"""

import numba
import numpy as np

from densecontact.numba_options import INLINE_OPTIONS

from ._baseline_kernels import hertz

HERTZ = 0
"""Law id of :class:`dem_contact.HertzLaw`; ``params = [E / (1 - nu**2)]``."""

LAW_NAMES = {HERTZ: "hertz"}


@numba.njit(**INLINE_OPTIONS)
def radical_plane_distance(distance, radius_i, radius_j):
    """Distance from the centre of particle i to the radical (power) plane of the pair.

    .. math:: r_{ij} = \\frac{d^2 + R_i^2 - R_j^2}{2 d}

    Eq. (M-38); the contact circle then has the same radius seen from both particles (M-39).
    """
    return (distance * distance + radius_i * radius_i - radius_j * radius_j) / (2.0 * distance)


@numba.njit(**INLINE_OPTIONS)
def pair_force(law_id, params, table, distance, radius_i, radius_j, req_i, req_j, history):
    """Normal force of the pair contact (i, j) under the law ``law_id``.

    Returns
    -------
    force : float
        Repulsive normal force [N], >= 0.
    stiffness : float
        dF/d(overlap) [N/m] at fixed equivalent radii (for the critical time step).
    dforce_dreq_i, dforce_dreq_j : float
        dF/dR_eq,i and dF/dR_eq,j [N/m] (zero for laws without R_eq).
    history : float
        The updated per-contact state.
    """
    overlap = radius_i + radius_j - distance
    if law_id == HERTZ:
        effective_radius = radius_i * radius_j / (radius_i + radius_j)
        force, stiffness = hertz(0.5 * params[0], effective_radius, overlap)
        return force, stiffness, 0.0, 0.0, history
    return np.nan, np.nan, 0.0, 0.0, history


@numba.njit(**INLINE_OPTIONS)
def wall_force(law_id, params, table, distance, radius, req, history):
    """Normal force between a particle and a rigid frictionless wall at ``distance`` from its centre.

    Returns ``(force, stiffness, dforce_dreq, history)`` with the meaning of :func:`pair_force`.
    """
    overlap = radius - distance
    if law_id == HERTZ:
        force, stiffness = hertz(params[0], radius, overlap)
        return force, stiffness, 0.0, history
    return np.nan, np.nan, 0.0, history


@numba.njit(**INLINE_OPTIONS)
def equivalent_radius_update(law_id, params, radius, req, virial, dvirial_dreq):
    """New equivalent radius R_eq of one particle from its contact virial (M-35, M-36).

    Laws that do not use R_eq return ``radius`` unchanged.
    """
    return radius
