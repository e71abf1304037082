"""Read and write :class:`~dem_mini.Packing` as LAMMPS data files (``atom_style sphere``), no LAMMPS needed."""

from pathlib import Path

import numpy as np

from densecontact import checks
from densecontact.io import atomic_write_text

from .packing import Packing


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


def _atom_lines(path, n):
    with open(path, encoding="utf-8") as handle:
        lines = handle.read().splitlines()
    begin = next(k for k, line in enumerate(lines) if line.startswith("Atoms"))
    return lines, lines[begin + 2:begin + 2 + n]


def read_lammps_positions(path, n):
    """Positions (n, 3) [m] from a LAMMPS ``write_data`` file of ``atom_style sphere``, by atom id."""
    positions = np.empty((n, 3))
    for line in _atom_lines(path, n)[1]:
        fields = line.split()
        positions[int(fields[0]) - 1] = [float(v) for v in fields[4:7]]
    return positions


def read_lammps_packing(path):
    """The :class:`Packing` of a LAMMPS data file of ``atom_style sphere`` (atoms by id, box from
    ``xlo xhi`` ...; positions taken relative to the lower box corner)."""
    with open(path, encoding="utf-8") as handle:
        header = handle.read(1 << 16).splitlines()
    n = next(int(line.split()[0]) for line in header if line.strip().endswith(" atoms"))
    bounds = {}
    for line in header:
        fields = line.split()
        if len(fields) == 4 and fields[2][1:] == "lo" and fields[3][1:] == "hi":
            bounds[fields[2][0]] = (float(fields[0]), float(fields[1]))
    low = np.array([bounds[axis][0] for axis in "xyz"])
    lengths = np.array([bounds[axis][1] for axis in "xyz"]) - low
    positions, radii = np.empty((n, 3)), np.empty(n)
    for line in _atom_lines(path, n)[1]:
        fields = line.split()
        k = int(fields[0]) - 1
        radii[k] = 0.5 * float(fields[2])
        positions[k] = [float(v) for v in fields[4:7]]
    return Packing(positions - low, radii, lengths)
