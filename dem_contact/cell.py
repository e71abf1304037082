"""The simple-cubic cell driven through the engine interface: one particle between six walls.

This is what a DEM engine does for a particle with a per-particle R_eq, reduced to the hydrostatic
cell of docs/model.md §2: each step, evaluate the six wall forces at the current R_eq, sum the virial
S = 6 F r and its slope S' = 6 (dF/dR_eq) r, and update R_eq once. It measures how the update
(:func:`dem_contact.engine.equivalent_radius_update`) converges to the self-consistent root of
(M-31), and shows that the fixed-point form (S' = 0) does not near full density (§7.1).
"""

import numba
import numpy as np

from densecontact.numba_options import NUMBA_OPTIONS

from . import engine
from ._arrays import finite


@numba.njit(**NUMBA_OPTIONS)
def _updates(law_id, params, table, radius, wall_distances, req, linearised):
    out = np.empty(wall_distances.size)
    for k in range(wall_distances.size):
        r = wall_distances[k]
        force, _, dforce_dreq, _ = engine.wall_force(law_id, params, table, r, radius, req, 0.0)
        slope = 6.0 * dforce_dreq * r if linearised else 0.0
        req = engine.equivalent_radius_update(law_id, params, radius, req, 6.0 * force * r, slope)
        out[k] = req
    return out


def simple_cubic_updates(law, wall_distances, initial_radius=None, linearised=True):
    """R_eq [m] after each update step of a particle between six walls, one step per wall distance.

    Parameters
    ----------
    law : ContactLaw
        Usually a ``FrenningLaw(..., variant="particle")``; laws without R_eq keep the radius.
    wall_distances : array_like
        Wall distance r [m] at each step (constant for a relaxation, decreasing for a compression).
    initial_radius : float, optional
        R_eq before the first step; default ``law.radius``.
    linearised : bool
        Pass S' (the Newton-type update, default) or S' = 0 (fixed-point iteration of M-36).
    """
    walls = np.ascontiguousarray(finite("wall_distances", wall_distances).ravel())
    start = law.radius if initial_radius is None else float(finite("initial_radius", initial_radius))
    return _updates(law.law_id, law.params, law.table, law.radius, walls, start, bool(linearised))
