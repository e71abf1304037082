"""DEM compactions of the validation: one packing, the Frenning law, protocols at several settings.

The packing is a loose random periodic packing of spheres of mean radius R_p0 = 0.5 mm (the FEM
particle) with 10 % uniform polydispersity at D = 0.6; the law is :class:`dem_contact.FrenningLaw`
of the ν = 0.3, σy = 100 MPa case with its per-particle R_eq (``variant="particle"``), so that a
compressed packing can be coloured by each particle's pressure p = κ(1 − (R_eq/R_p0)³) (docs/model.md (S-4)).
Runs go into directories of their own and are resumed if interrupted (``dem_mini.run``).
"""

import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .cases import RADIUS, Case

DEM_CASE = Case(0.3, 100e6)
"""Material of the DEM compactions."""
PARTICLE_DENSITY = 1000.0
"""Solid density [kg/m³] (the material is rate-independent: it only sets the time scale)."""
START_DENSITY = 0.6
DEM_DENSITY_RANGE = (0.65, 0.93)
"""Relative densities over which two compactions' pressure–density curves are compared."""


@dataclass(frozen=True)
class DemRun:
    """A finished compaction: its history, wall time [s] and directory."""

    history: dict
    wall_time: float
    directory: Path


def dem_law(case=DEM_CASE, **options):
    """The Frenning law of ``case`` with per-particle R_eq (options passed to FrenningLaw)."""
    from dem_contact import FrenningLaw

    return FrenningLaw(case.E, case.nu, case.yield_stress, case.radius, variant="particle", **options)


def packing(n, seed=1):
    """The loose packing of ``n`` spheres (cached on disk by the caller's run directories)."""
    from dem_mini import random_packing

    return random_packing(n=n, radius=RADIUS, density=START_DENSITY, seed=seed, polydispersity=0.1)


def compaction(start, law, directory, to_density, inertial_number=1e-3, dt_safety=0.5,
               frames=0, history_interval=200, **settings):
    """Isotropic compaction of ``start`` at constant inertial number into ``directory``.

    A finished run (``timing.json`` present) is read back; an interrupted one is resumed. The wall
    time is that of the computing process(es), summed over resumptions.
    """
    from dem_mini import compress
    from densecontact import io

    directory = Path(directory)
    timing = directory / "timing.json"
    if timing.exists():
        return DemRun(io.read_history(directory), json.loads(timing.read_text())["wall_time"], directory)
    resume = (directory / "checkpoint.npz").exists()
    spent = json.loads((directory / "partial_time.json").read_text())["wall_time"] if resume and \
        (directory / "partial_time.json").exists() else 0.0
    started = time.perf_counter()
    try:
        history = compress(start, law, to_density=to_density, out=directory,
                           inertial_number=inertial_number, frames=frames, resume=resume,
                           particle_density=PARTICLE_DENSITY, dt_safety=dt_safety,
                           history_interval=history_interval, control_interval=50, progress=False,
                           **settings)
    finally:
        elapsed = spent + time.perf_counter() - started
        io.atomic_write_json(directory / "partial_time.json", {"wall_time": elapsed})
    io.atomic_write_json(timing, {"wall_time": elapsed})
    return DemRun(history, elapsed, directory)


def pressure_density_error(history, reference):
    """(median, max) of |P/P_ref − 1| over ``DEM_DENSITY_RANGE``: a compaction's pressure against
    that of a ``reference`` compaction at equal relative density (log-interpolated)."""
    low, high = DEM_DENSITY_RANGE
    grid = np.linspace(low, high, 57)
    values = np.interp(grid, history["relative_density"], np.log(np.maximum(history["pressure"], 1e-30)))
    base = np.interp(grid, reference["relative_density"], np.log(np.maximum(reference["pressure"], 1e-30)))
    errors = np.abs(np.expm1(values - base))
    return float(np.median(errors)), float(np.max(errors))
