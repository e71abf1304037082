"""The dem_contact laws inside LAMMPS: a plug-in with pair styles, law files and table export.

``python -m dem_contact.lammps build`` compiles the plug-in against the installed LAMMPS wheel;
``write_law_file`` writes a law for ``pair_coeff * * FILE``; ``write_pair_table`` writes a plain
``pair_style table`` file for a monodisperse law, with its interpolation error.
"""

from .build import LammpsError, build_plugin, installation, run_lammps
from .laws import EQUIVALENT_RADIUS_PROPERTY, PAIR_STYLES, pair_style, write_law_file
from .sweep import PairSweep, engine_pair_forces, lammps_pair_forces, sweep_pairs
from .table import PairTable, write_pair_table

__all__ = [
    "EQUIVALENT_RADIUS_PROPERTY",
    "PAIR_STYLES",
    "LammpsError",
    "PairSweep",
    "PairTable",
    "build_plugin",
    "engine_pair_forces",
    "installation",
    "lammps_pair_forces",
    "pair_style",
    "run_lammps",
    "sweep_pairs",
    "write_law_file",
    "write_pair_table",
]
