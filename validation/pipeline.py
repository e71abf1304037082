"""The main job: every validation stage in order, timed, into one report.

``run_validation(mode="quick")`` runs, with progress lines on standard output,

1. **FEM runs** made here: the eight hydrostatic octants at a coarse level (quick: n = 6), one
   octant with ``.vtu`` frames for the snapshots (quick: n = 8), and the triaxial paths the
   dataset lacks; in ``full`` mode the hydrostatic cases at n = 12, 16, 24 and the triaxial paths
   at n = 16, from which the reference curves and Richardson tables are rebuilt here
   (:mod:`validation.rebuilt_dataset`) instead of read from the committed dataset;
2. **LAMMPS's MDR model** (:mod:`validation.mdr`) on the same single-particle scenes as every
   comparison below, first, so that its rows and curves stand beside ours in every table and
   figure (skipped with a note where LAMMPS is not installed);
3. **hydrostatic comparison** (:mod:`validation.hydrostatic_comparison`), the **triaxial
   comparison** (:mod:`validation.triaxial_comparison`) and the **lattice comparison**
   (:mod:`validation.lattice_comparison`) on the committed dataset's BCC and FCC cases and its
   added triaxial paths (no mode reruns those);
4. **multi-particle FEM** (:mod:`validation.mpfem_comparison`): every DEM law on the committed
   MPFEM packings' own start state and path; quick mode reads the committed MPFEM runs, ``full``
   reruns them from their own ``run.json`` and start packing (about an hour each);
5. **error against cost** (:mod:`validation.error_vs_cost`), with the DEM compactions;
6. **stability matrix** (:mod:`validation.stability_matrix`);
7. **snapshots** (:mod:`validation.snapshots`);
8. **report**: ``REPORT.md`` and its figures (:mod:`validation.report`).

Runs go into ``work_dir``; each is read back if finished and resumed if interrupted, so a killed
``--full`` run continues where it stopped (default ``runs/validation-full``, relative to the
working directory; ``runs/`` is git-ignored). Quick mode uses a fresh temporary directory unless a
``work_dir`` is given, so that its stage timings are real.
"""

import os
import shutil
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

from .cases import HYDROSTATIC_CASES, TRIAXIAL_PATHS, triaxial_case_name
from .fem_data import DATA_DIR, LOADING_PERIODS, dataset_curve, dataset_histories

PACKAGE_DIR = Path(__file__).resolve().parent
FULL_WORK_DIR = Path("runs") / "validation-full"
"""Default run directory of ``--full`` (relative to the working directory, git-ignored)."""


@dataclass(frozen=True)
class Mode:
    """Resolution of one kind of run of the main job."""

    name: str
    hydrostatic_levels: tuple
    frames_level: int
    triaxial_level: int
    dem: str
    use_dataset: bool
    loading_periods: float | None = None
    """Loading time of the FEM runs [T₁] (None: the scene's default, 30)."""


MODES = {
    "quick": Mode("quick", (6,), 8, 6, "quick", True),
    "full": Mode("full", (12, 16, 24), 24, 16, "full", False, LOADING_PERIODS),
}


@dataclass
class Stages:
    """Wall time of each stage [s], in order, printed as the job goes."""

    log: object = print
    times: dict = field(default_factory=dict)

    def run(self, name, action):
        self.log(f"[{name}] ...")
        started = time.perf_counter()
        result = action()
        self.times[name] = time.perf_counter() - started
        self.log(f"[{name}] done in {self.times[name]:.1f} s")
        return result


def fem_runs(mode, work_dir, log=print):
    """The FEM octants of ``mode``: dict case name -> [FemCurve per level], and the frames run."""
    from .fem_data import quick_hydrostatic

    curves = {}
    for case in HYDROSTATIC_CASES:
        for n in mode.hydrostatic_levels:
            curve = quick_hydrostatic(case, n, work_dir / "fem" / f"{case.name}_n{n}",
                                      loading_periods=mode.loading_periods)
            curves.setdefault(case.name, []).append(curve)
            log(f"  {case.name} n={n}: {curve.wall_time:.1f} s, F(ρ=0.78) = {curve.force[-1]:.1f} N")
    frames_case = HYDROSTATIC_CASES[0]
    frames_dir = work_dir / "fem" / f"{frames_case.name}_n{mode.frames_level}_frames"
    # the scene's default loading time: the snapshots are pictures, not reference data
    frames = quick_hydrostatic(frames_case, mode.frames_level, frames_dir, frames=9)
    if mode.frames_level not in mode.hydrostatic_levels:
        curves[frames_case.name].append(frames)
    log(f"  frames run {frames_case.name} n={mode.frames_level}: {frames.wall_time:.1f} s")
    return curves, (frames_dir, frames)


def reference_data(mode, work_dir, quick_curves, log=print):
    """The directory of the FEM reference data: the committed dataset, or (full) one rebuilt here."""
    if mode.use_dataset:
        return DATA_DIR
    from .rebuilt_dataset import write_reference_data

    return write_reference_data(quick_curves, work_dir / "fem_data", mode, work_dir / "fem", log)


def dataset_status(data_dir):
    """(present, missing) file stems of the hydrostatic and triaxial reference curves."""
    stems = [c.name for c in HYDROSTATIC_CASES] + [triaxial_case_name(path) for path in TRIAXIAL_PATHS]
    stems.append("rigid_plastic_hydrostatic_nu0.30_sy10")
    present = [s for s in stems if dataset_curve(s, data_dir) is not None]
    missing = [s for s in stems if s not in present]
    return present, missing


def run_validation(mode="quick", work_dir=None, report_path=None, log=print):
    """Run every stage and write the report; returns the path of ``REPORT.md``."""
    from . import default_law, error_vs_cost, hydrostatic_comparison, mdr, report, snapshots, stability_matrix
    from . import lattice_comparison, mpfem_comparison, triaxial_comparison
    from .hydrostatic_comparison import hydrostatic_curves

    mode = MODES[mode]
    report_path = Path(report_path) if report_path else PACKAGE_DIR / "REPORT.md"
    figures_dir = report_path.parent / "report"
    figures_dir.mkdir(parents=True, exist_ok=True)
    temporary = None
    if work_dir is None and mode.name == "quick":
        temporary = tempfile.mkdtemp(prefix="densecontact-validation-")
        work_dir = temporary
    elif work_dir is None:
        work_dir = FULL_WORK_DIR
    work_dir = Path(work_dir)
    work_dir.mkdir(parents=True, exist_ok=True)
    log(f"validation ({mode.name}): work directory {work_dir}, report {report_path}; "
        f"load average {os.getloadavg()[0]:.2f}")
    stages = Stages(log)
    load_before = os.getloadavg()
    started = time.perf_counter()
    try:
        quick_curves, frames = stages.run("FEM runs", lambda: fem_runs(mode, work_dir, log))
        data_dir = reference_data(mode, work_dir, quick_curves, log)
        present, missing = dataset_status(data_dir)
        coarse = {name: levels[0] for name, levels in quick_curves.items()}
        curves = hydrostatic_curves(data_dir, fallback=coarse)
        paths = triaxial_comparison.path_histories(data_dir, work_dir / "fem", mode.triaxial_level)
        lattices = dataset_histories(DATA_DIR, "lattice")
        anchor = stages.run("MDR (LAMMPS)", lambda: mdr.comparison(curves, paths, lattices, cache_dir=work_dir / "mdr"))
        if anchor.unavailable:
            log(f"  MDR rows skipped: {anchor.unavailable}")
        hydro = stages.run("hydrostatic comparison", lambda: hydrostatic_comparison.compare(
            curves, figures_dir, data_dir, log=log, mdr_forces=anchor.hydrostatic_forces))
        profile = stages.run("default law: onset profile", lambda: default_law.onset_profile(curves))
        triax = stages.run("triaxial comparison", lambda: triaxial_comparison.compare(
            hydro.calibrations, paths, figures_dir, anchor.triaxial_forces))
        lattice = stages.run("lattice comparison", lambda: lattice_comparison.compare(
            lattices, hydro.calibrations, figures_dir, anchor.lattice_extra()))
        mpfem = stages.run("multi-particle FEM", lambda: mpfem_comparison.compare(
            work_dir / "mpfem", figures_dir, rerun=not mode.use_dataset, log=log))
        hydro.rows.extend(anchor.hydrostatic)
        triax[0].extend(anchor.triaxial)
        hydrostatic_comparison.write_csv(figures_dir / "hydrostatic_errors.csv", hydro.rows)
        hydrostatic_comparison.write_csv(figures_dir / "triaxial_errors.csv", triax[0])
        cost = stages.run("error against cost", lambda: error_vs_cost.study(
            quick_curves, hydro, data_dir, figures_dir, work_dir / "dem", mode.dem, log))
        matrix = stages.run("stability matrix", lambda: stability_matrix.matrix(
            {n: c[0] for n, c in quick_curves.items()}, hydro.calibrations, work_dir / "fem",
            figures_dir, cost[1], n=mode.hydrostatic_levels[0], data_dir=data_dir))
        pictures = stages.run("snapshots", lambda: snapshot_stage(snapshots, frames, cost[1], figures_dir))
        context = report.Context(
            mode=mode.name, data_dir=data_dir, present=present, missing=missing, hydrostatic=hydro,
            triaxial=triax, cost_rows=cost[0], cost_figure=cost[2], matrix=matrix,
            snapshots=pictures, stage_times=stages.times, load_before=load_before,
            total_time=time.perf_counter() - started, figures_dir=figures_dir, onset_profile=profile,
            mdr=anchor, lattice=lattice, mpfem=mpfem)
        path = stages.run("report", lambda: report.write(context, report_path))
    finally:
        if temporary is not None:
            shutil.rmtree(temporary, ignore_errors=True)
    log(f"validation ({mode.name}) finished in {time.perf_counter() - started:.0f} s: {path}")
    return path


def snapshot_stage(snapshots, frames, dem_runs, out_dir):
    """Octant PNGs from the frames run and the packing PNG from the DEM run with frames."""
    from .dem_runs import DEM_CASE

    frames_dir, curve = frames
    paths = snapshots.octant_snapshots(frames_dir, curve.history, out_dir)
    with_frames = [run for run in dem_runs.values() if (run.directory / "frames.pvd").exists()]
    if with_frames:
        paths.append(snapshots.packing_snapshot(with_frames[0].directory, out_dir, DEM_CASE.bulk_modulus))
    return paths

