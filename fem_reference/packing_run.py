"""Loading paths of a periodic packing and their run directories (docs/fem.md §7.6).

:class:`PackingScene` drives the cell of a :class:`~fem_reference.packing.Packing` along a strain
path at constant rate to a target relative density (``hydrostatic``: the three lengths in
proportion; ``closed_die``: L_x only), after a smooth ramp-up from rest over ``ramp_periods`` T₁
and before an optional damped hold, and writes a run directory::

    run.json            scene parameters (the material, the path, the mesh, the options)
    packing.npz         the initial particles: centres, radii, lengths
    history.csv / .npz  one row per output: :data:`COLUMNS`
    contacts.npz        per output row r the pairs rows[offsets[r]:offsets[r + 1]]: particles,
                        image, force on the first [N], area [m²], slave nodes
    checkpoint.npz      the simulation state, the rows written and the contact lists
    outcome.json        status, steps, wall time, the end-of-run warnings (:func:`quality_warnings`)

``run(out, resume=True)`` continues from the last checkpoint and gives the history of an
uninterrupted run.
"""

import math
import time as wall_clock
import warnings
from pathlib import Path

import numpy as np

from densecontact import checks, io

from .material import Material
from .packing import Packing, PackingSimulation
from .quality import LIMITS, QualityWarning
from .scenes import record_outcome
from .walls import WallSchedule

PATHS = ("hydrostatic", "closed_die")
COLUMNS = (
    "time", "length_x", "length_y", "length_z", "relative_density", "solid_fraction",
    "stress_xx", "stress_yy", "stress_zz", "stress_xy", "stress_xz", "stress_yz",
    "element_stress_xx", "element_stress_yy", "element_stress_zz",
    "kinetic_energy", "elastic_energy", "hourglass_energy", "contact_energy", "plastic_dissipation",
    "damping_dissipation", "external_work", "energy_balance_error", "hourglass_to_internal",
    "kinetic_to_internal", "max_penetration", "contacts",
)
"""History columns (SI units; stresses Cauchy from the contact virial, tension > 0;
``element_stress_*`` the elements' volume average; ``contacts`` the number of contact pairs)."""
_PAIR_FIELDS = ("pairs", "pair_image", "pair_force", "pair_area", "pair_nodes")
PACKING_LIMITS = {
    "hourglass_to_internal": LIMITS["hourglass_to_internal"],
    "kinetic_to_internal": LIMITS["kinetic_to_internal"],
    "energy_balance_error": 0.01,
    "stress_mismatch": 0.02,
}
"""End-of-run acceptance limits of a packing (docs/fem.md §7.6): the octant's hourglass share at the
end and kinetic share over the second half of the run, |energy-balance error| at the end, and
|p_c − p_e|/|p_e| at the end, p the mean stress of the contact virial and of the elements."""


def cell_schedule(lengths, path, to_density, density, period, loading_periods=30.0, ramp_periods=2.0,
                  hold_periods=0.0, damping=0.05):
    """The lengths' schedule from relative ``density`` to ``to_density`` along ``path``.

    Constant rate after a ramp-up from rest over ``ramp_periods`` T₁ (profile ``"ramp"``, half the
    cruise rate on average), the whole loading over ``loading_periods`` T₁ = ``period`` s, then a
    hold with damping ratio 1 for ``hold_periods`` T₁.
    """
    path = checks.choice("path", path, PATHS)
    to_density = checks.in_range("to_density", to_density, density, 2.0, low_open=True)
    total = checks.positive("loading_periods", loading_periods) * period
    ramp = checks.in_range("ramp_periods", ramp_periods, 0.0, loading_periods, low_open=False) * period
    ratio = density / to_density
    if path == "hydrostatic":
        end = lengths * ratio ** (1.0 / 3.0)
    else:
        end = lengths * np.array([ratio, 1.0, 1.0])
    speed = (end - lengths) / (total - 0.5 * ramp)
    schedule = WallSchedule(start=lengths)
    if ramp > 0.0:
        schedule = schedule.move(duration=ramp, rates=0.5 * speed, damping=damping, profile="ramp")
    schedule = schedule.move(duration=total - ramp, to=end, damping=damping)
    if hold_periods > 0.0:
        schedule = schedule.hold(duration=hold_periods * period, damping=1.0)
    return schedule


class PackingScene:
    """A packing compressed along a strain path (module docstring).

    Parameters
    ----------
    material : Material
    packing : Packing
        The initial particles and cell (without overlaps).
    path : {"hydrostatic", "closed_die"}
    to_density : float
        Final relative density Σ V₀,p / V_cell, above the packing's and ≤ 2.
    loading_periods, ramp_periods, hold_periods, damping
        As for :func:`cell_schedule` (T₁ of the mean radius).
    outputs : int
        History rows after t = 0 (≥ 1), evenly spaced in time.
    penalty, time_step_safety : float
        As for :class:`PackingSimulation`.
    """

    def __init__(self, material, packing, path, to_density, loading_periods=30.0, ramp_periods=2.0,
                 hold_periods=0.0, damping=0.05, outputs=100, penalty=1.0, time_step_safety=0.85):
        self.material, self.packing = material, packing
        self.options = {
            "path": checks.choice("path", path, PATHS), "to_density": float(to_density),
            "loading_periods": float(loading_periods), "ramp_periods": float(ramp_periods),
            "hold_periods": float(hold_periods), "damping": float(damping),
            "outputs": checks.integer("outputs", outputs, low=1), "penalty": float(penalty),
            "time_step_safety": float(time_step_safety),
        }
        period = material.fundamental_period(float(packing.radii.mean()))
        self.cell = cell_schedule(packing.lengths, path, to_density, packing.relative_density, period,
                                  loading_periods, ramp_periods, hold_periods, damping)

    def parameters(self):
        """JSON-ready record of the scene (``run.json``); the particles are in ``packing.npz``."""
        m = self.material
        return {
            "material": {"E": m.E, "nu": m.nu, "yield_stress": m.yield_stress, "density": m.density,
                         "volumetric": m.volumetric},
            "mesh": {"n": self.packing.template.n, "m": self.packing.template.m},
            "particles": self.packing.n_particles, **self.options,
        }

    @classmethod
    def from_directory(cls, directory):
        """The scene of a run directory (its ``run.json`` and ``packing.npz``)."""
        record = io.read_run_json(directory)["parameters"]
        particles = io.load_npz(Path(directory) / "packing.npz")
        packing = Packing(particles["centres"], particles["radii"], particles["lengths"], **record["mesh"])
        options = {k: v for k, v in record.items() if k not in ("material", "mesh", "particles")}
        return cls(Material(**record["material"]), packing, **options)

    def simulation(self):
        return PackingSimulation(self.packing, self.material, self.cell, penalty=self.options["penalty"],
                                 time_step_safety=self.options["time_step_safety"])

    def run(self, out, resume=False, checkpoint_every=120.0):
        """Run into directory ``out`` (or continue it with ``resume``); returns the history as arrays."""
        return _Run(self, Path(out), resume, checkpoint_every).execute()


def quality_measures(history):
    """The measures :data:`PACKING_LIMITS` bounds, from a packing history (dict name → float)."""
    half = len(history["time"]) // 2
    contact = sum(history[f"stress_{a}{a}"][-1] for a in "xyz")
    element = sum(history[f"element_stress_{a}{a}"][-1] for a in "xyz")
    return {
        "hourglass_to_internal": float(history["hourglass_to_internal"][-1]),
        "kinetic_to_internal": float(np.max(history["kinetic_to_internal"][half:])),
        "energy_balance_error": float(abs(history["energy_balance_error"][-1])),
        "stress_mismatch": float(abs(contact - element) / abs(element)) if element != 0.0 else 0.0,
    }


def quality_warnings(history):
    """Messages for every measure of :func:`quality_measures` above its limit (empty: all good)."""
    return [f"{name} = {value:.3g} exceeds {PACKING_LIMITS[name]:g}"
            for name, value in quality_measures(history).items() if not value <= PACKING_LIMITS[name]]


def history_row(output):
    """The :data:`COLUMNS` of one :class:`PackingOutput`."""
    s, e = output.contact_stress, output.element_stress
    internal = output.elastic_energy + output.hourglass_energy + output.plastic_dissipation
    values = (
        output.time, *output.lengths, output.relative_density, output.solid_fraction,
        s[0, 0], s[1, 1], s[2, 2], s[0, 1], s[0, 2], s[1, 2], e[0, 0], e[1, 1], e[2, 2],
        output.kinetic_energy, output.elastic_energy, output.hourglass_energy, output.contact_energy,
        output.plastic_dissipation, output.damping_dissipation, output.external_work,
        output.energy_balance_error, output.hourglass_to_internal,
        output.kinetic_energy / internal if internal > 0.0 else 0.0, output.max_penetration, len(output.pairs),
    )
    return dict(zip(COLUMNS, (float(v) for v in values)))


class _Run:
    """The loop of :meth:`PackingScene.run`: outputs, history rows, contact lists, checkpoints."""

    def __init__(self, scene, directory, resume, checkpoint_every):
        self.scene, self.directory = scene, directory
        self.checkpoint_every = checks.in_range("checkpoint_every", checkpoint_every, 0.0, math.inf, low_open=False)
        self.checkpoint_path = directory / "checkpoint.npz"
        self.sim = scene.simulation()
        self.pairs = {name: [] for name in _PAIR_FIELDS}
        self.elapsed = 0.0
        if resume and self.checkpoint_path.exists():
            self._resume()
            return
        if not resume:
            io.existing_run(directory, "fem_reference")
            if (directory / "history.csv").exists():
                raise ValueError(f"out={str(directory)!r} already holds a run; resume it or pick a new directory")
            io.write_run_json(directory, "fem_reference.packing", scene.parameters())
            p = scene.packing
            io.atomic_savez(directory / "packing.npz", centres=p.centres, radii=p.radii, lengths=p.lengths)
        self.history = io.History(directory, COLUMNS)
        self.history.truncate(0)
        self.next_output = 1

    def _resume(self):
        state = io.load_npz(self.checkpoint_path)
        self.sim.load_state(state)
        self.history = io.History(self.directory, COLUMNS, resume=True)
        self.history.truncate(int(state["rows"]))
        self.next_output = int(state["next_output"])
        self.elapsed = float(state["elapsed"])
        offsets = state["pair_offsets"]
        for name in _PAIR_FIELDS:
            flat = state[name]
            self.pairs[name] = [flat[offsets[r]:offsets[r + 1]] for r in range(len(offsets) - 1)]

    def _pair_arrays(self):
        counts = [len(rows) for rows in self.pairs["pairs"]]
        arrays = {"offsets": np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)}
        for name in _PAIR_FIELDS:
            rows = self.pairs[name]
            arrays[name] = np.concatenate(rows) if rows else np.zeros((0,))
        return arrays

    def _checkpoint(self, elapsed):
        pairs = self._pair_arrays()
        offsets = pairs.pop("offsets")
        io.atomic_savez(self.checkpoint_path, **self.sim.state(), rows=np.array(len(self.history)),
                        next_output=np.array(self.next_output), elapsed=np.array(elapsed),
                        pair_offsets=offsets, **pairs)
        io.atomic_savez(self.directory / "contacts.npz", offsets=offsets, **pairs)
        self.history.save()

    def execute(self):
        scene, sim = self.scene, self.sim
        end, outputs = scene.cell.duration, scene.options["outputs"]
        started = last = wall_clock.perf_counter()
        status, flagged = "interrupted", []
        try:
            while self.next_output <= outputs:
                target = end * self.next_output / outputs
                steps = max(1, math.ceil((target - sim.time) / sim.planned_time_step() - 1e-9))
                output = sim.advance(steps)
                self.history.append(history_row(output))
                for name in _PAIR_FIELDS:
                    self.pairs[name].append(getattr(output, name))
                self.next_output += 1
                now = wall_clock.perf_counter()
                if now - last >= self.checkpoint_every:
                    self._checkpoint(self.elapsed + now - started)
                    last = now
            status = "finished"
            self._checkpoint(self.elapsed + wall_clock.perf_counter() - started)
            flagged = quality_warnings(self.history.as_arrays())
        except Exception as error:
            status = f"failed: {error}"
            raise
        finally:
            record_outcome(self.directory, self.history, status, sim.step,
                           self.elapsed + wall_clock.perf_counter() - started, flagged)
        for message in flagged:
            warnings.warn(f"{self.directory}: {message}", QualityWarning, stacklevel=3)
        return self.history.as_arrays()
