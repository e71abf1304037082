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

**Against the FEM** the rows follow the conventions of the tables they join:
:func:`hydrostatic_rows` e = F_MDR/F_FEM − 1 at the FEM rows with ρ ∈ [0.78, 0.98] for a particle
of the FEM's discrete radius s R_p0 (as :func:`validation.calibration.law_force` treats every law,
see :mod:`validation.fem_data`); :func:`triaxial_rows` per wall over the rows where the fastest
wall is in [ρ_end, 0.98] (closed die [0.6, 0.98]) and the FEM wall force exceeds 1 % of its
largest value, for R_p0 (as :mod:`validation.triaxial_comparison`). :func:`sweep_psi_b` picks the
ψ_b of least median error over the rows of given hydrostatic curves (the training cases).
``python -m validation.mdr`` prints the tables, the sweep, the rate check and the run times.
"""

import argparse
import functools
import hashlib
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
        if not isinstance(self.model, MdrModel):
            raise ValueError(f"model must be an MdrModel, got {type(self.model).__name__}")
        if not isinstance(self.schedule, WallSchedule):
            raise ValueError(f"schedule must be a WallSchedule, got {type(self.schedule).__name__}")
        checks.positive("radius", self.radius)
        checks.integer("steps", self.steps, low=10)
        checks.integer("output_every", self.output_every, low=1, high=self.steps)
        checks.positive("loading_time", self.loading_time)

    def input(self, tag=0):
        """The LAMMPS input of the scene (text). Its output lines ``MDR_ROW tag step s w_x w_y w_z
        F_+x F_-x F_+y F_-y F_+z F_-z R ψ`` come at step 0 and every ``output_every`` steps."""
        s, radius, steps = self.schedule, float(self.radius), int(self.steps)
        box = 1.5 * max(max(s.start), radius)
        coefficients = self.model.coefficients()
        lines = [
            "# one MDR particle between six moving rigid planes, written by validation.mdr",
            "units si", "atom_style sphere 1", "atom_modify map array", "newton off", "comm_modify vel yes",
            "boundary f f f",
            f"region box block {-box:.17g} {box:.17g} {-box:.17g} {box:.17g} {-box:.17g} {box:.17g} units box",
            "create_box 1 box", "create_atoms 1 single 0 0 0 units box",
            f"set atom 1 diameter {2.0 * radius:.17g} density 1000",
            f"neighbor {0.2 * radius:.17g} bin", "neigh_modify delay 0 every 1 check yes",
            "pair_style granular", f"pair_coeff * * {coefficients}",
            f"variable load equal elapsed/{steps}",
        ]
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
        row = " ".join([_ROW, str(int(tag)), "$(step)", "$(v_load:%.17g)", "$(v_wx:%.17g)", "$(v_wy:%.17g)",
                        "$(v_wz:%.17g)", *forces, "$(v_radius:%.17g)", "$(v_psi:%.17g)"])
        lines += [
            f"timestep {self.loading_time / steps:.17g}",
            "thermo 0",
            "run 0",  # creates MDR's per-atom properties (d_psi) used below
            "compute mdr_psi all property/atom d_psi",
            "compute mdr_psi_sum all reduce sum c_mdr_psi",
            "variable radius equal radius[1]",
            "variable psi equal c_mdr_psi_sum",
            f'fix mdr_rows all print {int(self.output_every)} "{row}" screen yes',
            f"run {steps}",
        ]
        return "\n".join(lines) + "\n"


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
    """Run MDR ``scenes`` (uncached ones in one LAMMPS process); a list of :class:`MdrHistory`.

    Parameters
    ----------
    scenes : sequence of MdrScene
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
        if not isinstance(scene, MdrScene):
            raise ValueError(f"scenes must hold MdrScene objects, got {type(scene).__name__}")
    cache = None if cache_dir is False else Path(cache_dir or default_cache_directory())
    results, missing = [None] * len(scenes), []
    for index, scene in enumerate(scenes):
        if cache is not None:
            path = cache / f"{_key(scene)}.npz"
            if path.exists():
                results[index] = MdrHistory.from_arrays(load_npz(path), cached=True)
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
        history = MdrHistory(load=table[:, 1], wall_position=table[:, 2:5], wall_forces=table[:, 5:11],
                             free_radius=table[:, 11], psi=table[:, 12], radius=float(scene.radius),
                             psi_b=scene.model.psi_b, steps=int(scene.steps), loop_time=loop)
        results[index] = history
        if cache is not None:
            key = _key(scene)
            atomic_write_text(cache / f"{key}.in", scene.input())
            atomic_savez(cache / f"{key}.npz", **history.arrays())
    return results


def _key(scene):
    return hashlib.sha1(f"LAMMPS {lammps_version()}\n{scene.input()}".encode()).hexdigest()[:20]


def run_mdr(model, schedule, **options):
    """One scene (:class:`MdrScene` options ``radius``, ``steps``, ``output_every``,
    ``loading_time``; :func:`run_scenes` options ``cache_dir``, ``timeout``, ``timing``); its
    :class:`MdrHistory`."""
    run_options = {k: options.pop(k) for k in ("cache_dir", "timeout", "timing") if k in options}
    return run_scenes([MdrScene(model, schedule, **options)], **run_options)[0]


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

    ``unavailable`` holds the reason when LAMMPS or its MDR model is missing (then no rows).
    """

    best_psi_b: float = float("nan")
    sweep: dict = field(default_factory=dict)
    hydrostatic: list = field(default_factory=list)
    triaxial: list = field(default_factory=list)
    unavailable: str = ""

    @property
    def labels(self):
        """The row labels, ψ_b = 0.5 first."""
        return list(dict.fromkeys(r["law"] for r in self.hydrostatic + self.triaxial))


def best_label(psi_b):
    """Row label of MDR at the swept ψ_b."""
    return f"{LAW_NAME}, ψ_b={psi_b:g} (best of sweep)"


def comparison(curves, histories, cache_dir=None, **options):
    """MDR against the FEM for the main job: the ψ_b sweep on the training cases, then the
    hydrostatic and triaxial rows at ψ_b = 0.5 and at the best ψ_b (:class:`MdrComparison`)."""
    try:
        training = [(c, curves[c.name]) for c in TRAINING if c.name in curves]
        best, sweep = sweep_psi_b(training, cache_dir=cache_dir, **options)
        result = MdrComparison(best_psi_b=best, sweep=sweep)
        for psi_b, law in ((PSI_B_DEFAULT, None), (best, best_label(best))):
            result.hydrostatic += hydrostatic_rows(curves, psi_b, law=law, cache_dir=cache_dir, **options)
            result.triaxial += triaxial_rows(histories, psi_b, law=law, cache_dir=cache_dir, **options)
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
        _print_oracle(everyone, sweep_psi_b(everyone, cache_dir=cache_dir, timing=timing("ψ_b sweep, all cases"),
                                            **options)[1])
        print(f"## Rate: {args.steps} → {2 * args.steps} steps (ψ_b = {PSI_B_DEFAULT:g}), |F(2N)/F(N) − 1| "
              "over the error rows\n")
        changes = rate_change(everyone, steps=args.steps, cache_dir=cache_dir, timing=timing("rate check"))
        _print_table(["scene", "max", "median"],
                     [[r["case"], f"{100 * r['max']:.3f} % at ρ = {r['rho_of_max']:.3f}", f"{100 * r['median']:.4f} %"]
                      for r in changes]
                     + [[name, f"{100 * m:.3f} %", f"{100 * d:.4f} %"] for name, m, d in
                        _triaxial_rate_change(paths, args.steps, cache_dir, timing("rate check"))])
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


__all__ = ["BatchTiming", "FORCE_FLOOR", "LAW_NAME", "MdrComparison", "MdrHistory", "MdrModel", "MdrScene",
           "MdrUnavailable", "best_label", "comparison",
           "PSI_B_DEFAULT", "PSI_B_SWEEP", "STEPS", "WALLS", "WallSchedule", "default_cache_directory",
           "hydrostatic_errors", "hydrostatic_forces", "hydrostatic_rows", "hydrostatic_scene", "rate_change",
           "run_mdr", "run_scenes", "sweep_psi_b", "triaxial_forces", "triaxial_rows", "triaxial_scene",
           "triaxial_window"]


if __name__ == "__main__":
    sys.exit(main())
