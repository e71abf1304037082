"""A plain LAMMPS ``pair_style table`` file for a monodisperse, stateless dem_contact law.

No plug-in needed: LAMMPS's own ``pair_style table linear N`` then runs the law for equal spheres
of the law's radius (it knows no radii: every pair is two such spheres). The file has ``N`` points
uniform in r^2 (keyword ``RSQ``) from ``min_distance`` to the contact distance 2R, so that with
``pair_style table linear N`` and the cut-off 2R LAMMPS uses the file's values without re-splining
them and interpolates F/r linearly in r^2 between them. :func:`write_pair_table` reproduces that
interpolation and states its error against the exact law, measured at the midpoint and quarter
points of every bin:

- ``max_relative_error``: max |F_table - F| / F where F >= 1e-3 F_max, and
- ``max_error_over_max_force``: max |F_table - F| / F_max over the whole table,

with F_max the force at ``min_distance``. Closer than ``min_distance`` LAMMPS stops with "Pair
distance < table inner cutoff". The energy column is the work integral E(r) = int_r^2R F ds
(Gauss-Legendre, 8 points per bin).
"""

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from densecontact import checks
from densecontact.io import atomic_write_text

from .. import _frenning_layout
from ..frenning import FrenningLaw
from ..tabulated import TabulatedLaw

_GAUSS_POINTS, _GAUSS_WEIGHTS = np.polynomial.legendre.leggauss(8)
_SAMPLES = (0.25, 0.5, 0.75)


@dataclass(frozen=True)
class PairTable:
    """A written table: file, LAMMPS commands and the interpolation error of the force."""

    path: Path
    keyword: str
    n_points: int
    min_distance: float
    cutoff: float
    max_relative_error: float
    max_error_over_max_force: float

    @property
    def commands(self):
        """The two LAMMPS commands that use the table."""
        return (f"pair_style table linear {self.n_points}",
                f"pair_coeff * * {self.path.name} {self.keyword} {self.cutoff!r}")


def _exact(law):
    """The exact law a table stands for (a tabulated law stands for its source)."""
    return law.source if isinstance(law, TabulatedLaw) else law


def _default_min_distance(law):
    """The closest pair distance the law covers: 2 rho_floor R (Frenning), R (the others)."""
    if isinstance(law, (FrenningLaw, TabulatedLaw)):
        return 2.0 * law.radius * law.params[_frenning_layout.FLOOR_DISTANCE]
    return law.radius


def lammps_grid(min_distance, cutoff, n_points):
    """Pair distances r_k of the file, computed as LAMMPS recomputes them for keyword ``RSQ``."""
    k = np.arange(n_points, dtype=np.float64)
    return np.sqrt(min_distance * min_distance
                   + (cutoff * cutoff - min_distance * min_distance) * k / (n_points - 1))


def lammps_interpolation(forces, min_distance, cutoff, distance):
    """The force LAMMPS's ``pair_style table linear`` gives at ``distance`` from file ``forces``.

    Its arithmetic (src/pair_table.cpp): bins uniform in r^2 from ``min_distance``^2 to
    ``cutoff``^2, f_k = F_k / r_k, and F(r) = r (f_k + ((r^2 - r_k^2) / delta) (f_k+1 - f_k)).
    """
    n = forces.size
    inner = min_distance * min_distance
    delta = (cutoff * cutoff - inner) / (n - 1)
    r_nodes = np.sqrt(inner + np.arange(n) * delta)
    scaled = forces / r_nodes
    rsq = np.asarray(distance, dtype=np.float64) ** 2
    index = np.clip(((rsq - inner) * (1.0 / delta)).astype(np.int64), 0, n - 2)
    fraction = (rsq - (inner + index * delta)) * (1.0 / delta)
    return np.sqrt(rsq) * (scaled[index] + fraction * (scaled[index + 1] - scaled[index]))


def write_pair_table(path, law, n_points=10000, *, keyword="DENSECONTACT", min_distance=None):
    """Write a ``pair_style table`` file for ``law`` between two spheres of radius ``law.radius``.

    Parameters
    ----------
    path : path
        The file to write (atomically).
    law : ContactLaw
        A law without per-contact history or per-particle state (Hertz, Storakers, truncated
        geometry, Frenning hydrostatic, or its :func:`dem_contact.tabulate` table).
    n_points : int
        Table points, in [10, 10^6]; the interpolation error falls like n_points^-2.
    keyword : str
        Section keyword in the file (one word).
    min_distance : float, optional
        Smallest pair distance [m] in the table, in (0, 2R); default: the law's range
        (2 rho_floor R for the Frenning laws, R otherwise).

    Returns
    -------
    PairTable
        File, LAMMPS commands and the stated interpolation error.
    """
    if getattr(law, "has_history", True) or getattr(law, "uses_equivalent_radius", True):
        raise ValueError("law must be a stateless dem_contact law (no per-contact history, no "
                         f"per-particle R_eq) for pair_style table, got {type(law).__name__}"
                         + (" (variant='particle')" if getattr(law, "uses_equivalent_radius", False) else ""))
    n_points = checks.integer("n_points", n_points, low=10, high=10**6)
    if not keyword.isidentifier():
        raise ValueError(f"keyword must be one word of letters, digits and underscores, got {keyword!r}")
    cutoff = 2.0 * law.radius
    if min_distance is None:
        min_distance = _default_min_distance(law)
    min_distance = checks.in_range("min_distance", min_distance, 0.0, cutoff)
    exact = _exact(law)
    distance = lammps_grid(min_distance, cutoff, n_points)
    distance[-1] = cutoff
    forces = law.force(cutoff - distance)
    energies = _work_integral(law, distance)

    low, high = distance[:-1], distance[1:]
    samples = np.concatenate([low + s * (high - low) for s in _SAMPLES])
    reference = exact.force(cutoff - samples)
    error = np.abs(lammps_interpolation(forces, min_distance, cutoff, samples) - reference)
    max_force = float(exact.force(cutoff - min_distance))
    significant = reference >= 1e-3 * max_force
    relative = float(np.max(error[significant] / reference[significant])) if np.any(significant) else 0.0
    table = PairTable(Path(path), keyword, n_points, float(min_distance), cutoff, relative,
                      float(error.max() / max_force))
    lines = [
        f"# {type(law).__name__} ({law.name}) between two spheres of radius {law.radius!r} m, "
        "written by dem_contact.lammps.write_pair_table",
        f"# LAMMPS: {table.commands[0]}; {table.commands[1]}   (units si: m, J, N)",
        f"# interpolation error of the force against {type(exact).__name__}: max relative "
        f"{relative:.3g} where F >= 1e-3 F_max, max {table.max_error_over_max_force:.3g} F_max "
        f"(F_max = {max_force:.6g} N at r = {min_distance!r} m)",
        "",
        keyword,
        f"N {n_points} RSQ {min_distance!r} {cutoff!r}",
        "",
    ]
    lines += [f"{k + 1} {r!r} {e!r} {f!r}" for k, (r, e, f) in
              enumerate(zip(distance.tolist(), energies.tolist(), forces.tolist()))]
    atomic_write_text(table.path, "\n".join(lines) + "\n")
    return table


def _work_integral(law, distance):
    """E(r_k) = int_{r_k}^{2R} F(s) ds on the grid (8-point Gauss-Legendre per bin)."""
    cutoff = 2.0 * law.radius
    low, high = distance[:-1], distance[1:]
    middle, half = 0.5 * (low + high), 0.5 * (high - low)
    points = middle[:, None] + half[:, None] * _GAUSS_POINTS[None, :]
    bins = half * (law.force(cutoff - points) @ _GAUSS_WEIGHTS)
    return np.concatenate([np.cumsum(bins[::-1])[::-1], [0.0]])
