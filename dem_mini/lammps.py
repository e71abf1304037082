"""Run a dem_mini experiment in LAMMPS: the same packing, law, protocol, damping and time step.

``packing -> law -> lammps.compress(...) -> history``::

    from dem_contact import FrenningLaw, tabulate
    from dem_mini import lammps, random_packing

    packing = random_packing(n=2000, radius=50e-6, density=0.6, seed=1, polydispersity=0.1)
    law = tabulate(FrenningLaw(E=10e9, nu=0.3, yield_stress=200e6, radius=50e-6))
    history = lammps.compress(packing, law, 0.95, "run_lammps", rate=1000.0, ranks=2,
                              particle_density=1500.0, dt=5e-9)

The input it writes (``out/in.lammps``): ``units si``, ``atom_style sphere``, a periodic box
``[0, l_k)`` from the packing (``out/data.packing``), the densecontact plug-in with the law's pair
style and law file (:mod:`dem_contact.lammps`; built on first use), a size-aware neighbour list
with dem_mini's skin (``skin_fraction`` x mean diameter), ``fix nve``, dem_mini's Cundall local
damping (the plug-in's ``fix dc/damping``: the same rule and coefficient, default 0.7), a fixed
time step, and per stage:

- :class:`~dem_mini.Compression` with ``rate`` or ``rates``: ``fix deform 1 x trate -r_x ... remap x``
  (the cell length obeys dl/dt = -rate l, as in dem_mini), for as many steps as reach
  ``to_density`` (evaluated by LAMMPS at the start of the stage), ``max_steps`` or ``max_time``,
  stopped early by ``fix halt`` at ``to_pressure``;
- :class:`~dem_mini.Hold`: a fixed cell until the unbalanced-force ratio is below its threshold
  (``fix halt``, checked every ``control_interval`` steps), or ``max_steps``/``max_time``.

Constant-inertial-number compressions and pressure control are dem_mini's own feedback loops and
are refused here (give ``rate``), as are friction and viscous damping. The one difference that
remains between the engines: LAMMPS deforms the cell after the force pass of a step, dem_mini
before it, so LAMMPS's forces lag the cell by one step (3 rate dt in volume; ~1e-3 of the pressure
in the agreement study).

The history (``out/history.csv``/``.npz``, one row every ``history_interval`` steps and at the end
of every stage, parsed from ``out/log.lammps``, which LAMMPS writes as it goes) has the columns of
:data:`LAMMPS_COLUMNS`, named and defined as in :data:`dem_mini.HISTORY_COLUMNS`.
"""

import math
import tempfile
from pathlib import Path

import numpy as np

from dem_contact import lammps as plugin_tools
from densecontact import DivergenceError, checks
from densecontact.io import History, read_history, read_run_json, write_run_json

from .lammps_io import read_lammps_packing, write_lammps_data
from .packing import Packing
from .protocols import Compression, Hold

LAMMPS_COLUMNS = (
    "time", "step", "dt", "relative_density", "volumetric_strain", "strain_xx", "strain_yy",
    "strain_zz", "strain_rate_xx", "strain_rate_yy", "strain_rate_zz", "pressure", "stress_xx",
    "stress_yy", "stress_zz", "stress_xy", "stress_yz", "stress_xz", "coordination",
    "kinetic_energy", "unbalanced_force_ratio", "inertial_number",
)
"""History columns of a LAMMPS run (meaning and units: :data:`dem_mini.HISTORY_COLUMNS`), plus
``mean_req_ratio`` and ``min_req_ratio`` for the per-particle Frenning law. The stress is LAMMPS's
pressure tensor (virial plus kinetic term of the fluctuation velocities, compression positive)."""

_THERMO = ("step", "dt", "time", "vol", "lx", "ly", "lz", "c_dc_stress[1]", "c_dc_stress[2]",
           "c_dc_stress[3]", "c_dc_stress[4]", "c_dc_stress[5]", "c_dc_stress[6]", "c_dc_ke",
           "c_dc_contacts", "v_dc_unbalanced")
_REQ_THERMO = ("c_dc_req_mean", "c_dc_req_min")
_DIVERGENCE = ("Lost atoms", "beyond the range", "non-finite", "Out of range atoms")
_UNBOUNDED_STEPS = 10**9
CHECKPOINTS = ("checkpoint.a.restart", "checkpoint.b.restart")
"""The two LAMMPS restart files a run writes in turn (one is always complete)."""


def _supported(settings):
    """``settings`` as a dict; ``ValueError`` for names the runner does not know or cannot mirror."""
    settings = dict(settings)
    known = {"particle_density", "local_damping", "viscous_damping", "friction", "tangential_ratio",
             "dt", "dt_safety", "skin_fraction"}
    unknown = sorted(set(settings) - known)
    if unknown:
        raise ValueError(f"unknown settings {unknown}; the LAMMPS runner takes {sorted(known)}")
    if settings.get("friction", 0.0) != 0.0 or settings.get("viscous_damping", 0.0) != 0.0:
        raise ValueError("friction and viscous_damping must be 0: the LAMMPS plug-in has normal "
                         "forces only")
    return settings


def _settings(packing, law, settings):
    """dem_mini's simulation settings, checked, with the unsupported ones refused."""
    settings = _supported(settings)
    out = {
        "particle_density": checks.positive("particle_density", settings.get("particle_density", 1000.0)),
        "local_damping": checks.in_range("local_damping", settings.get("local_damping", 0.7), 0.0, 1.0,
                                         low_open=False),
        "skin_fraction": checks.in_range("skin_fraction", settings.get("skin_fraction", 0.1), 0.0, 1.0,
                                         high_open=False),
    }
    if settings.get("dt") is None:
        from .simulation import Simulation  # numba kernels only when dem_mini must choose dt

        kept = {k: v for k, v in settings.items() if k in ("particle_density", "dt_safety", "skin_fraction")}
        out["dt"] = Simulation(packing, law, **kept).dt
    else:
        out["dt"] = checks.positive("dt", settings["dt"])
    return out


def _stage_rates(stage):
    if isinstance(stage, Hold):
        return np.zeros(3)
    if not isinstance(stage, Compression):
        raise ValueError(f"the LAMMPS runner runs Compression and Hold stages, got {type(stage).__name__}")
    if stage.inertial_number is not None:
        raise ValueError("a constant-inertial-number compression is dem_mini's feedback loop; give the "
                         "LAMMPS runner a Compression with rate= or rates=")
    return np.array(stage.rates) if stage.rates is not None else np.full(3, stage.rate)


def _stage_commands(stage, index, solid_volume, dt, control_interval, done=0):
    """The input lines of one stage of which ``done`` steps have run: deformation, stop conditions, ``run``."""
    rates = _stage_rates(stage)
    lines = [f"# stage {index}: {stage.describe()}" + (f", resumed after {done} steps" if done else "")]
    limits = []
    if stage.max_steps is not None:
        limits.append(str(max(stage.max_steps - done, 0)))
    if stage.max_time is not None:
        limits.append(str(max(math.ceil(stage.max_time / dt) - done, 0)))
    if isinstance(stage, Compression):
        axes = " ".join(f"{axis} trate {-rate:.17g}" for axis, rate in zip("xyz", rates) if rate != 0.0)
        lines.append(f"fix dc_deform all deform 1 {axes} remap x")
        if stage.to_density is not None:
            total = float(np.sum(rates))
            if total <= 0.0:
                raise ValueError("to_density needs a compressive volumetric rate (sum of rates > 0)")
            remaining = f"ln({stage.to_density:.17g}*vol/{solid_volume:.17g})/({total:.17g}*dt)"
            limits.append(f"ternary({remaining}>0,ceil({remaining}),0)")
        if stage.to_pressure is not None:
            lines.append(f"fix dc_halt all halt {control_interval} v_dc_pressure >= "
                         f"{stage.to_pressure:.17g} error continue message no")
    else:
        lines.append(f"fix dc_halt all halt {control_interval} v_dc_unbalanced <= "
                     f"{stage.unbalanced_force_ratio:.17g} error continue message no")
    steps = str(_UNBOUNDED_STEPS)
    for limit in limits:
        steps = f"ternary({limit}<{steps},{limit},{steps})"
    lines.append(f"run $({steps})")
    lines += [f"unfix {name}" for name in ("dc_deform", "dc_halt") if f"fix {name} " in "\n".join(lines)]
    return lines


def lammps_input(packing, law, stages, plugin, *, dt, particle_density=1000.0, local_damping=0.7,
                 skin_fraction=0.1, history_interval=1000, control_interval=50, checkpoint_interval=0,
                 data_file="data.packing", law_file="law.dclaw", restart_file=None, first_stage=0, steps_done=0):
    """The LAMMPS input of the experiment (text), for the files ``data_file`` and ``law_file``.

    Parameters are those of :func:`run`; ``plugin`` is the path of ``densecontactplugin.so``. With
    ``checkpoint_interval`` > 0 LAMMPS writes a restart file every that many steps, alternately
    :data:`CHECKPOINTS`; with ``restart_file`` the input continues from it, at stage
    ``first_stage`` of which ``steps_done`` steps have run.
    """
    style = plugin_tools.pair_style(law)
    stages = list(stages)
    skin = skin_fraction * 2.0 * float(np.mean(packing.radii))
    solid_volume = float(np.sum(4.0 / 3.0 * np.pi * packing.radii**3))
    thermo = list(_THERMO)
    lines = ["# dem_mini experiment in LAMMPS, written by dem_mini.lammps", "units si", "atom_modify map array"]
    if restart_file is None:
        lines += ["atom_style sphere", "boundary p p p", "newton on", f"read_data {data_file}"]
    else:  # atoms, velocities, cell, step, time and d_req (with its fix, below) from the restart file
        lines += ["newton on", f"read_restart {restart_file}"]
    lines.append(f"plugin load {plugin}")
    if law.uses_equivalent_radius:
        lines.append("fix dc_req all property/atom d_req ghost yes")
        if restart_file is None:
            lines += ["variable dc_radius atom radius", "set group all d_req v_dc_radius"]
        lines += ["variable dc_req_ratio atom d_req/radius",
                  "compute dc_req_mean all reduce ave v_dc_req_ratio",
                  "compute dc_req_min all reduce min v_dc_req_ratio"]
        thermo += _REQ_THERMO
    lines += [
        f"pair_style {style}",
        f"pair_coeff * * {law_file}",
        f"neighbor {skin:.17g} bin",
        "neigh_modify delay 0 every 1 check yes",
        f"timestep {dt:.17g}",
        "fix dc_nve all nve",
        "fix dc_contact_force all store/force",  # before damping: the undamped net force
    ]
    if local_damping > 0.0:
        lines.append(f"fix dc_damping all dc/damping {local_damping:.17g}")
    lines += [
        "compute dc_stress all pressure thermo_temp",
        "compute dc_ke all ke",
        "compute dc_contact_atom all contact/atom",
        "compute dc_contacts all reduce sum c_dc_contact_atom",
        "variable dc_pressure equal (c_dc_stress[1]+c_dc_stress[2]+c_dc_stress[3])/3.0",
        "variable dc_net_force atom sqrt(f_dc_contact_force[1]^2+f_dc_contact_force[2]^2+"
        "f_dc_contact_force[3]^2)",
        "compute dc_net_mean all reduce ave v_dc_net_force",
        "compute dc_pairs all pair/local force cutoff radius",
        "compute dc_pair_mean all reduce ave c_dc_pairs inputs local",
        "variable dc_unbalanced equal c_dc_net_mean/(c_dc_pair_mean+1.0e-300)",
        f"thermo_style custom {' '.join(thermo)}",
        "thermo_modify format float %.17g norm no flush yes lost error",
        f"thermo {history_interval}",
    ]
    if checkpoint_interval:
        lines.append(f"restart {checkpoint_interval} {' '.join(CHECKPOINTS)}")
    for index in range(first_stage, len(stages)):
        done = steps_done if index == first_stage else 0
        lines += _stage_commands(stages[index], index, solid_volume, dt, control_interval, done)
    lines.append("write_data final.data")
    return "\n".join(lines) + "\n"


def _thermo_blocks(log_path):
    """The thermo blocks of a LAMMPS log, one list of rows (dicts) per ``run``."""
    blocks, header = [], None
    for line in Path(log_path).read_text().splitlines():
        fields = line.split()
        if fields[:1] == ["Step"]:
            header, rows = fields, []
            blocks.append(rows)
        elif header is not None and line.startswith("Loop time"):
            header = None
        elif header is not None and len(fields) == len(header):
            try:
                rows.append(dict(zip(header, map(float, fields))))
            except ValueError:
                continue
    return blocks


def _history_row(entry, rates, packing, scales, particle_density):
    """One history row from one thermo row of a stage with strain ``rates``."""
    solid_volume, diameter = scales
    strain = -np.log(np.array([entry["Lx"], entry["Ly"], entry["Lz"]]) / packing.lengths)
    stress = [entry[f"c_dc_stress[{k}]"] for k in range(1, 7)]
    pressure = sum(stress[:3]) / 3.0
    rate = float(np.max(np.abs(rates)))
    inertial = 0.0 if rate == 0.0 else (math.inf if pressure <= 0.0 else
                                        rate * diameter * math.sqrt(particle_density / pressure))
    unbalanced = entry["v_dc_unbalanced"]
    row = {
        "time": entry["Time"], "step": int(entry["Step"]), "dt": entry["Dt"],
        "relative_density": solid_volume / entry["Volume"],
        "volumetric_strain": float(strain.sum()),
        "pressure": pressure,
        "stress_xx": stress[0], "stress_yy": stress[1], "stress_zz": stress[2],
        "stress_xy": stress[3], "stress_xz": stress[4], "stress_yz": stress[5],
        "coordination": entry["c_dc_contacts"] / packing.n,
        "kinetic_energy": entry["c_dc_ke"],
        "unbalanced_force_ratio": math.inf if unbalanced > 1e290 else unbalanced,
        "inertial_number": inertial,
    }
    for k, axis in enumerate("xyz"):
        row[f"strain_{axis}{axis}"] = float(strain[k])
        row[f"strain_rate_{axis}{axis}"] = float(rates[k])
    if "c_dc_req_mean" in entry:
        row["mean_req_ratio"] = entry["c_dc_req_mean"]
        row["min_req_ratio"] = entry["c_dc_req_min"]
    return row


def history_from_log(log_path, packing, stages, particle_density):
    """The history of a LAMMPS run from its log (also from the log of an interrupted run).

    Returns a dict of arrays with the columns of :data:`LAMMPS_COLUMNS` (and the R_eq columns if
    the log has them).
    """
    return history_from_logs([(log_path, 0, None)], packing, stages, particle_density)


def history_from_logs(segments, packing, stages, particle_density):
    """The history of a run continued from checkpoints, from the logs of its segments.

    ``segments``: ``(log_path, first_stage, up_to_step)`` per LAMMPS process in order; a segment's
    rows after ``up_to_step`` (``None``: all) were run again by the next one from a checkpoint.
    """
    scales = (float(np.sum(4.0 / 3.0 * np.pi * packing.radii**3)), 2.0 * float(np.mean(packing.radii)))
    rows, seen = [], set()
    for log_path, first, last in segments:
        for stage, block in zip(stages[first:], _thermo_blocks(log_path)):
            for entry in block:
                step = int(entry["Step"])
                if step not in seen and (last is None or step <= last):
                    seen.add(step)
                    rows.append(_history_row(entry, _stage_rates(stage), packing, scales, particle_density))
    columns = [c for c in LAMMPS_COLUMNS] + [c for c in ("mean_req_ratio", "min_req_ratio") if rows and c in rows[0]]
    return {name: np.array([row[name] for row in rows], dtype=np.float64) for name in columns}


def run(packing, law, stages, out=None, *, ranks=1, settings=None, history_interval=1000,
        control_interval=50, checkpoint_interval=None, plugin=None, resume=False, timeout=None):
    """Run ``stages`` on ``packing`` under ``law`` in LAMMPS on ``ranks`` MPI ranks.

    Parameters
    ----------
    packing : Packing
        Start state.
    law : dem_contact.ContactLaw
        A law the plug-in provides (:data:`dem_contact.lammps.PAIR_STYLES`).
    stages : sequence
        :class:`~dem_mini.Compression` (``rate``/``rates``) and :class:`~dem_mini.Hold` stages.
    out : path, optional
        Run directory (a temporary one, deleted on return, if omitted).
    ranks : int
        MPI ranks (``mpirun -np ranks lmp``), >= 1.
    settings : dict
        dem_mini's ``particle_density``, ``local_damping``, ``skin_fraction`` and ``dt`` (default:
        the time step dem_mini starts with, ``Simulation(packing, law, **settings).dt``; pass the
        same ``dt`` to dem_mini to compare like for like). ``friction`` and ``viscous_damping``
        must be 0.
    history_interval, control_interval : int
        Steps between history rows, and between checks of ``fix halt`` stop conditions.
    checkpoint_interval : int, optional
        Steps between LAMMPS restart files (:data:`CHECKPOINTS`, written alternately, so one is
        always complete); default 10 history rows, 0 for none.
    plugin : path, optional
        A built ``densecontactplugin.so`` (default: :func:`dem_contact.lammps.build_plugin`).
    resume : bool
        Continue the run in ``out``: a finished run returns its history; an interrupted one goes on
        from its latest readable checkpoint with the settings it started with (or starts again if
        it has none). The continued trajectory is not bit-identical: LAMMPS rebuilds its
        neighbour lists, so sums run in another order.
    timeout : float, optional
        Seconds before the LAMMPS processes are stopped.

    Returns
    -------
    dict of ndarray
        The history; the final configuration is in ``out/final_packing.npz``.
    """
    if not isinstance(packing, Packing):
        raise ValueError(f"packing must be a dem_mini.Packing, got {type(packing).__name__}")
    ranks, history_interval, control_interval = (checks.integer(name, value, low=1) for name, value in (
        ("ranks", ranks), ("history_interval", history_interval), ("control_interval", control_interval)))
    checkpoint_interval = (10 * history_interval if checkpoint_interval is None
                           else checks.integer("checkpoint_interval", checkpoint_interval, low=0))
    stages = [stage for stage in stages if _stage_rates(stage) is not None]  # refuses what LAMMPS cannot run
    if not stages:
        raise ValueError("stages must hold at least one protocol stage")
    plugin_tools.pair_style(law)
    _supported(settings or {})  # refused before any plug-in build
    if out is None:
        with tempfile.TemporaryDirectory(prefix="dem_mini-lammps-") as tmp:
            return run(packing, law, stages, tmp, ranks=ranks, settings=settings, history_interval=history_interval,
                       control_interval=control_interval, checkpoint_interval=checkpoint_interval,
                       plugin=plugin, timeout=timeout)
    out = Path(out)
    record = read_run_json(out)["parameters"] if resume and (out / "run.json").exists() else None
    if record is not None and record["complete"]:
        return read_history(out)
    plugin = Path(plugin) if plugin is not None else plugin_tools.build_plugin()
    checkpoint = None if record is None else _latest_checkpoint(out)
    if checkpoint is None:
        chosen = _settings(packing, law, settings or {})
        segments, first_stage, done, restart_file = [], 0, 0, None
        out.mkdir(parents=True, exist_ok=True)
        for stale in (*CHECKPOINTS, "history.csv", "history.npz", "final_packing.npz", "final.data"):
            (out / stale).unlink(missing_ok=True)
        write_lammps_data(out / "data.packing", packing, chosen["particle_density"])
        packing.save(out / "initial_packing.npz")
        plugin_tools.write_law_file(out / "law.dclaw", law)
    else:
        chosen, (restart_file, step) = record["settings"], checkpoint
        segments = [{**segment, "up_to": step if segment["up_to"] is None else min(segment["up_to"], step)}
                    for segment in record["segments"]]
        first_stage, done = _resume_point(out, segments, step)
    suffix = f".resume{len(segments)}" if segments else ""
    segments.append({"log": f"log{suffix}.lammps", "first_stage": first_stage, "steps_done": done, "up_to": None})
    text = lammps_input(packing, law, stages, plugin, history_interval=history_interval,
                        control_interval=control_interval, checkpoint_interval=checkpoint_interval,
                        restart_file=restart_file, first_stage=first_stage, steps_done=done, **chosen)
    parameters = {"n": packing.n, "law": law.name, "law_class": type(law).__name__,
                  "law_params": law.params, "pair_style": plugin_tools.pair_style(law), "ranks": ranks,
                  "settings": chosen, "stages": [s.describe() for s in stages],
                  "history_interval": history_interval, "control_interval": control_interval,
                  "checkpoint_interval": checkpoint_interval, "plugin": str(plugin), "segments": segments,
                  "complete": False}
    write_run_json(out, "dem_mini.lammps", parameters)

    def history():
        logs = [(out / g["log"], g["first_stage"], g["up_to"]) for g in segments if (out / g["log"]).exists()]
        return history_from_logs(logs, packing, stages, chosen["particle_density"])

    try:
        plugin_tools.run_lammps(text, out, ranks=ranks, timeout=timeout, name=f"in{suffix}.lammps",
                                log=segments[-1]["log"])
    except plugin_tools.LammpsError as error:
        partial = history()
        _save_history(out, partial)
        if any(marker in str(error) for marker in _DIVERGENCE):
            step = int(partial["step"][-1]) if partial["step"].size else None
            time = float(partial["time"][-1]) if partial["time"].size else None
            raise DivergenceError(f"LAMMPS: {error}", step, time) from None
        raise
    result = history()
    _save_history(out, result)
    read_lammps_packing(out / "final.data").save(out / "final_packing.npz")
    write_run_json(out, "dem_mini.lammps", {**parameters, "complete": True})
    return result


def _latest_checkpoint(out):
    """(file name, step) of the newest restart file LAMMPS can read in ``out``, or ``None``."""
    found = []
    for name in CHECKPOINTS:
        if (out / name).exists():
            try:
                screen = plugin_tools.run_lammps(f"units si\nread_restart {name}\nprint \"DC_STEP $(step)\"\n",
                                                 out, name="in.checkpoint.lammps", log="log.checkpoint.lammps")
            except plugin_tools.LammpsError:  # written when the run was killed
                continue
            found.append((int(screen.split("DC_STEP ")[-1].split()[0]), name))
    return (max(found)[1], max(found)[0]) if found else None


def _resume_point(out, segments, step):
    """(stage, steps of it done) at ``step``, from the last thermo block that started at or before
    it (the first block of a resumed segment continues a stage that had ``steps_done`` steps)."""
    point = (0, step)
    for segment in segments:
        if not (out / segment["log"]).exists():
            continue
        for offset, block in enumerate(_thermo_blocks(out / segment["log"])):
            start = int(block[0]["Step"]) if block else None
            if start is not None and start <= min(step, segment["up_to"]):
                earlier = segment["steps_done"] if offset == 0 else 0
                point = (segment["first_stage"] + offset, step - start + earlier)
    return point


def _save_history(out, history):
    columns = list(history)
    if not columns:
        return
    record = History(out, columns)
    for k in range(history["step"].size):
        record.append({name: history[name][k] for name in columns})
    record.save()


def compress(packing, law, to_density, out=None, *, rate, ranks=1, hold_steps=None, **settings):
    """Isotropic compression at the constant true strain ``rate`` [1/s] to ``to_density`` in LAMMPS.

    Then, with ``hold_steps``, a fixed cell for that many steps. ``settings`` are those of
    :func:`run` (``particle_density``, ``local_damping``, ``skin_fraction``, ``dt``) and its
    keywords (``history_interval``, ``control_interval``, ``checkpoint_interval``, ``plugin``,
    ``resume``, ``timeout``).
    """
    to_density = checks.positive("to_density", to_density)
    if to_density <= packing.relative_density:
        raise ValueError(f"to_density must be > the packing's relative density "
                         f"{packing.relative_density:.6g}, got {to_density!r}")
    stages = [Compression(to_density=to_density, rate=rate)]
    if hold_steps is not None:
        stages.append(Hold(max_steps=hold_steps))
    keys = {"history_interval", "control_interval", "checkpoint_interval", "plugin", "resume", "timeout"}
    options = {k: settings.pop(k) for k in list(settings) if k in keys}
    return run(packing, law, stages, out, ranks=ranks, settings=settings, **options)


__all__ = ["CHECKPOINTS", "LAMMPS_COLUMNS", "compress", "history_from_log", "history_from_logs",
           "lammps_input", "run"]
