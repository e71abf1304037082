"""Plan of the FEM reference runs beyond the simple-cubic cell (issue 21), and their measured cost.

The dataset's conventions (``validation/fem_data.py``: E = 10 GPa, R_p0 = 0.5 mm, m = round(2n/3),
ξ = 0.05, a 2 T₁ ramp-up), loaded over ``LOADING_PERIODS`` = 240 T₁, half the simple-cubic cases'
480 T₁, for the time one session has. The hydrostatic loading-rate study in the dataset README
measured, from 240 to 480 T₁, |ΔF|/F ≤ 0.21 % (n = 12) and 0.24 % (n = 16) at ν = 0.3, below the
0.5 % criterion, but 0.92 % at ν = 0.49 (at the pore-closure knee, median 0.03 %), above it; the
lattice walls travel 0.56–0.78 × the hydrostatic wall's distance in that time, so they load more
slowly. The loading-rate check at n = 12 over ``RATE_PERIODS`` = 480 T₁ (``_P480``) measures it
for the ν = 0.3, σy = 100 MPa lattices (``RATE_CASES``); at ν = 0.49 it is not measured. The runs:

- **Lattice dies** ``lattice_<kind>_nu<ν>_sy<σy>``, kind ∈ {bcc, fcc} × ν ∈ {0.3, 0.49} × σy ∈
  {100, 200} MPa: isotropic compression in the Voronoi cell (``fem_reference.lattice``) to the
  nominal relative density 1.1033 of the simple-cubic cases' end (ρ_nn = 0.851 for bcc, 0.876 for
  fcc; bcc at ν = 0.49 to 1.02, ``LATTICE_DENSITY``), at n = 12, 16 and 24, and at n = 8 as the
  cheap second level whose difference to n = 12 estimates the mesh error (for an error C hᵖ, the
  error of n = 12 is the difference × 1/(1.5ᵖ − 1): 2 × for p = 1, 0.8 × for p = 2); the levels run
  are those the time allowed (the dataset README's block says which). Their nearest-neighbour walls
  travel 0.149 (bcc) and 0.124 R_p0 (fcc), bcc's {100} walls 0.172 R_p0, against 0.22 R_p0 of the
  hydrostatic walls, so the same loading time loads them more slowly.
- **Triaxial paths of the simple-cubic cell** (ν = 0.3, σy = 100 MPa, n = 8, 12 and 16), not
  proportional to those: ``plates_1-1-0`` (walls x, y at equal rates to ρ = 0.78, z free: it
  starts at 2 R_p0 and never touches; 240 T₁), ``1-0.2-0.2`` (strongly deviatoric, to ρ_x = 0.65,
  D0 = 0.93; its x wall travels 0.35 R_p0, so twice the time, as the closed die's 0.40 R_p0) and
  ``closed_die_then_lateral`` (the closed die to ρ_x = 0.78, then y and z to 0.78: the final cell
  of the hydrostatic path by another path; 240 T₁ per stage).

**Calibration and held out.** All of these are held out: the law keeps the parameters calibrated
on the simple-cubic training cases (``validation.cases.TRAINING``), and the new data measure how
it transfers to 8–14 (bcc) and 12 (fcc) contacts per particle and to non-proportional paths.

``add`` puts the finished runs into ``validation/data/fem`` (:func:`add`: the finest level's
history, the two-level differences, the loading-rate check, the index rows and the README block;
``study_fem_dataset extract`` keeps them). ``commands`` prints one ``nice -n 15 python -m
fem_reference …`` line per run (each resumable with ``--resume DIR``); ``cost`` runs every distinct
scene at a small mesh level over a short loading, and extrapolates the steps and wall time of every
run of the plan (dt ∝ the elements' smallest V/A_max, steps ∝ loading time), checking the rule
against the steps of the dataset's finished hydrostatic runs (``validation/data/fem/index.csv``)::

    python -m validation.studies.study_fem_lattice commands [--runs runs/fem]
    python -m validation.studies.study_fem_lattice add [--runs runs/fem]
    nice -n 10 python -m validation.studies.study_fem_lattice cost [--n 8 --periods 12 --rate 3.7e6]
"""

import argparse
import csv
import json
import sys
import tempfile
import time
from pathlib import Path

from validation.cases import mesh_shell_divisions, triaxial_case_name
from validation.fem_data import DATA_DIR

RUNS = "runs/fem"
"""Default run directory of the plan (repo-relative, git-ignored)."""
LATTICE_LEVELS = (8, 12, 16, 24)
LATTICE_CASES = tuple((kind, nu, sy) for kind in ("bcc", "fcc") for nu in (0.3, 0.49) for sy in (100, 200))
LATTICE_DENSITY = {("bcc", 0.49): 1.02}
"""Final nominal density where it is not the default 1.1033. BCC at ν = 0.49 inverts an element on
the edge between the (1, 1, 1) and {100} walls once D reaches 1 (nodes held by both walls slide
along the edge line until three of one face are on it): at ρ_111 = 0.8665 / 0.8673 / 0.8665
(D0 = 1.045, D = 0.9997 / 0.9999 / 1.0000, P = 6.4–7.0 GPa) at n = 8 / 12 / 16 over 12 T₁, and at
0.8659 over 48 T₁ (n = 8), so it ends at D0 = 1.02, ρ_111 = 0.874."""
TRIAXIAL_LEVELS = (8, 12, 16)
NEW_TRIAXIAL_PATHS = {
    "plates_1-1-0": {"rates": "1,1,0", "start": "1,1,2", "to": "0.78", "factor": 1},
    "1-0.2-0.2": {"rates": "1,0.2,0.2", "start": "1,1,1", "to": "0.65", "factor": 2},
    "closed_die_then_lateral": {"rates": "1,0,0/0,1,1", "start": "1,1,1", "to": "0.78/0.78", "factor": 2},
}
"""The new triaxial paths (CLI arguments) and their loading time in units of ``LOADING_PERIODS``."""


LOADING_PERIODS = 240
"""Loading time of the plan's runs [T₁] (the triaxial paths × their factor)."""
RATE_PERIODS = 2 * LOADING_PERIODS
"""Loading time of the loading-rate check [T₁] (n = 12)."""
RATE_CASES = (("bcc", 0.3, 100), ("fcc", 0.3, 100))
"""The lattice cases with a loading-rate check."""


def lattice_name(kind, nu, sy):
    return f"lattice_{kind}_nu{nu:.2f}_sy{sy:g}"


def lattice_arguments(kind, nu, sy, n, periods):
    density = LATTICE_DENSITY.get((kind, nu))
    return (f"lattice --kind {kind} --nu {nu} --yield-stress {sy}e6 --n {n} --loading-periods {periods:g}"
            + ("" if density is None else f" --density {density:g}"))


def triaxial_arguments(path, n, periods):
    spec = NEW_TRIAXIAL_PATHS[path]
    return (f"triaxial --rates {spec['rates']} --start {spec['start']} --to {spec['to']} --nu 0.3 "
            f"--yield-stress 100e6 --n {n} --loading-periods {periods:g}")


def plan():
    """(case, n, arguments, shape) of every run: ``shape`` names the scene whose cost it scales."""
    loading, rate = LOADING_PERIODS, RATE_PERIODS
    runs = []
    for kind, nu, sy in LATTICE_CASES:
        for n in LATTICE_LEVELS:
            runs.append((lattice_name(kind, nu, sy), n, lattice_arguments(kind, nu, sy, n, loading), (kind, nu)))
    for kind, nu, sy in RATE_CASES:
        runs.append((f"{lattice_name(kind, nu, sy)}_P{rate:g}", 12, lattice_arguments(kind, nu, sy, 12, rate), (kind, nu)))
    for path, spec in NEW_TRIAXIAL_PATHS.items():
        for n in TRIAXIAL_LEVELS:
            runs.append((triaxial_case_name(path), n, triaxial_arguments(path, n, spec["factor"] * loading), (path, 0.3)))
    return runs


def command(runs, case, n, arguments):
    return f"nice -n 15 python -m fem_reference {arguments} --out {Path(runs) / f'{case}_n{n}'}"


def shapes():
    """The distinct scenes of the plan's runs and their CLI arguments at mesh ``n`` over ``periods``."""
    out = {("sc", nu): lambda n, p, nu=nu: f"hydrostatic --nu {nu} --yield-stress 100e6 --n {n} --to 0.78 "
                                             f"--loading-periods {p:g}" for nu in (0.3, 0.49)}
    for kind in ("bcc", "fcc"):
        for nu in (0.3, 0.49):
            out[(kind, nu)] = lambda n, p, kind=kind, nu=nu: lattice_arguments(kind, nu, 100, n, p)
    for path, spec in NEW_TRIAXIAL_PATHS.items():
        out[(path, 0.3)] = lambda n, p, path=path, spec=spec: triaxial_arguments(path, n, spec["factor"] * p)
    return out


def smallest_length(n):
    """min V/A_max of the undeformed octant mesh at level n (the length dt is proportional to) [m]."""
    import numpy as np

    from fem_reference import _geometry_kernels, octant_mesh

    mesh = octant_mesh(radius=0.5e-3, n=n, m=mesh_shell_divisions(n))
    return _geometry_kernels.inspect_elements(mesh.points, np.zeros_like(mesh.points), mesh.cells,
                                              np.empty(mesh.n_elements)), mesh.n_elements


def measure(n, periods, log=print):
    """Run every shape at level ``n`` over ``periods`` (in units of the plan's loading times: the
    triaxial paths over their factor × periods); {shape: (steps, wall seconds, elements, periods)}."""
    import warnings

    from densecontact import DivergenceError, io
    from fem_reference import QualityWarning
    from fem_reference.__main__ import scene_from_arguments

    measured = {}
    for shape, arguments in shapes().items():
        scene = scene_from_arguments(f"{arguments(n, periods)} --outputs 40".split())
        with tempfile.TemporaryDirectory() as directory, warnings.catch_warnings():
            warnings.simplefilter("ignore", QualityWarning)
            start = time.perf_counter()
            try:
                scene.run(out=directory, progress=False)
                failure = ""
            except DivergenceError as error:
                failure = f"; DIVERGED: {error}"
            elapsed = time.perf_counter() - start
            steps = json.loads((Path(directory) / "outcome.json").read_text())["steps"]
            history = io.read_history(directory)
        lead = scene.lead_name
        reached = history[f"relative_position_{lead}"][-1]
        if failure:  # steps to the planned end at the step size reached (a lower bound: dt falls further)
            steps = round(steps * scene.walls.duration / history["time"][-1])
        measured[shape] = (steps, elapsed, scene.mesh.n_elements, scene.loading_periods)
        log(f"  {shape[0]:>24} ν={shape[1]:<4}: {steps:6d} steps over {scene.loading_periods:g} T₁ in {elapsed:6.1f} s "
            f"({steps * scene.mesh.n_elements / elapsed / 1e6:.2f} M element-steps/s); end ρ_{lead} = {reached:.3f}, "
            f"D = {history['relative_density'][-1]:.3f}, hourglass/internal {history['hourglass_to_internal'][-1]:.3f}"
            f"{failure}")
    return measured


def predicted_steps(measured_steps, measured_periods, measured_length, periods, length):
    """Steps over ``periods`` T₁ on a mesh whose smallest V/A_max is ``length``: steps ∝ loading
    time / dt and dt ∝ that length, along the same path of wall positions."""
    return measured_steps * (periods / measured_periods) * (measured_length / length)


def dataset_index(data=None):
    """{(case, n): (steps, wall seconds)} of the dataset's finished runs (``index.csv``)."""
    data = DATA_DIR if data is None else Path(data)
    with open(data / "index.csv", newline="", encoding="utf-8") as handle:
        return {(row["case"], int(row["n"])): (int(row["steps"]), float(row["wall_time_seconds"]))
                for row in csv.DictReader(handle)}


def dataset_rates(index, elements):
    """Median element-steps/s of the dataset's runs at each level (as they ran on this shared machine)."""
    import statistics

    return {n: statistics.median(steps * count / seconds for (case, level), (steps, seconds) in index.items()
                                 if level == n and seconds > 0) for n, count in elements.items()}


def cost(n, periods, rate, log=print):
    """Measure the shapes at level ``n`` over ``periods`` T₁ and print the extrapolated steps and wall
    time (at ``rate`` element-steps/s) of every run of the plan."""
    from validation.fem_data import LOADING_PERIODS as loading  # the hydrostatic runs' (480 T₁)

    log(f"measuring every scene at n = {n} over {periods:g} T₁ (the triaxial paths × their factor):")
    measured = measure(n, periods, log)
    length = {level: smallest_length(level) for level in {n, 12, 16, 24}}
    index = dataset_index()
    log("\nthe rule against the dataset's hydrostatic runs (480 T₁), predicted / actual steps:")
    for nu in (0.3, 0.49):
        steps, _, _, p = measured[("sc", nu)]
        row = [f"n = {level}: {predicted_steps(steps, p, length[n][0], loading, length[level][0]) / index[(f'hydrostatic_nu{nu:.2f}_sy100', level)][0]:.3f}"
               for level in (12, 16, 24)]
        log(f"  ν = {nu}: " + ", ".join(row))
    observed = dataset_rates(index, {level: length[level][1] for level in (12, 16, 24)})
    log("\npredicted runs, wall time at " + f"{rate / 1e6:.2f} M element-steps/s (an idle machine) and at the "
        "dataset's median rate at that level (" + ", ".join(f"n = {k}: {v / 1e6:.2f} M/s" for k, v in observed.items())
        + ", as its runs shared this machine):")
    totals = [0.0, 0.0]
    for case, level, arguments, shape in plan():
        steps, _, _, p = measured[shape]
        planned = float(arguments.split("--loading-periods ")[1].split()[0])
        steps_run = predicted_steps(steps, p, length[n][0], planned, length[level][0])
        seconds = [steps_run * length[level][1] / r for r in (rate, observed[level])]
        totals = [t + s for t, s in zip(totals, seconds)]
        log(f"  {case:>46} n={level:<2} {planned:5g} T₁: {steps_run / 1e3:5.0f} k steps, "
            f"{seconds[0] / 60:6.1f} min / {seconds[1] / 60:6.1f} min")
    log(f"  total {totals[0] / 3600:.1f} h / {totals[1] / 3600:.1f} h of the 2 cores")

REPORT_BLOCK = "Beyond the simple-cubic cell (printed by `python -m validation.studies.study_fem_lattice add`)"
"""First line of this plan's block in the dataset README's report (:func:`add` replaces it)."""
TABLE_DENSITY = (0.6, 0.7, 0.8, 0.9, 1.0, 1.1)
"""Nominal relative densities D0 of the rows the report prints per case."""
EQUIVALENT_WALLS = {"bcc": (("x", "y", "z"),), "fcc": (("110", "101", "011"),)}
"""Walls of the octant that the lattice's symmetry makes equal (their forces must agree to round-off)."""
DIFFERENCE_SHARE = 0.01
"""Mesh differences are summarised over the rows where a wall carries > 1 % of its final force."""


FULL_CELL = 0.999
"""A run that diverges once its cell is this full (D = V/V_cell) still gives its rows up to there."""


def usable(directory):
    """Whether the run in ``directory`` finished, or diverged only after its cell was full
    (``FULL_CELL``: an element inverts on a cell edge once the pores have closed; the rows before
    are valid)."""
    from densecontact import io
    from validation.fem_data import finished

    if finished(directory):
        return True
    outcome = Path(directory) / "outcome.json"
    if not outcome.exists() or not json.loads(outcome.read_text())["status"].startswith("failed: run stopped"):
        return False
    return bool(io.read_history(directory)["relative_density"][-1] >= FULL_CELL)


SYMMETRY_TOLERANCE = 1e-9
"""Largest relative force difference of equivalent walls in a row the dataset keeps."""


def symmetric_rows(case, history):
    """Number of leading rows of ``history`` in which the equivalent walls of the lattice ``case``
    (``EQUIVALENT_WALLS``) carry the same force to ``SYMMETRY_TOLERANCE`` of their largest; all
    rows for a case without equivalent walls. A run that inverts an element on a cell edge breaks
    the symmetry a few rows before it stops."""
    import numpy as np

    rows = len(history["time"])
    for group in EQUIVALENT_WALLS.get(case.split("_")[1], ()) if case.startswith("lattice_") else ():
        forces = np.stack([history[f"force_{w}"] for w in group])
        scale = np.maximum(np.abs(forces).max(axis=0), np.finfo(float).tiny)
        broken = np.flatnonzero(np.ptp(forces, axis=0) > SYMMETRY_TOLERANCE * scale)
        rows = min(rows, int(broken[0]) if broken.size else rows)
    return rows


def finished_levels(runs, case, levels):
    """{n: directory} of the usable runs (:func:`usable`) of ``case`` at ``levels`` in ``runs``."""
    return {n: Path(runs) / f"{case}_n{n}" for n in levels if usable(Path(runs) / f"{case}_n{n}")}


def wall_names(history):
    """The walls of a history, lead first as the scene wrote them (``force_<wall>`` columns)."""
    return [name[len("force_"):] for name in history if name.startswith("force_")]


def lead_wall(directory):
    """Name of the wall that leads the run in ``directory`` (``run.json``; x for the triaxial paths)."""
    from densecontact import io

    return io.read_run_json(directory)["parameters"]["scene"].get("lead", "x")


def level_table(case, histories, lead, slow=None):
    """The columns of ``convergence_<case>.csv``: the case's mesh levels and its slow run, or None
    if it has neither a second level nor a slow run.

    With two levels or more, per wall w: ``force_<w>_n<N>`` and ``area_<w>_n<N>`` at the two finest and their relative
    difference ``<q>_difference`` = |q(fine) − q(coarse)|/|q(fine)|; with the slow run ``slow``
    (n = 12 over ``RATE_PERIODS``) ``force_<lead>_n12``, ``force_<lead>_n12_P480`` and
    ``force_<lead>_rate_error`` (:func:`validation.fem_data.rate_columns` on the lead wall). Rows
    are those of the finest level. ValueError if the levels' rows are not at the same lead-wall
    position to 1 % of the row spacing (:func:`validation.studies.study_fem_dataset.check_same_rows`)."""
    import numpy as np

    from validation.fem_data import RATE_LEVEL, rate_columns
    from validation.studies.study_fem_dataset import check_same_rows

    fine = max(histories)
    position = f"relative_position_{lead}"
    rho = histories[fine][position]
    table = {position: rho, "nominal_relative_density": histories[fine]["nominal_relative_density"]}
    for coarse in sorted(histories)[-2:-1]:  # the next finer level
        check_same_rows(case, {coarse: histories[coarse], fine: histories[fine]}, position=position)
        for wall in wall_names(histories[fine]):
            for name in (f"force_{wall}", f"area_{wall}"):
                table[f"{name}_n{coarse}"], table[f"{name}_n{fine}"] = histories[coarse][name], histories[fine][name]
                with np.errstate(invalid="ignore", divide="ignore"):
                    table[f"{name}_difference"] = np.abs(histories[fine][name] - histories[coarse][name]) / np.abs(histories[fine][name])
    if slow is not None and RATE_LEVEL in histories:
        force = histories[RATE_LEVEL][f"force_{lead}"]
        table[f"force_{lead}_n{RATE_LEVEL}"] = force
        columns = rate_columns(rho, force, slow[position], slow[f"force_{lead}"], LOADING_PERIODS, RATE_PERIODS)
        table.update({name.replace("force_x", f"force_{lead}"): values for name, values in columns.items()})
    return table if len(table) > 2 else None


def loaded_rows(force):
    """Rows where ``force`` exceeds ``DIFFERENCE_SHARE`` of its final value."""
    return force > DIFFERENCE_SHARE * force[-1]


def case_block(case, histories, lead, table):
    """The report lines of one case: forces, areas and densities per wall at the rows nearest
    ``TABLE_DENSITY`` (finest level), the mesh differences and the loading-rate error if run."""
    import numpy as np

    from validation.fem_data import RATE_LEVEL, relative_change

    fine = max(histories)
    h = histories[fine]
    walls = wall_names(h)
    groups = [group for group in EQUIVALENT_WALLS.get(case.split("_")[1], ()) if set(group) <= set(walls)]
    shown = [w for w in walls if not any(w in group[1:] for group in groups)]
    out = [f"\n{case}: levels n = {sorted(histories)}, the file from n = {fine}; walls {', '.join(walls)} (lead {lead})"]
    for group in groups:
        forces = np.stack([h[f"force_{w}"] for w in group])
        spread = np.ptp(forces, axis=0).max() / np.abs(forces).max()
        out.append(f"  equivalent walls {', '.join(group)}: largest force difference {spread:.1e} of the largest force "
                   f"(shown: {group[0]})")
    walls = shown
    out.append("  D0      D       " + "".join(f"ρ_{w:<7}" for w in walls) + "".join(f"F_{w} [N]".ljust(11) for w in walls)
               + "".join(f"A_{w} [mm²]".ljust(12) for w in walls) + "hourglass/internal")
    for target in TABLE_DENSITY:
        i = int(np.argmin(np.abs(h["nominal_relative_density"] - target)))
        if abs(h["nominal_relative_density"][i] - target) > 0.01:
            continue
        out.append(f"  {h['nominal_relative_density'][i]:.4f}  {h['relative_density'][i]:.4f}  "
                   + "".join(f"{h[f'relative_position_{w}'][i]:.4f}   " for w in walls)
                   + "".join(f"{h[f'force_{w}'][i]:9.3f}  " for w in walls)
                   + "".join(f"{h[f'area_{w}'][i] * 1e6:9.4f}   " for w in walls) + f"{h['hourglass_to_internal'][i]:.1%}")
    if table is not None:
        coarse = sorted(histories)[-2] if len(histories) > 1 else None
        for wall in walls if coarse else ():
            inside = loaded_rows(table[f"force_{wall}_n{fine}"])
            if not inside.any():
                out.append(f"  wall {wall} carries no force at n = {fine}")
                continue
            for name in (f"force_{wall}", f"area_{wall}"):
                difference = table[f"{name}_difference"][inside]
                out.append(f"  |{name}(n={fine}) − {name}(n={coarse})|/{name}, rows above {DIFFERENCE_SHARE:.0%} of the "
                           f"final force: median {np.nanmedian(difference):.2%}, max {np.nanmax(difference):.2%}")
        rate = f"force_{lead}_rate_error"
        if rate in table:
            force, slow = table[f"force_{lead}_n{RATE_LEVEL}"], table[f"force_{lead}_n{RATE_LEVEL}_P{RATE_PERIODS}"]
            inside = loaded_rows(force)
            change = relative_change(force[inside], slow[inside])
            where = table["nominal_relative_density"][inside][np.argmax(change)]
            out.append(f"  loading rate, |F_{lead}(n={RATE_LEVEL}, {LOADING_PERIODS} T₁) − F_{lead}(n={RATE_LEVEL}, {RATE_PERIODS} T₁)|/F: "
                       f"median {np.median(change):.2%}, max {change.max():.2%} at D0 = {where:.3f}; as the uncertainty "
                       f"(`{rate}`): median {np.median(table[rate][inside]):.2%}")
    return out


def collect(runs):
    """Read and check every finished run of the plan in ``runs`` before anything is written.

    Returns (index entries, {case: (finest history rows, convergence table or None)}, report lines)."""
    from densecontact import io
    from validation.fem_data import RATE_LEVEL
    from validation.studies.study_fem_dataset import check_loading_time, rows_every

    index, cases, report = [], {}, ["", REPORT_BLOCK,
                                    "All these cases are held out: no law parameter is fitted to them (validation/REPORT.md §2)."]
    entries = {}
    for case, n, arguments, _ in plan():
        entries.setdefault(case, []).append((n, arguments))
    for case, levels in entries.items():
        directories = finished_levels(runs, case, [n for n, _ in levels])
        for n, arguments in levels:
            if n not in directories:
                continue
            check_loading_time(directories[n], arguments)
            outcome = json.loads((directories[n] / "outcome.json").read_text())
            index.append({"case": case, "n": n, "command": command(runs, case, n, arguments),
                          "wall_time_seconds": round(outcome["wall_time_seconds"], 1), "steps": outcome["steps"],
                          "warnings": "; ".join(outcome.get("warnings", []))})
        if not directories or case.endswith(f"_P{RATE_PERIODS:g}"):
            continue
        histories = {n: rows_every(io.read_history(d)) for n, d in directories.items()}
        lead = lead_wall(directories[max(directories)])
        stops = []
        for n, directory in directories.items():
            status, h = json.loads((directory / "outcome.json").read_text())["status"], histories[n]
            if status != "finished":
                stops.append(f"  n = {n} stopped at D0 = {h['nominal_relative_density'][-1]:.4f} (D = "
                             f"{h['relative_density'][-1]:.4f}, ρ_{lead} = {h[f'relative_position_{lead}'][-1]:.4f}): "
                             f"{status.removeprefix('failed: ')}")
        keep = min(symmetric_rows(case, h) for h in histories.values())
        cut = [f"  rows from D0 = {h['nominal_relative_density'][keep]:.4f} on dropped at n = {n}: its equivalent walls "
               f"differ by more than {SYMMETRY_TOLERANCE:g} there" for n, h in histories.items() if len(h["time"]) > keep]
        histories = {n: {name: values[:keep] for name, values in h.items()} for n, h in histories.items()}
        slow_dir = Path(runs) / f"{case}_P{RATE_PERIODS:g}_n{RATE_LEVEL}"
        slow = rows_every(io.read_history(slow_dir)) if slow_dir.joinpath("outcome.json").exists() else None
        table = level_table(case, histories, lead, slow)
        cases[case] = (histories[max(histories)], table)
        report += case_block(case, histories, lead, table) + stops + cut
        for entry in index:
            if entry["case"] == case and entry["n"] == max(histories):
                entry["file"] = f"{case}.csv"
    return index, cases, report


def add(runs, data=None):
    """Put the plan's finished runs in ``runs`` into the dataset ``data`` (``validation/data/fem``).

    Writes ``<case>.csv`` (every second row of the finest level, as the other cases),
    ``convergence_<case>.csv`` where two levels or the slow run are finished (:func:`level_table`), the plan's rows
    of ``index.csv`` (the other rows kept) and ``README.md`` (its run table from the index, its
    report with this plan's block, :data:`REPORT_BLOCK`, replaced). Every run is read and checked
    first, so a failed check writes nothing."""
    from validation.fem_data import write_csv
    from validation.studies.study_fem_dataset import (
        read_entries, read_rate_sentence_and_spacing, read_report, write_index, write_readme)

    data = DATA_DIR if data is None else Path(data)
    index, cases, block = collect(runs)
    if not cases:
        raise ValueError(f"runs={str(runs)!r} holds no finished run of the plan")
    own = {case for case, *_ in plan()}
    kept = [entry for entry in read_entries(data) if entry["case"] not in own]
    report = without_block(read_report(data))
    rate_sentence, spacing = read_rate_sentence_and_spacing(data)
    print("\n".join(block))
    for case, (history, table) in cases.items():
        write_csv(data / f"{case}.csv", history)
        if table is not None:
            write_csv(data / f"convergence_{case}.csv", table)
    write_index(kept + index, data)
    write_readme(kept + index, report + block, rate_sentence, spacing, data)
    print(f"wrote {len(cases)} case files, index.csv and README.md to {data}")


def without_block(report):
    """The dataset README's report lines without this plan's block (it runs to the end)."""
    if REPORT_BLOCK not in report:
        return report
    return report[:report.index(REPORT_BLOCK) - 1]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("action", choices=("commands", "cost", "add"))
    parser.add_argument("--runs", default=RUNS, help=f"run directory ({RUNS})")
    parser.add_argument("--n", type=int, default=8, help="cost: mesh level of the measurements (8)")
    parser.add_argument("--periods", type=float, default=12.0, help="cost: short loading time [T1] (12)")
    parser.add_argument("--rate", type=float, default=3.7e6,
                        help="cost: element-steps/s of the planned runs (3.7e6: bench_fem on 2 idle cores)")
    args = parser.parse_args()
    if args.action == "commands":
        for case, n, arguments, _ in plan():
            print(command(args.runs, case, n, arguments))
    elif args.action == "add":
        from densecontact.cli import run_command

        sys.exit(run_command("study_fem_lattice", lambda: add(args.runs)))
    else:
        cost(args.n, args.periods, args.rate)


if __name__ == "__main__":
    main()
