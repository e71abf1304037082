"""Write a :class:`~dem_mini.Packing` as a LAMMPS data file (``atom_style sphere``), no LAMMPS needed."""

from pathlib import Path

import numpy as np

from densecontact import checks
from densecontact.io import atomic_write_text


def write_lammps_data(path, packing, particle_density):
    """Write ``packing`` to the LAMMPS data file ``path`` for ``atom_style sphere``.

    The box is ``[0, l_k)`` per axis (periodic in ``read_data``'s default ``p p p`` when the input
    sets ``boundary p p p``); every atom has type 1, diameter ``2 R`` [m] and density
    ``particle_density`` [kg/m^3], in the input order with ids 1..n. Use ``units si``.
    """
    particle_density = checks.positive("particle_density", particle_density)
    lines = [
        "LAMMPS data file written by dem_mini.write_lammps_data",
        "",
        f"{packing.n} atoms",
        "1 atom types",
        "",
    ]
    for axis, length in zip("xyz", packing.lengths):
        lines.append(f"0.0 {length:.17g} {axis}lo {axis}hi")
    lines += ["", "Atoms # sphere", ""]
    for k, (position, radius) in enumerate(zip(packing.positions, packing.radii), start=1):
        x, y, z = position
        lines.append(f"{k} 1 {2.0 * radius:.17g} {particle_density:.17g} {x:.17g} {y:.17g} {z:.17g}")
    return atomic_write_text(Path(path), "\n".join(lines) + "\n")


def read_lammps_positions(path, n):
    """Positions (n, 3) [m] from a LAMMPS ``write_data`` file of ``atom_style sphere``, by atom id."""
    positions = np.empty((n, 3))
    with open(path, encoding="utf-8") as handle:
        lines = handle.read().splitlines()
    begin = next(k for k, line in enumerate(lines) if line.startswith("Atoms"))
    for line in lines[begin + 2:begin + 2 + n]:
        fields = line.split()
        positions[int(fields[0]) - 1] = [float(v) for v in fields[4:7]]
    return positions
