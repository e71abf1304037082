"""The engine's pair-loop forms against the plain dispatchers they rearrange."""

import numba
import numpy as np

from dem_contact import FrenningLaw, engine, tabulate
from densecontact.numba_options import NUMBA_OPTIONS

RADIUS = 50e-6


@numba.njit(**NUMBA_OPTIONS)
def _both_forms(table, distance, radius_i, radius_j):
    """(F, k) of tabulated_pair_force and (F/d * d, k) of tabulated_pair_force_per_distance."""
    n = distance.size
    plain = np.empty((n, 2))
    loop = np.empty((n, 2))
    header = engine.tabulated_header(table)
    for k in range(n):
        plain[k, 0], plain[k, 1] = engine.tabulated_pair_force(table, distance[k], radius_i[k], radius_j[k])
        per_distance, loop[k, 1] = engine.tabulated_pair_force_per_distance(
            table, header, distance[k], 1.0 / distance[k], radius_i[k], radius_j[k])
        loop[k, 0] = per_distance * distance[k]
    return plain, loop


def test_tabulated_pair_force_per_distance_equals_the_dispatcher_to_round_off():
    """Three divisions instead of seven, the header read once: the same force and stiffness to a
    few ulp over polydisperse and equal pairs from contact onset to past the bulk switch."""
    law = tabulate(FrenningLaw(E=10e9, nu=0.3, yield_stress=200e6, radius=RADIUS))
    rng = np.random.default_rng(4)
    n = 20000
    radius_i = RADIUS * rng.uniform(0.8, 1.2, n)
    radius_j = np.where(rng.random(n) < 0.2, radius_i, RADIUS * rng.uniform(0.8, 1.2, n))
    distance = (radius_i + radius_j) * rng.uniform(0.55, 0.99999, n)
    plain, loop = _both_forms(law.table, distance, radius_i, radius_j)
    assert np.all(plain[:, 0] > 0) and np.all(plain[:, 1] > 0)
    # near contact onset F ~ t^3 amplifies the last-bit change of r_i = (d^2 + R_i^2 - R_j^2) / (2 d)
    # by ~3 r / (R - r): 8e-13 at d = 0.9999 (R_i + R_j); 2e-14 for the stiffness
    np.testing.assert_allclose(loop[:, 0], plain[:, 0], rtol=2e-12)
    np.testing.assert_allclose(loop[:, 1], plain[:, 1], rtol=1e-13)
    equal = radius_i == radius_j
    np.testing.assert_allclose(loop[equal, 1], plain[equal, 1], rtol=1e-15)  # the same single lookup
