"""Wall-loading scenes of one particle: hydrostatic, triaxial and lattice compression, with holds.

A scene is a mesh, a material and a wall path: frictionless plane walls start at rest touching
the particle or beyond it and move toward the centre at constant rates in a given ratio until the
lead wall (by default the fastest) reaches ``to``·R_p0, over ``loading_periods`` fundamental
periods T₁ with light mass-proportional damping ξ, optionally followed by a heavily damped hold.
Over the first ``ramp_periods`` T₁ the walls accelerate smoothly to their constant rates
(``WallSchedule`` profile ``"ramp"``), so that the start excites no vibration. A wall of rate 0
stays where it is: ``rates=(1, 0, 0)`` is closed-die uniaxial compression, the lateral walls held
at first contact (they touch the particle from the start). A path of several *stages*
(``rates`` a list of ratios, ``to`` one final position per stage) changes direction: each stage
but the last ends with a ramp-down to rest (profile ``"stop"``) and the next starts with a
ramp-up; the loading time is shared among the stages in proportion to their fastest wall's travel::

    material = Material(E=10e9, nu=0.3, yield_stress=100e6)
    scene = hydrostatic(material, octant_mesh(n=12, m=8), to=0.78)
    history = scene.run(out="runs/hydrostatic")      # dict of columns, also history.csv/.npz
    print(history["relative_position_x"][-1], history["force_x"][-1])
    die_then_sides = triaxial(material, mesh, rates=[(1, 0, 0), (0, 1, 1)], to=[0.78, 0.78])
    bcc = lattice(material, mesh, kind="bcc", density=1.1)   # walls 111, x, y, z

The walls of :func:`hydrostatic` and :func:`triaxial` are the three axis walls x = w_x, y = w_y,
z = w_z of the simple-cubic cell; those of :func:`lattice` the Voronoi cell of a BCC or FCC
particle (:mod:`fem_reference.lattices`).

:meth:`Scene.run` writes a run directory (``densecontact.io``): ``run.json`` (every parameter),
``history.csv`` appended row by row (a killed run leaves a valid prefix), ``history.npz``,
``checkpoint.npz`` written atomically every ``checkpoint_interval`` seconds and on Ctrl-C, ``outcome.json``
(status, wall time, steps, the quality warnings of :mod:`fem_reference.quality`), and with ``frames`` > 0 ``frames/*.vtu`` + ``frames.pvd``
(:mod:`fem_reference.fields`). ``run(out, resume=True)`` continues from the last checkpoint and
gives the same history, bit for bit, as an uninterrupted run.

History columns (SI units; **full-particle values**: the meshed octant's wall forces and contact
areas × the wall's multiplicity — 4 for an axis wall, 2 for a (1, 1, 0) wall, 1 for a (1, 1, 1)
wall, ``PlaneWall.multiplicity`` — its reactions × 4, its volume and energies × 8), one row per
output, the first at t = 0: see :data:`COLUMN_DOCS` (the three axis walls) and
:func:`column_docs` (any walls; ``Scene.column_docs``). Per wall ``w`` the columns
``wall_position_w``, ``relative_position_w``, ``scaled_position_w``, ``force_w``, ``area_w``,
``tributary_area_w`` and ``contact_nodes_w``; per symmetry plane ``reaction_x|y|z``.
"""

import json
import math
import tempfile
import time as wall_clock
import warnings
from pathlib import Path

import numpy as np

from densecontact import checks, io
from densecontact.interrupt import deferred_interrupt
from densecontact.progress import progress_bar

from .fields import FrameWriter
from .lattices import LATTICES, octant_cell_volume
from .material import Material
from .mesh import OctantMesh, octant_mesh
from .quality import QualityWarning, quality_warnings
from .solver import Output, Simulation
from .surface import ContactSurface
from .walls import AXES, WallSchedule, WallSet

_AXES = AXES


def column_docs(names=tuple(AXES), multiplicities=(4.0, 4.0, 4.0), box=True):
    """(name, unit, meaning) of every history column of a scene with walls ``names``.

    ``multiplicities``: full-particle faces per octant wall (``PlaneWall.multiplicity``); ``box``:
    the walls are the three axis walls x, y, z (the simple-cubic cell, :data:`COLUMN_DOCS`).
    """
    def per_wall(name, unit, meaning):
        return [(f"{name}_{w}", unit, meaning.format(axis=w, mult=m)) for w, m in zip(names, multiplicities)]

    def per_axis(name, unit, meaning):
        return [(f"{name}_{a}", unit, meaning.format(axis=a)) for a in _AXES]

    if box:
        reaction = "symmetry-plane reaction normal to {axis} × 4 (equals force_{axis} in equilibrium)"
        density = ("D = V_h/(w_x w_y w_z): mesh volume over the octant cell volume (M-20); exactly 1 when "
                   "the cell is filled")
        nominal = "D0 = V_p0/(8 w_x w_y w_z), V_p0 = 4πR_p0³/3 (can exceed 1)"
        stress = "σ_{a}{a} of (S-2), σ = (1/V) Σ F_i ⊗ r_i over the six faces: −2 force_{a} w_{a}/V"
    else:
        reaction = ("symmetry-plane reaction normal to {axis} × 4 (equals 4 Σ_k force_k n_k,{axis}/m_k over "
                    "the walls k, m_k their multiplicities, in equilibrium)")
        density = ("D = V_h/V_c: mesh volume over the octant of the cell the walls bound (the lattice's "
                   "Voronoi cell; M-20); exactly 1 when the cell is filled")
        nominal = "D0 = V_p0/(8 V_c), V_p0 = 4πR_p0³/3 (can exceed 1)"
        stress = ("σ_{a}{a} of (S-2), σ = (1/V) Σ F_i ⊗ r_i over the cell's faces: "
                  "−(8/V) Σ_k force_k d_k n_k,{a}²/m_k over the walls k (distance d_k, normal n_k)")
    return (
        [("time", "s", "simulated time of the force evaluation"),
         ("step", "-", "index of the force evaluation"),
         ("time_step", "s", "step size in use")]
        + per_wall("wall_position", "m", "position w of the wall normal to {axis} (distance r from the centre)")
        + per_wall("relative_position", "-", "ρ = w/R_p0, R_p0 the initial particle radius")
        + per_wall("scaled_position", "-", "r̄ = w/R_eq (docs/model.md §2)")
        + per_wall("force", "N", "compressive force on one full-particle face {axis} ({mult:g} × octant wall force)")
        + per_axis("reaction", "N", reaction)
        + per_wall("area", "m²", "contact area of one full face {axis}, interpolated boundary (× {mult:g}; "
                   "fem_reference.surface)")
        + per_wall("tributary_area", "m²", "contact area of one full face {axis}, nodal tributary area (× {mult:g})")
        + per_wall("contact_nodes", "-", "nodes of the octant held by wall {axis}")
        + [("volume", "m³", "particle volume V = (V_h/V_h0)·4πR_p0³/3: the mesh volume V_h normalised by its discrete initial value V_h0"),
           ("volume_ratio", "-", "V/V_p0 = V_h/V_h0"),
           ("equivalent_radius", "m", "R_eq = (3V/4π)^(1/3) (S-1)"),
           ("relative_density", "-", density),
           ("nominal_relative_density", "-", nominal)]
        + [(f"average_stress_{a}{a}", "Pa", stress.format(a=a)) for a in _AXES]
        + [("pressure", "Pa", "P = −tr σ/3 of (S-2)/(S-3), compression positive"),
           ("kinetic_energy", "J", "kinetic energy ½ m v^(n−½)·v^(n+½) × 8"),
           ("elastic_energy", "J", "stored elastic energy Σ V0 W × 8"),
           ("hourglass_energy", "J", "hourglass energy Σ W_hg × 8"),
           ("plastic_dissipation", "J", "plastic work Σ V0 σy ε̄p × 8"),
           ("internal_energy", "J", "elastic_energy + plastic_dissipation (work of the stresses, hourglass excluded)"),
           ("damping_dissipation", "J", "work of the mass-proportional damping × 8"),
           ("external_work", "J", "work of the walls on the particle × 8"),
           ("kinetic_to_internal", "-", "kinetic_energy / internal_energy (0 while internal_energy = 0)"),
           ("hourglass_to_internal", "-", "hourglass_energy / internal_energy (0 while internal_energy = 0)"),
           ("energy_balance_error", "-", "[W_ext − (E_kin + E_el + E_hg + D_p + D_damp)] / W_ext"),
           ("min_scaled_jacobian", "-", "smallest corner scaled Jacobian of any element (≤ 0: inverted)")]
    )


COLUMN_DOCS = tuple(column_docs())
"""The history columns of the simple-cubic scenes (walls x, y, z)."""
COLUMNS = tuple(name for name, _, _ in COLUMN_DOCS)

KINDS = ("hydrostatic", "triaxial", "lattice_bcc", "lattice_fcc")
# Chosen from validation/studies/study_fem_rate.py (see validation/data/fem/README.md).
DEFAULT_LOADING_PERIODS = 30.0
DEFAULT_DAMPING = 0.05
DEFAULT_RAMP_PERIODS = 2.0
DEFAULT_LATTICE_DENSITY = math.pi / (6.0 * 0.78**3)
"""Final nominal relative density of :func:`lattice` (1.1033): that of the simple-cubic cell at
ρ = 0.78, where the hydrostatic scenes end."""


class Scene:
    """One particle between plane walls driven at constant rates (module docstring).

    Parameters
    ----------
    material : Material
        Particle material.
    mesh : OctantMesh
        Octant of the particle, radius R_p0 = ``mesh.radius``.
    rates : sequence of n_walls floats, or a list of them (one per stage)
        Relative wall speeds (≥ 0, largest > 0); normalised so that the largest is 1.
    to : float, or one per stage
        Final position of the lead wall over R_p0, in (0.5, its start); of a later stage, below
        the lead wall's position at the stage's start.
    start : float or sequence of n_walls floats
        Initial wall positions over R_p0 (≥ 1; default 1, touching the poles). A wall of rate 0
        beyond 1 never touches: ``rates=(0, 0, 1), start=(2, 2, 1)`` squeezes the particle
        between two plates only.
    loading_periods : float
        Loading time in fundamental periods T₁ (``Material.fundamental_period``), > 0, of all
        stages together.
    damping : float
        Damping ratio ξ while loading, in [0, 1].
    hold_periods : float
        Length of a hold (damping ratio 1) after loading, in T₁ (0: none).
    ramp_periods : float
        Duration of the ramp-up from rest at the start of each stage (and of the ramp-down at the
        end of each stage but the last), in T₁ (0: constant rates from t = 0); the ramps must fit
        into each stage.
    outputs : int
        History rows after the first (evenly spaced in time, hence in wall position while loading).
    stabilisation, time_step_safety, hourglass_scale
        Passed to :class:`Simulation` (``hourglass_scale`` is recorded in ``run.json`` only when it
        is not 1, so the records of earlier runs stay valid).
    kind : {"hydrostatic", "triaxial", "lattice_bcc", "lattice_fcc"}
        Name recorded in ``run.json``.
    normals : sequence of (3,) vectors, optional
        Wall normals (default: the axis walls x, y, z); any nonzero length, normalised.
    names : sequence of str, optional
        Wall names (the history column suffixes), with ``normals``.
    lead : str, optional
        Name of the wall whose final position ``to`` gives (default: each stage's fastest).
    """

    def __init__(
        self, material, mesh, rates, to, loading_periods=DEFAULT_LOADING_PERIODS,
        damping=DEFAULT_DAMPING, hold_periods=0.0, outputs=440, stabilisation="gamma",
        time_step_safety=0.85, kind="triaxial", start=1.0, ramp_periods=DEFAULT_RAMP_PERIODS,
        hourglass_scale=1.0, normals=None, names=None, lead=None,
    ):
        if not isinstance(material, Material):
            raise ValueError(f"material must be a Material, got {type(material).__name__}")
        if not isinstance(mesh, OctantMesh):
            raise ValueError(f"mesh must be an OctantMesh, got {type(mesh).__name__}")
        if (normals is None) != (names is None):
            raise ValueError("give both normals and names, or neither (the axis walls x, y, z)")
        self.normals = np.eye(3) if normals is None else np.asarray(normals, dtype=np.float64)
        self.names = tuple(_AXES) if names is None else tuple(names)
        if self.normals.ndim != 2 or self.normals.shape != (len(self.names), 3):
            raise ValueError(f"normals must be one 3-vector per wall name ({len(self.names)}), got shape {self.normals.shape}")
        count = len(self.names)
        stages = [rates] if np.ndim(rates) <= 1 else list(rates)
        targets = [to] if len(stages) == 1 and np.ndim(to) == 0 else list(np.atleast_1d(to))
        if len(targets) != len(stages):
            raise ValueError(f"to must have one final position per stage ({len(stages)}), got {to!r}")
        stage_rates = []
        for s, stage in enumerate(stages):
            label = "rates" if len(stages) == 1 else f"rates[{s}]"
            if np.ndim(stage) == 1 and len(stage) != count:
                raise ValueError(f"{label} must have {count} entries (one per wall), got {len(stage)}")
            values = np.array([checks.non_negative(f"{label}[{k}]", r) for k, r in enumerate(np.broadcast_to(stage, count))])
            if not values.max() > 0.0:
                raise ValueError(f"{label} must have a positive entry, got {values.tolist()}")
            stage_rates.append(values / values.max())
        self.material, self.mesh, self.kind = material, mesh, checks.choice("kind", kind, KINDS)
        if np.ndim(start) == 1 and len(start) != count:
            raise ValueError(f"start must have {count} entries (one per wall), got {len(start)}")
        self.start = np.array([checks.in_range(f"start[{k}]", w, 1.0, None, low_open=False)
                               for k, w in enumerate(np.broadcast_to(start, count))])
        self.lead = None if lead is None else checks.choice("lead", lead, self.names)
        self.loading_periods = checks.positive("loading_periods", loading_periods)
        self.damping = checks.in_range("damping", damping, 0.0, 1.0, low_open=False, high_open=False)
        self.hold_periods = checks.non_negative("hold_periods", hold_periods)
        self.ramp_periods = checks.in_range("ramp_periods", ramp_periods, 0.0, self.loading_periods, low_open=False)
        self.outputs = checks.integer("outputs", outputs, low=1)
        self.stabilisation = stabilisation
        self.time_step_safety = time_step_safety
        self.hourglass_scale = checks.in_range("hourglass_scale", hourglass_scale, 0.0, 1.0, high_open=False)
        self.period = material.fundamental_period(mesh.radius)
        # nominal positions at each stage's start, and the travel per unit rate τ of each stage
        position, travels, leads = self.start.copy(), [], []
        for s, (values, target) in enumerate(zip(stage_rates, targets)):
            lead_index = int(np.argmax(values)) if self.lead is None else self.names.index(self.lead)
            if not values[lead_index] > 0.0:
                raise ValueError(f"the lead wall {self.lead!r} must move in every stage (rate 0 in stage {s})")
            name = "to" if len(stages) == 1 else f"to[{s}]"
            checks.in_range(name, target, 0.5, position[lead_index])
            travels.append((position[lead_index] - target) / values[lead_index])
            leads.append(lead_index)
            position = position - values * travels[-1]
        if len(stages) == 1:
            self.rates, self.to = stage_rates[0], float(targets[0])
        else:
            self.rates, self.to = np.array(stage_rates), [float(t) for t in targets]
        self.lead_name = self.names[leads[0]]
        self.walls = self._schedule(stage_rates, travels)

    def _schedule(self, stage_rates, travels):
        """The walls and their common schedule: per stage a ramp-up, a constant rate and (but for
        the last) a ramp-down, then the hold."""
        radius, total = self.mesh.radius, self.loading_periods * self.period
        ramp = self.ramp_periods * self.period
        walls = WallSchedule(start=self.start * radius)
        for s, (values, travel) in enumerate(zip(stage_rates, travels)):
            duration = total * (travel / sum(travels))
            last = s == len(travels) - 1
            cruise = duration - ramp if last else duration - 2.0 * ramp
            if not cruise > 0.0:
                raise ValueError(f"ramp_periods = {self.ramp_periods:g} leaves no constant-rate part in stage {s} "
                                 f"({duration / self.period:.4g} T₁): lengthen loading_periods or shorten the ramps")
            speed = -values * travel * radius / (duration - 0.5 * ramp if last else duration - ramp)
            if ramp > 0.0:
                walls = walls.move(duration=ramp, rates=0.5 * speed, damping=self.damping, profile="ramp")
            walls = walls.move(duration=cruise, to=walls.end + speed * cruise, damping=self.damping)
            if ramp > 0.0 and not last:
                walls = walls.move(duration=ramp, rates=0.5 * speed, damping=self.damping, profile="stop")
        if self.hold_periods > 0.0:
            walls = walls.hold(duration=self.hold_periods * self.period, damping=1.0)
        return WallSet.from_schedule(walls, self.normals, self.names)

    @property
    def is_box(self):
        """True for the three axis walls x, y, z (the simple-cubic cell)."""
        return self.walls.is_box

    def column_docs(self):
        """(name, unit, meaning) of every history column of this scene (:func:`column_docs`)."""
        return tuple(column_docs(self.names, self.walls.multiplicities, self.is_box))

    @property
    def columns(self):
        """Names of the history columns."""
        return tuple(name for name, _, _ in self.column_docs())

    # -- construction from and to run.json ------------------------------------------------------

    def parameters(self):
        """Every parameter of the scene, JSON-ready (``run.json``; :meth:`from_parameters` inverts it).

        The walls and the lead are recorded only where they are not the axis walls and the
        fastest, so the records of the simple-cubic scenes stay those of earlier runs."""
        m = self.material
        record = {
            "kind": self.kind,
            "material": {"E": m.E, "nu": m.nu, "yield_stress": m.yield_stress, "density": m.density,
                         "volumetric": m.volumetric},
            "mesh": {"radius": self.mesh.radius, "n": self.mesh.n, "m": self.mesh.m,
                     "elements": self.mesh.n_elements},
            "rates": self.rates.tolist(), "start": self.start.tolist(), "to": self.to, "loading_periods": self.loading_periods,
            "damping": self.damping, "hold_periods": self.hold_periods, "outputs": self.outputs,
            "ramp_periods": self.ramp_periods,
            "stabilisation": self.stabilisation, "time_step_safety": self.time_step_safety,
            "fundamental_period": self.period,
            "loading_time": self.loading_periods * self.period,
            "initial_volume_discrete": 8.0 * self.mesh.volume(),
            "volume_normalisation": (4.0 * math.pi * self.mesh.radius**3 / 3.0) / (8.0 * self.mesh.volume()),
        }
        if not self.is_box:
            record["walls"] = {"names": list(self.names), "normals": self.normals.tolist()}
        if self.lead is not None:
            record["lead"] = self.lead
        if self.hourglass_scale != 1.0:
            record["hourglass_scale"] = self.hourglass_scale
        return record

    def record(self, frames=0):
        """The ``parameters`` of ``run.json`` for a run with ``frames`` frames (as read back from JSON)."""
        return json.loads(json.dumps({"scene": self.parameters(), "options": {"frames": frames}}))

    @classmethod
    def from_parameters(cls, parameters):
        """The scene of a :meth:`parameters` record (mesh rebuilt by :func:`octant_mesh`)."""
        p = parameters
        material = Material(**p["material"])
        mesh = octant_mesh(radius=p["mesh"]["radius"], n=p["mesh"]["n"], m=p["mesh"]["m"])
        walls = p.get("walls", {})
        return cls(
            material, mesh, p["rates"], p["to"], loading_periods=p["loading_periods"],
            damping=p["damping"], hold_periods=p["hold_periods"], outputs=p["outputs"],
            stabilisation=p["stabilisation"], time_step_safety=p["time_step_safety"], kind=p["kind"],
            start=p["start"], ramp_periods=p["ramp_periods"], hourglass_scale=p.get("hourglass_scale", 1.0),
            normals=walls.get("normals"), names=walls.get("names"), lead=p.get("lead"),
        )

    @classmethod
    def from_run(cls, directory):
        """The scene recorded in ``directory/run.json``, and the run options (``frames``) as a dict."""
        record = io.existing_run(directory, "fem_reference")
        if record is None:
            raise ValueError(f"there is no fem_reference run to resume in {str(directory)!r} (no run.json)")
        return cls.from_parameters(record["parameters"]["scene"]), record["parameters"]["options"]

    def simulation(self):
        """A fresh :class:`Simulation` of the scene."""
        return Simulation(
            self.mesh, self.material, self.walls, stabilisation=self.stabilisation,
            time_step_safety=self.time_step_safety, hourglass_scale=self.hourglass_scale,
        )

    # -- running --------------------------------------------------------------------------------

    def run(self, out=None, frames=0, resume=False, progress=None, checkpoint_interval=120.0):
        """Run the scene and return its history as a dict of float64 arrays (:data:`COLUMNS`).

        Parameters
        ----------
        out : path, optional
            Run directory (a temporary one, deleted afterwards, if omitted).
        frames : int
            Number of ``.vtu`` frames, evenly spaced over the rows, the first (t = 0) and the last
            included (0: none; meshio stays unimported).
        resume : bool
            Continue the run in ``out`` from its last checkpoint (``run.json`` must match).
        progress : bool, optional
            Progress bar (default: :func:`densecontact.progress.progress_enabled`).
        checkpoint_interval : float
            Wall-clock seconds between checkpoints (>= 0; 0 writes one at every history row). Ctrl-C
            or SIGTERM also writes one, then raises ``RunInterrupted`` (``resume=True`` continues).

        Raises
        ------
        DivergenceError
            When the simulation detects divergence; the history so far is kept.
        RunInterrupted
            On Ctrl-C or SIGTERM with ``out`` given, after writing a checkpoint.
        """
        frames = checks.integer("frames", frames, low=0, high=self.outputs + 1)
        checkpoint_interval = checks.non_negative("checkpoint_interval", checkpoint_interval)
        if out is None:
            if resume:
                raise ValueError("resume=True needs the run directory out")
            with tempfile.TemporaryDirectory(prefix="fem_reference-") as directory:
                return _Run(self, Path(directory), frames, False, checkpoint_interval).execute(progress, False)
        return _Run(self, io.run_directory(out), frames, resume, checkpoint_interval).execute(progress)


def hydrostatic(material, mesh, to=0.78, **options):
    """Hydrostatic compression: the three walls at equal rates to ``to``·R_p0 (see :class:`Scene`)."""
    return Scene(material, mesh, (1.0, 1.0, 1.0), to, kind="hydrostatic", **options)


def triaxial(material, mesh, rates, to=0.78, **options):
    """Triaxial compression at relative wall ``rates`` until the fastest wall reaches ``to``·R_p0.

    ``rates=(1, 0, 0)`` is closed-die uniaxial compression (lateral walls held at first contact);
    with ``start=(1, 2, 2)`` it is compression between two plates (see :class:`Scene`);
    ``rates=[(1, 0, 0), (0, 1, 1)], to=[0.78, 0.78]`` a closed die, then the lateral walls in.
    """
    return Scene(material, mesh, rates, to, kind="triaxial", **options)


def lattice(material, mesh, kind="bcc", to=None, density=None, **options):
    """Isotropic compression of a particle in a cubic lattice: its Voronoi cell as a die.

    Every wall of the cell (:mod:`fem_reference.lattices`) moves toward the centre in proportion to
    its distance, so the cell shrinks homothetically, as the lattice does under isotropic
    compression. The walls start with the nearest-neighbour walls touching the particle (ρ = 1):
    for ``"bcc"`` the wall ``111`` at R_p0 and the walls ``x``, ``y``, ``z`` at 2/√3 R_p0, for
    ``"fcc"`` the walls ``110``, ``101``, ``011`` at R_p0; ``"sc"`` is :func:`hydrostatic`.

    Parameters
    ----------
    kind : {"bcc", "fcc", "sc"}
        The lattice.
    to : float, optional
        Final ρ = d_nn/R_p0 of the nearest-neighbour walls (the scene's lead wall), in (0.5, 1).
    density : float, optional
        Final nominal relative density D0 = V_p0/V_cell instead (give at most one of the two;
        default :data:`DEFAULT_LATTICE_DENSITY`): ρ = (D_touch/D0)^(1/3) with D_touch = π√3/8
        (bcc), π/(3√2) (fcc), π/6 (sc) the packing fraction of touching spheres.
    **options
        As for :class:`Scene`.

    The octant mesh is not aligned with the cell's edges: nodes held by two walls slide along
    their edge line, and once the pores close (D → 1) three nodes of one element face can end up
    on it. At ν = 0.49 a bcc run stops there with an inverted element on the (1, 1, 1)/{100} edge
    (ρ_111 = 0.8665–0.8673, D = 0.9997–1.0000 at n = 8, 12, 16; ``validation/studies/study_fem_lattice.py``),
    so run it to ``density=1.02``; fcc at ν = 0.49 and both at ν = 0.3 reach the default.
    """
    geometry = LATTICES[checks.choice("kind", kind, tuple(LATTICES))]
    if to is not None and density is not None:
        raise ValueError("give at most one of to and density")
    if to is None:
        to = geometry.position_for_density(DEFAULT_LATTICE_DENSITY if density is None else density)
    if kind == "sc":
        return hydrostatic(material, mesh, to=to, **options)
    ratios = geometry.distance_ratios
    return Scene(material, mesh, ratios, to, start=ratios, normals=geometry.normals, names=geometry.wall_names,
                 lead=geometry.wall_names[0], kind=f"lattice_{kind}", **options)




def record_outcome(directory, history, status, steps, wall_time, flagged):
    """Save ``history`` and write the run's ``outcome.json`` (status, steps, rows, wall time [s],
    quality warnings) atomically: what a finished, failed or interrupted run leaves."""
    history.save()
    io.atomic_write_json(directory / "outcome.json", {
        "status": status, "steps": steps, "rows": len(history), "wall_time_seconds": wall_time,
        "warnings": flagged,
    })

class _Run:
    """The loop of :meth:`Scene.run`: outputs, history rows, frames and checkpoints."""

    def __init__(self, scene, directory, frames, resume, checkpoint_interval):
        self.scene, self.directory = scene, directory
        self.checkpoint_path = directory / "checkpoint.npz"
        self.checkpoint_interval = checkpoint_interval
        self.sim = scene.simulation()
        self.surface = ContactSurface(scene.mesh.points, scene.mesh.cells, scene.mesh.radius)
        self.columns = scene.columns
        self.initial_volume = scene.mesh.volume()
        record = scene.record(frames)
        # frames evenly spaced over the rows 0 … outputs, the first and the last included
        self.frame_rows = {round(j * scene.outputs / max(frames - 1, 1)) for j in range(frames)}
        if frames == 1:
            self.frame_rows = {scene.outputs}
        self.elapsed = 0.0
        if resume:
            self._resume(record)
        else:
            io.existing_run(directory, "fem_reference")  # refuses another package's run
            if (directory / "history.csv").exists():
                raise ValueError(f"out={str(directory)!r} already holds a run; resume it or pick a new directory")
            io.write_run_json(directory, f"fem_reference.{scene.kind}", record)
            self.history = io.History(directory, self.columns)
            self.frames = FrameWriter(directory) if frames else None
            self.history.append(self._row(self._initial_output()))
            self._maybe_frame(0, 0.0)
            self.next_output = 1

    def _resume(self, record):
        existing = io.existing_run(self.directory, "fem_reference")
        if existing is None:
            raise ValueError(f"there is no run to resume in {str(self.directory)!r} (no run.json)")
        saved = existing["parameters"]
        if saved != record:
            differing = "; ".join(io.differences(saved, record)[:6]) or "its record"
            raise ValueError(f"cannot resume {self.directory}: its run.json describes another scene or options "
                             f"({differing})")
        self.history = io.History(self.directory, self.columns, resume=True)
        if not self.checkpoint_path.exists():  # killed before the first checkpoint: start over
            self.history.truncate(0)
            self.frames = FrameWriter(self.directory) if self.frame_rows else None
            self.history.append(self._row(self._initial_output()))
            self._maybe_frame(0, 0.0)
            self.next_output = 1
            return
        state = io.load_npz(self.checkpoint_path)
        self.sim.load_state(state)
        self.sim.min_scaled_jacobian = float(state["min_scaled_jacobian"])
        self.history.truncate(int(state["rows"]))
        self.next_output = int(state["next_output"])
        self.elapsed = float(state["elapsed"])
        self.frames = FrameWriter(self.directory, state["frame_times"]) if self.frame_rows else None

    def execute(self, progress, interruptible=True):
        scene, sim = self.scene, self.sim
        end = scene.walls.duration
        bar = progress_bar(scene.outputs, f"fem_reference {scene.kind}", unit="output", enabled=progress)
        bar.update(self.next_output - 1)
        started = last_checkpoint = wall_clock.perf_counter()
        status, flagged = "interrupted", []
        interrupt = deferred_interrupt(interruptible).install()  # Ctrl-C: checkpoint, RunInterrupted
        try:
            while self.next_output <= scene.outputs:
                target = end * self.next_output / scene.outputs
                steps = max(1, math.ceil((target - sim.time) / sim.planned_time_step() - 1e-9))
                output = sim.advance(steps)
                row = self._row(output)
                self.history.append(row)
                self._maybe_frame(self.next_output, output.time)
                self.next_output += 1
                bar.update(1)
                lead = scene.lead_name
                bar.set_postfix(rho=f"{row[f'relative_position_{lead}']:.4f}", F=f"{row[f'force_{lead}']:.4g} N")
                now = wall_clock.perf_counter()
                if now - last_checkpoint >= self.checkpoint_interval:
                    self._checkpoint(self.elapsed + now - started)
                    last_checkpoint = now
                interrupt.stop_if_requested(
                    lambda: self._checkpoint(self.elapsed + wall_clock.perf_counter() - started),
                    self.directory, sim.step)
            status = "finished"
            self._checkpoint(self.elapsed + wall_clock.perf_counter() - started)
            flagged = quality_warnings(self.history.as_arrays(), wall=scene.lead_name)
        except Exception as error:  # DivergenceError and anything else: keep what was written
            status = f"failed: {error}"
            raise
        finally:
            interrupt.restore()
            bar.close()
            record_outcome(self.directory, self.history, status, sim.step,
                           self.elapsed + wall_clock.perf_counter() - started, flagged)
        for message in flagged:
            warnings.warn(f"{self.directory}: {message}", QualityWarning, stacklevel=3)
        return self.history.as_arrays()

    def _checkpoint(self, elapsed):
        self.history.save()
        frame_times = np.array(self.frames.times if self.frames else [], dtype=np.float64)
        io.atomic_savez(
            self.checkpoint_path, **self.sim.state(), rows=np.array(len(self.history)),
            next_output=np.array(self.next_output), elapsed=np.array(elapsed),
            frame_times=frame_times, min_scaled_jacobian=np.array(self.sim.min_scaled_jacobian),
        )

    def _maybe_frame(self, index, time):
        if self.frames is not None and index in self.frame_rows:
            self.frames.write(self.sim, time)

    def _initial_output(self):
        zero = np.zeros(len(self.scene.walls))
        return Output(
            step=0, time=0.0, time_step=self.sim.planned_time_step(),
            wall_position=self.scene.walls.start, wall_force=zero, symmetry_reaction=np.zeros(3),
            contact_nodes=zero, volume=self.initial_volume, kinetic_energy=0.0, elastic_energy=0.0,
            hourglass_energy=0.0, plastic_dissipation=0.0, damping_dissipation=0.0,
            external_work=0.0, internal_work=0.0, initial_kinetic_energy=0.0,
        )

    def _row(self, output):
        """One history row (full-particle values) from an Output and the current contact state."""
        sim, radius, walls = self.sim, self.scene.mesh.radius, self.sim.walls
        distances = output.wall_position
        area, tributary = self.surface.areas(sim.displacement, sim.contact, walls.position(sim.time), walls.normals)
        ratio = output.volume / self.initial_volume
        volume = ratio * 4.0 * math.pi * radius**3 / 3.0
        equivalent_radius = radius * ratio ** (1.0 / 3.0)
        multiplicity = walls.multiplicities
        force = multiplicity * output.wall_force
        # (S-2) over the cell's faces: −(8/V) Σ_k (F_k/m_k) d_k n_k ⊗ n_k (its diagonal); a box: −2 F w/V
        stress = ((-8.0 / multiplicity) * force * distances) @ walls.normals**2 / volume
        cell = octant_cell_volume(walls.normals, distances)
        internal = 8.0 * (output.elastic_energy + output.plastic_dissipation)
        row = {
            "time": output.time, "step": output.step, "time_step": output.time_step,
            "volume": volume, "volume_ratio": ratio, "equivalent_radius": equivalent_radius,
            "relative_density": output.volume / cell,
            "nominal_relative_density": (4.0 * math.pi * radius**3 / 3.0) / (8.0 * cell),
            "pressure": -stress.sum() / 3.0,
            "kinetic_energy": 8.0 * output.kinetic_energy,
            "elastic_energy": 8.0 * output.elastic_energy,
            "hourglass_energy": 8.0 * output.hourglass_energy,
            "plastic_dissipation": 8.0 * output.plastic_dissipation,
            "internal_energy": internal,
            "damping_dissipation": 8.0 * output.damping_dissipation,
            "external_work": 8.0 * output.external_work,
            "kinetic_to_internal": 8.0 * output.kinetic_energy / internal if internal > 0 else 0.0,
            "hourglass_to_internal": 8.0 * output.hourglass_energy / internal if internal > 0 else 0.0,
            "energy_balance_error": output.energy_balance_error,
            "min_scaled_jacobian": sim.min_scaled_jacobian if output.step else float(
                sim.mesh.scaled_jacobians().min()),
        }
        for k, w in enumerate(walls.names):
            row[f"wall_position_{w}"] = distances[k]
            row[f"relative_position_{w}"] = distances[k] / radius
            row[f"scaled_position_{w}"] = distances[k] / equivalent_radius
            row[f"force_{w}"] = force[k]
            row[f"area_{w}"] = multiplicity[k] * area[k]
            row[f"tributary_area_{w}"] = multiplicity[k] * tributary[k]
            row[f"contact_nodes_{w}"] = output.contact_nodes[k]
        for k, a in enumerate(_AXES):
            row[f"reaction_{a}"] = 4.0 * output.symmetry_reaction[k]
            row[f"average_stress_{a}{a}"] = stress[k]
        return row
