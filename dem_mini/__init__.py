"""A numba DEM engine that compresses periodic sphere packings to high relative density.

``packing -> law -> compress(...) -> history``::

    from dem_contact import HertzLaw
    from dem_mini import compress, random_packing

    packing = random_packing(n=2000, radius=50e-6, density=0.6, seed=1)
    law = HertzLaw(E=8e9, nu=0.3, radius=50e-6)
    history = compress(packing, law, to_density=0.7, out="run_dir", particle_density=1500.0)

The periodic cell is orthorhombic with each length driven independently (``[0, l)`` per axis,
fractional coordinates, fluctuation velocities); forces come from any :mod:`dem_contact` law
through its integer id. History columns and units: :data:`dem_mini.run.HISTORY_COLUMNS`.
"""

from .lammps_io import write_lammps_data
from .neighbours import neighbour_list
from .packing import Packing, random_packing, simple_cubic_packing
from .protocols import Compression, Hold, PressureControl
from .run import HISTORY_COLUMNS, compress, run
from .simulation import Simulation

__all__ = [
    "HISTORY_COLUMNS",
    "Compression",
    "Hold",
    "Packing",
    "PressureControl",
    "Simulation",
    "compress",
    "neighbour_list",
    "random_packing",
    "run",
    "simple_cubic_packing",
    "write_lammps_data",
]
