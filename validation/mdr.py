"""LAMMPS's MDR model on the validation's single-particle scenes: the anchor our laws must beat.

MDR (Zunker & Kamrin 2024, *J. Mech. Phys. Solids* 183, 105492 and 105493; model.md §10 (B-6)
and §9.4 "Option M") is ``pair_style granular`` with normal model ``mdr`` in the ``lammps[mpi]``
wheel. Per contact it is a method-of-dimensionality-reduction elastic–plastic law with the yield
pressure p_Y = Y (1.75 e^(−4.4 δ_max/R) + 1); per particle it grows an apparent radius R so that
the volume its contacts displace is conserved (the internal ``fix GRANULAR/MDR`` that
``pair_style granular`` adds by itself), and once the free-surface fraction ψ = A_free/A_total
falls below ψ_b it freezes R and adds a bulk force F_BULK = κ A_con δ_BULK A_c / V_geo. Walls are
``fix wall/gran/region`` planes with the same ``mdr`` coefficients (MDR supports no other wall;
LAMMPS also requires ``newton off``, ``atom_style sphere 1`` and ``damping mdr``).

**Scene** (:class:`MdrScene`): one particle of radius ``radius`` at the origin between six rigid
planes at ±w_k(s), w_k(s) = start_k + s (end_k − start_k), the load s running from 0 to 1
linearly in the step count (:class:`WallSchedule`: hydrostatic, or per-axis rates such as the
dataset's 1:0:0 closed die, 1:0.5:0.5 and 1:1:0.5). Every scene is symmetric about the centre,
so the particle's net force is zero and it is **not integrated**: no inertia, quasi-static by
construction, no damping needed (the default coefficient is 0; a positive one adds MDR's viscous
term, ∝ the wall speed). What remains of a rate is MDR's incremental update (radius increments
averaged over 10 steps, contact areas from the previous step): :func:`rate_change` measures it by
doubling the steps.

:func:`run_scenes` runs scenes in one LAMMPS process (``clear`` between them; a repeated scene
gives identical numbers) and returns one :class:`MdrHistory` each: per output row the load s, the
wall distances [m], the six wall forces [N] (compressive, on the full face, as ``force_x`` of the
FEM histories), MDR's apparent radius and ψ. Each scene is cached by the hash of its input and the
LAMMPS version (``$XDG_CACHE_HOME/densecontact/mdr``, written atomically), so the main job pays
for it once. :class:`MdrUnavailable` says clearly when LAMMPS or its MDR model is missing.

**Walls of any normal, on any path** (:class:`PlaneWalls`, :class:`PlaneScene`): any number of
planes n_j·x = d_j(s), each distance piecewise linear in s between common knots, moved along
their normals (one vector-style LAMMPS variable per path holds its ramps), the force
reported per wall and per family of equivalent walls (:class:`PlaneHistory`). They cover the
lattice dies (:meth:`PlaneWalls.lattice`: bcc's 8 {111} and 6 {100} walls, fcc's 12 {110}),
paths of several stages and walls that start far away (plates), and an MDR scene that follows an
FEM history's own wall path (:func:`fem_walls`: knots at the rows that keep every row within
10⁻⁶ R_p0; the load grows with the travel of the fastest wall). The six walls of a
:class:`WallSchedule` give, as :class:`PlaneWalls`, the same numbers as :class:`MdrScene`.

**Against the FEM** the rows follow the conventions of the tables they join:
:func:`hydrostatic_rows` e = F_MDR/F_FEM − 1 at the FEM rows with ρ ∈ [0.78, 0.98] for a particle
of the FEM's discrete radius s R_p0 (as :func:`validation.calibration.law_force` treats every law,
see :mod:`validation.fem_data`); :func:`triaxial_rows` per wall over the rows where the fastest
wall is in [ρ_end, 0.98] (closed die [0.6, 0.98]) and the FEM wall force exceeds 1 % of its
largest value, for R_p0 (as :mod:`validation.triaxial_comparison`); :func:`path_rows` (any
triaxial path, per axis wall) and :func:`lattice_rows` (per wall family, the force on one wall
against the FEM's full-face ``force_<wall>``) by the same rule along the FEM's own walls, with
the lead (nearest) wall in [its final ρ, 0.98] (:func:`fem_rows`). :func:`sweep_psi_b` picks the
ψ_b of least median error over the rows of given hydrostatic curves (the training cases).
``python -m validation.mdr`` prints the tables, the sweep, the rate check and the run times.
"""

import argparse
import functools
import hashlib
import itertools
import re
import resource
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from densecontact import DivergenceError, checks
from densecontact.io import atomic_savez, atomic_write_text, load_npz

from .cases import (DENSE, ERROR_WINDOW, HELD_OUT, HYDROSTATIC_CASES, RADIUS, TRAINING, TRIAXIAL_CASE, TRIAXIAL_PATHS,
                    triaxial_case_name, triaxial_final_position)
from .fem_data import dataset_histories

PSI_B_DEFAULT = 0.5
"""ψ_b of LAMMPS's MDR examples (``in.triaxial.compaction.12``, ``in.tableting.200``)."""
PSI_B_SWEEP = tuple(round(0.1 * k, 1) for k in range(1, 10))
"""ψ_b values of :func:`sweep_psi_b` (MDR accepts 0 ≤ ψ_b ≤ 1)."""
STEPS = 20000
"""Default steps from s = 0 to 1 (``python -m validation.mdr`` prints what doubling them changes)."""
OUTPUT_EVERY = 10
"""Default steps between output rows."""
LOADING_TIME = 1e-3
"""Default duration of a scene [s]; it sets the wall speed, which matters only with damping."""
FORCE_FLOOR = 0.01
"""Triaxial rows count where the FEM wall force exceeds this fraction of its largest value
(the rule of :mod:`validation.triaxial_comparison`)."""
LOAD_TOLERANCE = 1e-4
"""FEM rows may overshoot the scene's load range [0, 1] by this much (their last wall step)."""
AXES = "xyz"
WALLS = ("+x", "-x", "+y", "-y", "+z", "-z")
"""Order of the six walls in :attr:`MdrHistory.wall_forces`."""
LAW_NAME = "MDR (LAMMPS)"
_LACKS_MDR = re.compile(r"Illegal model type mdr\b|Unrecognized (pair|fix) style '(granular|wall/gran/region)'")
"""What LAMMPS says when it was built without the MDR model or the GRANULAR package."""
_ROW = "MDR_ROW"


class MdrUnavailable(RuntimeError):
    """LAMMPS, or the MDR model in it, is not available; the message says what to install."""


@dataclass(frozen=True)
class MdrModel:
    """MDR's six coefficients: E [Pa], ν, Y = σy [Pa], surface energy γ [J/m²], ψ_b, damping η_n0.

    ``damping`` is the normal damping coefficient of ``damping mdr 1`` (0: none; the scenes have
    no inertia, so none is needed).
    """

    E: float
    nu: float
    yield_stress: float
    psi_b: float = PSI_B_DEFAULT
    surface_energy: float = 0.0
    damping: float = 0.0

    def __post_init__(self):
        checks.positive("E", self.E)
        checks.in_range("nu", self.nu, 0.0, 0.5, low_open=False, high_open=False)
        checks.positive("yield_stress", self.yield_stress)
        checks.in_range("psi_b", self.psi_b, 0.0, 1.0, low_open=False, high_open=False)
        checks.non_negative("surface_energy", self.surface_energy)
        checks.non_negative("damping", self.damping)

    @classmethod
    def of_case(cls, case, psi_b=PSI_B_DEFAULT, **options):
        """The model of a :class:`validation.cases.Case` (its E, ν, σy; γ = 0 unless given)."""
        return cls(case.E, case.nu, case.yield_stress, psi_b, **options)

    def coefficients(self):
        """The ``mdr ...`` model text shared by ``pair_coeff`` and every wall (LAMMPS checks they agree)."""
        values = " ".join(f"{v:.17g}" for v in (self.E, self.nu, self.yield_stress, self.surface_energy,
                                                 self.psi_b, self.damping))
        return f"mdr {values} tangential linear_nohistory 0 0 damping mdr 1"


@dataclass(frozen=True)
class WallSchedule:
    """Wall distances from the particle centre [m], per axis, linear in the load s ∈ [0, 1]."""

    start: tuple
    end: tuple

    def __post_init__(self):
        start = checks.finite_array("start", self.start, shape=(3,))
        end = checks.finite_array("end", self.end, shape=(3,))
        if np.any(start <= 0.0) or np.any(end <= 0.0):
            raise ValueError(f"wall distances must be > 0, got start={start.tolist()}, end={end.tolist()}")
        if np.any(end > start) or not np.any(end < start):
            raise ValueError("end must not exceed start on any axis and must be below it on one "
                             f"(walls move in), got start={start.tolist()}, end={end.tolist()}")
        object.__setattr__(self, "start", tuple(float(v) for v in start))
        object.__setattr__(self, "end", tuple(float(v) for v in end))

    @classmethod
    def triaxial(cls, rates, to, start=RADIUS):
        """Walls from ``start`` in at ``rates`` (per axis, ≥ 0) until the fastest is at ``to`` × ``start``."""
        rates = checks.finite_array("rates", rates, shape=(3,))
        if np.any(rates < 0.0) or rates.max() <= 0.0:
            raise ValueError(f"rates must be >= 0 with one > 0, got {rates.tolist()}")
        to = checks.in_range("to", to, 0.0, 1.0)
        start = checks.positive("start", start)
        travel = (1.0 - to) * start * rates / rates.max()
        return cls((start,) * 3, tuple(start - travel))

    @classmethod
    def hydrostatic(cls, to, start=RADIUS):
        """Six walls moving in together from ``start`` to ``to`` × ``start``."""
        return cls.triaxial((1.0, 1.0, 1.0), to, start)

    @property
    def fastest(self):
        """Index of the axis that travels furthest."""
        return int(np.argmax(np.subtract(self.start, self.end)))

    def positions(self, load):
        """Wall distances (rows, 3) [m] at the loads ``load`` (rows,)."""
        load = np.atleast_1d(np.asarray(load, dtype=np.float64))
        return np.asarray(self.start) + load[:, None] * (np.asarray(self.end) - np.asarray(self.start))

    def load_of(self, walls):
        """The load s of the wall distances ``walls`` (rows, 3), from the fastest axis; a
        ``ValueError`` if a row is off the schedule (by > 1e-4 of the travel) or beyond it."""
        walls = np.atleast_2d(np.asarray(walls, dtype=np.float64))
        k = self.fastest
        travel = self.start[k] - self.end[k]
        load = (self.start[k] - walls[:, k]) / travel
        if np.any(load < -LOAD_TOLERANCE) or np.any(load > 1.0 + LOAD_TOLERANCE):
            raise ValueError(f"walls lie beyond the schedule: loads in [{load.min():.6g}, {load.max():.6g}]")
        load = np.clip(load, 0.0, 1.0)
        off = np.max(np.abs(self.positions(load) - walls)) / travel
        if off > LOAD_TOLERANCE:
            raise ValueError(f"walls leave the schedule by {off:.3g} of its travel")
        return load


def _check_stepping(scene):
    """ValueError unless the scene's model, radius, steps, output interval and loading time are usable."""
    if not isinstance(scene.model, MdrModel):
        raise ValueError(f"model must be an MdrModel, got {type(scene.model).__name__}")
    checks.positive("radius", scene.radius)
    checks.integer("steps", scene.steps, low=10)
    checks.integer("output_every", scene.output_every, low=1, high=scene.steps)
    checks.positive("loading_time", scene.loading_time)


@dataclass(frozen=True)
class MdrScene:
    """One MDR run: model, wall schedule, particle radius [m] and how finely it is stepped."""

    model: MdrModel
    schedule: WallSchedule
    radius: float = RADIUS
    steps: int = STEPS
    output_every: int = OUTPUT_EVERY
    loading_time: float = LOADING_TIME

    def __post_init__(self):
        if not isinstance(self.schedule, WallSchedule):
            raise ValueError(f"schedule must be a WallSchedule, got {type(self.schedule).__name__}")
        _check_stepping(self)

    def input(self, tag=0):
        """The LAMMPS input of the scene (text). Its output lines ``MDR_ROW tag step s w_x w_y w_z
        F_+x F_-x F_+y F_-y F_+z F_-z R ψ`` come at step 0 and every ``output_every`` steps."""
        s, radius, steps = self.schedule, float(self.radius), int(self.steps)
        coefficients = self.model.coefficients()
        lines = _input_head("six moving rigid planes", 1.5 * max(max(s.start), radius), radius, coefficients, steps)
        for k, axis in enumerate("xyz"):
            travel = s.end[k] - s.start[k]
            lines += [f"variable w{axis} equal {s.start[k]:.17g}+v_load*({travel:.17g})",
                      f"variable in{axis} equal v_load*({travel:.17g})",
                      f"variable out{axis} equal -v_load*({travel:.17g})"]
        forces = []
        for k, axis in enumerate("xyz"):
            for sign, side in ((1, "p"), (-1, "m")):
                name = f"w{axis}{side}"
                point, normal, move = ["0"] * 3, ["0"] * 3, ["NULL"] * 3
                point[k] = f"{sign * s.start[k]:.17g}"
                normal[k] = str(-sign)  # side in: the particle is on the side the normal points to
                move[k] = f"v_in{axis}" if sign > 0 else f"v_out{axis}"
                lines += [f"region {name} plane {' '.join(point)} {' '.join(normal)} side in "
                          f"move {' '.join(move)} units box",
                          f"fix {name} all wall/gran/region granular {coefficients} region {name} contacts",
                          f"compute {name} all reduce sum f_{name}[{k + 2}]",  # force on the particle
                          f"variable f{name} equal {'-' if sign > 0 else ''}c_{name}"]
                forces.append(f"$(v_f{name}:%.17g)")
        lines += _input_tail(self, tag, ["$(v_wx:%.17g)", "$(v_wy:%.17g)", "$(v_wz:%.17g)", *forces])
        return "\n".join(lines) + "\n"


def _input_head(walls, box, radius, coefficients, steps):
    """The first lines of a scene's input: one MDR particle of ``radius`` at the origin of a cubic
    box of half-width ``box``, pair coefficients, and the load s = elapsed/steps (``v_load``)."""
    return [
        f"# one MDR particle between {walls}, written by validation.mdr",
        "units si", "atom_style sphere 1", "atom_modify map array", "newton off", "comm_modify vel yes",
        "boundary f f f",
        f"region box block {-box:.17g} {box:.17g} {-box:.17g} {box:.17g} {-box:.17g} {box:.17g} units box",
        "create_box 1 box", "create_atoms 1 single 0 0 0 units box",
        f"set atom 1 diameter {2.0 * radius:.17g} density 1000",
        f"neighbor {0.2 * radius:.17g} bin", "neigh_modify delay 0 every 1 check yes",
        "pair_style granular", f"pair_coeff * * {coefficients}",
        f"variable load equal elapsed/{steps}",
    ]


def _input_tail(scene, tag, values):
    """The last lines of a scene's input: the output rows ``MDR_ROW tag step s <values> R ψ`` and the run."""
    row = " ".join([_ROW, str(int(tag)), "$(step)", "$(v_load:%.17g)", *values, "$(v_radius:%.17g)",
                    "$(v_psi:%.17g)"])
    return [
        f"timestep {scene.loading_time / int(scene.steps):.17g}",
        "thermo 0",
        "run 0",  # creates MDR's per-atom properties (d_psi) used below
        "compute mdr_psi all property/atom d_psi",
        "compute mdr_psi_sum all reduce sum c_mdr_psi",
        "variable radius equal radius[1]",
        "variable psi equal c_mdr_psi_sum",
        f'fix mdr_rows all print {int(scene.output_every)} "{row}" screen yes',
        f"run {int(scene.steps)}",
    ]


@dataclass(frozen=True)
class MdrHistory:
    """One MDR run (arrays over the output rows; row 0 is the start).

    Attributes
    ----------
    load : ndarray (rows,)
        s ∈ [0, 1].
    wall_position : ndarray (rows, 3)
        Wall distances from the centre [m] (the planes sit at ±w_k).
    wall_forces : ndarray (rows, 6)
        Compressive normal force of each wall on the particle [N], in :data:`WALLS` order.
    free_radius : ndarray (rows,)
        MDR's apparent radius R [m].
    psi : ndarray (rows,)
        MDR's free-surface fraction ψ (1 without contacts).
    radius, psi_b : float
        Initial particle radius [m]; the model's ψ_b.
    steps : int
        Steps run.
    loop_time : float
        LAMMPS's loop time of the run [s] (start-up excluded), measured when it was computed.
    cached : bool
        Read from the cache.
    """

    load: np.ndarray
    wall_position: np.ndarray
    wall_forces: np.ndarray
    free_radius: np.ndarray
    psi: np.ndarray
    radius: float
    psi_b: float
    steps: int
    loop_time: float
    cached: bool = field(default=False, compare=False)

    @property
    def force(self):
        """Face force per axis (rows, 3) [N]: the mean of the axis's two walls (equal by symmetry)."""
        return 0.5 * (self.wall_forces[:, 0::2] + self.wall_forces[:, 1::2])

    def force_at(self, load):
        """Face forces (rows, 3) [N] at the loads ``load`` ∈ [0, 1], linear between output rows."""
        load = np.atleast_1d(np.asarray(load, dtype=np.float64))
        if load.size and (load.min() < 0.0 or load.max() > 1.0):
            raise ValueError(f"load must be in [0, 1], got values in [{load.min():g}, {load.max():g}]")
        return np.stack([np.interp(load, self.load, self.force[:, k]) for k in range(3)], axis=1)

    @property
    def bulk_onset(self):
        """Load s at which ψ first falls below ψ_b (MDR's bulk response starts), NaN if it never does."""
        below = np.flatnonzero(self.psi < self.psi_b)
        return float(self.load[below[0]]) if below.size else float("nan")

    def arrays(self):
        """The history as a dict of arrays (for ``.npz``)."""
        return {"load": self.load, "wall_position": self.wall_position, "wall_forces": self.wall_forces,
                "free_radius": self.free_radius, "psi": self.psi, "radius": np.float64(self.radius),
                "psi_b": np.float64(self.psi_b), "steps": np.int64(self.steps),
                "loop_time": np.float64(self.loop_time)}

    @classmethod
    def from_arrays(cls, arrays, cached=False):
        """The inverse of :meth:`arrays`."""
        return cls(arrays["load"], arrays["wall_position"], arrays["wall_forces"], arrays["free_radius"],
                   arrays["psi"], float(arrays["radius"]), float(arrays["psi_b"]), int(arrays["steps"]),
                   float(arrays["loop_time"]), cached)


# --- walls of any normal, piecewise linear in the load -------------------------------------------

AXIS_NORMALS = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}


def wall_normal(name):
    """Unit outward normal of the FEM wall ``name``: ``x``, ``y``, ``z``, or three digits read as a
    direction (``111`` → (1, 1, 1)/√3, ``110`` → (1, 1, 0)/√2), the names of the FEM histories."""
    if isinstance(name, str) and name in AXIS_NORMALS:
        return np.array(AXIS_NORMALS[name])
    if isinstance(name, str) and re.fullmatch(r"\d{3}", name) and name != "000":
        direction = np.array([float(c) for c in name])
        return direction / np.linalg.norm(direction)
    raise ValueError(f"wall name must be x, y, z or three digits such as 111 or 110, got {name!r}")


def mirror_images(normal):
    """The normals equivalent to ``normal`` under the mirror planes x, y, z = 0: every sign flip of
    its non-zero components, ``normal`` itself first (2^(non-zero components) of them: the full-cell
    walls of which an octant holds the wall ``normal``)."""
    normal = np.asarray(normal, dtype=np.float64)
    nonzero = np.flatnonzero(normal != 0.0)
    images = []
    for signs in itertools.product((1.0, -1.0), repeat=nonzero.size):
        image = normal.copy()
        image[nonzero] *= signs
        images.append(image)
    return images


@dataclass(frozen=True, eq=False)
class PlaneWalls:
    """Rigid planes n_j·x = d_j(s) around a particle held at the origin (it stays on the side
    n_j·x ≤ d_j), each distance piecewise linear in the load s ∈ [0, 1] between common knots.

    Parameters
    ----------
    normals : array (k, 3)
        Outward normals (any nonzero length; stored normalised), distinct.
    loads : array (m,)
        The knots: m ≥ 2 loads rising strictly from 0 to 1.
    distances : array (m, k)
        d_j at the knots [m], > 0. Between knots d_j is linear in s; a wall may start far from the
        particle (plates), stop, move on, or move out.
    families : sequence of k str, optional
        Name of each wall's family: walls equivalent by symmetry share one, and
        :class:`PlaneHistory` reports their mean force per family (default: one per wall, "0", "1" …).

    The particle is not integrated (:class:`MdrScene`): a wall set that is not symmetric about the
    centre holds the particle in place.
    """

    normals: np.ndarray
    loads: np.ndarray
    distances: np.ndarray
    families: tuple = None

    def __post_init__(self):
        normals = checks.finite_array("normals", self.normals, shape=(-1, 3)).copy()
        if normals.shape[0] == 0:
            raise ValueError("normals must hold at least one wall")
        length = np.linalg.norm(normals, axis=1)
        if not np.all(length > 0.0):
            raise ValueError(f"normals must be nonzero vectors, got {normals[~(length > 0.0)].tolist()}")
        normals /= length[:, None]
        for i in range(len(normals)):
            for j in range(i):
                if np.allclose(normals[i], normals[j], rtol=0.0, atol=1e-12):
                    raise ValueError(f"normals must be distinct, walls {j} and {i} are both {normals[i].tolist()}")
        loads = checks.finite_array("loads", self.loads, shape=(-1,)).copy()
        if loads.size < 2 or loads[0] != 0.0 or loads[-1] != 1.0 or np.any(np.diff(loads) <= 0.0):
            raise ValueError(f"loads must rise strictly from 0 to 1 (at least two knots), got {loads.tolist()[:8]}"
                             + (" …" if loads.size > 8 else ""))
        distances = checks.finite_array("distances", self.distances, shape=(loads.size, normals.shape[0])).copy()
        if not np.all(distances > 0.0):
            raise ValueError(f"distances must be > 0 at every knot, got a minimum of {distances.min():g}")
        count = normals.shape[0]
        families = tuple(str(k) for k in range(count)) if self.families is None else tuple(
            str(f) for f in self.families)
        if len(families) != count:
            raise ValueError(f"families must name each of the {count} walls, got {len(families)} names")
        for name, value in (("normals", normals), ("loads", loads), ("distances", distances)):
            value.flags.writeable = False
            object.__setattr__(self, name, value)
        object.__setattr__(self, "families", families)

    @classmethod
    def from_schedule(cls, schedule):
        """The six axis walls of a :class:`WallSchedule` (+x, −x, +y, −y, +z, −z; families x, y, z),
        two knots: the same path as :class:`MdrScene` of that schedule."""
        if not isinstance(schedule, WallSchedule):
            raise ValueError(f"schedule must be a WallSchedule, got {type(schedule).__name__}")
        return cls.cell(tuple(AXES), (0.0, 1.0), (schedule.start, schedule.end))

    @classmethod
    def cell(cls, names, loads, distances, normals=None):
        """The full cell of an octant's walls: each wall ``names[i]`` (normal ``normals[i]``, default
        :func:`wall_normal` of its name, components ≥ 0) with its :func:`mirror_images`, all in
        family ``names[i]`` at the distances ``distances[:, i]`` (m, len(names)) at the knots ``loads``."""
        names = tuple(names)
        normals = [wall_normal(n) for n in names] if normals is None else list(
            checks.finite_array("normals", normals, shape=(len(names), 3)))
        distances = checks.finite_array("distances", distances, shape=(-1, len(names)))
        walls, families, columns = [], [], []
        for i, (name, normal) in enumerate(zip(names, normals)):
            if np.any(np.asarray(normal) < 0.0):
                raise ValueError(f"normals of an octant's walls must have components >= 0, got {name!r}: "
                                 f"{np.asarray(normal).tolist()}")
            for image in mirror_images(normal):
                walls.append(image)
                families.append(name)
                columns.append(i)
        return cls(np.array(walls), loads, distances[:, columns], families)

    @classmethod
    def lattice(cls, kind, loads, nearest):
        """The full Voronoi cell of a cubic lattice (``"sc"``, ``"bcc"``, ``"fcc"``;
        :mod:`fem_reference.lattices`): bcc 8 {111} walls (family ``111``) at the nearest-neighbour
        distance d_111 and 6 {100} walls (families ``x``, ``y``, ``z``) at (2/√3) d_111, fcc 12 {110}
        walls (families ``110``, ``101``, ``011``), sc 6 axis walls; ``nearest`` (m,): d_nn at the knots [m]."""
        from fem_reference.lattices import LATTICES

        geometry = LATTICES[checks.choice("kind", kind, tuple(LATTICES))]
        nearest = checks.finite_array("nearest", nearest, shape=(-1,))
        return cls.cell(geometry.wall_names, loads, nearest[:, None] * geometry.distance_ratios[None, :],
                        geometry.normals)

    @property
    def n_walls(self):
        return self.normals.shape[0]

    @property
    def family_names(self):
        """The families, in the order of their first wall."""
        return tuple(dict.fromkeys(self.families))

    def members(self, family):
        """Indices of the walls of ``family``."""
        found = [j for j, f in enumerate(self.families) if f == family]
        if not found:
            raise ValueError(f"family must be one of {self.family_names}, got {family!r}")
        return np.array(found)

    def positions(self, load):
        """Wall distances (rows, k) [m] at the loads ``load`` (rows,) ∈ [0, 1]."""
        load = np.atleast_1d(np.asarray(load, dtype=np.float64))
        if load.size and (load.min() < 0.0 or load.max() > 1.0):
            raise ValueError(f"load must be in [0, 1], got values in [{load.min():g}, {load.max():g}]")
        return np.stack([np.interp(load, self.loads, self.distances[:, j]) for j in range(self.n_walls)], axis=1)


def _number(value):
    """``value`` with 17 significant digits (round trip), −0 written as 0."""
    return f"{float(value) + 0.0:.17g}"


def _displacement(group, loads, column):
    """The displacement d(s) − d(0) of one wall path (knots ``loads``, distances ``column`` [m]) as
    an equal-style expression, and the lines that define what it uses; ``None`` for a static wall.

    d(s) − d(0) = β s + Σ_k γ_k (|s − s_k| − s_k) over the interior knots s_k where the slope changes
    (γ_k half the change, β the mean of the first and last slopes): the piecewise-linear
    interpolant, 0 at s = 0. The terms are a vector-style variable, which LAMMPS evaluates element
    by element in compiled code: hundreds of knots cost little (:data:`MAX_KNOTS`), whereas a sum
    written out term by term is parsed anew at every read (10 knots made a run 10× slower). One
    segment is ``v_load*(Δd)``, as :class:`MdrScene` writes it, so the two give the same numbers. The
    expression is written out wherever it is used, not read through another equal-style variable:
    LAMMPS passes such references on rounded to 15 significant digits.
    """
    start = column[0]
    if np.all(column == start):
        return None, []
    slopes = np.diff(column) / np.diff(loads)
    kinks = 0.5 * np.diff(slopes)
    used = np.flatnonzero(kinks != 0.0)
    if used.size == 0:
        return f"v_load*({_number(column[-1] - start)})", []
    knots = loads[1:-1][used]
    lines = [f"variable K{group} vector [{','.join(_number(v) for v in knots)}]",
             f"variable G{group} vector [{','.join(_number(v) for v in kinks[used])}]",
             f"variable T{group} vector v_G{group}*(abs(v_load-v_K{group})-v_K{group})"]
    return f"v_load*({_number(0.5 * (slopes[0] + slopes[-1]))})+sum(v_T{group})", lines


def _plane_lines(j, normal, start, displacement, coefficients):
    """Input lines of wall ``j``: a plane region through ``start`` × ``normal`` facing the centre,
    moved by ``displacement`` (an expression, None: static) along ``normal``; its MDR wall fix; and
    ``v_f<j>``, the compressive normal force on the particle, −normal·f of the fix's force f."""
    lines, move = [], ""
    if displacement is not None:
        components = []
        for c, component in enumerate(normal):
            if component == 0.0:
                components.append("NULL")
                continue
            if component == 1.0:
                value = displacement
            elif component == -1.0:
                value = f"-({displacement})" if "sum(" in displacement else f"-{displacement}"
            else:
                value = f"({_number(component)})*({displacement})"
            lines.append(f"variable m{j}{AXES[c]} equal {value}")
            components.append(f"v_m{j}{AXES[c]}")
        move = f" move {' '.join(components)}"
    point = " ".join(_number(start * v) for v in normal)
    facing = " ".join(_number(-v) for v in normal)  # side in: the particle is on the side it points to
    lines += [f"region w{j} plane {point} {facing} side in{move} units box",
              f"fix w{j} all wall/gran/region granular {coefficients} region w{j} contacts"]
    axis = int(np.argmax(np.abs(normal)))
    if abs(normal[axis]) == 1.0:  # as MdrScene writes it
        return lines + [f"compute w{j} all reduce sum f_w{j}[{axis + 2}]",
                        f"variable f{j} equal {'-' if normal[axis] > 0 else ''}c_w{j}"]
    projection = "+".join(f"({_number(v)})*c_w{j}[{c + 1}]" for c, v in enumerate(normal) if v != 0.0)
    return lines + [f"compute w{j} all reduce sum f_w{j}[2] f_w{j}[3] f_w{j}[4]",
                    f"variable f{j} equal -({projection})"]


@dataclass(frozen=True)
class PlaneScene:
    """One MDR run between :class:`PlaneWalls`: model, walls, particle radius [m] and stepping (the
    load s = step/steps, as :class:`MdrScene`)."""

    model: MdrModel
    walls: PlaneWalls
    radius: float = RADIUS
    steps: int = STEPS
    output_every: int = OUTPUT_EVERY
    loading_time: float = LOADING_TIME

    def __post_init__(self):
        if not isinstance(self.walls, PlaneWalls):
            raise ValueError(f"walls must be PlaneWalls, got {type(self.walls).__name__}")
        _check_stepping(self)

    def input(self, tag=0):
        """The LAMMPS input of the scene (text). Its output lines ``MDR_ROW tag step s d_1 … d_k
        F_1 … F_k R ψ`` (the distances as LAMMPS moves the regions, the compressive normal force of
        each wall on the particle) come at step 0 and every ``output_every`` steps.

        Each wall is a ``region plane`` through d_j(0) n_j facing the centre, moved along n_j by
        the displacement of its path (:func:`_displacement`; walls on the same path share it), and
        a ``fix wall/gran/region`` with the model's coefficients (:func:`_plane_lines`). Printed
        values pass through LAMMPS's 15-digit variable references, as :class:`MdrScene`'s do."""
        walls, radius, steps = self.walls, float(self.radius), int(self.steps)
        coefficients = self.model.coefficients()
        lines = _input_head(f"{walls.n_walls} rigid planes", 1.5 * max(float(walls.distances.max()), radius),
                            radius, coefficients, steps)
        paths, group = {}, []
        for j in range(walls.n_walls):
            group.append(paths.setdefault(walls.distances[:, j].tobytes(), len(paths)))
        displacements = []
        for g in range(len(paths)):
            column = walls.distances[:, group.index(g)]
            expression, definitions = _displacement(g, walls.loads, column)
            distance = _number(column[0]) + ("" if expression is None else f"+{expression}")
            lines += definitions + [f"variable d{g} equal {distance}"]
            displacements.append(expression)
        forces = []
        for j, normal in enumerate(walls.normals):
            lines += _plane_lines(j, normal, walls.distances[0, j], displacements[group[j]], coefficients)
            forces.append(f"$(v_f{j}:%.17g)")
        lines += _input_tail(self, tag, [f"$(v_d{g}:%.17g)" for g in group] + forces)
        return "\n".join(lines) + "\n"


@dataclass(frozen=True)
class PlaneHistory:
    """One MDR run between :class:`PlaneWalls` (arrays over the output rows; row 0 is the start).

    Attributes
    ----------
    load : ndarray (rows,)
        s ∈ [0, 1].
    distances : ndarray (rows, k)
        Wall distances from the centre [m], evaluated by LAMMPS from the expressions that move the planes.
    wall_forces : ndarray (rows, k)
        Compressive normal force of each wall on the particle [N].
    free_radius, psi : ndarray (rows,)
        MDR's apparent radius R [m] and free-surface fraction ψ.
    families : tuple of str
        Family of each wall (:class:`PlaneWalls`).
    radius, psi_b, steps, loop_time, cached
        As :class:`MdrHistory`.
    """

    load: np.ndarray
    distances: np.ndarray
    wall_forces: np.ndarray
    free_radius: np.ndarray
    psi: np.ndarray
    families: tuple
    radius: float
    psi_b: float
    steps: int
    loop_time: float
    cached: bool = field(default=False, compare=False)

    @property
    def family_names(self):
        """The families, in the order of their first wall."""
        return tuple(dict.fromkeys(self.families))

    @property
    def family_forces(self):
        """Force on one wall of each family (rows, families) [N]: the mean over its walls."""
        families = np.array(self.families)
        return np.stack([self.wall_forces[:, families == f].mean(axis=1) for f in self.family_names], axis=1)

    def family_spread(self):
        """Largest (max − min)/mean of the forces within a family over the rows where its mean is
        positive: 0 where symmetry makes the walls of a family equal."""
        families, spread = np.array(self.families), 0.0
        for f in self.family_names:
            forces = self.wall_forces[:, families == f]
            mean = forces.mean(axis=1)
            loaded = mean > 0.0
            if np.any(loaded):
                spread = max(spread, float(np.max(np.ptp(forces[loaded], axis=1) / mean[loaded])))
        return spread

    def force_at(self, load):
        """Family forces (rows, families) [N] at the loads ``load`` ∈ [0, 1], linear between output rows."""
        load = np.atleast_1d(np.asarray(load, dtype=np.float64))
        if load.size and (load.min() < 0.0 or load.max() > 1.0):
            raise ValueError(f"load must be in [0, 1], got values in [{load.min():g}, {load.max():g}]")
        forces = self.family_forces
        return np.stack([np.interp(load, self.load, forces[:, f]) for f in range(forces.shape[1])], axis=1)

    @property
    def bulk_onset(self):
        """Load s at which ψ first falls below ψ_b (MDR's bulk response starts), NaN if it never does."""
        below = np.flatnonzero(self.psi < self.psi_b)
        return float(self.load[below[0]]) if below.size else float("nan")

    def arrays(self):
        """The history as a dict of arrays (for ``.npz``)."""
        return {"load": self.load, "distances": self.distances, "wall_forces": self.wall_forces,
                "free_radius": self.free_radius, "psi": self.psi, "families": np.array(self.families),
                "radius": np.float64(self.radius), "psi_b": np.float64(self.psi_b), "steps": np.int64(self.steps),
                "loop_time": np.float64(self.loop_time)}

    @classmethod
    def from_arrays(cls, arrays, cached=False):
        """The inverse of :meth:`arrays`."""
        return cls(arrays["load"], arrays["distances"], arrays["wall_forces"], arrays["free_radius"], arrays["psi"],
                   tuple(str(f) for f in arrays["families"]), float(arrays["radius"]), float(arrays["psi_b"]),
                   int(arrays["steps"]), float(arrays["loop_time"]), cached)


@dataclass
class BatchTiming:
    """What the LAMMPS processes of :func:`run_scenes` cost: scenes run, wall and CPU time [s]
    (pass one to ``timing=``; it accumulates over calls, scenes = 0 if all were cached)."""

    scenes: int = 0
    wall_time: float = 0.0
    cpu_time: float = 0.0


def default_cache_directory():
    """``$XDG_CACHE_HOME/densecontact/mdr`` (``~/.cache`` by default)."""
    from dem_contact.lammps import build

    return build.default_directory().parent / "mdr"


@functools.lru_cache(maxsize=None)
def lammps_version():
    """The installed LAMMPS's version text (part of every cache key); :class:`MdrUnavailable` without it."""
    from dem_contact.lammps import build

    try:
        return build.installation().version_text
    except RuntimeError as error:
        raise MdrUnavailable(f"the MDR rows need LAMMPS, which is not available: {error}") from None


def _run_lammps(text, directory, timeout):
    from dem_contact.lammps import build

    try:
        return build.run_lammps(text, directory, timeout=timeout)
    except build.LammpsError as error:
        if _LACKS_MDR.search(str(error)):
            raise MdrUnavailable("this LAMMPS lacks the MDR model (pair_style granular with normal model mdr, "
                                 f"GRANULAR package, as in the lammps[mpi] wheel 2025.7.22): {error}") from None
        raise


def _parse(output, scenes):
    """Per scene (in order): its rows (array) and LAMMPS's loop time of its main run."""
    rows = {tag: [] for tag in range(len(scenes))}
    loops = []
    for line in output.splitlines():
        if line.startswith(_ROW + " "):
            fields = line.split()[1:]
            rows[int(fields[0])].append([float(v) for v in fields[1:]])
        elif line.startswith("Loop time of "):
            loops.append(float(line.split()[3]))
    tables = []
    for tag, scene in enumerate(scenes):
        if not rows[tag]:
            raise RuntimeError(f"LAMMPS printed no MDR rows for scene {tag}; its output ends:\n{output[-1500:]}")
        table = np.array(rows[tag])
        _, first = np.unique(table[:, 0], return_index=True)  # fix print fires again at the run's setup
        table = table[np.sort(first)]
        bad = np.flatnonzero(~np.all(np.isfinite(table), axis=1))
        if bad.size:
            raise DivergenceError(f"non-finite MDR output in scene {tag}", int(table[bad[0], 0]))
        if int(table[-1, 0]) != scene.steps:
            raise RuntimeError(f"MDR scene {tag} stopped at step {int(table[-1, 0])} of {scene.steps}")
        tables.append(table)
    main_loops = loops[1::2] if len(loops) == 2 * len(scenes) else [float("nan")] * len(scenes)
    return tables, main_loops


def run_scenes(scenes, cache_dir=None, timeout=1800.0, timing=None):
    """Run MDR ``scenes`` (uncached ones in one LAMMPS process); a list of :class:`MdrHistory`
    (:class:`PlaneHistory` for a :class:`PlaneScene`).

    Parameters
    ----------
    scenes : sequence of MdrScene or PlaneScene
    cache_dir : path or False, optional
        Cache of results (default :func:`default_cache_directory`; ``False``: none). A result is
        reused only for the same scene input and LAMMPS version.
    timeout : float
        Seconds before the LAMMPS process is stopped.
    timing : BatchTiming, optional
        Adds the scenes run and the process's wall and CPU time to it.

    Raises
    ------
    MdrUnavailable
        LAMMPS is not installed, or has no MDR model.
    densecontact.DivergenceError
        A scene produced non-finite output.
    """
    scenes = list(scenes)
    for scene in scenes:
        if not isinstance(scene, (MdrScene, PlaneScene)):
            raise ValueError(f"scenes must hold MdrScene or PlaneScene objects, got {type(scene).__name__}")
    cache = None if cache_dir is False else Path(cache_dir or default_cache_directory())
    results, missing = [None] * len(scenes), []
    for index, scene in enumerate(scenes):
        if cache is not None:
            path = cache / f"{_key(scene)}.npz"
            if path.exists():
                kind = PlaneHistory if isinstance(scene, PlaneScene) else MdrHistory
                results[index] = kind.from_arrays(load_npz(path), cached=True)
                continue
        missing.append(index)
    if not missing:
        return results
    lammps_version()  # MdrUnavailable before anything runs if LAMMPS is missing
    todo = [scenes[k] for k in missing]
    text = "clear\n".join(scene.input(tag) for tag, scene in enumerate(todo))
    with tempfile.TemporaryDirectory(prefix="densecontact-mdr-") as directory:
        cpu = resource.getrusage(resource.RUSAGE_CHILDREN)
        started = time.perf_counter()
        output = _run_lammps(text, directory, timeout)
        wall_time = time.perf_counter() - started
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if timing is not None:
        timing.scenes += len(todo)
        timing.wall_time += wall_time
        timing.cpu_time += (after.ru_utime - cpu.ru_utime) + (after.ru_stime - cpu.ru_stime)
    tables, loops = _parse(output, todo)
    for index, scene, table, loop in zip(missing, todo, tables, loops):
        history = _history(scene, table, loop)
        results[index] = history
        if cache is not None:
            key = _key(scene)
            atomic_write_text(cache / f"{key}.in", scene.input())
            atomic_savez(cache / f"{key}.npz", **history.arrays())
    return results


def _history(scene, table, loop):
    """The history of ``scene`` from its output rows (columns: step, s, then the scene's values)."""
    common = {"radius": float(scene.radius), "psi_b": scene.model.psi_b, "steps": int(scene.steps), "loop_time": loop}
    if isinstance(scene, PlaneScene):
        k = scene.walls.n_walls
        return PlaneHistory(load=table[:, 1], distances=table[:, 2:2 + k], wall_forces=table[:, 2 + k:2 + 2 * k],
                            free_radius=table[:, 2 + 2 * k], psi=table[:, 3 + 2 * k], families=scene.walls.families,
                            **common)
    return MdrHistory(load=table[:, 1], wall_position=table[:, 2:5], wall_forces=table[:, 5:11],
                      free_radius=table[:, 11], psi=table[:, 12], **common)


def _key(scene):
    return hashlib.sha1(f"LAMMPS {lammps_version()}\n{scene.input()}".encode()).hexdigest()[:20]


def run_mdr(model, schedule, **options):
    """One scene (:class:`MdrScene` options ``radius``, ``steps``, ``output_every``,
    ``loading_time``; :func:`run_scenes` options ``cache_dir``, ``timeout``, ``timing``); its
    :class:`MdrHistory`, or for ``schedule`` :class:`PlaneWalls` its :class:`PlaneScene`'s
    :class:`PlaneHistory`."""
    run_options = {k: options.pop(k) for k in ("cache_dir", "timeout", "timing") if k in options}
    kind = PlaneScene if isinstance(schedule, PlaneWalls) else MdrScene
    return run_scenes([kind(model, schedule, **options)], **run_options)[0]


# --- the validation's scenes ------------------------------------------------------------------


def hydrostatic_scene(case, curve, psi_b=PSI_B_DEFAULT, **options):
    """The hydrostatic scene of ``case`` for the discrete particle of the FEM ``curve``: radius
    s R_p0, walls from R_p0 to 0.78 R_p0 (:class:`MdrScene` ``options``)."""
    return MdrScene(MdrModel.of_case(case, psi_b), WallSchedule.hydrostatic(ERROR_WINDOW[0], start=case.radius),
                    radius=curve.radius_scale * case.radius, **options)


def triaxial_scene(path, psi_b=PSI_B_DEFAULT, case=TRIAXIAL_CASE, radius_scale=1.0, **options):
    """The scene of the triaxial path ``path`` (a key of ``TRIAXIAL_PATHS``): walls from R_p0 at
    the path's rates, particle radius ``radius_scale`` × R_p0 (1, as the triaxial comparison
    evaluates every law; with the n = 16 octant's discrete s = R_h0/R_p0 = 0.99960 MDR's error
    medians change by at most 3 points, e.g. the closed-die lateral walls 110 → 107 %)."""
    if path not in TRIAXIAL_PATHS:
        raise ValueError(f"path must be one of {sorted(TRIAXIAL_PATHS)}, got {path!r}")
    schedule = WallSchedule.triaxial(TRIAXIAL_PATHS[path], triaxial_final_position(path), start=case.radius)
    return MdrScene(MdrModel.of_case(case, psi_b), schedule, radius=radius_scale * case.radius, **options)


def hydrostatic_forces(case, curve, history, scene):
    """MDR's face force [N] at every row of the FEM ``curve`` (all three walls at ρ R_p0)."""
    walls = np.repeat(curve.rho[:, None] * case.radius, 3, axis=1)
    return history.force_at(scene.schedule.load_of(walls))[:, 0]


def triaxial_forces(fem_history, history, scene):
    """MDR's face forces (rows, 3) [N] at the wall positions of the FEM triaxial ``fem_history``."""
    walls = np.stack([fem_history[f"wall_position_{a}"] for a in "xyz"], axis=1)
    return history.force_at(scene.schedule.load_of(walls))


def _summary(errors, mask=None):
    e = np.abs(errors if mask is None else errors[mask])
    return (float(np.median(e)), float(np.max(e))) if e.size else (float("nan"), float("nan"))


def _at(rho, rows_rho, values):
    """``values`` interpolated at ρ = ``rho`` along FEM rows (NaN for NaN)."""
    if np.isnan(rho):
        return float("nan")
    order = np.argsort(rows_rho)
    return float(np.interp(rho, rows_rho[order], values[order]))


def hydrostatic_errors(case, curve, history, scene, window=ERROR_WINDOW):
    """e = F_MDR/F_FEM − 1 over ``curve``'s rows with ρ in ``window`` and F_FEM > 0; a dict with
    ``rho``, ``errors``, ``density``, ``before_bulk`` (rows before MDR's bulk onset) (arrays)."""
    inside = curve.window(*window) & (curve.force > 0.0)
    errors = hydrostatic_forces(case, curve, history, scene)[inside] / curve.force[inside] - 1.0
    rho = curve.rho[inside]
    onset = history.bulk_onset
    before = np.ones(rho.shape, bool) if np.isnan(onset) else scene.schedule.load_of(
        np.repeat(rho[:, None] * case.radius, 3, axis=1)) < onset
    return {"rho": rho, "errors": errors, "density": curve.density[inside], "before_bulk": before}


def hydrostatic_rows(curves, psi_b=PSI_B_DEFAULT, cases=None, law=None, cache_dir=None, timing=None, **options):
    """MDR's error rows on the hydrostatic ``curves`` ({case name: FemCurve}) of ``cases``
    (default: the eight :data:`validation.cases.HYDROSTATIC_CASES`).

    One dict per case with the keys of :func:`validation.hydrostatic_comparison.error_rows`
    (``law``, ``kind``, ``case``, ``label``, ``split``, ``fem_source``, ``rows``, ``median``,
    ``max``, ``rho_of_max``, ``signed_error_at_max``, ``median_dense``, ``max_dense``) and
    ``psi_b``, ``bulk_onset_rho`` (ρ where ψ < ψ_b starts, NaN if never), ``bulk_onset_density``
    (the FEM's D there), ``median_before_bulk``,
    ``max_before_bulk``, ``median_after_bulk``, ``max_after_bulk``, ``loop_time``; all scenes run
    in one LAMMPS process (``cache_dir``, ``timing``: :func:`run_scenes`; ``options``: :class:`MdrScene`).
    """
    cases = [c for c in (HYDROSTATIC_CASES if cases is None else cases) if c.name in curves]
    scenes = [hydrostatic_scene(c, curves[c.name], psi_b, **options) for c in cases]
    histories = run_scenes(scenes, cache_dir, timing=timing)
    held_out = {c.name for c in HELD_OUT}
    rows = []
    for case, scene, history in zip(cases, scenes, histories):
        curve = curves[case.name]
        result = hydrostatic_errors(case, curve, history, scene)
        e, before = result["errors"], result["before_bulk"]
        worst = int(np.argmax(np.abs(e)))
        onset = history.bulk_onset
        onset_rho = float("nan") if np.isnan(onset) else float(scene.schedule.positions(onset)[0, 0] / case.radius)
        rows.append({
            "law": law or f"{LAW_NAME}, ψ_b={psi_b:g}", "kind": "MDR", "case": case.name, "label": case.label,
            "split": "held-out" if case.name in held_out else "training", "fem_source": curve.source,
            "rows": int(e.size), "median": _summary(e)[0], "max": _summary(e)[1],
            "rho_of_max": float(result["rho"][worst]), "signed_error_at_max": float(e[worst]),
            "median_dense": _summary(e, result["density"] > DENSE)[0],
            "max_dense": _summary(e, result["density"] > DENSE)[1],
            "psi_b": psi_b,
            "bulk_onset_rho": onset_rho, "bulk_onset_density": _at(onset_rho, curve.rho, curve.density),
            "median_before_bulk": _summary(e, before)[0], "max_before_bulk": _summary(e, before)[1],
            "median_after_bulk": _summary(e, ~before)[0], "max_after_bulk": _summary(e, ~before)[1],
            "loop_time": history.loop_time,
        })
    return rows


def triaxial_window(path):
    """ρ window of the fastest wall for the triaxial path ``path``: [ρ_end, 0.98]."""
    return (triaxial_final_position(path), ERROR_WINDOW[1])


def triaxial_rows(histories, psi_b=PSI_B_DEFAULT, law=None, cache_dir=None, timing=None, **options):
    """MDR's error rows on the triaxial FEM ``histories`` ({path: (history, source)}, as
    :func:`validation.triaxial_comparison.path_histories` returns them).

    One dict per path and wall with the keys of :func:`validation.triaxial_comparison.error_rows`
    (``path``, ``law``, ``wall``, ``fem_source``, ``rows``, ``median``, ``max``,
    ``fem_force_end``, ``law_force_end``) and ``psi_b``, ``bulk_onset_rho`` (fastest wall's ρ),
    ``bulk_onset_density`` (the FEM's D there),
    ``median_before_bulk``, ``max_before_bulk``, ``median_after_bulk``, ``max_after_bulk``,
    ``loop_time``.
    """
    paths = [p for p in histories if p in TRIAXIAL_PATHS]
    scales = [histories[p][2] if len(histories[p]) > 2 else 1.0 for p in paths]
    scenes = [triaxial_scene(p, psi_b, radius_scale=s, **options) for p, s in zip(paths, scales)]
    mdr = run_scenes(scenes, cache_dir, timing=timing)
    rows = []
    for path, scene, history in zip(paths, scenes, mdr):
        fem, source = histories[path][:2]
        forces = triaxial_forces(fem, history, scene)
        fastest = np.min(np.stack([fem[f"relative_position_{a}"] for a in "xyz"], axis=1), axis=1)
        low, high = triaxial_window(path)
        inside = (fastest >= low - 1e-12) & (fastest <= high + 1e-12)
        walls = np.stack([fem[f"wall_position_{a}"] for a in "xyz"], axis=1)
        onset = history.bulk_onset
        before = np.ones(fastest.shape, bool) if np.isnan(onset) else scene.schedule.load_of(walls) < onset
        k_fast = scene.schedule.fastest
        onset_rho = (float("nan") if np.isnan(onset) else
                     float(scene.schedule.positions(onset)[0, k_fast] / scene.schedule.start[k_fast]))
        for k, axis in enumerate("xyz"):
            force = fem[f"force_{axis}"]
            use = inside & (force > FORCE_FLOOR * force.max())
            if not np.any(use):
                continue
            e = forces[use, k] / force[use] - 1.0
            rows.append({
                "path": path, "law": law or f"{LAW_NAME}, ψ_b={psi_b:g}", "wall": axis, "fem_source": source,
                "rows": int(use.sum()), "median": _summary(e)[0], "max": _summary(e)[1],
                "fem_force_end": float(force[inside][-1]), "law_force_end": float(forces[inside, k][-1]),
                "psi_b": psi_b,
                "bulk_onset_rho": onset_rho, "bulk_onset_density": _at(onset_rho, fastest, fem["relative_density"]),
                "median_before_bulk": _summary(e, before[use])[0], "max_before_bulk": _summary(e, before[use])[1],
                "median_after_bulk": _summary(e, ~before[use])[0], "max_after_bulk": _summary(e, ~before[use])[1],
                "loop_time": history.loop_time,
            })
    return rows


# --- any FEM wall path: multi-stage and plate paths, lattice dies -------------------------------

KNOT_TOLERANCE = 1e-6
"""Largest distance, over R_p0, between an FEM row's walls and the piecewise-linear path through
the knots :func:`fem_walls` keeps (far above the 10⁻⁹ rounding of the dataset's CSV files)."""
MAX_KNOTS = 400
"""Most knots :func:`fem_walls` keeps. The FEM's paths need 2 (one stage) or 3 (two stages); 400
knots on all 14 walls of a bcc cell made a 20000-step run take 7.4 s instead of 4.9 s (``lmp`` loop
time; 50 knots: 5.5 s)."""
_CASE_IN_NAME = re.compile(r"nu(\d+(?:\.\d+)?)_sy(\d+(?:\.\d+)?)")


def fem_wall_names(history):
    """The walls of an FEM history, from its ``wall_position_<name>`` columns, in column order."""
    names = [key[len("wall_position_"):] for key in history if key.startswith("wall_position_")]
    if not names:
        raise ValueError("history must have wall_position_<wall> columns (an fem_reference history)")
    return names


def _first_contact(positions, radius):
    """The wall positions where the first segment of a path (rows 0 → 1), extrapolated backwards,
    puts its nearest moving wall at ``radius`` (first contact, where every FEM scene starts), or
    row 0 if no moving wall is inside ``radius`` there."""
    if positions.shape[0] < 2:
        raise ValueError("history must have at least two rows")
    direction = positions[1] - positions[0]
    moving = direction < 0.0
    if not np.any(moving):
        raise ValueError("the history's walls do not move in from its first to its second row")
    back = (radius - positions[0, moving]) / -direction[moving]  # steps of direction back to contact
    back = back[back >= 0.0]
    return positions[0] - (back.min() if back.size else 0.0) * direction


def _knot_rows(loads, path, tolerance):
    """Rows of ``path`` (rows, walls) at strictly rising ``loads`` whose piecewise-linear interpolant
    stays within ``tolerance`` of every row (Ramer–Douglas–Peucker, the error measured at equal load)."""
    rows = np.flatnonzero(np.r_[True, np.diff(loads) > 0.0])  # rows of a hold share the first's load
    chosen, spans = {0, rows.size - 1}, [(0, rows.size - 1)]
    while spans:
        a, b = spans.pop()
        if b - a < 2:
            continue
        inner = rows[a + 1:b]
        weight = (loads[inner] - loads[rows[a]]) / (loads[rows[b]] - loads[rows[a]])
        line = path[rows[a]] + weight[:, None] * (path[rows[b]] - path[rows[a]])
        error = np.max(np.abs(path[inner] - line), axis=1)
        worst = int(np.argmax(error))
        if error[worst] > tolerance:
            c = a + 1 + worst
            chosen.add(c)
            spans += [(a, c), (c, b)]
    return rows[sorted(chosen)]


def fem_walls(history, radius=RADIUS, tolerance=KNOT_TOLERANCE, max_knots=MAX_KNOTS, start=None):
    """The full-cell walls that follow an FEM history's wall path, and the load s of every row.

    Parameters
    ----------
    history : mapping of arrays
        An ``fem_reference`` history (any walls: x, y, z of the simple-cubic cell, 111, 110 … of a
        lattice die; :func:`fem_wall_names`), the t = 0 row included or not.
    radius : float
        R_p0 of the FEM particle [m].
    tolerance : float
        Largest deviation of a row's walls from the path through the knots, over R_p0.
    max_knots : int
        A ``ValueError`` if the path needs more knots at ``tolerance``.
    start : sequence of float, optional
        Wall distances at s = 0 [m], one per FEM wall. Default: the history's t = 0 row, or, if
        the history starts later (``validation.fem_data.FemCurve`` drops t = 0), the first
        segment extrapolated back to first contact (:func:`_first_contact`).

    Returns
    -------
    walls : PlaneWalls
        :meth:`PlaneWalls.cell` of the FEM walls: every octant wall with its mirror images, in
        its own family (the FEM wall's name), at knots chosen among the rows.
    loads : ndarray (rows,)
        The load of each history row.

    The load is the path's length, normalised: s grows with the largest distance any wall moved
    since the last row (so MDR's steps are even in the travel of the fastest wall, as in
    :class:`WallSchedule`). Every FEM path is a chain of straight stages (the ramps change the
    speed, not the direction), so a few knots usually suffice.
    """
    names = fem_wall_names(history)
    positions = np.stack([checks.finite_array(f"history['wall_position_{n}']", history[f"wall_position_{n}"],
                                              shape=(-1,)) for n in names], axis=1)
    radius = checks.positive("radius", radius)
    tolerance = checks.positive("tolerance", tolerance)
    max_knots = checks.integer("max_knots", max_knots, low=2)
    if start is not None:
        start = checks.finite_array("start", start, shape=(len(names),))
    elif "time" in history and float(np.asarray(history["time"])[0]) == 0.0:
        start = positions[0]
    else:
        start = _first_contact(positions, radius)
    prepend = not np.array_equal(start, positions[0])
    path = np.vstack([start, positions]) if prepend else positions
    steps = np.r_[0.0, np.max(np.abs(np.diff(path, axis=0)), axis=1)]
    length = np.cumsum(steps)
    if not length[-1] > 0.0:
        raise ValueError("the history's walls do not move")
    loads = length / length[-1]
    knots = _knot_rows(loads, path, tolerance * radius)
    if knots.size > max_knots:
        raise ValueError(f"the path needs {knots.size} knots at tolerance={tolerance:g}, more than "
                         f"max_knots={max_knots}: raise one of them")
    walls = PlaneWalls.cell(names, loads[knots], path[knots])
    return walls, loads[1:] if prepend else loads


def path_deviation(walls, loads, history):
    """Largest |d_FEM − d_walls(s)| over the rows and walls of ``history``, in metres."""
    names = fem_wall_names(history)
    first = [walls.members(n)[0] for n in names]
    fem = np.stack([np.asarray(history[f"wall_position_{n}"], dtype=np.float64) for n in names], axis=1)
    return float(np.max(np.abs(walls.positions(loads)[:, first] - fem)))


def case_of(name, cases=None, default=TRIAXIAL_CASE):
    """The material of the FEM history ``name``: ``cases`` if a :class:`validation.cases.Case`,
    ``cases[name]`` if a mapping holds it, else read from the name (``…_nu0.30_sy100``: ν = 0.3,
    σy = 100 MPa, E and R_p0 of the dataset), else ``default`` (a ``ValueError`` if None)."""
    from .cases import Case

    if isinstance(cases, Case):
        return cases
    if cases is not None and name in cases:
        return cases[name]
    found = _CASE_IN_NAME.search(name)
    if found:
        return Case(float(found.group(1)), float(found.group(2)) * 1e6)
    if default is None:
        raise ValueError(f"no material for {name!r}: give cases (a Case or {{name: Case}}) or a name with _nu…_sy…")
    return default


def fem_scene(history, case=TRIAXIAL_CASE, psi_b=PSI_B_DEFAULT, radius_scale=1.0, tolerance=KNOT_TOLERANCE,
              max_knots=MAX_KNOTS, start=None, **options):
    """The MDR scene of an FEM history (its walls by :func:`fem_walls`, the material of ``case``, a
    particle of radius ``radius_scale`` × R_p0; ``options``: :class:`PlaneScene`), and the load of
    each history row: ``(scene, loads)``."""
    walls, loads = fem_walls(history, case.radius, tolerance, max_knots, start)
    model = MdrModel.of_case(case, psi_b)
    return PlaneScene(model, walls, radius=checks.positive("radius_scale", radius_scale) * case.radius,
                      **options), loads


def _lead_position(history, radius):
    """ρ of the nearest wall at each row: the smallest wall distance over R_p0."""
    return np.min(np.stack([np.asarray(history[f"wall_position_{n}"], dtype=np.float64)
                            for n in fem_wall_names(history)], axis=1), axis=1) / radius


def fem_rows(histories, psi_b=PSI_B_DEFAULT, law=None, cases=None, windows=None, cache_dir=None, timing=None,
             tolerance=KNOT_TOLERANCE, max_knots=MAX_KNOTS, default_case=TRIAXIAL_CASE, **options):
    """MDR's error rows on FEM histories with any walls, following each history's own wall path.

    Parameters
    ----------
    histories : mapping
        {name: (history, source) or (history, source, s)}: an ``fem_reference`` history (any walls,
        any number of stages), where it comes from, and s = R_h0/R_p0 of its discrete particle
        (default 1); as :func:`validation.triaxial_comparison.path_histories` returns them.
    psi_b : float
        MDR's ψ_b.
    law : str, optional
        Row label (default ``"MDR (LAMMPS), ψ_b=<ψ_b>"``).
    cases : Case or {name: Case}, optional
        Materials (default: :func:`case_of` each name, else ``default_case``).
    windows : {name: (low, high)}, optional
        ρ window of the lead (nearest) wall; default :func:`triaxial_window` for the paths of
        ``TRIAXIAL_PATHS``, else [the lead wall's smallest ρ, 0.98].
    cache_dir, timing : as :func:`run_scenes` (all scenes in one LAMMPS process)
    tolerance, max_knots : as :func:`fem_walls`
    **options : :class:`PlaneScene` options (``steps``, ``output_every`` …)

    Returns
    -------
    list of dict
        One per history and FEM wall (family): the keys of :func:`triaxial_rows` (``path`` = the
        name, ``wall`` = the FEM wall's name), e = F_MDR/F_FEM − 1 over the rows where the lead wall
        is in the window and F_FEM exceeds ``FORCE_FLOOR`` of its largest value, F_MDR the force on
        one wall of the family and F_FEM the history's ``force_<wall>`` (the full face: the octant
        wall's force × its multiplicity); and ``material`` (the case's label), ``knots``,
        ``path_deviation`` (:func:`path_deviation` over R_p0), ``family_spread``
        (:meth:`PlaneHistory.family_spread`).
    """
    rows = []
    for name, case, scene, loads, history in _fem_runs(histories, psi_b, cases, cache_dir, timing, tolerance,
                                                       max_knots, default_case, options):
        fem, source = histories[name][0], histories[name][1]
        forces = history.force_at(loads)
        lead = _lead_position(fem, case.radius)
        if windows is not None and name in windows:
            low, high = windows[name]
        elif name in TRIAXIAL_PATHS:
            low, high = triaxial_window(name)
        else:
            low, high = float(lead.min()), ERROR_WINDOW[1]
        inside = (lead >= low - 1e-12) & (lead <= high + 1e-12)
        onset = history.bulk_onset
        before = np.ones(loads.shape, bool) if np.isnan(onset) else loads < onset
        onset_rho = float("nan") if np.isnan(onset) else float(scene.walls.positions(onset).min() / case.radius)
        onset_density = (float(np.interp(onset, loads, fem["relative_density"]))
                         if not np.isnan(onset) and "relative_density" in fem else float("nan"))
        deviation = path_deviation(scene.walls, loads, fem) / case.radius
        for k, wall in enumerate(history.family_names):
            force = np.asarray(fem[f"force_{wall}"], dtype=np.float64)
            use = inside & (force > FORCE_FLOOR * force.max())
            if not np.any(use):
                continue
            e = forces[use, k] / force[use] - 1.0
            rows.append({
                "path": name, "law": law or f"{LAW_NAME}, ψ_b={psi_b:g}", "wall": wall, "fem_source": source,
                "rows": int(use.sum()), "median": _summary(e)[0], "max": _summary(e)[1],
                "fem_force_end": float(force[inside][-1]), "law_force_end": float(forces[inside, k][-1]),
                "psi_b": psi_b, "bulk_onset_rho": onset_rho, "bulk_onset_density": onset_density,
                "median_before_bulk": _summary(e, before[use])[0], "max_before_bulk": _summary(e, before[use])[1],
                "median_after_bulk": _summary(e, ~before[use])[0], "max_after_bulk": _summary(e, ~before[use])[1],
                "loop_time": history.loop_time, "material": case.label, "knots": int(scene.walls.loads.size),
                "path_deviation": deviation, "family_spread": history.family_spread(),
            })
    return rows


def _fem_runs(histories, psi_b, cases, cache_dir, timing, tolerance, max_knots, default_case, options):
    """One MDR run per FEM history along its own wall path: (name, case, scene, loads, PlaneHistory)."""
    names = list(histories)
    materials = [case_of(name, cases, default_case) for name in names]
    built = [fem_scene(histories[name][0], case, psi_b, radius_scale=_radius_scale(histories[name]),
                       tolerance=tolerance, max_knots=max_knots, **options) for name, case in zip(names, materials)]
    runs = run_scenes([scene for scene, _ in built], cache_dir, timing=timing)
    return [(name, case, scene, loads, run) for name, case, (scene, loads), run in zip(names, materials, built, runs)]


def fem_forces(histories, psi_b=PSI_B_DEFAULT, cases=None, cache_dir=None, timing=None, tolerance=KNOT_TOLERANCE,
               max_knots=MAX_KNOTS, default_case=TRIAXIAL_CASE, **options):
    """MDR's force on one wall of each family [N] at every row of each FEM history:
    ``{name: {FEM wall: forces (rows,)}}``; arguments as :func:`fem_rows` (the same cached runs)."""
    out = {}
    for name, _, _, loads, history in _fem_runs(histories, psi_b, cases, cache_dir, timing, tolerance, max_knots,
                                                default_case, options):
        forces = history.force_at(loads)
        out[name] = {wall: forces[:, k] for k, wall in enumerate(history.family_names)}
    return out


def _radius_scale(entry):
    return float(entry[2]) if len(entry) > 2 else 1.0


def path_rows(histories, psi_b=PSI_B_DEFAULT, law=None, **options):
    """MDR's error rows, per axis wall, on triaxial FEM histories of the simple-cubic cell along
    any path: proportional, several stages (``closed_die_then_lateral``), plates whose third wall
    never touches (``plates_1-1-0``); ν = 0.3, σy = 100 MPa unless the names or ``cases`` say
    otherwise. :func:`fem_rows` with its options; keys as :func:`triaxial_rows`."""
    return fem_rows(histories, psi_b, law, **options)


def lattice_rows(histories, psi_b=PSI_B_DEFAULT, law=None, **options):
    """MDR's error rows, per wall family, on lattice-die FEM histories ({name: (history, source[, s])},
    names such as ``lattice_bcc_nu0.30_sy100`` that carry the material, or ``cases``): the full
    Voronoi cell's walls (bcc: 8 {111} and 6 {100}; fcc: 12 {110}) along the history's own path,
    F_MDR the force on one wall against the FEM's ``force_<wall>`` of one full face.
    :func:`fem_rows` with its options (lead wall: the nearest-neighbour wall, window [its final ρ,
    0.98]), and ``lattice`` (the kind, from the walls: ``bcc``, ``fcc``, ``sc``)."""
    rows = fem_rows(histories, psi_b, law, default_case=None, **options)
    for row in rows:
        row["lattice"] = lattice_kind(histories[row["path"]][0])
    return rows


def lattice_kind(history):
    """``"bcc"``, ``"fcc"`` or ``"sc"`` from a history's walls (:data:`fem_reference.lattices.LATTICES`)."""
    from fem_reference.lattices import LATTICES

    names = tuple(fem_wall_names(history))
    for kind, lattice in LATTICES.items():
        if names == lattice.wall_names:
            return kind
    raise ValueError(f"history walls {names} are none of the lattices' {[l.wall_names for l in LATTICES.values()]}")


def fem_rate_change(histories, steps=STEPS, psi_b=PSI_B_DEFAULT, cases=None, cache_dir=None, timing=None,
                    default_case=TRIAXIAL_CASE, **options):
    """What doubling the steps changes on FEM wall paths: per history and wall, the largest and the
    median |F(2 steps)/F(steps) − 1| over the rows :func:`fem_rows` compares (default window) where
    MDR's force also exceeds ``FORCE_FLOOR`` of its largest (a wall that MDR's radius only just
    reaches starts from a tiny force); a list of dicts (``path``, ``wall``, ``max``, ``median``, ``steps``)."""
    names = list(histories)
    materials = [case_of(name, cases, default_case) for name in names]
    scenes = []
    for n in (steps, 2 * steps):
        for name, case in zip(names, materials):
            scenes.append(fem_scene(histories[name][0], case, psi_b, radius_scale=_radius_scale(histories[name]),
                                    steps=n, output_every=max(1, n // 2000), **options))
    runs = run_scenes([scene for scene, _ in scenes], cache_dir, timing=timing)
    out = []
    for k, (name, case) in enumerate(zip(names, materials)):
        fem, loads = histories[name][0], scenes[k][1]
        coarse, fine = runs[k].force_at(loads), runs[k + len(names)].force_at(loads)
        lead = _lead_position(fem, case.radius)
        low, high = triaxial_window(name) if name in TRIAXIAL_PATHS else (float(lead.min()), ERROR_WINDOW[1])
        inside = (lead >= low - 1e-12) & (lead <= high + 1e-12)
        for j, wall in enumerate(runs[k].family_names):
            force = np.asarray(fem[f"force_{wall}"], dtype=np.float64)
            use = inside & (force > FORCE_FLOOR * force.max()) & (coarse[:, j] > FORCE_FLOOR * coarse[:, j].max())
            if np.any(use):
                change = np.abs(fine[use, j] / coarse[use, j] - 1.0)
                out.append({"path": name, "wall": wall, "max": float(change.max()),
                            "median": float(np.median(change)), "steps": steps})
    return out


def sweep_psi_b(targets, values=PSI_B_SWEEP, cache_dir=None, timing=None, **options):
    """The ψ_b of least median |F_MDR/F_FEM − 1| over the rows of the hydrostatic ``targets``.

    ``targets``: sequence of ``(case, curve)`` (use the training cases); the median is over all
    their rows in the error window together, every scene runs in one LAMMPS process. Returns
    ``(best, table)``, ``table`` = {ψ_b: {"median": pooled median, "cases": {name: (median, max)}}}.
    """
    values = [checks.in_range("psi_b", v, 0.0, 1.0, low_open=False, high_open=False) for v in values]
    targets = list(targets)
    if not values or not targets:
        raise ValueError("values and targets must not be empty")
    scenes = [hydrostatic_scene(case, curve, psi_b, **options) for psi_b in values for case, curve in targets]
    histories = iter(run_scenes(scenes, cache_dir, timing=timing))
    scenes = iter(scenes)
    table = {}
    for psi_b in values:
        pooled, cases = [], {}
        for case, curve in targets:
            errors = np.abs(hydrostatic_errors(case, curve, next(histories), next(scenes))["errors"])
            pooled.append(errors)
            cases[case.name] = (float(np.median(errors)), float(np.max(errors)))
        table[psi_b] = {"median": float(np.median(np.concatenate(pooled))), "cases": cases}
    return min(table, key=lambda v: table[v]["median"]), table


def rate_change(targets, psi_b=PSI_B_DEFAULT, steps=STEPS, cache_dir=None, timing=None):
    """What doubling the steps (halving the loading rate) changes: per hydrostatic target
    ``(case, curve)`` the largest and median |F(2 steps)/F(steps) − 1| over the error window's
    rows and the ρ of the largest; a list of dicts."""
    targets = list(targets)
    scenes = [hydrostatic_scene(case, curve, psi_b, steps=n, output_every=max(1, n // 2000))
              for n in (steps, 2 * steps) for case, curve in targets]
    histories = run_scenes(scenes, cache_dir, timing=timing)
    out = []
    for k, (case, curve) in enumerate(targets):
        coarse, fine = (hydrostatic_errors(case, curve, histories[j], scenes[j])
                        for j in (k, k + len(targets)))
        change = np.abs((fine["errors"] + 1.0) / (coarse["errors"] + 1.0) - 1.0)
        worst = int(np.argmax(change))
        out.append({"case": case.name, "max": float(change[worst]), "median": float(np.median(change)),
                    "rho_of_max": float(coarse["rho"][worst]), "steps": steps})
    return out


@dataclass
class MdrComparison:
    """What the main job shows of MDR: rows at ψ_b = 0.5 and at the training sweep's best ψ_b.

    ``hydrostatic``, ``triaxial``, ``lattice``: error rows (the lattice rows as
    :mod:`validation.lattice_comparison` makes them, from ``lattice_forces``). The forces along the
    FEM rows, for the figures: ``hydrostatic_forces`` {label: {case: (rows,)}},
    ``triaxial_forces`` {label: {path: (rows, 3)}}, ``lattice_forces`` {label: {case: {wall: (rows,)}}}.
    ``unavailable`` holds the reason when LAMMPS or its MDR model is missing (then nothing else).
    """

    best_psi_b: float = float("nan")
    sweep: dict = field(default_factory=dict)
    hydrostatic: list = field(default_factory=list)
    triaxial: list = field(default_factory=list)
    hydrostatic_forces: dict = field(default_factory=dict)
    triaxial_forces: dict = field(default_factory=dict)
    lattice_forces: dict = field(default_factory=dict)
    unavailable: str = ""

    @property
    def labels(self):
        """The row labels, ψ_b = 0.5 first."""
        return list(dict.fromkeys(r["law"] for r in self.hydrostatic + self.triaxial))

    def lattice_extra(self):
        """{case: {label: {wall: forces}}}: the lattice forces as ``lattice_comparison.compare`` takes them."""
        out = {}
        for label, cases in self.lattice_forces.items():
            for case, walls in cases.items():
                out.setdefault(case, {})[label] = walls
        return out


def best_label(psi_b):
    """Row label of MDR at the swept ψ_b."""
    return f"{LAW_NAME}, ψ_b={psi_b:g} (best of sweep)"


def hydrostatic_curve_forces(curves, psi_b=PSI_B_DEFAULT, cases=None, cache_dir=None, timing=None, **options):
    """MDR's face force [N] at every row of each hydrostatic FEM curve: {case name: (rows,)} (the
    scenes of :func:`hydrostatic_rows`, so a cached run is reused)."""
    cases = [c for c in (HYDROSTATIC_CASES if cases is None else cases) if c.name in curves]
    scenes = [hydrostatic_scene(c, curves[c.name], psi_b, **options) for c in cases]
    histories = run_scenes(scenes, cache_dir, timing=timing)
    return {c.name: hydrostatic_forces(c, curves[c.name], h, sc) for c, sc, h in zip(cases, scenes, histories)}


def triaxial_path_forces(histories, psi_b=PSI_B_DEFAULT, cache_dir=None, timing=None, **options):
    """MDR's wall forces (rows, 3) [N] along each proportional triaxial FEM history (the scenes of
    :func:`triaxial_rows`, so a cached run is reused): {path: forces}."""
    paths = [p for p in histories if p in TRIAXIAL_PATHS]
    scenes = [triaxial_scene(p, psi_b, radius_scale=_radius_scale(histories[p]), **options) for p in paths]
    runs = run_scenes(scenes, cache_dir, timing=timing)
    return {p: triaxial_forces(histories[p][0], run, scene) for p, scene, run in zip(paths, scenes, runs)}


def comparison(curves, histories, lattices=None, cache_dir=None, **options):
    """MDR against the FEM for the main job: the ψ_b sweep on the training cases, then at ψ_b = 0.5
    and at the best ψ_b the hydrostatic rows, the triaxial rows (the dataset's three proportional
    paths by :func:`triaxial_rows`, any other path in ``histories`` by :func:`path_rows`) and the
    forces along every FEM history, lattice dies (``lattices``, {case: (history, source, s)}) included
    (:class:`MdrComparison`)."""
    proportional = {p: h for p, h in histories.items() if p in TRIAXIAL_PATHS}
    other = {p: h for p, h in histories.items() if p not in TRIAXIAL_PATHS}
    try:
        training = [(c, curves[c.name]) for c in TRAINING if c.name in curves]
        best, sweep = sweep_psi_b(training, cache_dir=cache_dir, **options)
        result = MdrComparison(best_psi_b=best, sweep=sweep)
        for psi_b, law in ((PSI_B_DEFAULT, None), (best, best_label(best))):
            label = law or f"{LAW_NAME}, ψ_b={psi_b:g}"
            result.hydrostatic += hydrostatic_rows(curves, psi_b, law=law, cache_dir=cache_dir, **options)
            result.triaxial += triaxial_rows(proportional, psi_b, law=law, cache_dir=cache_dir, **options)
            if other:
                result.triaxial += path_rows(other, psi_b, law=law, cache_dir=cache_dir, **options)
            result.hydrostatic_forces[label] = hydrostatic_curve_forces(curves, psi_b, cache_dir=cache_dir, **options)
            result.triaxial_forces[label] = triaxial_path_forces(proportional, psi_b, cache_dir=cache_dir, **options)
            for path, walls in (fem_forces(other, psi_b, cache_dir=cache_dir, **options) if other else {}).items():
                rows = len(other[path][0]["time"])
                result.triaxial_forces[label][path] = np.stack([walls.get(a, np.zeros(rows)) for a in "xyz"], axis=1)
            if lattices:
                result.lattice_forces[label] = fem_forces(lattices, psi_b, cache_dir=cache_dir, default_case=None,
                                                          **options)
        return result
    except MdrUnavailable as error:
        return MdrComparison(unavailable=str(error).splitlines()[0])


def _pct(value, digits=1):
    return "n/a" if not np.isfinite(value) else f"{100 * value:.{digits}f} %"


def _pair(median, maximum):
    return f"{_pct(median)} / {_pct(maximum)}"


def _onset(row):
    if np.isnan(row["bulk_onset_rho"]):
        return "never"
    return f"{row['bulk_onset_rho']:.3f} ({row['bulk_onset_density']:.3f})"


def _print_table(header, rows):
    print("| " + " | ".join(header) + " |")
    print("|" + "---|" * len(header))
    for row in rows:
        print("| " + " | ".join(str(v) for v in row) + " |")
    print()


def _dataset(data_dir):
    from .fem_data import dataset_curve

    curves = {c.name: curve for c in HYDROSTATIC_CASES if (curve := dataset_curve(c.name, data_dir)) is not None}
    paths = {}
    for path in TRIAXIAL_PATHS:
        curve = dataset_curve(triaxial_case_name(path), data_dir)
        if curve is not None:
            paths[path] = (curve.history, curve.source)
    return curves, paths


def _triaxial_rate_change(histories, steps, cache_dir, timing):
    """Per triaxial path and wall: largest and median |F(2 steps)/F(steps) − 1| over the error rows."""
    out = []
    for path, (fem, _) in histories.items():
        scenes = [triaxial_scene(path, steps=n, output_every=max(1, n // 2000)) for n in (steps, 2 * steps)]
        runs = run_scenes(scenes, cache_dir, timing=timing)
        coarse, fine = (triaxial_forces(fem, h, s) for h, s in zip(runs, scenes))
        fastest = np.min(np.stack([fem[f"relative_position_{a}"] for a in "xyz"], axis=1), axis=1)
        low, high = triaxial_window(path)
        for k, axis in enumerate("xyz"):
            force = fem[f"force_{axis}"]
            use = (fastest >= low - 1e-12) & (fastest <= high + 1e-12) & (force > FORCE_FLOOR * force.max())
            change = np.abs(fine[use, k] / coarse[use, k] - 1.0)
            out.append((f"{path}, wall {axis}", float(change.max()), float(np.median(change))))
    return out


def _print_oracle(targets, table):
    print("## Each case's own best ψ_b by median (an oracle over the same sweep, not a held-out figure)\n")
    rows = []
    for case, _ in targets:
        own = min(table, key=lambda v: table[v]["cases"][case.name][0])
        rows.append([case.label, f"{own:g}", _pair(*table[own]["cases"][case.name])])
    _print_table(["case", "best ψ_b", "median / max"], rows)


def _print_hydrostatic(psi_b, rows, best):
    note = (" (LAMMPS examples)" if psi_b == PSI_B_DEFAULT else "") + (" (best on training)" if psi_b == best else "")
    print(f"## Hydrostatic, ψ_b = {psi_b:g}{note}: median / max of |F_MDR/F_FEM − 1|\n")
    _print_table(["case", "split", "ρ ∈ [0.78, 0.98]", "max at ρ (signed)", "D > 0.9", "bulk onset ρ (D)",
                  "before onset", "after onset"],
                 [[r["label"], r["split"], _pair(r["median"], r["max"]),
                   f"{r['rho_of_max']:.3f} ({100 * r['signed_error_at_max']:+.0f} %)",
                   _pair(r["median_dense"], r["max_dense"]), _onset(r),
                   _pair(r["median_before_bulk"], r["max_before_bulk"]),
                   _pair(r["median_after_bulk"], r["max_after_bulk"])] for r in rows])


def _print_triaxial(psi_b, rows):
    print(f"## Triaxial (ν = 0.3, σy = 100 MPa), ψ_b = {psi_b:g}: median / max of |F_MDR/F_FEM − 1| per wall\n")
    _print_table(["path", "wall", "rows", "all rows", "bulk onset ρ_x (D)", "before onset", "after onset",
                  "F_FEM / F_MDR at the end [N]"],
                 [[r["path"], r["wall"], r["rows"], _pair(r["median"], r["max"]), _onset(r),
                   _pair(r["median_before_bulk"], r["max_before_bulk"]),
                   _pair(r["median_after_bulk"], r["max_after_bulk"]),
                   f"{r['fem_force_end']:.1f} / {r['law_force_end']:.1f}"] for r in rows])


def _print_walls(title, rows):
    print(f"## {title}: median / max of |F_MDR/F_FEM − 1| per wall (lead wall in its window)\n")
    _print_table(["path", "wall", "rows", "all rows", "bulk onset ρ_lead (D)", "before onset", "after onset",
                  "F_FEM / F_MDR at the end [N]", "knots"],
                 [[r["path"], r["wall"], r["rows"], _pair(r["median"], r["max"]), _onset(r),
                   _pair(r["median_before_bulk"], r["max_before_bulk"]),
                   _pair(r["median_after_bulk"], r["max_after_bulk"]),
                   f"{r['fem_force_end']:.1f} / {r['law_force_end']:.1f}", r["knots"]] for r in rows])


def main(argv=None):
    """``python -m validation.mdr``: MDR's error tables against the FEM dataset, the ψ_b sweep on
    the training cases, the rate check and the run times."""
    from .fem_data import DATA_DIR

    parser = argparse.ArgumentParser(prog="python -m validation.mdr", description=main.__doc__.splitlines()[0])
    parser.add_argument("--data", default=str(DATA_DIR), help="FEM dataset directory (default: the committed one)")
    parser.add_argument("--steps", type=int, default=STEPS, help=f"steps per scene (default {STEPS})")
    parser.add_argument("--no-cache", action="store_true", help="run every scene (measures the run times)")
    args = parser.parse_args(argv)
    cache_dir, options = (False if args.no_cache else None), {"steps": args.steps}
    timings = {}

    def timing(name):
        return timings.setdefault(name, BatchTiming())

    try:
        version = lammps_version()
        curves, paths = _dataset(args.data)
        new_paths = {p: h for p, h in dataset_histories(args.data, "triaxial").items() if p not in TRIAXIAL_PATHS}
        lattices = dataset_histories(args.data, "lattice")
        if not curves:
            parser.exit(2, f"no hydrostatic FEM curves in {args.data}\n")
        everyone = [(c, curves[c.name]) for c in HYDROSTATIC_CASES if c.name in curves]
        training = [(c, curve) for c, curve in everyone if c in TRAINING]
        best, sweep = sweep_psi_b(training, cache_dir=cache_dir, timing=timing("ψ_b sweep, training"), **options)
        print(f"# LAMMPS MDR on the FEM scenes (LAMMPS {version}, {args.steps} steps per scene)\n")
        print("## ψ_b sweep on the training cases (median / max of |F_MDR/F_FEM − 1|, ρ ∈ [0.78, 0.98])\n")
        _print_table(["ψ_b", "pooled median"] + [c.label for c, _ in training],
                     [[f"{v:g}" + (" (best)" if v == best else ""), _pct(t["median"], 2)]
                      + [_pair(*t["cases"][c.name]) for c, _ in training] for v, t in sweep.items()])
        loops = []
        for psi_b in dict.fromkeys((PSI_B_DEFAULT, best)):
            rows = hydrostatic_rows(curves, psi_b, cache_dir=cache_dir, timing=timing(f"hydrostatic, ψ_b={psi_b:g}"),
                                    **options)
            _print_hydrostatic(psi_b, rows, best)
            triaxial = triaxial_rows(paths, psi_b, cache_dir=cache_dir, timing=timing(f"triaxial, ψ_b={psi_b:g}"),
                                     **options)
            _print_triaxial(psi_b, triaxial)
            loops += [r["loop_time"] for r in rows] + [r["loop_time"] for r in triaxial]
            for title, build, histories in (("Triaxial paths along the FEM's own walls", path_rows, new_paths),
                                            ("Lattice dies, one wall per family", lattice_rows, lattices)):
                if histories:
                    general = build(histories, psi_b, cache_dir=cache_dir, timing=timing(f"{title}, ψ_b={psi_b:g}"),
                                    **options)
                    _print_walls(f"{title}, ψ_b = {psi_b:g}", general)
        _print_oracle(everyone, sweep_psi_b(everyone, cache_dir=cache_dir, timing=timing("ψ_b sweep, all cases"),
                                            **options)[1])
        print(f"## Rate: {args.steps} → {2 * args.steps} steps (ψ_b = {PSI_B_DEFAULT:g}), |F(2N)/F(N) − 1| "
              "over the error rows\n")
        changes = rate_change(everyone, steps=args.steps, cache_dir=cache_dir, timing=timing("rate check"))
        _print_table(["scene", "max", "median"],
                     [[r["case"], f"{100 * r['max']:.3f} % at ρ = {r['rho_of_max']:.3f}", f"{100 * r['median']:.4f} %"]
                      for r in changes]
                     + [[name, f"{100 * m:.3f} %", f"{100 * d:.4f} %"] for name, m, d in
                        _triaxial_rate_change(paths, args.steps, cache_dir, timing("rate check"))]
                     + [[f"{r['path']}, wall {r['wall']}", f"{100 * r['max']:.3f} %", f"{100 * r['median']:.4f} %"]
                        for r in fem_rate_change({**new_paths, **lattices}, args.steps, cache_dir=cache_dir,
                                                 timing=timing("rate check"))])
        print("## Run time\n")
        print(f"LAMMPS loop time per scene ({args.steps} steps, one particle, six MDR walls): median "
              f"{np.nanmedian(loops):.2f} s, max {np.nanmax(loops):.2f} s"
              + ("" if args.no_cache else " (cached scenes: as measured when they were computed)") + ".\n")
        _print_table(["scenes (one LAMMPS process per call)", "scenes run", "wall time [s]", "CPU time [s]",
                      "CPU time per scene [s]"],
                     [[name, t.scenes, f"{t.wall_time:.1f}", f"{t.cpu_time:.1f}",
                       f"{t.cpu_time / t.scenes:.2f}" if t.scenes else "all cached"] for name, t in timings.items()])
    except MdrUnavailable as error:
        parser.exit(1, f"MDR unavailable: {str(error).splitlines()[0]}\n")
    return 0


__all__ = ["BatchTiming", "FORCE_FLOOR", "KNOT_TOLERANCE", "LAW_NAME", "MAX_KNOTS", "MdrComparison", "MdrHistory",
           "MdrModel", "MdrScene", "MdrUnavailable", "PlaneHistory", "PlaneScene", "PlaneWalls", "best_label",
           "case_of", "comparison", "dataset_histories", "fem_rate_change", "fem_rows", "fem_scene", "fem_wall_names",
           "fem_walls", "lattice_kind", "lattice_rows", "mirror_images", "path_deviation", "path_rows",
           "PSI_B_DEFAULT", "PSI_B_SWEEP", "STEPS", "WALLS", "WallSchedule", "default_cache_directory",
           "hydrostatic_errors", "hydrostatic_forces", "hydrostatic_rows", "hydrostatic_scene", "rate_change",
           "run_mdr", "run_scenes", "sweep_psi_b", "triaxial_forces", "triaxial_rows", "triaxial_scene",
           "triaxial_window", "wall_normal"]


if __name__ == "__main__":
    sys.exit(main())
