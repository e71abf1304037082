"""numba kernel of the reference side of a LAMMPS force sweep: dem_contact's engine on each pair."""

import numba
import numpy as np

from densecontact.numba_options import NUMBA_OPTIONS

from .. import engine


@numba.njit(**NUMBA_OPTIONS)
def engine_pairs(law_id, params, table, distance, radius_i, radius_j, req_i, req_j):
    """Per pair: the force of ``engine.pair_force`` and both particles' R_eq after the update that
    follows a force pass with this one contact (virial F r on the radical plane, docs/model.md (M-35), (M-38))."""
    n = distance.size
    force, new_i, new_j = np.empty(n), np.empty(n), np.empty(n)
    for k in range(n):
        d = distance[k]
        f, _, dreq_i, dreq_j, _ = engine.pair_force(law_id, params, table, d, radius_i[k], radius_j[k],
                                                    req_i[k], req_j[k], 0.0)
        arm = engine.radical_plane_distance(d, radius_i[k], radius_j[k])
        force[k] = f
        new_i[k] = engine.equivalent_radius_update(law_id, params, radius_i[k], req_i[k], f * arm, dreq_i * arm)
        new_j[k] = engine.equivalent_radius_update(law_id, params, radius_j[k], req_j[k], f * (d - arm),
                                                   dreq_j * (d - arm))
    return force, new_i, new_j
