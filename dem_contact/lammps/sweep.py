"""Evaluate pair forces through LAMMPS itself: isolated pairs in a large box, one ``run 0``.

Used to check that the plug-in (or a ``pair_style table`` file) gives dem_contact's force. Each
pair sits alone on the x axis; LAMMPS computes the forces once (and, for the per-particle law,
the R_eq update that follows a force pass); they are read back from a ``write_dump`` with 17
significant digits, together with the pair distances as LAMMPS sees them (positions in a data
file do not round-trip to the last bit of the distance).
"""

import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from densecontact import checks

from . import _sweep_kernels
from .build import run_lammps
from .laws import EQUIVALENT_RADIUS_PROPERTY, pair_style, write_law_file


@dataclass(frozen=True)
class PairSweep:
    """Forces [N] on the first atom of each pair (repulsive positive), the pair distances [m] as
    LAMMPS computed them, and both particles' R_eq after the force pass (per-particle law)."""

    force: np.ndarray
    distance: np.ndarray
    req_i: np.ndarray
    req_j: np.ndarray


def sweep_pairs(n, radius, lowest_plane_ratio, seed):
    """Radii and distances of ``n`` test pairs: half with two equal radii ``radius``, half with
    radii uniform in [0.6, 1.4] ``radius``; the smaller particle's contact-plane distance over its
    radius (docs/model.md (M-38)) is uniform in [``lowest_plane_ratio``, 1). Returns (radius_i, radius_j, distance)."""
    rng = np.random.default_rng(seed)
    equal = np.arange(n) % 2 == 0
    radius_i = np.where(equal, radius, radius * rng.uniform(0.6, 1.4, n))
    radius_j = np.where(equal, radius, radius * rng.uniform(0.6, 1.4, n))
    small, big = np.minimum(radius_i, radius_j), np.maximum(radius_i, radius_j)
    plane = rng.uniform(lowest_plane_ratio, 1.0, n) * small
    return radius_i, radius_j, plane + np.sqrt(plane**2 - small**2 + big**2)


def engine_pair_forces(law, distance, radius_i, radius_j, req_i=None, req_j=None):
    """dem_contact's side of a sweep: :class:`PairSweep` of ``engine.pair_force`` (and the R_eq
    update of both particles after the force pass, for the per-particle law) at ``distance``."""
    distance = checks.finite_array("distance", distance, shape=(-1,))
    radius_i, radius_j = (np.ascontiguousarray(np.broadcast_to(r, distance.shape), dtype=np.float64)
                          for r in (radius_i, radius_j))
    req_i = radius_i if req_i is None else np.ascontiguousarray(np.broadcast_to(req_i, distance.shape))
    req_j = radius_j if req_j is None else np.ascontiguousarray(np.broadcast_to(req_j, distance.shape))
    force, new_i, new_j = _sweep_kernels.engine_pairs(law.law_id, law.params, law.table, distance, radius_i,
                                                      radius_j, req_i, req_j)
    return PairSweep(force, distance, new_i, new_j)


def _data_file(path, distance, radius_i, radius_j, spacing):
    n = distance.size
    lines = ["isolated pairs written by dem_contact.lammps.sweep", "", f"{2 * n} atoms", "1 atom types", "",
             f"0 {spacing * n!r} xlo xhi", f"{-spacing!r} {spacing!r} ylo yhi", f"{-spacing!r} {spacing!r} zlo zhi",
             "", "Atoms # sphere", ""]
    for k in range(n):
        x = spacing * (k + 0.25)
        lines.append(f"{2 * k + 1} 1 {float(2 * radius_i[k])!r} 1000 {x!r} 0 0")
        lines.append(f"{2 * k + 2} 1 {float(2 * radius_j[k])!r} 1000 {float(x + distance[k])!r} 0 0")
    Path(path).write_text("\n".join(lines) + "\n")


def lammps_pair_forces(law, distance, radius_i, radius_j, req_i=None, req_j=None, *, plugin=None,
                       pair_commands=None, directory=None, ranks=1):
    """Pair forces of ``law`` at centre distances ``distance`` [m], computed by LAMMPS.

    Parameters
    ----------
    law : ContactLaw
        The law (its pair style and law file are written unless ``pair_commands`` is given).
    distance, radius_i, radius_j : array_like
        Centre distances and the two radii of every pair [m].
    req_i, req_j : array_like, optional
        Equivalent radii [m] (per-particle Frenning law only; default the radii).
    plugin : path, optional
        ``densecontactplugin.so`` (needed for the plug-in's pair styles).
    pair_commands : sequence of str, optional
        Other pair commands instead (e.g. :attr:`PairTable.commands` of a ``pair_style table``
        file in ``directory``).
    directory : path, optional
        Where to run (a temporary directory if omitted).
    ranks : int
        MPI ranks.
    """
    distance = checks.finite_array("distance", distance, shape=(-1,))
    radius_i = checks.finite_array("radius_i", np.broadcast_to(radius_i, distance.shape))
    radius_j = checks.finite_array("radius_j", np.broadcast_to(radius_j, distance.shape))
    if directory is None:
        with tempfile.TemporaryDirectory(prefix="dc-sweep-") as tmp:
            return lammps_pair_forces(law, distance, radius_i, radius_j, req_i, req_j, plugin=plugin,
                                      pair_commands=pair_commands, directory=tmp, ranks=ranks)
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    spacing = 4.0 * float(np.max(radius_i + radius_j))
    _data_file(directory / "pairs.data", distance, radius_i, radius_j, spacing)
    lines = ["units si", "atom_style sphere", "atom_modify map array", "boundary f f f",
             "read_data pairs.data"]
    if plugin is not None:
        lines.append(f"plugin load {plugin}")
    per_particle = getattr(law, "uses_equivalent_radius", False) and pair_commands is None
    dump = "id fx x"
    if per_particle:
        req_i = radius_i if req_i is None else np.broadcast_to(req_i, distance.shape)
        req_j = radius_j if req_j is None else np.broadcast_to(req_j, distance.shape)
        lines.append(f"fix dc_req all property/atom {EQUIVALENT_RADIUS_PROPERTY} ghost yes")
        for k in range(distance.size):
            lines.append(f"set atom {2 * k + 1} {EQUIVALENT_RADIUS_PROPERTY} {float(req_i[k])!r}")
            lines.append(f"set atom {2 * k + 2} {EQUIVALENT_RADIUS_PROPERTY} {float(req_j[k])!r}")
        dump += f" {EQUIVALENT_RADIUS_PROPERTY}"
    if pair_commands is None:
        write_law_file(directory / "law.dclaw", law)
        pair_commands = (f"pair_style {pair_style(law)}", "pair_coeff * * law.dclaw")
    lines += list(pair_commands)
    lines += [f"neighbor {0.25 * spacing!r} bin", "run 0",
              f"write_dump all custom forces.dump {dump} modify format float %.17g"]
    run_lammps("\n".join(lines) + "\n", directory, ranks=ranks)
    table = np.loadtxt(directory / "forces.dump", skiprows=9, ndmin=2)
    table = table[np.argsort(table[:, 0])]
    first, second = table[0::2], table[1::2]
    req = (first[:, 3], second[:, 3]) if per_particle else (radius_i.copy(), radius_j.copy())
    return PairSweep(-first[:, 1], second[:, 2] - first[:, 2], *req)
