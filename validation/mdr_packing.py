"""LAMMPS's MDR model on a small periodic sphere packing compressed along a strain path.

The MDR side of the multi-particle FEM comparison (docs/fem.md §7): the packing of a
:class:`dem_mini.Packing` in a periodic LAMMPS box, ``pair_style granular`` with the normal model
``mdr`` (:class:`validation.mdr.MdrModel`, Zunker & Kamrin 2024), the cell compressed at a
constant true strain rate along a :data:`PATHS` path until a target relative density.

**Input** (:meth:`PackingRun.input`). What MDR requires (LAMMPS docs of the ``mdr`` normal
model): ``atom_style sphere 1`` (the apparent radius is the atom radius and grows), ``newton
off`` (MDR's contact-penalty screening), ``comm_modify vel yes``, ``damping mdr`` (the only
damping it accepts; ``damping mdr 1`` is η_n = η_n0 √(m_eff k_mdr), k_mdr = 2 E_eff a), a
``run 0`` before its per-atom properties (``d_Ro``, ``d_psi``) can be read, and ``cutoff radius``
for every local compute (the apparent radius decides what touches). Then ``fix nve/sphere``, no
friction (``tangential linear_nohistory 0 0``), and per path ``fix deform 1 x trate -r ... remap
x``: L_k(t) = L_k(0) e^(−r t) on the compressed axes (``hydrostatic``: all three;
``closed_die``: x only, L_y and L_z fixed). The relative density D = Σ (4/3)π R_0³ / V_cell of
the initial radii therefore follows D(t) = D_0 e^(n r t) (n compressed axes), and the run has
exactly the steps that reach the target.

**Damping.** Two dampers. MDR's own contact damping (η_n0 = :attr:`MdrModel.damping`, default
here :data:`DAMPING`) acts on the normal relative velocity, which under ``remap x`` is the
non-affine part only: it adds no viscous stress ∝ the affine compression rate. It is not enough:
once particles enter MDR's bulk regime (ψ < ψ_b) the kinetic energy jumps by five to seven
orders of magnitude (to 10⁻²–10⁻¹ of the work done, particles at tens of m/s), with η_n0 = 0.5
or 2 and with a time step four times smaller alike. So a ``fix viscous`` drag F = −γ v on every
particle, rattlers included, is on by default: γ = 2 ζ_b ω_ref m̄ (:func:`reference_frequency`,
ζ_b = :data:`BACKGROUND_DAMPING`). It resists the rearrangements in proportion to ζ_b × rate:
at the default :data:`RATE` halving the rate changes the hydrostatic pressure by < 1 %, at twice
that rate by 2–4 %. The history carries the kinetic energy and the
work done on the cell, W = Σ_k ∫ σ_kk V dε_k, to show the run is quasi-static
(:attr:`PackingHistory.kinetic_ratio`).

**Output** (:class:`PackingHistory`). Every ``output_every`` steps: relative density, the
LAMMPS pressure tensor (``compute pressure thermo_temp``: pair virial plus the kinetic term of
the fluctuation velocities, compression positive), pressure = mean stress, coordination Z (the
contacts of ``compute contact/atom`` per particle), kinetic energy, MDR's mean apparent-radius
ratio R/R_0, the mean ψ and the fraction of particles in MDR's bulk regime (ψ < ψ_b). At each of
``force_densities`` the run stops, and a ``run 0`` dumps every contact (``compute
property/local patom1 patom2`` and ``compute pair/local dist force``, both ``cutoff radius``):
:class:`ContactForces` per density. A run is cached by the hash of its input, its data file and
the LAMMPS version (as :mod:`validation.mdr`), written atomically. ``python -m
validation.mdr_packing`` prints the table of a run and, with ``--rate-check``, what halving the
rate changes.

**Limits** (numbers in ``docs/mdr_packing.md``): on the 16-sphere packing of the MPFEM the
hydrostatic pressure converges with the rate (5 → 2.5 s⁻¹: < 0.2 % at D = 0.85–0.95, 1 % at
D = 0.8), the closed die does not past D ≈ 0.8: MDR's apparent radii run away there and the
pressure swings by tens of per cent, without any error to stop the run.
"""

import argparse
import hashlib
import math
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from densecontact import DivergenceError, checks
from densecontact.io import atomic_savez, atomic_write_text, load_npz
from dem_mini import Packing
from dem_mini.lammps_io import write_lammps_data

from .mdr import MdrModel, MdrUnavailable, _run_lammps, default_cache_directory, lammps_version

PATHS = {"hydrostatic": (1.0, 1.0, 1.0), "closed_die": (1.0, 0.0, 0.0)}
"""Strain paths: which cell lengths shrink (at the same true strain rate) and which stay fixed."""
DAMPING = 0.5
"""Default η_n0 of ``damping mdr 1`` for the packing runs (the sixth ``mdr`` coefficient of
LAMMPS's MDR examples)."""
BACKGROUND_DAMPING = 0.15
"""Default ζ_b of the ``fix viscous`` drag (γ = 2 ζ_b ω_ref m̄): without it MDR's kinetic energy
jumps by 10⁵–10⁷ once particles enter its bulk regime (``docs/mdr_packing.md``)."""
RATE = 5.0
"""Default true strain rate of each compressed axis [1/s] (``--rate-check`` prints what halving it changes)."""
DT_FACTOR = 0.08
"""Time step Δt = DT_FACTOR √(m_min / (κ R_min)), κ = E / (3(1 − 2ν)): the conservative start of
LAMMPS's MDR documentation."""
SKIN_FRACTION = 0.2
"""Neighbour skin as a fraction of the mean initial diameter: room for the apparent radii to grow
between neighbour-list builds."""
PRESSURE_LIMIT = 1e3
"""The run stops with an error once the pressure exceeds this multiple of the yield stress (diverged)."""
ROWS = 400
"""Default number of history rows."""
DENSITY_TOLERANCE = 1e-6
"""Relative shortfall of the last row's density that :meth:`PackingHistory.at` still accepts as
the target (the run's step count is rounded)."""
_DUMP = "pairs.{}.txt"
_COLUMNS = ("step", "volume", "lx", "ly", "lz", "stress_xx", "stress_yy", "stress_zz", "stress_xy",
            "stress_xz", "stress_yz", "kinetic_energy", "contacts", "radius_ratio", "mean_psi", "bulk_fraction")


def reference_frequency(packing, model, particle_density):
    """ω_ref = √(κ R_min / m_min) [rad/s], κ = E / (3(1 − 2ν)) (for ν = 0.5 the elastic E stands in
    for κ): the bulk-elastic contact frequency of the smallest particle, LAMMPS's MDR time-step scale."""
    radius = float(packing.radii.min())
    mass = particle_density * 4.0 / 3.0 * math.pi * radius**3
    kappa = model.E / (3.0 * (1.0 - 2.0 * model.nu)) if model.nu < 0.5 else model.E
    return math.sqrt(kappa * radius / mass)


def time_step(packing, model, particle_density):
    """Δt = :data:`DT_FACTOR` / ω_ref [s] (:func:`reference_frequency`; LAMMPS's MDR docs)."""
    return DT_FACTOR / reference_frequency(packing, model, particle_density)


@dataclass(frozen=True, eq=False)
class PackingRun:
    """One MDR compression of a periodic packing (the arguments of :func:`mdr_packing_run`).

    ``rate`` is the true strain rate of each compressed axis [1/s]; ``dt`` the time step [s];
    ``force_densities`` the relative densities at which the contact forces are dumped.
    """

    packing: Packing
    model: MdrModel
    path: str
    to_density: float
    rate: float
    dt: float
    particle_density: float = 1000.0
    force_densities: tuple = ()
    background_damping: float = BACKGROUND_DAMPING
    output_every: int = 0

    def __post_init__(self):
        if not isinstance(self.packing, Packing):
            raise ValueError(f"packing must be a dem_mini.Packing, got {type(self.packing).__name__}")
        if not isinstance(self.model, MdrModel):
            raise ValueError(f"model must be an MdrModel, got {type(self.model).__name__}")
        checks.choice("path", self.path, tuple(PATHS))
        start = self.packing.relative_density
        checks.in_range("to_density", self.to_density, start, 1.0)
        checks.positive("rate", self.rate)
        checks.positive("dt", self.dt)
        checks.positive("particle_density", self.particle_density)
        checks.non_negative("background_damping", self.background_damping)
        densities = tuple(sorted(float(checks.in_range("force_densities", d, start, self.to_density,
                                                       high_open=False)) for d in self.force_densities))
        object.__setattr__(self, "force_densities", densities)
        every = self.output_every or max(1, self.steps // ROWS)
        object.__setattr__(self, "output_every", checks.integer("output_every", every, low=1))

    @property
    def viscous_gamma(self):
        """γ of ``fix viscous`` [N s/m]: 2 ζ_b ω_ref m̄ (ζ_b = ``background_damping``, m̄ the mean mass)."""
        mass = self.particle_density * 4.0 / 3.0 * math.pi * float(np.mean(self.packing.radii**3))
        return 2.0 * self.background_damping * reference_frequency(self.packing, self.model, self.particle_density) * mass

    @property
    def rates(self):
        """True strain rate per axis [1/s] (compression positive)."""
        return self.rate * np.array(PATHS[self.path])

    def step_of(self, density):
        """The step at which the relative density reaches ``density``: ln(D/D_0) / (Σ_k r_k Δt), rounded."""
        return int(round(math.log(density / self.packing.relative_density) / (float(self.rates.sum()) * self.dt)))

    @property
    def steps(self):
        """Steps of the whole run (to :attr:`to_density`)."""
        return self.step_of(self.to_density)

    def data(self):
        """The LAMMPS data file of the packing (text)."""
        with tempfile.TemporaryDirectory(prefix="densecontact-mdrpack-") as directory:
            path = write_lammps_data(Path(directory) / "data.packing", self.packing, self.particle_density)
            return path.read_text()

    def input(self):
        """The LAMMPS input (text) for the data file ``data.packing``. Thermo rows (:data:`_THERMO`)
        every :attr:`output_every` steps and at the first and last step of every run; per force
        density a stop, a ``run 0`` and the contact dump ``pairs.<k>.txt``."""
        return "\n".join(self._setup_lines() + self._output_lines() + self._run_lines()) + "\n"

    def _setup_lines(self):
        """Box, atoms, MDR pair style, integration, dampers, time step."""
        skin = SKIN_FRACTION * 2.0 * float(np.mean(self.packing.radii))
        lines = [
            "# MDR on a periodic packing, written by validation.mdr_packing",
            "units si", "atom_style sphere 1", "atom_modify map array", "newton off", "comm_modify vel yes",
            "boundary p p p", "read_data data.packing",
            f"neighbor {skin:.17g} bin", "neigh_modify delay 0 every 1 check yes",
            "pair_style granular", f"pair_coeff * * {self.model.coefficients()}",
            "fix mdr_nve all nve/sphere",
        ]
        if self.background_damping > 0.0:
            lines.append(f"fix mdr_viscous all viscous {self.viscous_gamma:.17g}")
        return lines + [f"timestep {self.dt:.17g}"]

    def _output_lines(self):
        """Computes, MDR's per-atom properties (after a ``run 0``), the divergence halt, thermo rows."""
        limit = PRESSURE_LIMIT * self.model.yield_stress
        return [
            "compute mdr_stress all pressure thermo_temp",
            "compute mdr_ke all ke",
            "compute mdr_contact_atom all contact/atom",
            "compute mdr_contacts all reduce sum c_mdr_contact_atom",
            "compute mdr_pair_ids all property/local patom1 patom2 cutoff radius",
            "compute mdr_pairs all pair/local dist force cutoff radius",
            "variable mdr_pressure equal (c_mdr_stress[1]+c_mdr_stress[2]+c_mdr_stress[3])/3.0",
            "thermo 0",
            "run 0",  # creates MDR's per-atom properties read below
            "compute mdr_r0 all property/atom d_Ro",
            "compute mdr_psi all property/atom d_psi",
            "variable mdr_ratio atom radius/c_mdr_r0",
            f"variable mdr_bulk atom c_mdr_psi<{self.model.psi_b:.17g}",
            "compute mdr_ratio_mean all reduce ave v_mdr_ratio",
            "compute mdr_psi_mean all reduce ave c_mdr_psi",
            "compute mdr_bulk_mean all reduce ave v_mdr_bulk",
            f"fix mdr_halt all halt {self.output_every} v_mdr_pressure > {limit:.17g} error hard",
            f"thermo_style custom {' '.join(_THERMO)}",
            "thermo_modify format float %.17g norm no lost error flush yes",
            f"thermo {self.output_every}",
        ]

    def _run_lines(self):
        """The deformation and the runs: up to each force density, its contact dump, on to the target."""
        lines, done = [f"fix mdr_deform all deform 1 {self._deform()} remap x"], 0
        for k, density in enumerate(self.force_densities):
            step = self.step_of(density)
            if step > done:
                lines.append(f"run {step - done}")
            done = max(done, step)
            lines += [f"dump mdr_pairs{k} all local 1 {_DUMP.format(k)} index c_mdr_pair_ids[1] "
                      "c_mdr_pair_ids[2] c_mdr_pairs[1] c_mdr_pairs[2]",
                      f"dump_modify mdr_pairs{k} format float %.17g", "run 0", f"undump mdr_pairs{k}"]
        if self.steps > done:
            lines.append(f"run {self.steps - done}")
        return lines

    def _deform(self):
        return " ".join(f"{axis} trate {-rate:.17g}" for axis, rate in zip("xyz", self.rates) if rate > 0.0)


_THERMO = ("step", "vol", "lx", "ly", "lz", *(f"c_mdr_stress[{k}]" for k in range(1, 7)), "c_mdr_ke",
           "c_mdr_contacts", "c_mdr_ratio_mean", "c_mdr_psi_mean", "c_mdr_bulk_mean")
"""The thermo columns, in the order of :data:`_COLUMNS`."""


@dataclass(frozen=True)
class ContactForces:
    """The contacts at one relative density: atom indices ``i``, ``j`` (0-based, as in the
    packing), centre distance ``distance`` [m] and normal force magnitude ``force`` [N] (> 0 in
    compression), one row per contacting pair (periodic images as LAMMPS's neighbour list sees them)."""

    density: float
    i: np.ndarray
    j: np.ndarray
    distance: np.ndarray
    force: np.ndarray


@dataclass(frozen=True)
class PackingHistory:
    """The history of one :class:`PackingRun` (arrays over the output rows; row 0 is the start).

    Attributes
    ----------
    step, time : ndarray
        Step and time [s].
    relative_density : ndarray
        Σ (4/3)π R_0³ / V_cell of the initial radii.
    lengths : ndarray (rows, 3)
        Cell lengths [m].
    stress_xx, stress_yy, stress_zz, stress_xy, stress_xz, stress_yz : ndarray
        LAMMPS pressure tensor [Pa], compression positive.
    coordination : ndarray
        Contacts per particle.
    kinetic_energy : ndarray
        Translational kinetic energy [J].
    radius_ratio, mean_psi, bulk_fraction : ndarray
        MDR's mean apparent-radius ratio R/R_0, mean free-surface fraction ψ and the fraction of
        particles with ψ < ψ_b.
    contacts : dict
        {density: :class:`ContactForces`} at the run's force densities.
    loop_time : float
        LAMMPS's loop time of the run [s] (sum over its segments), measured when it was computed.
    cached : bool
        Read from the cache.
    """

    step: np.ndarray
    time: np.ndarray
    relative_density: np.ndarray
    lengths: np.ndarray
    stress_xx: np.ndarray
    stress_yy: np.ndarray
    stress_zz: np.ndarray
    stress_xy: np.ndarray
    stress_xz: np.ndarray
    stress_yz: np.ndarray
    coordination: np.ndarray
    kinetic_energy: np.ndarray
    radius_ratio: np.ndarray
    mean_psi: np.ndarray
    bulk_fraction: np.ndarray
    contacts: dict = field(default_factory=dict)
    loop_time: float = float("nan")
    cached: bool = field(default=False, compare=False)

    @property
    def pressure(self):
        """Mean stress (σ_xx + σ_yy + σ_zz)/3 [Pa]."""
        return (self.stress_xx + self.stress_yy + self.stress_zz) / 3.0

    @property
    def volume(self):
        return np.prod(self.lengths, axis=1)

    @property
    def work(self):
        """Work done on the cell W = Σ_k ∫ σ_kk V dε_k [J] (ε_k = −ln(L_k/L_k0)), trapezoidal over the rows."""
        strain = -np.log(self.lengths / self.lengths[0])
        stress = np.stack([self.stress_xx, self.stress_yy, self.stress_zz], axis=1) * self.volume[:, None]
        increments = 0.5 * (stress[1:] + stress[:-1]) * np.diff(strain, axis=0)
        return np.concatenate([[0.0], np.cumsum(increments.sum(axis=1))])

    @property
    def kinetic_ratio(self):
        """Kinetic energy over the work done so far (NaN before any work)."""
        work = self.work
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(work > 0.0, self.kinetic_energy / work, np.nan)

    def at(self, density, name):
        """The column ``name`` (``pressure``, ``stress_xx`` …) at the relative density ``density``,
        linear between rows; a ``ValueError`` outside the run's range."""
        low, high = self.relative_density[0], self.relative_density[-1]
        if not low <= density <= high * (1.0 + DENSITY_TOLERANCE):  # the last step's rounding
            raise ValueError(f"density must be in [{low:.6g}, {high:.6g}], got {density!r}")
        return float(np.interp(density, self.relative_density, np.asarray(getattr(self, name))))

    def arrays(self):
        """The history as a dict of arrays (for ``.npz``)."""
        out = {name: getattr(self, name) for name in _ARRAY_FIELDS}
        out["loop_time"] = np.float64(self.loop_time)
        out["contact_densities"] = np.array(sorted(self.contacts), dtype=np.float64)
        for k, density in enumerate(sorted(self.contacts)):
            c = self.contacts[density]
            out[f"contacts{k}"] = np.stack([c.i, c.j, c.distance, c.force], axis=1)
        return out

    @classmethod
    def from_arrays(cls, arrays, cached=False):
        """The inverse of :meth:`arrays`."""
        contacts = {}
        for k, density in enumerate(arrays["contact_densities"]):
            table = arrays[f"contacts{k}"]
            contacts[float(density)] = ContactForces(float(density), table[:, 0].astype(int), table[:, 1].astype(int),
                                                     table[:, 2], table[:, 3])
        return cls(**{name: arrays[name] for name in _ARRAY_FIELDS}, contacts=contacts,
                   loop_time=float(arrays["loop_time"]), cached=cached)


_ARRAY_FIELDS = ("step", "time", "relative_density", "lengths", "stress_xx", "stress_yy", "stress_zz", "stress_xy",
                 "stress_xz", "stress_yz", "coordination", "kinetic_energy", "radius_ratio", "mean_psi",
                 "bulk_fraction")


def _rows(output):
    """The thermo rows of every run (array, one row per distinct step in order: a run's last row
    is the next one's first) and LAMMPS's total loop time."""
    rows, loop, width = {}, 0.0, None
    for line in output.splitlines():
        fields = line.split()
        if fields[:2] == ["Step", "Volume"]:
            width = len(fields)
        elif line.startswith("Loop time of "):
            loop += float(fields[3])
            width = None
        elif width is not None and len(fields) == width:
            try:
                values = [float(v) for v in fields]
            except ValueError:
                continue
            rows.setdefault(int(values[0]), values)
    return np.array([rows[s] for s in sorted(rows)]), loop


def _read_dump(path, density):
    """The :class:`ContactForces` of one ``dump local`` file (columns index, i, j, dist, force)."""
    lines = Path(path).read_text().splitlines()
    start = next(k for k, line in enumerate(lines) if line.startswith("ITEM: ENTRIES")) + 1
    table = np.array([[float(v) for v in line.split()] for line in lines[start:] if line.strip()]).reshape(-1, 5)
    return ContactForces(density, table[:, 1].astype(int) - 1, table[:, 2].astype(int) - 1, table[:, 3], table[:, 4])


def _history(run, output, directory):
    table, loop = _rows(output)
    if table.size == 0:
        raise RuntimeError(f"LAMMPS printed no MDR rows; its output ends:\n{output[-1500:]}")
    bad = np.flatnonzero(~np.all(np.isfinite(table), axis=1))
    if bad.size:
        raise DivergenceError("non-finite MDR output", int(table[bad[0], 0]))
    columns = dict(zip(_COLUMNS, table.T))
    if int(columns["step"][-1]) != run.steps:
        raise RuntimeError(f"the MDR packing run stopped at step {int(columns['step'][-1])} of {run.steps}")
    solid = float(np.sum(4.0 / 3.0 * np.pi * run.packing.radii**3))
    contacts = {d: _read_dump(Path(directory) / _DUMP.format(k), d) for k, d in enumerate(run.force_densities)}
    return PackingHistory(
        step=columns["step"].astype(np.int64), time=columns["step"] * run.dt,
        relative_density=solid / columns["volume"],
        lengths=np.stack([columns["lx"], columns["ly"], columns["lz"]], axis=1),
        **{name: columns[name] for name in ("stress_xx", "stress_yy", "stress_zz", "stress_xy", "stress_xz",
                                            "stress_yz", "kinetic_energy", "radius_ratio")},
        coordination=columns["contacts"] / run.packing.n, mean_psi=columns["mean_psi"],
        bulk_fraction=columns["bulk_fraction"], contacts=contacts, loop_time=loop)


def _execute(run, timeout):
    """Run ``run`` in LAMMPS in a temporary directory; its :class:`PackingHistory`."""
    lammps_version()  # MdrUnavailable before anything runs if LAMMPS is missing
    with tempfile.TemporaryDirectory(prefix="densecontact-mdrpack-") as directory:
        atomic_write_text(Path(directory) / "data.packing", run.data())
        try:
            output = _run_lammps(run.input(), directory, timeout)
        except subprocess.TimeoutExpired:
            raise DivergenceError(f"LAMMPS did not finish the {run.steps} steps within timeout={timeout:g} s "
                                  "(MDR diverging, or give a larger timeout)") from None
        except RuntimeError as error:
            if isinstance(error, MdrUnavailable):
                raise
            if "Fix halt condition" in str(error) or "NaN" in str(error) or "Lost atoms" in str(error):
                raise DivergenceError(f"LAMMPS MDR packing run diverged: {error}") from None
            raise
        return _history(run, output, directory)


def _key(run):
    text = f"LAMMPS {lammps_version()}\n{run.input()}\n{run.data()}"
    return hashlib.sha1(text.encode()).hexdigest()[:20]


def run_packing(run, cache_dir=None, timeout=1800.0):
    """The :class:`PackingHistory` of ``run`` (:class:`PackingRun`), from the cache if it holds it
    (``cache_dir``: default ``<validation.mdr cache>/packing``; ``False``: none)."""
    if not isinstance(run, PackingRun):
        raise ValueError(f"run must be a PackingRun, got {type(run).__name__}")
    timeout = checks.positive("timeout", timeout)
    cache = None if cache_dir is False else Path(cache_dir or default_cache_directory() / "packing")
    if cache is not None:
        path = cache / f"{_key(run)}.npz"
        if path.exists():
            return PackingHistory.from_arrays(load_npz(path), cached=True)
    history = _execute(run, timeout)
    if cache is not None:
        key = _key(run)
        atomic_write_text(cache / f"{key}.in", run.input())
        atomic_savez(cache / f"{key}.npz", **history.arrays())
    return history


def mdr_packing_run(packing, model, path, to_density, *, rate=None, steps=None, particle_density=1000.0,
                    dt=None, force_densities=(), background_damping=BACKGROUND_DAMPING, output_every=0, cache_dir=None,
                    timeout=1800.0):
    """Compress ``packing`` under MDR ``model`` along ``path`` to the relative density ``to_density``.

    Parameters
    ----------
    packing : dem_mini.Packing
        Start state (its relative density is D_0, of the initial radii).
    model : validation.mdr.MdrModel
        E, ν, σy, ψ_b, γ and η_n0 (its ``damping``: MDR's contact damping, the run's damper).
    path : str
        A key of :data:`PATHS`: ``"hydrostatic"`` or ``"closed_die"``.
    to_density : float
        Target relative density, in (D_0, 1).
    rate, steps
        Exactly one: the true strain rate of each compressed axis [1/s], or the number of steps
        (then rate = ln(D/D_0) / (n steps Δt)).
    particle_density : float
        Solid density [kg/m³].
    dt : float, optional
        Time step [s] (default :func:`time_step`).
    force_densities : sequence of float
        Relative densities in (D_0, to_density] at which the contact forces are dumped.
    background_damping : float
        ζ_b of the ``fix viscous`` drag F = −γ v, γ = 2 ζ_b ω_ref m̄ (:func:`reference_frequency`,
        m̄ the mean mass), 0: none.
    output_every : int
        Steps between history rows (0: about :data:`ROWS` rows).
    cache_dir : path or False, optional
        As :func:`run_packing`.
    timeout : float
        Seconds before LAMMPS is stopped (then :class:`densecontact.DivergenceError`).

    Returns
    -------
    PackingHistory

    Raises
    ------
    MdrUnavailable
        LAMMPS or its MDR model is missing.
    densecontact.DivergenceError
        LAMMPS diverged (non-finite output, pressure above :data:`PRESSURE_LIMIT` σy, lost
        atoms) or did not finish within ``timeout``.
    """
    if not isinstance(model, MdrModel):
        raise ValueError(f"model must be an MdrModel, got {type(model).__name__}")
    if not isinstance(packing, Packing):
        raise ValueError(f"packing must be a dem_mini.Packing, got {type(packing).__name__}")
    particle_density = checks.positive("particle_density", particle_density)
    dt = time_step(packing, model, particle_density) if dt is None else checks.positive("dt", dt)
    if (rate is None) == (steps is None):
        raise ValueError("give exactly one of rate and steps")
    if steps is not None:
        steps = checks.integer("steps", steps, low=1)
        checks.in_range("to_density", to_density, packing.relative_density, 1.0)
        axes = float(np.sum(PATHS[checks.choice("path", path, tuple(PATHS))]))
        rate = math.log(to_density / packing.relative_density) / (axes * steps * dt)
    run = PackingRun(packing, model, path, to_density, rate, dt, particle_density, tuple(force_densities),
                     background_damping, output_every)
    return run_packing(run, cache_dir, timeout)


# --- command line ----------------------------------------------------------------------------

TABLE_DENSITIES = (0.7, 0.8, 0.85, 0.9, 0.95)
"""Relative densities of the CLI's table (those the run reaches)."""


def _table(history, densities):
    print("| D | pressure [MPa] | σ_xx [MPa] | σ_yy [MPa] | σ_zz [MPa] | Z | KE/W | R/R_0 | bulk fraction |")
    print("|---|---|---|---|---|---|---|---|---|")
    for d in densities:
        cells = [history.at(d, n) for n in ("pressure", "stress_xx", "stress_yy", "stress_zz")]
        ratio = np.interp(d, history.relative_density, np.nan_to_num(history.kinetic_ratio))
        print(f"| {d:.3f} | " + " | ".join(f"{1e-6 * v:.2f}" for v in cells)
              + f" | {history.at(d, 'coordination'):.2f} | {ratio:.1e} | {history.at(d, 'radius_ratio'):.4f}"
              f" | {history.at(d, 'bulk_fraction'):.2f} |")
    print()


def _packing(args):
    if args.packing:
        return Packing.load(args.packing)
    from dem_mini.jamming import jammed_packing

    return jammed_packing(16, 0.5e-3, seed=args.seed, polydispersity=0.1).packing


def main(argv=None):
    """``python -m validation.mdr_packing``: MDR on a periodic packing, pressure and stresses vs D."""
    parser = argparse.ArgumentParser(prog="python -m validation.mdr_packing", description=main.__doc__.splitlines()[0])
    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument("--packing", help="a dem_mini.Packing .npz")
    source.add_argument("--seed", type=int, help="build jammed_packing(16, 0.5 mm, seed, polydispersity 0.1)")
    parser.add_argument("--path", choices=tuple(PATHS), default="hydrostatic")
    parser.add_argument("--to-density", type=float, default=0.95)
    parser.add_argument("--psi-b", type=float, default=0.5)
    parser.add_argument("--E", type=float, default=10e9, help="Young's modulus [Pa] (default 10 GPa)")
    parser.add_argument("--nu", type=float, default=0.3)
    parser.add_argument("--yield-stress", type=float, default=100e6, help="[Pa] (default 100 MPa)")
    parser.add_argument("--damping", type=float, default=DAMPING, help=f"η_n0 of damping mdr 1 (default {DAMPING})")
    parser.add_argument("--background-damping", type=float, default=BACKGROUND_DAMPING,
                        help=f"ζ_b of fix viscous, γ = 2 ζ_b ω_ref m (default {BACKGROUND_DAMPING})")
    parser.add_argument("--rate", type=float, default=RATE, help=f"true strain rate per axis [1/s] (default {RATE})")
    parser.add_argument("--particle-density", type=float, default=1000.0)
    parser.add_argument("--dt", type=float, help="time step [s] (default: DT_FACTOR / ω_ref)")
    parser.add_argument("--rate-check", action="store_true", help="also run at half the rate and print the change")
    parser.add_argument("--no-cache", action="store_true", help="run even if cached (measures the run time)")
    parser.add_argument("--timeout", type=float, default=1800.0)
    args = parser.parse_args(argv)
    try:
        packing = _packing(args)
        model = MdrModel(args.E, args.nu, args.yield_stress, psi_b=args.psi_b, damping=args.damping)
        densities = [d for d in TABLE_DENSITIES if packing.relative_density < d <= args.to_density]
        options = {"particle_density": args.particle_density, "background_damping": args.background_damping,
                   "dt": args.dt,
                   "cache_dir": False if args.no_cache else None, "timeout": args.timeout,
                   "force_densities": densities}
        rates = (args.rate, 0.5 * args.rate) if args.rate_check else (args.rate,)
        histories = []
        for rate in rates:
            started = time.perf_counter()
            history = mdr_packing_run(packing, model, args.path, args.to_density, rate=rate, **options)
            wall = time.perf_counter() - started
            histories.append(history)
            print(f"# MDR packing: {packing.n} spheres, D_0 = {packing.relative_density:.4f}, {args.path} to "
                  f"D = {args.to_density:g}, ψ_b = {args.psi_b:g}, η_n0 = {args.damping:g}, rate {rate:g}/s, "
                  f"{history.step[-1]} steps of {history.time[-1] / history.step[-1]:.3g} s (LAMMPS {lammps_version()})\n")
            _table(history, densities + ([args.to_density] if args.to_density not in densities else []))
            print(f"run time: {wall:.1f} s wall, LAMMPS loop {history.loop_time:.1f} s"
                  + (" (cached: loop time as measured when computed)" if history.cached else "")
                  + f"; max KE/W past D_0 + 0.02: {_max_ratio(history, packing.relative_density + 0.02):.2e}\n")
        if args.rate_check:
            print(f"## Rate check: {rates[0]:g}/s → {rates[1]:g}/s, p(r/2)/p(r) − 1\n")
            print("| D | p(r) [MPa] | p(r/2) [MPa] | change |")
            print("|---|---|---|---|")
            for d in densities:
                coarse, fine = (h.at(d, "pressure") for h in histories)
                print(f"| {d:.3f} | {1e-6 * coarse:.3f} | {1e-6 * fine:.3f} | {100 * (fine / coarse - 1):+.2f} % |")
    except MdrUnavailable as error:
        parser.exit(1, f"MDR unavailable: {str(error).splitlines()[0]}\n")
    except DivergenceError as error:
        parser.exit(1, f"MDR packing run failed: {error}\n")
    return 0


def _max_ratio(history, from_density):
    ratio = history.kinetic_ratio[history.relative_density >= from_density]
    return float(np.nanmax(ratio)) if np.any(np.isfinite(ratio)) else float("nan")


__all__ = ["ContactForces", "DAMPING", "PATHS", "PackingHistory", "PackingRun", "RATE", "mdr_packing_run",
           "run_packing", "time_step"]


if __name__ == "__main__":
    sys.exit(main())
