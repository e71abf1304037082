"""Sphere packings in an orthorhombic periodic cell: the data, loose random packings and lattices.

Box convention: each axis spans ``[0, l_k)``; positions are stored in metres and wrapped into the
box. A :class:`Packing` is plain arrays so it can be saved, loaded and written for other codes
(:func:`dem_mini.lammps_io.write_lammps_data`).
"""

import math

import numpy as np

from densecontact import checks
from densecontact.io import atomic_savez, load_npz

from . import _packing_kernels
from .neighbours import fitted_skin, neighbour_list


class Packing:
    """Spheres in a periodic orthorhombic cell.

    Parameters
    ----------
    positions : array_like (n, 3)
        Centres [m]; wrapped into ``[0, l_k)``.
    radii : array_like (n,)
        Radii [m], > 0.
    lengths : array_like (3,)
        Cell lengths [m], > 0.
    """

    def __init__(self, positions, radii, lengths):
        self.lengths = checks.finite_array("lengths", lengths, shape=(3,))
        if np.any(self.lengths <= 0.0):
            raise ValueError(f"lengths must be > 0, got {self.lengths}")
        positions = checks.finite_array("positions", positions, shape=(-1, 3))
        self.radii = checks.finite_array("radii", radii, shape=(positions.shape[0],))
        if positions.shape[0] == 0:
            raise ValueError("a packing needs at least one particle")
        if np.any(self.radii <= 0.0):
            raise ValueError("radii must be > 0")
        self.positions = np.mod(positions, self.lengths)
        self.positions[self.positions >= self.lengths] = 0.0

    @property
    def n(self):
        """Number of particles."""
        return self.radii.shape[0]

    @property
    def volume(self):
        """Cell volume [m^3]."""
        return float(np.prod(self.lengths))

    @property
    def relative_density(self):
        """Mass-based relative density ``sum V_p / V_cell`` (can exceed 1 for overlapping spheres)."""
        return float(np.sum(4.0 / 3.0 * np.pi * self.radii**3)) / self.volume

    def tiled(self, copies):
        """The same packing repeated ``copies`` = (c_x, c_y, c_z) times along the axes (each >= 1):
        a cell of lengths c_k l_k holding prod(c) copies of every particle, at the same density.

        A periodic cell of a few particles per axis (a multi-particle FEM's) tiled so that a DEM
        engine whose list needs a larger cell runs the same periodic packing: tiled copies start
        identical and stay so up to round-off.
        """
        counts = np.asarray(copies)
        if counts.shape != (3,) or counts.dtype.kind not in "iu" or np.any(counts < 1):
            raise ValueError(f"copies must be three integers >= 1, got {copies!r}")
        shifts = np.stack(np.meshgrid(*[np.arange(c) for c in counts], indexing="ij"), axis=-1).reshape(-1, 3)
        positions = (self.positions[None, :, :] + (shifts * self.lengths)[:, None, :]).reshape(-1, 3)
        return Packing(positions, np.tile(self.radii, shifts.shape[0]), self.lengths * counts)

    def separated(self):
        """The packing expanded affinely (centres and cell by one factor c >= 1, radii kept) until no
        two spheres overlap, c = max(1, max_pairs (R_i + R_j) / d_ij): a jammed DEM packing as the
        start of a multi-particle FEM, whose contacts must begin with gaps >= 0. The relative
        density falls by c^3 (a jammed Hertz packing at low pressure: well below 1 %)."""
        lengths = self.lengths
        diameter = 2.0 * float(np.mean(self.radii))
        skin = fitted_skin(lengths, 2.0 * float(np.max(self.radii)), 0.1 * diameter, diameter)
        s = self.fractional()
        start, neighbours = neighbour_list(s, self.radii, lengths, skin)
        rows = np.repeat(np.arange(self.n), np.diff(start))
        branch = (s[neighbours] - s[rows] + 0.5) % 1.0 - 0.5
        distance = np.linalg.norm(branch * lengths, axis=1)
        factor = max(1.0, float(np.max((self.radii[rows] + self.radii[neighbours]) / distance, initial=1.0)))
        if factor == 1.0:
            return Packing(self.positions, self.radii, lengths)
        factor *= 1.0 + 1e-12  # the closed contacts touch, not overlap by a rounding
        return Packing(self.positions * factor, self.radii, lengths * factor)

    def fractional(self):
        """Fractional coordinates ``positions / lengths`` in [0, 1) (float64, C order)."""
        s = np.ascontiguousarray(self.positions / self.lengths)
        s[s >= 1.0] = 0.0
        return s

    def save(self, path):
        """Write the packing to the ``.npz`` file ``path`` (atomically)."""
        return atomic_savez(path, positions=self.positions, radii=self.radii, lengths=self.lengths)

    @classmethod
    def load(cls, path):
        """Read a packing written by :meth:`save`."""
        data = load_npz(path)
        return cls(data["positions"], data["radii"], data["lengths"])

    def __repr__(self):
        return (f"Packing(n={self.n}, lengths={self.lengths.tolist()}, "
                f"relative_density={self.relative_density:.4f})")


def sample_radii(n, radius, polydispersity, distribution, rng):
    """Radii with mean ``radius`` and coefficient of variation ``polydispersity``.

    ``"uniform"``: uniform on ``radius (1 +- sqrt(3) polydispersity)``; ``"lognormal"``: log-normal
    with the given mean and coefficient of variation.
    """
    if polydispersity == 0.0:
        return np.full(n, radius)
    if distribution == "uniform":
        half_width = math.sqrt(3.0) * polydispersity * radius
        return rng.uniform(radius - half_width, radius + half_width, n)
    sigma2 = math.log1p(polydispersity**2)
    return rng.lognormal(math.log(radius) - 0.5 * sigma2, math.sqrt(sigma2), n)


def random_packing(n, radius, density, seed=None, polydispersity=0.0, distribution="uniform",
                   max_sweeps=50000):
    """A loose random packing without overlaps in a periodic cube, reproducible from ``seed``.

    Centres are drawn uniformly in a cube of the size that gives the requested relative density;
    overlaps are then removed by Jacobi projection (a gradient descent on the harmonic overlap
    energy, as in O'Hern et al. 2003), with radii inflated by 0.1 % so that every final pair keeps
    a gap of at least 0.05 % of its mean radius. This converges below jamming (relative density
    about 0.64 for monodisperse spheres, higher for polydisperse ones); convergence slows as the
    jamming density is approached.

    Parameters
    ----------
    n : int
        Number of particles, >= 1.
    radius : float
        Mean radius [m], > 0.
    density : float
        Relative density ``sum V_p / V_cell``, in (0, 0.66].
    seed : int, optional
        Seed of ``numpy.random.default_rng``.
    polydispersity : float
        Coefficient of variation of the radii, in [0, 0.5] (``< 1/sqrt(3)`` for uniform).
    distribution : {"uniform", "lognormal"}
        Radius distribution.
    max_sweeps : int
        Projection sweeps allowed (>= 1) before giving up with a ``ValueError``.
    """
    n = checks.integer("n", n, low=1)
    radius = checks.positive("radius", radius)
    density = checks.in_range("density", density, 0.0, 0.66, high_open=False)
    polydispersity = checks.in_range("polydispersity", polydispersity, 0.0, 0.5, low_open=False, high_open=False)
    checks.choice("distribution", distribution, ("uniform", "lognormal"))
    if distribution == "uniform" and polydispersity >= 1.0 / math.sqrt(3.0):
        raise ValueError(f"polydispersity must be in [0, {1 / math.sqrt(3):.4f}) for uniform radii, "
                         f"got {polydispersity}")
    max_sweeps = checks.integer("max_sweeps", max_sweeps, low=1)
    if seed is not None:
        checks.integer("seed", seed, low=0)
    rng = np.random.default_rng(seed)
    radii = sample_radii(n, radius, polydispersity, distribution, rng)
    length = (np.sum(4.0 / 3.0 * np.pi * radii**3) / density) ** (1.0 / 3.0)
    lengths = np.full(3, length)
    s = rng.random((n, 3))
    _remove_overlaps(s, radii * 1.001, lengths, tolerance=5e-4, max_sweeps=max_sweeps)
    return Packing(s * lengths, radii, lengths)


def _remove_overlaps(s, radii, lengths, tolerance, max_sweeps):
    skin = fitted_skin(lengths, 2.0 * float(np.max(radii)), 0.5 * float(np.mean(radii)), 2.0 * float(np.mean(radii)))
    start, neighbours = neighbour_list(s, radii, lengths, skin)
    s_build = s.copy()
    for _ in range(max_sweeps):
        worst, max_disp2 = _packing_kernels.separate_overlaps(
            s, radii, lengths, start, neighbours, 1.0, s_build)
        if worst <= tolerance:
            return
        if 2.0 * math.sqrt(max_disp2) > skin:
            start, neighbours = neighbour_list(s, radii, lengths, skin)
            s_build[:] = s
    raise ValueError(
        f"could not remove overlaps in {max_sweeps} sweeps (largest overlap {worst:.3g} of the mean "
        "radius): the density is too close to jamming; lower it or raise max_sweeps")


def simple_cubic_packing(per_axis, radius, spacing):
    """Equal spheres on a simple-cubic lattice of ``per_axis`` sites per axis (periodic).

    Parameters
    ----------
    per_axis : int
        Sites per axis, >= 3 (the minimum image needs at least three).
    radius : float
        Radius [m], > 0.
    spacing : float
        Lattice spacing [m], > 0 (``< 2 radius`` makes the spheres overlap).
    """
    per_axis = checks.integer("per_axis", per_axis, low=3)
    radius = checks.positive("radius", radius)
    spacing = checks.positive("spacing", spacing)
    grid = (np.arange(per_axis) + 0.5) * spacing
    positions = np.stack(np.meshgrid(grid, grid, grid, indexing="ij"), axis=-1).reshape(-1, 3)
    return Packing(positions, np.full(per_axis**3, radius), np.full(3, per_axis * spacing))
