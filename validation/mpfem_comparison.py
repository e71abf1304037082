"""The DEM laws against the multi-particle FEM: the same packing along the same strain path.

**Data** (``validation/data/mpfem/<case>/``, written by :func:`write_dataset` from
``python -m fem_reference packing`` run directories, the command of each in ``index.csv``): the
FEM's ``run.json``, ``outcome.json``, ``history.csv``, ``packing.npz`` (the start packing) and
``contacts.npz`` (per history row the contact pairs, their periodic images, forces and areas;
docs/fem.md §7.6). A case is a jammed, rattler-free 16-sphere packing
(:func:`dem_mini.jamming.jammed_packing`, 10 % polydispersity) compressed hydrostatically or in a
closed die (L_x only) to D = 0.95, ν = 0.3, σy = 100 MPa, E = 10 GPa.

**DEM twin** (:func:`dem_run`). dem_mini starts from the FEM's packing with each radius scaled to
the discrete sphere's volume, R_h0 = s R_p0 (:func:`validation.fem_data.discrete_radius_scale`;
the convention of every comparison with the octants, so that D of the DEM equals D of the FEM at
every cell volume), tiled 2 × 2 × 2 (the 16-sphere cell is narrower than twice dem_mini's
neighbour reach at D = 0.95; :meth:`dem_mini.Packing.tiled`: copies stay identical), and follows
the FEM's path at the constant strain rate :data:`DEM_RATE` (quasi-static:
:func:`rate_check`) in three stages that end at :data:`FORCE_DENSITIES`, where the per-contact
forces are written (``stage<k>_contacts.npz``).

**Measures** (:func:`stress_rows`). The mean stress p = −tr σ / 3 of the FEM's contact virial and
of the DEM at equal D on the rows with D ∈ :data:`STRESS_WINDOW`: median and largest
|p_DEM/p_FEM − 1|, and the same over :data:`DENSE_WINDOW`; for the closed die also the axial stress σ_a = −σ_xx, the lateral
σ_l = −(σ_yy + σ_zz)/2 and the largest |K_DEM − K_FEM| of K = σ_l/σ_a. The goal (issue 25): mean
stress within 10 %, K within 0.1. :func:`force_rows`: per case and D ∈ :data:`FORCE_DENSITIES` the
number of force-carrying contacts per particle, the mean contact force and its coefficient of
variation, FEM against DEM.

``python -m validation.mpfem_comparison`` prints the tables; the main job puts them in REPORT.md.
"""

import argparse
import csv
import json
import math
import shutil
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from densecontact import io

from .candidates import DEFAULT_LAW
from .fem_data import discrete_radius_scale

DATA_DIR = Path(__file__).resolve().parent / "data" / "mpfem"
"""The committed multi-particle FEM runs, one directory per case."""
CASES = ("s2_hydrostatic", "s6_hydrostatic", "s2_closed_die", "s6_closed_die")
"""Cases of the dataset: seed of the jammed packing and strain path."""
STRESS_WINDOW = (0.7, 0.95)
"""Relative densities over which the stresses are compared (below 0.7 the stresses of a 16-sphere
cell are a few contacts' worth and the DEM's start gaps, R_p0 − R_h0, still matter)."""
DENSE_WINDOW = (0.85, 0.95)
"""The dense end of :data:`STRESS_WINDOW`, reported on its own."""
FORCE_DENSITIES = (0.85, 0.9, 0.95)
"""Relative densities of the per-contact force comparison."""
MEAN_STRESS_GOAL = 0.10
RATIO_GOAL = 0.1
PARTICLE_STATE = "particle-state law"
DEM_RATE = 200.0
"""Strain rate of the DEM compactions [1/s] (true rate on the compressed axes)."""
TILES = (2, 2, 2)
PARTICLE_DENSITY = 1000.0
"""Solid density of the FEM material [kg/m³]."""
FILES = ("run.json", "outcome.json", "history.csv", "packing.npz", "contacts.npz")


@dataclass(frozen=True)
class MpfemCase:
    """One committed MPFEM run: its history (arrays), start packing, path, mesh level, material."""

    name: str
    history: dict
    parameters: dict
    centres: np.ndarray
    radii: np.ndarray
    lengths: np.ndarray
    contacts: dict
    wall_time: float

    @property
    def path(self):
        return self.parameters["path"]

    @property
    def material(self):
        return self.parameters["material"]

    @property
    def level(self):
        return int(self.parameters["mesh"]["n"])


def load_case(name, data_dir=DATA_DIR):
    """The case ``name`` of the dataset in ``data_dir`` (``None`` if it is not there)."""
    directory = Path(data_dir) / name
    if not (directory / "history.csv").exists():
        return None
    packing = io.load_npz(directory / "packing.npz")
    outcome = json.loads((directory / "outcome.json").read_text())
    return MpfemCase(name, io.read_history(directory), io.read_run_json(directory)["parameters"],
                     packing["centres"], packing["radii"], packing["lengths"],
                     dict(io.load_npz(directory / "contacts.npz")), float(outcome["wall_time_seconds"]))


def load_cases(data_dir=DATA_DIR):
    """Every case of :data:`CASES` present in ``data_dir``, by name."""
    cases = {name: load_case(name, data_dir) for name in CASES}
    return {name: case for name, case in cases.items() if case is not None}


def write_dataset(run_dirs, data_dir=DATA_DIR, commands=None):
    """Copy the files of FEM run directories (dict case → directory) into the dataset and write
    ``index.csv`` (case, mesh level, steps, final D, status, wall time, warnings, command). Every
    run must have finished."""
    data_dir = Path(data_dir)
    rows = []
    for name, directory in run_dirs.items():
        directory = Path(directory)
        outcome = json.loads((directory / "outcome.json").read_text())
        if outcome["status"] != "finished":
            raise ValueError(f"{directory} is not a finished run (status {outcome['status']!r})")
        target = data_dir / name
        target.mkdir(parents=True, exist_ok=True)
        for file in FILES:
            shutil.copyfile(directory / file, target / file)
        n = io.read_run_json(directory)["parameters"]["mesh"]["n"]
        final = io.read_history(directory)["relative_density"][-1]
        rows.append({"case": name, "n": n, "steps": outcome["steps"], "final_density": f"{final:.4f}",
                     "status": outcome["status"], "wall_time_s": f"{outcome['wall_time_seconds']:.0f}",
                     "warnings": "; ".join(outcome["warnings"]), "command": (commands or {}).get(name, "")})
    with open(data_dir / "index.csv", "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    return data_dir


def mean_stress(history, sign=1.0):
    """p = sign (σ_xx + σ_yy + σ_zz) / 3 per row [Pa]."""
    return sign * (history["stress_xx"] + history["stress_yy"] + history["stress_zz"]) / 3.0


def fem_stresses(case):
    """(D, mean stress, axial, lateral) of the FEM's contact virial, compression positive [Pa]."""
    h = case.history
    return (h["relative_density"], mean_stress(h, -1.0), -h["stress_xx"], -0.5 * (h["stress_yy"] + h["stress_zz"]))


def dem_stresses(history):
    """The same four of a dem_mini (or LAMMPS) history, whose stresses are compression positive."""
    h = history
    return h["relative_density"], mean_stress(h), h["stress_xx"], 0.5 * (h["stress_yy"] + h["stress_zz"])


def dem_packing(case):
    """The FEM's start packing for dem_mini: radii R_h0 = s R_p0 (the discrete volume), tiled."""
    from dem_mini import Packing

    scale = discrete_radius_scale(case.level)
    return Packing(case.centres, case.radii * scale, case.lengths).tiled(TILES)


def dem_laws(case):
    """The laws compared (label → law) for the material of ``case``, mean radius of its packing."""
    from dem_contact import (FrenningLaw, HertzLaw, ParticleStateLaw, StorakersLaw, ThorntonNingLaw, tabulate,
                             tabulate_master_curve)

    m = case.material
    radius = float(np.mean(case.radii)) * discrete_radius_scale(case.level)
    E, nu, sy = m["E"], m["nu"], m["yield_stress"]
    default = FrenningLaw(E, nu, sy, radius)
    return {
        PARTICLE_STATE: ParticleStateLaw(E, nu, sy, radius),
        f"{DEFAULT_LAW}, local": tabulate(default),
        f"{DEFAULT_LAW}, per-particle R_eq": tabulate_master_curve(default),
        "Hertz": HertzLaw(E, nu, radius),
        "Thornton–Ning": ThorntonNingLaw(E, nu, sy, radius),
        "Storåkers": StorakersLaw(sy, radius),
    }


def path_rates(path, rate=DEM_RATE):
    """Per-axis strain rates of a path: hydrostatic (r, r, r), closed die (r, 0, 0)."""
    return (rate, rate, rate) if path == "hydrostatic" else (rate, 0.0, 0.0)


def dem_run(case, label, law, directory, rate=DEM_RATE):
    """dem_mini with ``law`` on the case's packing and path, into ``directory`` (read back if
    finished, resumed if not): (history, per-stage contact files, wall time [s])."""
    from dem_mini import Compression, run

    directory = Path(directory)
    timing = directory / "timing.json"
    if not timing.exists():
        stages = [Compression(to_density=d, rates=path_rates(case.path, rate)) for d in FORCE_DENSITIES]
        resume = (directory / "checkpoint.npz").exists()
        started = time.perf_counter()
        run(dem_packing(case), law, stages, out=directory, settings={"particle_density": PARTICLE_DENSITY},
            history_interval=100, control_interval=50, resume=resume)
        io.atomic_write_json(timing, {"wall_time": time.perf_counter() - started, "law": label})
    particles = {"particles": case.radii.size * int(np.prod(TILES))}
    contacts = [dict(io.load_npz(directory / f"stage{k}_contacts.npz"), **particles)
                for k in range(1, len(FORCE_DENSITIES) + 1)]
    final = io.load_npz(directory / "final_packing.npz")  # where the last stage ends
    contacts[-1]["normals"] = contact_normals(final["positions"], final["lengths"], contacts[-1]["first"],
                                              contacts[-1]["second"])
    return io.read_history(directory), contacts, json.loads(timing.read_text())["wall_time"]


def contact_normals(positions, lengths, first, second):
    """Unit branch vectors from ``first`` to ``second`` (minimum image in the periodic cell)."""
    branch = positions[second] - positions[first]
    branch -= np.rint(branch / lengths) * lengths
    return branch / np.linalg.norm(branch, axis=1)[:, None]


def _interpolated(d_ref, d, values):
    order = np.argsort(d)
    return np.interp(d_ref, d[order], values[order], left=np.nan, right=np.nan)


def stress_errors(case, history, window=STRESS_WINDOW):
    """Errors of a DEM ``history`` against the FEM ``case`` over the rows with D in ``window``:
    dict with mean-stress median/max |p/p_FEM − 1| and (closed die) max |K − K_FEM|."""
    d_fem, p_fem, a_fem, l_fem = fem_stresses(case)
    d, p, a, lateral = dem_stresses(history)
    rows = (d_fem >= window[0]) & (d_fem <= window[1] + 1e-9) & (p_fem > 0)
    mean = np.abs(_interpolated(d_fem[rows], d, p) / p_fem[rows] - 1.0)
    dense = d_fem[rows] >= DENSE_WINDOW[0]
    errors = {"median": float(np.nanmedian(mean)), "max": float(np.nanmax(mean)),
              "dense_median": float(np.nanmedian(mean[dense])), "dense_max": float(np.nanmax(mean[dense])),
              "rows": int(np.count_nonzero(np.isfinite(mean)))}
    if case.path == "closed_die":
        k_fem = l_fem[rows] / a_fem[rows]
        k_dem = _interpolated(d_fem[rows], d, lateral) / _interpolated(d_fem[rows], d, a)
        errors["ratio_max"] = float(np.nanmax(np.abs(k_dem - k_fem)))
        errors["ratio_fem_end"], errors["ratio_end"] = float(k_fem[-1]), float(k_dem[-1])
    return errors


def fem_pair_forces(case, density):
    """Force vectors [N] of the FEM's contact pairs (on the first particle) at the row nearest ``density``."""
    row = int(np.argmin(np.abs(case.history["relative_density"] - density)))
    offsets = case.contacts["offsets"]
    return case.contacts["pair_force"][offsets[row]:offsets[row + 1]]


def fem_contact_forces(case, density):
    """Normal-force magnitudes [N] of the FEM's contact pairs at the row nearest ``density``."""
    return np.linalg.norm(fem_pair_forces(case, density), axis=1)


def force_summary(forces, particles):
    """(contacts per particle, mean force [N], coefficient of variation) of a set of forces."""
    forces = np.asarray(forces, dtype=float)
    forces = forces[forces > 0.0]
    if forces.size == 0:
        return 0.0, 0.0, 0.0
    return 2.0 * forces.size / particles, float(forces.mean()), float(forces.std() / forces.mean())


def stress_rows(cases, runs):
    """One row per case and law: the stress errors (``runs[case][label]`` a history)."""
    rows = []
    for name, case in cases.items():
        for label, history in runs.get(name, {}).items():
            rows.append({"case": name, "law": label, **stress_errors(case, history)})
    return rows


def force_rows(cases, contact_sets):
    """One row per case, law and density: (Z, mean force, CV) of the FEM and of the law."""
    rows = []
    for name, case in cases.items():
        n_fem = len(case.radii)
        reached = [d for d in FORCE_DENSITIES if d <= case.history["relative_density"][-1] + 2e-3]  # a stopped run
        fem_at = {d: force_summary(fem_contact_forces(case, d), n_fem) for d in reached}
        for label, per_stage in contact_sets.get(name, {}).items():
            for density, contacts in zip(FORCE_DENSITIES, per_stage):
                if density not in fem_at:
                    continue
                fem = fem_at[density]
                dem = force_summary(contacts["force"], int(contacts["particles"]))
                rows.append({"case": name, "law": label, "density": density, "fem_z": fem[0], "fem_mean": fem[1],
                             "fem_cv": fem[2], "z": dem[0], "mean": dem[1], "cv": dem[2]})
    return rows


def anisotropy(normals, forces):
    """Fabric and force parts of a closed die's K (axis x) from contact normals n and force
    magnitudes |F| [N]: (K_fabric, K_force, axial over lateral mean force). K_fabric =
    Σ n_l² / Σ n_x² with n_l² = (n_y² + n_z²)/2 counts every contact alike; K_force weights both
    sums by |F| (the contact stress's K where branch lengths are equal); the force ratio compares
    the mean |F| of the axial contacts (|n_x| > cos 45°) with that of the others."""
    normals, forces = np.asarray(normals, dtype=float), np.asarray(forces, dtype=float)
    keep = forces > 0.0
    normals, forces = normals[keep], forces[keep]
    axial, lateral = normals[:, 0] ** 2, 0.5 * (normals[:, 1] ** 2 + normals[:, 2] ** 2)
    along = np.abs(normals[:, 0]) > math.cos(math.pi / 4)
    return (float(lateral.sum() / axial.sum()), float((forces * lateral).sum() / (forces * axial).sum()),
            float(forces[along].mean() / forces[~along].mean()))


def anisotropy_rows(cases, contact_sets):
    """Per closed-die case, the FEM and every law with contact normals (the dem_mini twins) at the
    last force density the FEM reached: :func:`anisotropy`'s three numbers."""
    rows = []
    for name, case in cases.items():
        if case.path != "closed_die":
            continue
        density = max(d for d in FORCE_DENSITIES if d <= case.history["relative_density"][-1] + 2e-3)
        force = fem_pair_forces(case, density)
        magnitude = np.linalg.norm(force, axis=1)
        normals = force / np.where(magnitude > 0.0, magnitude, 1.0)[:, None]
        rows.append({"case": name, "law": "FEM", "density": density,
                     **dict(zip(("fabric", "force", "ratio"), anisotropy(normals, magnitude)))})
        for label, per_stage in contact_sets.get(name, {}).items():
            last = per_stage[FORCE_DENSITIES.index(density)]
            if "normals" in last:
                rows.append({"case": name, "law": label, "density": density,
                             **dict(zip(("fabric", "force", "ratio"), anisotropy(last["normals"], last["force"])))})
    return rows


def _slug(label):
    return "".join(c if c.isalnum() else "_" for c in label.lower()).strip("_")


def run_laws(cases, work_dir, log=print):
    """Every law of :func:`dem_laws` on every case: (histories, contact sets, wall times)."""
    histories, contact_sets, times = {}, {}, {}
    for name, case in cases.items():
        for label, law in dem_laws(case).items():
            history, contacts, wall = dem_run(case, label, law, Path(work_dir) / name / _slug(label))
            histories.setdefault(name, {})[label] = history
            contact_sets.setdefault(name, {})[label] = contacts
            times[(name, label)] = wall
            log(f"  {name} {label}: {wall:.1f} s")
    return histories, contact_sets, times


def rate_check(case, work_dir, label=PARTICLE_STATE, factor=0.5, windows=(STRESS_WINDOW, DENSE_WINDOW)):
    """Largest relative change |p/p_slow − 1| of the DEM mean stress over each of ``windows`` when
    the rate is multiplied by ``factor``: the DEM twin's distance from quasi-static (a list, one
    value per window)."""
    law = dem_laws(case)[label]
    base, _, _ = dem_run(case, label, law, Path(work_dir) / case.name / _slug(label))
    slow, _, _ = dem_run(case, label, law, Path(work_dir) / case.name / f"{_slug(label)}_rate{factor:g}",
                         rate=DEM_RATE * factor)
    d, p, _, _ = dem_stresses(base)
    d_slow, p_slow, _, _ = dem_stresses(slow)
    changes = []
    for window in windows:
        grid = np.linspace(*window, 26)
        changes.append(float(np.max(np.abs(_interpolated(grid, d, p) / _interpolated(grid, d_slow, p_slow) - 1.0))))
    return changes


MDR_PSI_B = (0.5, 0.2)
"""ψ_b of the MDR rows: LAMMPS's examples' value and the best of the single-particle sweep
(:func:`validation.mdr.sweep_psi_b`)."""


def mdr_runs(cases, cache_dir=None, log=print):
    """LAMMPS's MDR (:mod:`validation.mdr_packing`) on every case's packing (the discrete radii,
    untiled: LAMMPS takes a 16-sphere cell) and path: (histories, contact sets) as
    :func:`run_laws` gives them, and a note (empty, or why MDR is missing or diverged)."""
    from densecontact import DivergenceError
    from dem_mini import Packing

    from .mdr import LAW_NAME, MdrModel, MdrUnavailable
    from .mdr_packing import RATE as MDR_RATE, mdr_packing_run

    histories, contact_sets, notes = {}, {}, []
    for name, case in cases.items():
        m = case.material
        packing = Packing(case.centres, case.radii * discrete_radius_scale(case.level), case.lengths)
        for psi_b in MDR_PSI_B:
            label = f"{LAW_NAME}, ψ_b = {psi_b:g}"
            try:
                run = mdr_packing_run(packing, MdrModel(m["E"], m["nu"], m["yield_stress"], psi_b), case.path,
                                      0.95, rate=MDR_RATE, force_densities=FORCE_DENSITIES,
                                      cache_dir=cache_dir)
            except MdrUnavailable as error:
                return {}, {}, f"MDR rows skipped: {error}"
            except DivergenceError as error:
                notes.append(f"{label} on {name} stopped: {str(error).splitlines()[-1]}")  # LAMMPS's message
                continue
            histories.setdefault(name, {})[label] = {
                "relative_density": run.relative_density,
                **{f"stress_{a}{a}": getattr(run, f"stress_{a}{a}") for a in "xyz"}}
            contact_sets.setdefault(name, {})[label] = [
                {"force": run.contacts[d].force, "particles": case.radii.size} for d in FORCE_DENSITIES]
            log(f"  {name} {label}: LAMMPS loop {run.loop_time:.1f} s")
    return histories, contact_sets, " ".join(notes)


@dataclass(frozen=True)
class MpfemResult:
    """What REPORT.md shows of the comparison."""

    cases: dict
    stress_rows: list
    force_rows: list
    anisotropy_rows: list
    figures: list
    verdict: str
    notes: str


def verdict(rows):
    """Per case, the best law by median mean-stress error, and whether it meets the goal."""
    parts = []
    for name in dict.fromkeys(r["case"] for r in rows):
        mine = [r for r in rows if r["case"] == name]
        best = min(mine, key=lambda r: r["median"])
        met = best["max"] <= MEAN_STRESS_GOAL and best.get("ratio_max", 0.0) <= RATIO_GOAL
        ratio = f", max |ΔK| {best['ratio_max']:.3f}" if "ratio_max" in best else ""
        parts.append(f"{name.replace('_', ' ')}: best {best['law']} ({best['median']:.1%} / {best['max']:.1%}{ratio}; "
                     f"goal {'met' if met else 'missed'})")
    return "Best law per case (median / max of the mean-stress error): " + "; ".join(parts) + "."


CHECKS = {"convergence.csv": "Mesh check", "convergence_fine.csv": "Finer mesh check", "rate.csv": "Rate check"}
"""The dataset's checks: two runs of one case that differ in mesh level or in loading time."""
MESH_LEVELS = (4, 6, 8)
"""Mesh levels n of the three-level estimate (:func:`mesh_order`): convergence.csv holds n = 4
against 6, convergence_fine.csv n = 6 against 8."""


def check_note(name, data_dir=DATA_DIR):
    """The check in ``data_dir/name`` (:data:`CHECKS`) as a sentence."""
    path = Path(data_dir) / name
    if not path.exists():
        return f"{CHECKS[name]}: none in the dataset."
    rows = _csv_rows(path)
    head = rows[0]
    parts = ", ".join(f"{float(r['relative_difference']):+.1%} at D = {float(r['density']):.2f}" for r in rows)
    return (f"{CHECKS[name]} ({head['case']}): {head['first']} against {head['second']}, mean stress "
            f"{parts}.")


def mesh_order(coarse, middle, fine, levels=MESH_LEVELS):
    """Observed order p and Richardson limit of a quantity on three mesh levels n (h ∝ 1/n):
    p solves (s₁ − s₂)/(s₂ − s₃) = (n₁^−p − n₂^−p)/(n₂^−p − n₃^−p), and s∞ = s₃ + (s₃ − s₂)/((n₃/n₂)^p − 1).
    (nan, nan) where the three are not monotone or p falls outside (0.25, 8)."""
    from scipy.optimize import brentq

    n1, n2, n3 = levels
    differences = (coarse - middle, middle - fine)
    if not differences[0] * differences[1] > 0.0:
        return math.nan, math.nan
    ratio = differences[0] / differences[1]

    def residual(p):
        return (n1**-p - n2**-p) / (n2**-p - n3**-p) - ratio
    if residual(0.25) * residual(8.0) > 0.0:
        return math.nan, math.nan
    order = brentq(residual, 0.25, 8.0, xtol=1e-12)
    return order, fine + (fine - middle) / ((n3 / n2) ** order - 1.0)


def mesh_levels(data_dir=DATA_DIR):
    """Seed 2's hydrostatic mean stress on the three :data:`MESH_LEVELS` at the check densities,
    from convergence.csv and convergence_fine.csv, with :func:`mesh_order`'s estimate: a list of
    (D, coarse, middle, fine, order, limit), empty without both files."""
    paths = [Path(data_dir) / name for name in ("convergence.csv", "convergence_fine.csv")]
    if not all(p.exists() for p in paths):
        return []
    coarse, fine = (_csv_rows(p) for p in paths)
    levels = []
    for a, b in zip(coarse, fine):
        stresses = float(a["first_stress_pa"]), float(b["first_stress_pa"]), float(b["second_stress_pa"])
        levels.append((float(a["density"]), *stresses, *mesh_order(*stresses)))
    return levels


def mesh_order_note(data_dir=DATA_DIR):
    """The three-level estimate of :func:`mesh_levels` as a sentence."""
    levels = mesh_levels(data_dir)
    if not levels:
        return ""
    _, middle_level, fine_level = MESH_LEVELS
    parts = []
    for density, _, middle, fine, order, limit in levels:
        if math.isnan(order):
            parts.append(f"not monotone at D = {density:.2f}")
            continue
        parts.append(f"p = {order:.1f}, n = {middle_level} {middle / limit - 1.0:+.1%} and n = {fine_level} "
                     f"{fine / limit - 1.0:+.1%} from the limit at D = {density:.2f}")
    return (f"Three mesh levels (n = {', '.join(map(str, MESH_LEVELS))}; observed order p, Richardson limit): "
            f"{'; '.join(parts)}.")


def limit_note(histories, data_dir=DATA_DIR):
    """Every law's mean stress on seed 2's hydrostatic case against the three-level Richardson
    limit of its FEM (:func:`mesh_levels`) at the check densities, as a sentence: how much of each
    law's error against the n = 6 run is the FEM's own mesh error."""
    runs = histories.get("s2_hydrostatic", {})
    finite = [(density, limit) for density, *_, limit in mesh_levels(data_dir) if np.isfinite(limit)]
    if not (runs and finite):
        return ""
    densities, limit = (np.array(column) for column in zip(*finite))
    parts = []
    for label, history in runs.items():
        d, p, _, _ = dem_stresses(history)
        errors = _interpolated(densities, d, p) / limit - 1.0
        parts.append(f"{label} {errors.min():+.1%} … {errors.max():+.1%}")
    return (f"Against the Richardson limit of s2_hydrostatic at D = {', '.join(f'{d:g}' for d in densities)} "
            f"(instead of its n = {MESH_LEVELS[1]} run), the mean-stress errors range: {'; '.join(parts)}.")


def _csv_rows(path):
    with open(path) as handle:
        return list(csv.DictReader(handle))


def _run_label(parameters):
    return f"n = {parameters['mesh']['n']} over {parameters['loading_periods']:g} T₁"


def write_check(name, case, first_dir, second_dir, data_dir=DATA_DIR, densities=(0.7, 0.8, 0.85, 0.9, 0.95)):
    """``data_dir/name`` (:data:`CHECKS`): the mean stress of two runs of ``case`` at ``densities``,
    the first's relative difference from the second."""
    if name not in CHECKS:
        raise ValueError(f"name must be one of {sorted(CHECKS)}, got {name!r}")
    histories = [io.read_history(Path(d)) for d in (first_dir, second_dir)]
    labels = [_run_label(io.read_run_json(Path(d))["parameters"]) for d in (first_dir, second_dir)]
    stresses = [np.interp(densities, h["relative_density"], mean_stress(h, -1.0)) for h in histories]
    with open(Path(data_dir) / name, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["case", "first", "second", "density", "first_stress_pa", "second_stress_pa",
                         "relative_difference"])
        for d, first, second in zip(densities, *stresses):
            writer.writerow([case, *labels, d, f"{first:.6g}", f"{second:.6g}", f"{first / second - 1.0:.5f}"])


def quality_note(cases):
    """The FEM runs' own end-of-run warnings (docs/fem.md §7.6), per case."""
    parts = []
    for name, case in cases.items():
        h = case.history
        element = {f"stress_{a}{a}": h[f"element_stress_{a}{a}"][-1:] for a in "xyz"}
        mismatch = mean_stress(h)[-1] / mean_stress(element)[0] - 1.0
        parts.append(f"{name} (D = {h['relative_density'][-1]:.3f}): hourglass share {h['hourglass_to_internal'][-1]:.1%}, energy-balance error "
                     f"{h['energy_balance_error'][-1]:+.2%}, contact virial against element stress "
                     f"{mismatch:+.1%}, "
                     f"largest penetration {h['max_penetration'].max() / np.mean(case.radii):.2%} R")
    return "FEM quality at the end of each run: " + "; ".join(parts) + "."


def rerun_dataset(work_dir, data_dir=DATA_DIR, log=print):
    """Rerun every committed case from its own ``run.json`` and ``packing.npz`` into
    ``work_dir/fem/<case>`` (resumed if interrupted, read back if finished); returns the directory
    of a dataset written from those runs (``work_dir/data``)."""
    from fem_reference.packing_run import PackingScene

    runs = {}
    for name in load_cases(data_dir):
        out = Path(work_dir) / "fem" / name
        outcome = out / "outcome.json"
        if not (outcome.exists() and json.loads(outcome.read_text())["status"] == "finished"):
            out.mkdir(parents=True, exist_ok=True)
            PackingScene.from_directory(Path(data_dir) / name).run(out, resume=(out / "checkpoint.npz").exists())
        log(f"  MPFEM {name}: {json.loads(outcome.read_text())['wall_time_seconds'] / 60:.0f} min")
        runs[name] = out
    return write_dataset(runs, Path(work_dir) / "data") if runs else Path(work_dir) / "data"


def compare(work_dir, figures_dir, data_dir=DATA_DIR, rerun=False, mdr=True, log=print):
    """Every law and (``mdr``) LAMMPS's MDR against every case; ``rerun``: against the cases rerun
    here (:func:`rerun_dataset`) instead of the committed ones."""
    if rerun:
        data_dir = rerun_dataset(work_dir, data_dir, log)
    cases = load_cases(data_dir)
    if not cases:
        return MpfemResult({}, [], [], [], [], "", "")
    histories, contacts, _ = run_laws(cases, work_dir, log)
    mdr_note = ""
    if mdr:
        mdr_histories, mdr_contacts, mdr_note = mdr_runs(cases, log=log)  # cached for the machine
        for name in mdr_histories:
            histories[name].update(mdr_histories[name])
            contacts[name].update(mdr_contacts[name])
    rows = stress_rows(cases, histories)
    notes = " ".join([*(check_note(name, data_dir) for name in CHECKS), mesh_order_note(data_dir),
                      limit_note(histories, data_dir), quality_note(cases), mdr_note])
    return MpfemResult(cases, rows, force_rows(cases, contacts), anisotropy_rows(cases, contacts),
                       plot(cases, histories, figures_dir), verdict(rows), notes)


def plot(cases, runs, out_dir):
    """Mean stress (and, for the closed die, K) against D: the FEM and every law; one PNG per case."""
    from .plotting import pyplot

    plt = pyplot()
    paths = []
    for name, case in cases.items():
        closed = case.path == "closed_die"
        fig, axes = plt.subplots(1, 2 if closed else 1, figsize=(11 if closed else 6, 4.2), squeeze=False)
        d_fem, p_fem, a_fem, l_fem = fem_stresses(case)
        axes[0, 0].plot(d_fem, p_fem / 1e6, "k-", lw=2.5, label=f"MPFEM (n = {case.level})")
        if closed:
            axes[0, 1].plot(d_fem, l_fem / np.where(a_fem > 0, a_fem, np.nan), "k-", lw=2.5, label="MPFEM")
        for label, history in runs.get(name, {}).items():
            d, p, a, lateral = dem_stresses(history)
            axes[0, 0].plot(d, p / 1e6, lw=1.2, label=label)
            if closed:
                axes[0, 1].plot(d, lateral / np.where(a > 0, a, np.nan), lw=1.2, label=label)
        axes[0, 0].set(xlabel="relative density D", ylabel="mean stress [MPa]", yscale="log", xlim=(0.6, 0.96),
                       ylim=(0.3, None), title=name.replace("_", " "))
        axes[0, 0].legend(fontsize=7)
        if closed:
            axes[0, 1].set(xlabel="relative density D", ylabel="lateral / axial stress", xlim=(0.6, 0.96),
                           ylim=(0, 1.2))
        fig.tight_layout()
        path = Path(out_dir) / f"mpfem_{name}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)
    return paths


def _table(rows, columns):
    lines = [" | ".join(columns)]
    for row in rows:
        lines.append(" | ".join(f"{row[c]:.3g}" if isinstance(row[c], float) else str(row[c]) for c in columns))
    return "\n".join(lines)


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python -m validation.mpfem_comparison", description=__doc__.splitlines()[0])
    parser.add_argument("--work-dir", default="runs/mpfem_comparison", help="DEM run directories (runs/mpfem_comparison)")
    parser.add_argument("--no-mdr", action="store_true", help="without LAMMPS's MDR rows")
    parser.add_argument("--rate-check", action="store_true", help="also halve the DEM rate on the first case")
    args = parser.parse_args(argv)
    figures = Path(args.work_dir) / "figures"
    figures.mkdir(parents=True, exist_ok=True)
    result = compare(args.work_dir, figures, mdr=not args.no_mdr)
    if not result.cases:
        print(f"no MPFEM cases in {DATA_DIR}", file=sys.stderr)
        return 1
    print(_table(result.stress_rows, ["case", "law", "median", "max", "dense_median", "dense_max", "rows"]))
    closed = [r for r in result.stress_rows if "ratio_max" in r]
    if closed:
        print(_table(closed, ["case", "law", "ratio_max", "ratio_fem_end", "ratio_end"]))
    print(_table(result.force_rows, ["case", "law", "density", "fem_z", "z", "fem_mean", "mean", "fem_cv", "cv"]))
    print(result.verdict)
    print(result.notes)
    if args.rate_check:
        first = next(iter(result.cases.values()))
        changes = rate_check(first, args.work_dir)
        print(f"rate check ({first.name}, {PARTICLE_STATE}, DEM rate halved): largest change of the mean stress "
              f"{changes[0]:.2%} over D = {STRESS_WINDOW[0]}–{STRESS_WINDOW[1]}, {changes[1]:.2%} over "
              f"D = {DENSE_WINDOW[0]}–{DENSE_WINDOW[1]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
