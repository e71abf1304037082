"""Overlap removal for loose random packings: Jacobi projection of overlapping pairs apart."""

import numba
import numpy as np

from densecontact.numba_options import NUMBA_OPTIONS

from ._step_kernels import move, pair_geometry


@numba.njit(**NUMBA_OPTIONS)
def separate_overlaps(s, radius, lengths, start, neighbours, relaxation, s_build):
    """One Jacobi sweep over the half list: particle i moves by ``-relaxation/2 sum_j h_ij n_ij``.

    h_ij is the overlap and n_ij the unit vector from i to j. This is a gradient step on the
    harmonic overlap energy ``sum h^2 / 4`` (O'Hern et al. 2003, PRE 68, 011306); below jamming it
    reaches zero overlap. Returns the largest overlap before the sweep divided by the pair's mean
    radius, and the largest squared displacement since ``s_build`` after it [m^2].
    """
    n = s.shape[0]
    shift = np.zeros((n, 3))
    worst = 0.0
    for i in range(n):
        for p in range(start[i], start[i + 1]):
            j = neighbours[p]
            dx, dy, dz, d, reach = pair_geometry(s, radius, lengths, i, j)
            if d >= reach:
                continue
            worst = max(worst, 2.0 * (reach - d) / reach)
            push = 0.5 * relaxation * (reach - d) / max(d, 1e-12 * reach)
            shift[i, 0] -= push * dx
            shift[i, 1] -= push * dy
            shift[i, 2] -= push * dz
            shift[j, 0] += push * dx
            shift[j, 1] += push * dy
            shift[j, 2] += push * dz
    max_disp2 = 0.0
    for i in range(n):
        disp2 = 0.0
        for k in range(3):
            disp2 += move(s, s_build, lengths, i, k, shift[i, k] / lengths[k])
        max_disp2 = max(max_disp2, disp2)
    return worst, max_disp2
