"""The numba loop that times a contact law's pair force (error against cost, and its benchmark).

A law enters as its three plain values (``law.law_id``, ``law.params``, ``law.table``), so one
compiled loop serves every law and numba's cache keeps working.
"""

import numba

from dem_contact import engine
from densecontact.numba_options import NUMBA_OPTIONS


@numba.njit(**NUMBA_OPTIONS)
def pair_force_loop(law_id, params, table, distance, req_i, req_j, radius):
    """Sum of forces and stiffnesses over all contacts (keeps the compiler from dropping work)."""
    total = 0.0
    for k in range(distance.size):
        force, stiffness, _, _, _ = engine.pair_force(
            law_id, params, table, distance[k], radius, radius, req_i[k], req_j[k], 0.0
        )
        total += force + 1e-9 * stiffness
    return total
