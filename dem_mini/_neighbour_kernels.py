"""Cell list and Verlet (neighbour) list in fractional coordinates of an orthorhombic periodic cell.

Conventions: fractional coordinates ``s`` in [0, 1) per axis, cell lengths ``lengths`` [m], real
separation ``dx = lengths * (s_j - s_i - floor(s_j - s_i + 1/2))`` (minimum image). The list is a
*half* list in CSR form (``start[i]:start[i+1]`` indexes ``neighbours``): a pair (i, j) is listed
once, in the row of the smaller index, when ``|dx| < R_i + R_j + skin``.

The cell list needs at least three bins per axis (bin width >= the largest list distance); for
smaller cells every pair is tested. Particles stored in bin order (as :class:`dem_mini.Simulation`
keeps them) are scanned faster: the three bins of a column along z are then one contiguous range
of particle indices, and only the indices above the row's need to be looked at.
"""


import numba
import numpy as np

from densecontact.numba_options import INLINE_OPTIONS, NUMBA_OPTIONS, PARALLEL_OPTIONS


@numba.njit(**INLINE_OPTIONS)
def _bin_coordinate(s_ik, n):
    b = int(s_ik * n)
    return n - 1 if b >= n else b


@numba.njit(**NUMBA_OPTIONS)
def bin_of(s, n_bins):
    """Linear bin index of each particle, ``(bx * ny + by) * nz + bz`` (int64, shape (n,))."""
    n = s.shape[0]
    bins = np.empty(n, dtype=np.int64)
    for i in range(n):
        linear = 0
        for k in range(3):
            linear = linear * n_bins[k] + _bin_coordinate(s[i, k], n_bins[k])
        bins[i] = linear
    return bins


@numba.njit(**NUMBA_OPTIONS)
def bin_sort(bins, n_total):
    """Counting sort by bin: ``(order, starts, in_order)``.

    ``order`` is the stable permutation that sorts ``bins`` (the same as
    ``np.argsort(bins, kind="stable")``), bin b holds ``order[starts[b]:starts[b+1]]``, and
    ``in_order`` tells whether ``bins`` was sorted already (``order`` is then the identity).
    """
    starts = np.zeros(n_total + 1, dtype=np.int64)
    in_order = True
    for k in range(bins.shape[0]):
        starts[bins[k] + 1] += 1
        if k > 0 and bins[k] < bins[k - 1]:
            in_order = False
    for b in range(n_total):
        starts[b + 1] += starts[b]
    order = np.empty(bins.shape[0], dtype=np.int64)
    fill = starts[:-1].copy()
    for k in range(bins.shape[0]):
        order[fill[bins[k]]] = k
        fill[bins[k]] += 1
    return order, starts, in_order


@numba.njit(**INLINE_OPTIONS)
def _wrap(b, n):
    """Periodic bin coordinate for b in [-1, n] (no integer division)."""
    if b < 0:
        return b + n
    if b >= n:
        return b - n
    return b


@numba.njit(**INLINE_OPTIONS)
def _is_neighbour(s, radius, lengths, skin, i, j):
    reach = radius[i] + radius[j] + skin
    d2 = 0.0
    for k in range(3):
        ds = s[j, k] - s[i, k]
        ds -= np.floor(ds + 0.5)
        dx = ds * lengths[k]
        d2 += dx * dx
    return d2 < reach * reach


@numba.njit(**INLINE_OPTIONS)
def _scan_range(s, radius, lengths, skin, members, in_order, lo, hi, i, row, c):
    """Append the neighbours j > i among ``members[lo:hi]`` (indices lo:hi if ``in_order``) to ``row``."""
    room = row.shape[0]
    sx, sy, sz = s[i, 0], s[i, 1], s[i, 2]
    reach_i = radius[i] + skin
    for q in range(max(lo, i + 1) if in_order else lo, hi):
        j = q if in_order else members[q]
        if j <= i:
            continue
        ax = s[j, 0] - sx
        ay = s[j, 1] - sy
        az = s[j, 2] - sz
        dx = (ax - np.floor(ax + 0.5)) * lengths[0]
        dy = (ay - np.floor(ay + 0.5)) * lengths[1]
        dz = (az - np.floor(az + 0.5)) * lengths[2]
        reach = reach_i + radius[j]
        if dx * dx + dy * dy + dz * dz < reach * reach:
            if c < room:
                row[c] = j
            c += 1
    return c


@numba.njit(**INLINE_OPTIONS)
def _scan_cells(s, radius, lengths, skin, n_bins, starts, members, in_order, i, row):
    """Neighbours j > i of particle i in the 27 bins around it, written to ``row`` while it has
    room. Returns the count (which may exceed the room).

    The bins are visited column by column (x, y) and, within a column, in z order; the three bins
    of a column are one range of ``members`` except where the column wraps around the cell.
    """
    nx, ny, nz = n_bins[0], n_bins[1], n_bins[2]
    bx = _bin_coordinate(s[i, 0], nx)
    by = _bin_coordinate(s[i, 1], ny)
    bz = _bin_coordinate(s[i, 2], nz)
    c = 0
    for ox in range(-1, 2):
        cx = _wrap(bx + ox, nx)
        for oy in range(-1, 2):
            column = (cx * ny + _wrap(by + oy, ny)) * nz
            if bz == 0:  # bins nz - 1 | 0, 1
                c = _scan_range(s, radius, lengths, skin, members, in_order, starts[column + nz - 1],
                                starts[column + nz], i, row, c)
                c = _scan_range(s, radius, lengths, skin, members, in_order, starts[column],
                                starts[column + 2], i, row, c)
            elif bz == nz - 1:  # bins nz - 2, nz - 1 | 0
                c = _scan_range(s, radius, lengths, skin, members, in_order, starts[column + nz - 2],
                                starts[column + nz], i, row, c)
                c = _scan_range(s, radius, lengths, skin, members, in_order, starts[column],
                                starts[column + 1], i, row, c)
            else:
                c = _scan_range(s, radius, lengths, skin, members, in_order, starts[column + bz - 1],
                                starts[column + bz + 2], i, row, c)
    return c


@numba.njit(**INLINE_OPTIONS)
def _scan_all(s, radius, lengths, skin, i, row):
    """Neighbours j > i of particle i by testing every j (small cells); as :func:`_scan_cells`."""
    room = row.shape[0]
    c = 0
    for j in range(i + 1, s.shape[0]):
        if _is_neighbour(s, radius, lengths, skin, i, j):
            if c < room:
                row[c] = j
            c += 1
    return c


@numba.njit(**PARALLEL_OPTIONS)
def scan_rows(s, radius, lengths, skin, n_bins, starts, members, in_order, scratch):
    """Half-list neighbours of every particle into ``scratch[i, :count_i]``; returns the counts.

    With at least 3 bins per axis (``n_bins``) bin b holds ``members[starts[b]:starts[b+1]]``
    (``in_order``: particles are in bin order, ``members`` is the identity); otherwise
    (``n_bins`` empty) every pair is tested. A count above the scratch width means the row did not
    fit: scan again with wider rows.
    """
    n = s.shape[0]
    counts = np.zeros(n, dtype=np.int64)
    brute_force = n_bins.shape[0] == 0
    for i in numba.prange(n):
        if brute_force:
            counts[i] = _scan_all(s, radius, lengths, skin, i, scratch[i])
        else:
            counts[i] = _scan_cells(s, radius, lengths, skin, n_bins, starts, members, in_order, i, scratch[i])
    return counts


@numba.njit(**PARALLEL_OPTIONS)
def compact_rows(scratch, start):
    """The CSR neighbour array from scratch rows and row offsets ``start``."""
    neighbours = np.empty(start[-1], dtype=np.int64)
    for i in numba.prange(start.shape[0] - 1):
        for c in range(start[i + 1] - start[i]):
            neighbours[start[i] + c] = scratch[i, c]
    return neighbours


@numba.njit(**NUMBA_OPTIONS)
def carry_history(old_start, old_neighbours, old_values, new_start, new_neighbours, old_index, odd):
    """Per-contact state of a new half list, copied from the old list where the pair was listed.

    Parameters
    ----------
    old_start, old_neighbours : int64 arrays
        The previous CSR half list, in the previous particle order.
    old_values : float64 array, shape (m_old, k)
        Per-contact state aligned with ``old_neighbours``.
    new_start, new_neighbours : int64 arrays
        The new CSR half list, in the new particle order.
    old_index : int64 array, shape (n,)
        ``old_index[a]`` is the previous index of the particle now at index ``a``.
    odd : bool
        The state is a vector attached to the row particle (a force on i): it changes sign when
        the pair is now stored from the other particle's row.

    Returns
    -------
    new_values : float64 array, shape (m_new, k)
        State of every new pair (zero for pairs that were not listed before).
    """
    n = new_start.shape[0] - 1
    width = old_values.shape[1]
    new_values = np.zeros((new_neighbours.shape[0], width))
    for a in range(n):
        for p in range(new_start[a], new_start[a + 1]):
            i_old = old_index[a]
            j_old = old_index[new_neighbours[p]]
            sign = 1.0
            if j_old < i_old:
                i_old, j_old = j_old, i_old
                sign = -1.0 if odd else 1.0
            for q in range(old_start[i_old], old_start[i_old + 1]):
                if old_neighbours[q] == j_old:
                    for k in range(width):
                        new_values[p, k] = sign * old_values[q, k]
                    break
    return new_values
