"""Measurements of a periodic packing at an output step: stress, contacts, overlap volume, rattlers.

All kernels read the contact forces recorded by the last force pass (``contact_force`` per pair
of the half list, ``tangential`` the tangential force on the row particle), so the measured state
is exactly the one the dynamics used.
"""

import math

import numba
import numpy as np

from densecontact.numba_options import NUMBA_OPTIONS

from ._step_kernels import pair_geometry


@numba.njit(**NUMBA_OPTIONS)
def lens_volume(distance, radius_i, radius_j):
    """Volume [m^3] of the lens shared by two overlapping spheres (docs/dem.md §4.1).

    .. math:: V = \\frac{\\pi h^2 (d^2 + 2 d (R_1 + R_2) - 3 (R_1 - R_2)^2)}{12 d},
              \\quad h = R_1 + R_2 - d
    """
    h = radius_i + radius_j - distance
    if h <= 0.0:
        return 0.0
    dr = radius_i - radius_j
    return math.pi * h * h * (distance * distance + 2.0 * distance * (radius_i + radius_j)
                              - 3.0 * dr * dr) / (12.0 * distance)


@numba.njit(**NUMBA_OPTIONS)
def contact_sums(s, radius, lengths, start, neighbours, contact_force, tangential):
    """Sums over the contacts of the half list: Love-Weber tensor, lens volume, overlap, counts.

    Returns
    -------
    fabric : ndarray (3, 3)
        ``sum_c f_a l_b`` [N m] with f the force exerted by i on j and l = x_j - x_i the periodic
        branch vector (compression positive for repulsive contacts).
    lens : float
        Sum of the pair-lens volumes [m^3].
    force_sum : float
        Sum of contact force magnitudes [N].
    max_overlap_ratio : float
        Largest overlap divided by the pair's mean radius.
    energy_scale : float
        ``sum_c F_c delta_c`` [J], a scale of the elastic energy stored in the contacts (for
        Hertz it is 5/2 of it).
    contacts : int64 ndarray (n,)
        Number of contacts of each particle: geometric (d < R_i + R_j) or carrying force.
    """
    n = s.shape[0]
    fabric = np.zeros((3, 3))
    contacts = np.zeros(n, dtype=np.int64)
    lens = 0.0
    force_sum = 0.0
    max_overlap_ratio = 0.0
    energy_scale = 0.0
    with_friction = tangential.shape[0] > 0
    for i in range(n):
        for p in range(start[i], start[i + 1]):
            j = neighbours[p]
            dx, dy, dz, d, reach = pair_geometry(s, radius, lengths, i, j)
            if d >= reach and contact_force[p] <= 0.0:  # (a law of the particle state reaches farther)
                continue
            contacts[i] += 1
            contacts[j] += 1
            if d < reach:
                lens += lens_volume(d, radius[i], radius[j])
            max_overlap_ratio = max(max_overlap_ratio, 2.0 * (reach - d) / reach)
            energy_scale += contact_force[p] * max(reach - d, 0.0)
            f_n = contact_force[p] / d
            fx = f_n * dx
            fy = f_n * dy
            fz = f_n * dz
            if with_friction:
                fx -= tangential[p, 0]
                fy -= tangential[p, 1]
                fz -= tangential[p, 2]
            force_sum += math.sqrt(fx * fx + fy * fy + fz * fz)
            fabric[0, 0] += fx * dx
            fabric[0, 1] += fx * dy
            fabric[0, 2] += fx * dz
            fabric[1, 0] += fy * dx
            fabric[1, 1] += fy * dy
            fabric[1, 2] += fy * dz
            fabric[2, 0] += fz * dx
            fabric[2, 1] += fz * dy
            fabric[2, 2] += fz * dz
    return fabric, lens, force_sum, max_overlap_ratio, energy_scale, contacts


@numba.njit(**NUMBA_OPTIONS)
def rattlers(s, radius, lengths, start, neighbours, contacts, min_contacts):
    """Flags of rattlers: particles left with fewer than ``min_contacts`` contacts after
    iteratively removing such particles and their contacts (``contacts`` is modified)."""
    n = s.shape[0]
    removed = np.zeros(n, dtype=np.bool_)
    newly = np.zeros(n, dtype=np.bool_)
    changed = True
    while changed:
        changed = False
        for i in range(n):
            newly[i] = not removed[i] and contacts[i] < min_contacts
            changed = changed or newly[i]
        for i in range(n):
            for p in range(start[i], start[i + 1]):
                j = neighbours[p]
                _, _, _, d, reach = pair_geometry(s, radius, lengths, i, j)
                if d >= reach:
                    continue
                if newly[i] and not (removed[j] or newly[j]):
                    contacts[j] -= 1
                if newly[j] and not (removed[i] or newly[i]):
                    contacts[i] -= 1
        for i in range(n):
            removed[i] = removed[i] or newly[i]
    return removed
