"""Neighbour (Verlet) lists of a periodic orthorhombic cell, built from a cell list.

:func:`neighbour_list` returns a half CSR list of every pair closer than ``R_i + R_j + skin``
(minimum image), stored once in the row of the smaller index. :func:`bin_order` gives the
permutation that sorts particles by cell-list bin; applying it at every rebuild keeps neighbours
close in memory (docs/dem.md §2.1: 1.2-1.5x in the force kernel).
"""

import numpy as np

from . import _neighbour_kernels as kernels


def bins_per_axis(lengths, list_reach):
    """Number of cell-list bins per axis: ``floor(l_k / list_reach)``, at least 1 (int64 (3,))."""
    return np.maximum(np.floor(np.asarray(lengths) / list_reach), 1).astype(np.int64)


CELL_SKIN_SHARE = 0.9
"""In a cell too small for the requested skin, the skin takes this share of what the minimum image
leaves, ``min(l)/2 - 2 R_max``."""
SMALLEST_SKIN = 0.01
"""The smallest skin a small cell may force, as a fraction of the mean diameter (a thinner skin
rebuilds the list nearly every step)."""


def fitted_skin(lengths, contact_reach, skin, mean_diameter):
    """The Verlet skin [m] for a cell: ``skin``, or less where the cell is too small for it.

    A pair list under the minimum image holds each pair once only while every listed distance,
    up to ``contact_reach + skin`` (``contact_reach`` = 2 R_max, inflated for the particle-state
    law), stays below half the shortest cell length. A cell of a few particles per axis (the
    16-particle cells of a multi-particle FEM) leaves less than the default skin: the skin then
    shrinks to :data:`CELL_SKIN_SHARE` of ``min(l)/2 - contact_reach``, which costs rebuilds, not
    accuracy. Raises ``ValueError`` when even :data:`SMALLEST_SKIN` of ``mean_diameter`` does not fit.
    """
    room = 0.5 * float(np.min(lengths)) - contact_reach
    fitted = min(skin, CELL_SKIN_SHARE * room)
    if fitted < SMALLEST_SKIN * mean_diameter:
        raise ValueError(
            f"cell length {np.min(lengths):.6g} m must exceed twice the contact reach {contact_reach:.6g} m "
            f"(2 R_max) plus a skin of at least {SMALLEST_SKIN} mean diameters: use more particles per axis")
    return fitted


def check_cell_size(lengths, list_reach):
    """Refuse a cell whose length is not above twice the largest list distance (minimum image)."""
    if np.min(lengths) <= 2.0 * list_reach:
        raise ValueError(
            f"cell length {np.min(lengths):.6g} m must exceed twice the neighbour-list reach "
            f"{list_reach:.6g} m (2 R_max + skin): use more particles per axis")


def bin_order(s, lengths, list_reach):
    """Permutation (int64) that sorts particles by their cell-list bin (stable)."""
    n_bins = bins_per_axis(lengths, list_reach)
    return kernels.bin_sort(kernels.bin_of(s, n_bins), int(np.prod(n_bins)))[0]


def neighbour_list(s, radius, lengths, skin, row_width=32):
    """Half neighbour list in CSR form.

    Parameters
    ----------
    s : ndarray (n, 3)
        Fractional coordinates in [0, 1).
    radius : ndarray (n,)
        Particle radii [m].
    lengths : ndarray (3,)
        Cell lengths [m]; each must exceed twice the list reach ``2 max(radius) + skin``.
    skin : float
        Verlet skin [m].
    row_width : int
        First guess of the longest row (a wider scan follows if a row does not fit).

    Returns
    -------
    start : int64 ndarray (n + 1,)
        Row offsets.
    neighbours : int64 ndarray
        ``neighbours[start[i]:start[i+1]]`` are the particles j > i with
        ``|x_j - x_i| < R_i + R_j + skin``.
    """
    list_reach = 2.0 * float(np.max(radius)) + skin
    check_cell_size(lengths, list_reach)
    n_bins = bins_per_axis(lengths, list_reach)
    in_order = False
    if np.all(n_bins >= 3):
        members, starts, in_order = kernels.bin_sort(kernels.bin_of(s, n_bins), int(np.prod(n_bins)))
    else:
        n_bins = members = starts = np.zeros(0, dtype=np.int64)
    while True:
        scratch = np.empty((s.shape[0], row_width), dtype=np.int64)
        counts = kernels.scan_rows(s, radius, lengths, skin, n_bins, starts, members, in_order, scratch)
        longest = int(counts.max(initial=0))
        if longest <= row_width:
            break
        row_width = longest
    start = np.zeros(s.shape[0] + 1, dtype=np.int64)
    np.cumsum(counts, out=start[1:])
    return start, kernels.compact_rows(scratch, start)
