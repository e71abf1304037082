"""Running protocols with output: history, checkpoints and exact restart, frames, ``run.json``.

A run directory holds ``history.csv``/``history.npz`` (columns below, SI units, one row every
``history_interval`` steps and at the end of every stage), ``checkpoint.npz`` (written atomically
every ``checkpoint_every`` rows, at the end of every stage, and on Ctrl-C or SIGTERM, which then
raise :class:`densecontact.RunInterrupted`), ``final_packing.npz``, ``run.json``,
``stage<k>_contacts.npz`` at the end of stage k = 1, 2, ... (the force-carrying contacts of
:meth:`Simulation.contact_forces`: ``first``, ``second``, ``force``, ``relative_density``), and with
``frames > 0`` a ``frames/*.vtu`` file every ``frames`` rows plus ``frames.pvd``.

Run directories are checked, so that a run never continues or overwrites the wrong thing:

- ``resume=True`` compares the new call with ``run.json`` (law, its class, attributes and
  parameters; the simulation settings; the stages; the history, control and frame intervals; the
  number of force blocks, i.e. threads, that bit-identity needs) and ``initial_packing.npz``, and
  refuses a mismatch with a ``ValueError`` naming what differs. A finished run resumed with the
  same call returns its history; asked for more (another target) it is refused, never answered
  with the old history. Without a checkpoint (a run killed before its first) it starts over; an
  empty directory starts a new run.
- ``resume=False`` refuses a directory that holds a run (a ``checkpoint.npz``) unless
  ``overwrite=True``, which deletes that run's files first.
- A directory of another package's run is refused either way, and so is ``out=""``.
"""

import inspect
import math
import tempfile
from pathlib import Path

import numpy as np

from densecontact import DivergenceError, RunLimitError, checks, io
from densecontact.interrupt import deferred_interrupt
from densecontact.io import History, atomic_savez, load_npz, write_pvd, write_run_json
from densecontact.progress import progress_bar

from . import protocols
from .packing import Packing
from .protocols import Compression, Hold
from .simulation import Simulation, check_law, max_relative_density

HISTORY_COLUMNS = {
    "time": ("s", "simulated time"),
    "step": ("-", "time steps taken"),
    "dt": ("s", "time step in use"),
    "relative_density": ("-", "mass-based relative density sum V_p0 / V_cell (can exceed 1)"),
    "solid_fraction_pair_lens": ("-", "(sum V_p0 - sum of pair-lens overlap volumes) / V_cell; "
                                 "exact until triple overlaps appear (docs/dem.md §4.1)"),
    "volumetric_strain": ("-", "true volumetric strain -ln(V / V_0), compression positive"),
    "strain_xx": ("-", "true strain -ln(l_x / l_x0), compression positive (also _yy, _zz)"),
    "strain_rate_xx": ("1/s", "cell strain rate -dl_x/dt / l_x, compression positive (also _yy, _zz)"),
    "pressure": ("Pa", "mean stress (stress_xx + stress_yy + stress_zz) / 3, compression positive"),
    "stress_xx": ("Pa", "Love-Weber stress (1/V)(sum_c f_c (x) l_c + sum_p m u (x) u), compression "
                  "positive, symmetric part; f_c the force of i on j, l_c = x_j - x_i the periodic "
                  "branch vector (also _yy, _zz, _xy, _yz, _xz)"),
    "coordination": ("-", "2 N_contacts / N (geometric contacts, d < R_i + R_j)"),
    "mechanical_coordination": ("-", "mean contact number of the non-rattlers"),
    "rattler_fraction": ("-", "fraction of particles left with < 4 contacts after iterative removal"),
    "kinetic_energy": ("J", "translational (and rotational) kinetic energy of the fluctuations"),
    "boundary_work": ("J", "work done on the cell, integral of V sum_k sigma_kk rate_k dt "
                      "(trapezoidal over control intervals)"),
    "unbalanced_force_ratio": ("-", "mean |net contact force| / mean |contact force| (inf when no "
                               "contact carries force)"),
    "inertial_number": ("-", "max|rate| d_mean sqrt(rho_s / P)"),
    "max_overlap_ratio": ("-", "largest overlap / mean radius of the pair"),
    "rebuilds": ("-", "neighbour-list rebuilds so far"),
    "mean_req_ratio": ("-", "mean R_eq / R_p0 (laws with an equivalent radius only)"),
    "min_req_ratio": ("-", "smallest R_eq / R_p0 (laws with an equivalent radius only)"),
}
"""History columns: name -> (unit, meaning). ``_yy``/``_zz``/shear variants share their entry."""

_KINETIC_BLOWUP = 10.0
_MAX_STRAIN_PER_STEP = 1e-2
"""Largest cell strain per step a stage may ask for (the inertial-number default is 1e-4)."""
_RUN_FILES = ("checkpoint.npz", "history.csv", "history.npz", "initial_packing.npz", "final_packing.npz",
              "frames.pvd", "run.json")
_NOT_COMPARED = ("checkpoint_every",)
"""run.json parameters a resumed run may change: they do not change the results."""


def compress(packing, law, to_density, out=None, *, inertial_number=1e-3, rate=None,
             hold_unbalanced_force_ratio=None, frames=0, resume=False, overwrite=False, **settings):
    """Isotropic strain-controlled compression of ``packing`` to a relative density.

    Parameters
    ----------
    packing : Packing
        Start state.
    law : dem_contact.ContactLaw
        Contact law.
    to_density : float
        Target mass-based relative density, > the packing's and at most what the law can
        represent (:func:`dem_mini.simulation.max_relative_density`: 1, or 2 for the Frenning laws).
    out : path, optional
        Run directory (a temporary one, deleted on return, if omitted).
    inertial_number : float
        Constant inertial number of the compression (ignored when ``rate`` is given).
    rate : float, optional
        Constant true strain rate per axis [1/s] instead.
    hold_unbalanced_force_ratio : float, optional
        Then hold the cell until the unbalanced-force ratio is below this.
    frames : int
        Write a ``.vtu`` frame every ``frames`` history rows (0: none).
    resume : bool
        Continue the run in ``out`` (module docstring: what is checked).
    overwrite : bool
        Replace a run already in ``out`` (refused otherwise).
    **settings
        :class:`Simulation` settings (``particle_density``, ``local_damping``, ``friction``,
        ``dt`` ...) and :func:`run` intervals (``history_interval``, ``control_interval``,
        ``checkpoint_every``, ``progress``).

    Returns
    -------
    dict of ndarray
        The history, one array per column.
    """
    if not isinstance(packing, Packing):
        raise ValueError(f"packing must be a dem_mini.Packing, got {type(packing).__name__}")
    to_density = checks.positive("to_density", to_density)
    if to_density <= packing.relative_density:
        raise ValueError(f"to_density must be > the packing's relative density "
                         f"{packing.relative_density:.6g}, got {to_density!r}")
    stage = (Compression(to_density=to_density, rate=rate) if rate is not None
             else Compression(to_density=to_density, inertial_number=inertial_number))
    stages = [stage]
    if hold_unbalanced_force_ratio is not None:
        stages.append(Hold(unbalanced_force_ratio=hold_unbalanced_force_ratio))
    run_keys = {"history_interval", "control_interval", "checkpoint_every", "progress"}
    run_options = {k: settings.pop(k) for k in list(settings) if k in run_keys}
    return run(packing, law, stages, out, frames=frames, resume=resume, overwrite=overwrite,
               settings=settings, **run_options)


def run(packing, law, stages, out=None, *, settings=None, control_interval=50,
        history_interval=1000, checkpoint_every=10, frames=0, resume=False, overwrite=False,
        progress=None):
    """Run ``stages`` (protocol objects) on a new :class:`Simulation` and record the history.

    ``history_interval`` must be a multiple of ``control_interval`` (both in steps). Returns the
    history as a dict of arrays; the final configuration is in ``out/final_packing.npz``.
    ``resume`` and ``overwrite``: see the module docstring.

    Raises
    ------
    ValueError
        Bad input, a stage that cannot reach its target, a run directory that cannot be used.
    DivergenceError
        The run diverged (the history so far is kept).
    RunLimitError
        A stage without ``max_steps``/``max_time`` took :data:`dem_mini.protocols.DEFAULT_MAX_STEPS`.
    RunInterrupted
        Ctrl-C or SIGTERM (with ``out`` given): a checkpoint was written, ``resume=True`` continues.
    """
    control_interval = checks.integer("control_interval", control_interval, low=1)
    history_interval = checks.integer("history_interval", history_interval, low=1)
    if history_interval % control_interval:
        raise ValueError(f"history_interval must be a multiple of control_interval "
                         f"({control_interval}), got {history_interval}")
    checkpoint_every = checks.integer("checkpoint_every", checkpoint_every, low=1)
    frames = checks.integer("frames", frames, low=0)
    stages = list(stages)
    if not stages:
        raise ValueError("stages must hold at least one protocol stage")
    for k, stage in enumerate(stages):
        if not isinstance(stage, protocols._Stage):
            raise ValueError(f"stages[{k}] must be a protocol stage (Compression, PressureControl, Hold), "
                             f"got {type(stage).__name__}")
    if settings is not None and not isinstance(settings, dict):
        raise ValueError(f"settings must be a dict of Simulation settings, got {type(settings).__name__}")
    options = (settings or {}, control_interval, history_interval, checkpoint_every, frames, progress)
    if out is None:
        if resume:
            raise ValueError("resume=True needs the run directory out")
        with tempfile.TemporaryDirectory(prefix="dem_mini-") as tmp:
            return _Runner(packing, law, stages, Path(tmp), *options, False, False, False).execute()
    out = io.run_directory(out)
    return _Runner(packing, law, stages, out, *options, resume, overwrite, True).execute()


class _Runner:
    """The control loop of :func:`run` and its bookkeeping (kept in checkpoints)."""

    def __init__(self, packing, law, stages, out, settings, control_interval, history_interval,
                 checkpoint_every, frames, progress, resume, overwrite, interruptible):
        check_law(law)
        _check_targets(stages, law)
        self.sim = Simulation(packing, law, **settings)
        self.stages = stages
        self.out = out
        self.control_interval = control_interval
        self.history_interval = history_interval
        self.checkpoint_every = checkpoint_every
        self.frames = frames
        self.progress = progress
        self.interruptible = interruptible
        self.checkpoint_path = out / "checkpoint.npz"
        self.book = {"stage": 0, "stage_step": 0, "stage_time": 0.0, "boundary_work": 0.0,
                     "energy_scale": 0.0, "rows": 0, "frames_written": 0, "recorded_step": -1}
        self.frame_times = []
        law_scalars = {k: v for k, v in vars(law).items() if isinstance(v, (bool, int, float, str))}
        parameters = {"n": packing.n, "law": law.name, "law_class": type(law).__name__,
                      "law_attributes": law_scalars, "law_params": law.params,
                      "settings": self.sim.settings, "stages": [s.describe() for s in stages],
                      "control_interval": control_interval, "history_interval": history_interval,
                      "checkpoint_every": checkpoint_every, "frames": frames,
                      "force_blocks": self.sim.force_blocks}
        record = io.existing_run(out, "dem_mini.run")
        has_checkpoint = self.checkpoint_path.exists()
        if has_checkpoint and record is None:
            raise ValueError(f"{out} holds a checkpoint.npz but no run.json: not a dem_mini run directory "
                             "(or a damaged one); pick another directory")
        if resume and record is not None:
            self._check_resumable(record["parameters"], parameters, packing, has_checkpoint)
        if not resume and has_checkpoint:
            if not overwrite:
                raise ValueError(f"out={str(out)!r} already holds a run; resume it (resume=True, --resume) or "
                                 "replace it (overwrite=True, --overwrite)")
            _clear_run(out)
        if resume and has_checkpoint:
            self._restore()
        else:
            resume = False
            out.mkdir(parents=True, exist_ok=True)
            packing.save(out / "initial_packing.npz")
            write_run_json(out, "dem_mini.run", parameters)
        self.measured = self._measure()
        if not resume:
            self.book["energy_scale"] = self.measured["kinetic_energy"]
        self.history = History(out, _column_order(self.measured), resume=resume)
        if resume:
            self.history.truncate(self.book["rows"])
        else:
            self._record()

    # -- checkpoints -------------------------------------------------------------------------

    def _checkpoint(self):
        arrays = {f"sim_{k}": v for k, v in self.sim.state().items()}
        arrays.update({f"book_{k}": np.array(v) for k, v in self.book.items()})
        arrays["frame_times"] = np.array(self.frame_times, dtype=np.float64)
        atomic_savez(self.checkpoint_path, **arrays)
        self.history.save()

    def _restore(self):
        data = load_npz(self.checkpoint_path)
        missing = [k for k in [f"book_{key}" for key in self.book] + ["frame_times"] if k not in data]
        if missing:
            raise ValueError(f"{self.checkpoint_path} is not a dem_mini checkpoint (it lacks {', '.join(missing)})")
        try:
            self.sim.restore({k[4:]: v for k, v in data.items() if k.startswith("sim_")})
        except ValueError as error:
            raise ValueError(f"cannot resume from {self.checkpoint_path}: {error}") from None
        for key in self.book:
            self.book[key] = data[f"book_{key}"].item()
        self.frame_times = data["frame_times"].tolist()

    def _check_resumable(self, saved, parameters, packing, has_checkpoint):
        """Refuse to resume a run recorded with other parameters or another initial packing."""
        differences = io.differences(_with_defaults(saved), io.jsonable(parameters), skip=_NOT_COMPARED)
        start = self.out / "initial_packing.npz"
        if not differences and start.exists():
            initial = Packing.load(start)
            if not all(np.array_equal(a, b) for a, b in ((initial.positions, packing.positions),
                                                            (initial.radii, packing.radii),
                                                            (initial.lengths, packing.lengths))):
                differences.append("the initial packing (positions or radii: another seed or packing)")
        if not differences:
            return
        finished = has_checkpoint and _finished(self.checkpoint_path, len(saved.get("stages", [])))
        what = "a finished run is not extended or changed" if finished else "it would mix two runs"
        raise ValueError(
            f"cannot resume {self.out}: the call differs from its run.json in {'; '.join(differences[:6])}"
            f"{' ...' if len(differences) > 6 else ''} ({what}); repeat the recorded parameters, or start "
            "a new run in another directory (or overwrite=True, --overwrite)")

    # -- measurements and records ------------------------------------------------------------

    def _measure(self):
        measured = self.sim.measure()
        measured["boundary_work"] = self.book["boundary_work"]
        return measured

    def _record(self):
        self.history.append(self.measured)
        self.book["rows"] += 1
        self.book["recorded_step"] = self.sim.step
        if self.frames and (self.book["rows"] - 1) % self.frames == 0:
            self._write_frame()
        if self.book["rows"] % self.checkpoint_every == 0:
            self._checkpoint()

    def _write_frame(self):
        from .frames import write_frame  # meshio only when frames are asked for

        index = self.book["frames_written"]
        write_frame(self.out, index, self.sim)
        self.frame_times.append(self.sim.time)
        self.book["frames_written"] += 1
        write_pvd(self.out / "frames.pvd",
                  [(t, f"frames/frame_{k:05d}.vtu") for k, t in enumerate(self.frame_times)])

    # -- control loop ------------------------------------------------------------------------

    def execute(self):
        bar = progress_bar(len(self.stages), "dem_mini", unit="stage", enabled=self.progress)
        bar.update(self.book["stage"])
        try:
            with deferred_interrupt(self.interruptible) as interrupt:
                while self.book["stage"] < len(self.stages):
                    interrupt.stop_if_requested(self._checkpoint, self.out, self.sim.step)
                    stage = self.stages[self.book["stage"]]
                    reason = stage.target_reason(self.sim, self.measured) or stage.limit_reason(
                        self.book["stage_time"], self.book["stage_step"])
                    if reason is not None:
                        self._end_stage()
                        bar.update(1)
                        continue
                    stage.check_state(self.sim, self.measured)
                    if not stage.bounded and self.book["stage_step"] >= protocols.DEFAULT_MAX_STEPS:
                        self._stop_at_bound(stage)
                    self._chunk(stage)
                    bar.set_postfix(D=f"{self.measured['relative_density']:.4f}",
                                    P=f"{self.measured['pressure']:.3g}",
                                    Z=f"{self.measured['coordination']:.2f}")
                self.sim.packing().save(self.out / "final_packing.npz")
                self._checkpoint()
        finally:
            bar.close()
        return self.history.as_arrays()

    def _stop_at_bound(self, stage):
        if self.sim.step != self.book["recorded_step"]:
            self._record()
        self._checkpoint()
        index = self.book["stage"]
        raise RunLimitError(
            f"stage {index + 1} of {len(self.stages)} ({type(stage).__name__}) did not reach its target in "
            f"{protocols.DEFAULT_MAX_STEPS} steps, the default bound (relative density "
            f"{self.measured['relative_density']:.6g}, pressure {self.measured['pressure']:.4g} Pa, "
            f"unbalanced-force ratio {self.measured['unbalanced_force_ratio']:.3g}); the history and a "
            f"checkpoint are in {self.out}; give the stage max_steps or max_time to allow more (a bound "
            "given ends the stage without error)")

    def _end_stage(self):
        if self.sim.step != self.book["recorded_step"]:  # the stage's last state
            self._record()
        first, second, force = self.sim.contact_forces()
        atomic_savez(self.out / f"stage{self.book['stage'] + 1}_contacts.npz", first=first, second=second,
                     force=force, relative_density=np.array(self.sim.relative_density))
        self.book["stage"] += 1
        self.book["stage_step"] = 0
        self.book["stage_time"] = 0.0
        self._checkpoint()

    def _chunk(self, stage):
        sim = self.sim
        sim.rates[:] = stage.strain_rates(sim, self.measured)
        strain_per_step = float(np.max(np.abs(sim.rates))) * sim.dt
        if strain_per_step > _MAX_STRAIN_PER_STEP:
            raise ValueError(
                f"stage {self.book['stage'] + 1} ({type(stage).__name__}): the strain rate "
                f"{float(np.max(np.abs(sim.rates))):.4g} 1/s with the time step {sim.dt:.4g} s strains the cell by "
                f"{strain_per_step:.3g} per step, more than {_MAX_STRAIN_PER_STEP:g}: lower the rate")
        to_control = self.control_interval - sim.step % self.control_interval
        n_steps = stage.steps_allowed(sim, to_control)
        limit = stage.max_steps if stage.bounded else protocols.DEFAULT_MAX_STEPS
        if limit is not None:
            n_steps = min(n_steps, limit - self.book["stage_step"])
        before = self.measured
        before["volume"] = sim.volume
        time_before = sim.time
        sim.advance(n_steps)
        self.book["stage_step"] += n_steps
        self.book["stage_time"] += sim.time - time_before
        self.measured = self._measure()
        self._account_energy(before, sim.time - time_before)
        if sim.step % self.history_interval == 0:
            self._record()

    def _account_energy(self, before, elapsed):
        """Boundary work (trapezoid) and the kinetic-energy blow-up check."""
        sim, now = self.sim, self.measured
        power = 0.0  # trapezoidal mean of V sum_k sigma_kk rate_k over the interval
        for k, axis in enumerate("xyz"):
            name = f"stress_{axis}{axis}"
            power += 0.5 * (before[name] * before["volume"] + now[name] * sim.volume) * sim.rates[k]
        self.book["boundary_work"] += power * elapsed
        now["boundary_work"] = self.book["boundary_work"]
        if not all(math.isfinite(now[k]) for k in ("pressure", "kinetic_energy")):
            raise DivergenceError("non-finite stress or kinetic energy", sim.step, sim.time)
        scale = self.book["energy_scale"] = max(self.book["energy_scale"], sim.contact_energy_scale)
        budget = _KINETIC_BLOWUP * (abs(self.book["boundary_work"]) + scale)
        if now["kinetic_energy"] > budget and now["kinetic_energy"] > 0.0:
            raise DivergenceError(
                f"kinetic energy {now['kinetic_energy']:.3g} J exceeds {_KINETIC_BLOWUP:g}x the "
                f"energy put in (boundary work + contact energy scale = {budget / _KINETIC_BLOWUP:.3g} J)",
                sim.step, sim.time)


def _check_targets(stages, law):
    """Refuse density targets beyond what the law can represent."""
    limit = max_relative_density(law)
    for k, stage in enumerate(stages):
        target = getattr(stage, "to_density", None)
        if target is not None and target > limit:
            raise ValueError(f"stages[{k}].to_density must be <= {limit:g}, the largest relative density the "
                             f"law {law.name!r} can represent (dem_mini.simulation.max_relative_density), "
                             f"got {target!r}")


def _with_defaults(saved):
    """A saved run.json parameter record with the settings it left at their defaults filled in."""
    defaults = {name: p.default for name, p in inspect.signature(Simulation).parameters.items()
                if p.default is not inspect.Parameter.empty}
    return {**saved, "settings": io.jsonable({**defaults, **saved.get("settings", {})})}


def _finished(checkpoint_path, n_stages):
    try:
        return int(load_npz(checkpoint_path)["book_stage"]) >= n_stages
    except (ValueError, KeyError):
        return False


def _clear_run(out):
    """Delete the files of the run in ``out`` (``overwrite=True``), nothing else."""
    for name in _RUN_FILES:
        (out / name).unlink(missing_ok=True)
    for path in [*(out / "frames").glob("frame_*.vtu"), *out.glob("stage*_contacts.npz")]:
        path.unlink()


def _column_order(measured):
    order = []
    for name in HISTORY_COLUMNS:
        if name in measured:
            order.append(name)
        if name in ("strain_xx", "strain_rate_xx"):
            order += [name[:-2] + "yy", name[:-2] + "zz"]
        if name == "stress_xx":
            order += ["stress_yy", "stress_zz", "stress_xy", "stress_yz", "stress_xz"]
    missing = [k for k in measured if k not in order]
    if missing:
        raise RuntimeError(f"undocumented history columns {missing}")
    return order
