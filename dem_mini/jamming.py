"""Just-jammed random packings: the start state of a multi-particle FEM and of its DEM twins.

A loose :func:`~dem_mini.random_packing` rearranges as soon as it is compressed, and inertia
spent on rearrangement is not the quasi-static response a finite-element reference should
give. :func:`jammed_packing` therefore compresses a loose packing of frictionless elastic spheres
to a small pressure, lets it come to rest there, and expands it back until its closest pair just
touches (:meth:`~dem_mini.Packing.separated`): every load-bearing contact of the jammed state
starts closed or within a fraction of a per mille of the radius of closing.
"""

import math
import tempfile
from dataclasses import dataclass
from pathlib import Path

from densecontact import checks
from dem_contact import HertzLaw

from .packing import Packing, random_packing
from .protocols import Compression, Hold
from .run import run

#: Young's modulus of the jamming spheres [Pa]; the geometry depends only on pressure / modulus.
JAMMING_MODULUS = 1e8
SOLID_DENSITY = 1000.0
"""Solid density of the jamming spheres [kg/m^3]."""


@dataclass(frozen=True)
class JammedPacking:
    """A jammed packing expanded to touching contacts, and what the jamming measured.

    ``rattlers``: particles with fewer than four force-carrying contacts in the jammed state
    (frictionless spheres need d + 1 = 4 to be held); ``coordination``: mean contacts per
    non-rattler; ``jammed_density``: relative density at the jamming pressure, before the expansion.
    """

    packing: Packing
    rattlers: int
    coordination: float
    jammed_density: float


def jammed_packing(n, radius, seed=None, polydispersity=0.0, distribution="uniform",
                   pressure_ratio=1e-5, inertial_number=2e-4, loose_density=0.55):
    """A rattler-counted, just-jammed random packing of ``n`` frictionless spheres.

    Protocol: :func:`~dem_mini.random_packing` at ``loose_density``; compression of frictionless
    Hertz spheres (E = :data:`JAMMING_MODULUS`, nu = 0.3, solid density 1000 kg/m^3) at the
    constant rate that has the inertial number ``inertial_number`` at the jamming pressure
    P = ``pressure_ratio`` E, rate = I / d sqrt(P / rho), until P is reached; a hold of the cell
    until the unbalanced-force ratio is below 1e-4; then :meth:`~dem_mini.Packing.separated`.
    Faster compressions overshoot P dynamically and many 16-sphere packings fall apart in the hold
    (at I = 1e-3, three seeds of six); small monodisperse cells crystallise (seed 1: density 0.69),
    so a small cell wants some polydispersity. The Hertz overlaps at P are of order
    ``pressure_ratio^(2/3)`` radii (5e-4 at the default), which bounds the gaps the expansion opens.

    Parameters
    ----------
    n, radius, seed, polydispersity, distribution
        As :func:`~dem_mini.random_packing`.
    pressure_ratio : float
        Jamming pressure over the modulus, in (0, 1e-3].
    inertial_number : float
        Inertial number of the compression at the jamming pressure, in (0, 1e-2].
    loose_density : float
        Relative density of the loose start, in (0, 0.6].

    Returns
    -------
    JammedPacking
    """
    pressure_ratio = checks.in_range("pressure_ratio", pressure_ratio, 0.0, 1e-3, high_open=False)
    inertial_number = checks.in_range("inertial_number", inertial_number, 0.0, 1e-2, high_open=False)
    loose_density = checks.in_range("loose_density", loose_density, 0.0, 0.6, high_open=False)
    loose = random_packing(n, radius, loose_density, seed=seed, polydispersity=polydispersity,
                           distribution=distribution)
    law = HertzLaw(E=JAMMING_MODULUS, nu=0.3, radius=radius)
    pressure = pressure_ratio * JAMMING_MODULUS
    rate = inertial_number / (2.0 * float(loose.radii.mean())) * math.sqrt(pressure / SOLID_DENSITY)
    stages = [Compression(to_pressure=pressure, rate=rate), Hold(unbalanced_force_ratio=1e-4)]
    with tempfile.TemporaryDirectory(prefix="dem_mini-jam-") as tmp:
        history = run(loose, law, stages, out=tmp, settings={"particle_density": SOLID_DENSITY},
                      control_interval=50, history_interval=1000)
        jammed = Packing.load(Path(tmp) / "final_packing.npz")
    rattlers = round(float(history["rattler_fraction"][-1]) * n)
    return JammedPacking(jammed.separated(), rattlers, float(history["mechanical_coordination"][-1]),
                         jammed.relative_density)
