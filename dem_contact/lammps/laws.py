"""Law files: a :mod:`dem_contact` law as the LAMMPS plug-in reads it (``pair_coeff * * FILE``).

The file carries the law's engine identity, its ``params`` and ``table`` arrays and the geometric
constants of the hydrostatic cell, every number as a C99 hexadecimal float, so that the plug-in
evaluates the law on exactly the bits ``dem_contact`` uses. Which pair style runs which law:

==========================  =========================  ====================================
law                         pair style                 per-particle state
==========================  =========================  ====================================
``HertzLaw``                ``dc/hertz``               none
``FrenningLaw`` (hydro.)    ``dc/frenning``            none (a root solve per contact side)
``tabulate(FrenningLaw)``   ``dc/frenning/table``      none
``FrenningLaw`` (particle)  ``dc/frenning/particle``   R_eq in ``fix property/atom d_req``
==========================  =========================  ====================================
"""

from pathlib import Path

import numpy as np

from densecontact import __version__
from densecontact.io import atomic_write_text

from .. import engine
from .._frenning_kernels import _CBRT_FLOOR, _LOG_POROSITY_AT_CONTACT
from .._geometry_kernels import CORNER_COEFFICIENT, R_BAR_FULL_DENSITY, R_BAR_IMPINGEMENT

FORMAT = 1
PAIR_STYLES = {
    engine.HERTZ: "dc/hertz",
    engine.FRENNING_HYDROSTATIC: "dc/frenning",
    engine.FRENNING_PARTICLE: "dc/frenning/particle",
    engine.FRENNING_TABULATED: "dc/frenning/table",
}
"""dem_contact law id -> the plug-in's pair style."""

EQUIVALENT_RADIUS_PROPERTY = "d_req"
"""The ``fix property/atom`` vector that holds R_eq for ``dc/frenning/particle``."""

CONSTANTS = (R_BAR_IMPINGEMENT, R_BAR_FULL_DENSITY, CORNER_COEFFICIENT, _CBRT_FLOOR,
             _LOG_POROSITY_AT_CONTACT)


def pair_style(law):
    """The plug-in's pair style for ``law``; ``ValueError`` for laws it does not provide."""
    style = PAIR_STYLES.get(getattr(law, "law_id", None))
    if style is None:
        names = ", ".join(f"{engine.LAW_NAMES[k]} ({v})" for k, v in PAIR_STYLES.items())
        raise ValueError(f"law must be one the LAMMPS plug-in provides: {names}; got "
                         f"{type(law).__name__}")
    return style


def _numbers(label, values):
    values = np.asarray(values, dtype=np.float64).ravel()
    lines = [f"{label} {values.size}"]
    lines += [" ".join(float(v).hex() for v in values[k:k + 4]) for k in range(0, values.size, 4)]
    return lines


def write_law_file(path, law):
    """Write ``law`` to the law file ``path`` (atomically) and return the path.

    Parameters
    ----------
    path : path
        File to write.
    law : ContactLaw
        A law with a pair style in :data:`PAIR_STYLES` (Hertz, Frenning either variant, or a
        :func:`dem_contact.tabulate` table).
    """
    style = pair_style(law)
    lines = [
        f"# densecontact law file for the LAMMPS plug-in, written by dem_contact {__version__}",
        f"# {type(law).__name__} ({engine.LAW_NAMES[law.law_id]}, radius {law.radius:g} m): "
        f"pair_style {style}; pair_coeff * * {Path(path).name}",
        "# numbers are C99 hexadecimal floats (exact)",
        f"densecontact_law {FORMAT}",
        f"law_id {law.law_id}",
        f"name {engine.LAW_NAMES[law.law_id]}",
        *_numbers("constants", CONSTANTS),
        *_numbers("params", law.params),
        *_numbers("table", law.table),
        "end",
    ]
    return atomic_write_text(Path(path), "\n".join(lines) + "\n")
