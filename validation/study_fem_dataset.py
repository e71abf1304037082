"""The FEM reference dataset: its runs, the convergence study at n = 12, 16, 24, and the CSVs.

Cases (E = 10 GPa, R_p0 = 0.5 mm): the paper's eight hydrostatic cases ν ∈ {0.3, 0.4, 0.45, 0.49}
× σy ∈ {100, 200} MPa to ρ = 0.78 at n = 12, 16 and 24 (m = round(2n/3)); triaxial paths (closed
die 1:0:0, 1:0.5:0.5, 1:1:0.5) for ν = 0.3, σy = 100 MPa; a rigid-plastic check with E/σy = 1000
(σy = 10 MPa), hydrostatic at n = 12, 16, 24 and between two plates. Every run is loaded over
``LOADING_PERIODS`` = 480 T₁, the closed die over ``CLOSED_DIE_FACTOR`` × that; per hydrostatic
case a slow run at n = 12 over ``RATE_PERIODS`` = 960 T₁ measures the dataset's remaining
loading-rate error.

``commands`` prints one ``python -m fem_reference …`` line per run (run them with ``nice -n 15``;
each is resumable with ``--resume DIR``). ``extract`` reads the finished runs and

- prints, per hydrostatic case and at selected ρ, the force, contact area and R_eq at each level,
  the Richardson value f* and the observed order p solved from the three levels (refinement ratios
  4/3 and 3/2 differ, so p is the root of (h1^p − h2^p)/(h2^p − h3^p) = (f2 − f1)/(f3 − f2)), and
  the error estimate |f3 − f*|/|f*| of the finest level, and the loading-rate error
  (:func:`rate_error`: n = 12 over 480 T₁ against n = 12 over 960 T₁);
- writes ``validation/data/fem/``: one CSV per case at the finest level available (every second
  history row, Δρ = 0.001), ``convergence_<case>.csv`` (the levels, f*, p and error at every ρ),
  and ``index.csv`` (file, case, level, command, wall time, steps, the warnings of the run's end
  checks in ``outcome.json``).

``replace --case CASE`` rewrites one triaxial run's files (:func:`replace`), for a run redone when
the others are not at hand.

    python validation/study_fem_dataset.py commands [--runs /work/runs/fem480]
    python validation/study_fem_dataset.py extract  [--runs /work/runs/fem480]
    python validation/study_fem_dataset.py replace --case triaxial_closed_die_nu0.30_sy100 [--runs …]
"""

import argparse
import csv
import json
import math
import os
import subprocess
import time
from pathlib import Path

import numpy as np
from scipy.ndimage import maximum_filter1d
from scipy.optimize import brentq

from densecontact import io
from validation.cases import triaxial_case_name, triaxial_final_position

DATA = Path(__file__).resolve().parent / "data" / "fem"
LEVELS = (12, 16, 24)
HYDROSTATIC = [(nu, sy) for nu in (0.3, 0.4, 0.45, 0.49) for sy in (100, 200)]
TRIAXIAL = {"closed_die": "1,0,0", "1-0.5-0.5": "1,0.5,0.5", "1-1-0.5": "1,1,0.5"}
QUANTITIES = ("force_x", "area_x", "tributary_area_x", "equivalent_radius")
PLATES = "rigid_plastic_plates_nu0.30_sy10"
RIGID_PLASTIC = "rigid_plastic_hydrostatic_nu0.30_sy10"
"""The E/σy = 1000 hydrostatic case, run at every level of ``LEVELS`` like the eight cases: its
hourglass energy is a larger share (8–15 % of the internal energy at n = 24), so its mesh error
must be measured too."""
SMOOTHING_ROWS = 11  # of the CSV rows, Δρ ≈ 0.001 apart
RUNS = "/work/runs/fem480"
"""Where the runs are (default of ``--runs``; the commands in ``index.csv`` name that directory)."""
TABLE_RHO = (0.98, 0.95, 0.90, 0.85, 0.82, 0.81, 0.80, 0.79, 0.78)
LOADING_PERIODS = 480
"""Loading time [T₁] of every run of the dataset but the closed die (``CLOSED_DIE_FACTOR``): from
480 T₁ on, doubling it changes the wall force by less than 0.5 % for every hydrostatic case at
n = 12 (``validation/study_fem_rate.py``, table in the data README)."""
RATE_PERIODS = 2 * LOADING_PERIODS
"""Loading time [T₁] of the slow n = 12 run of each hydrostatic case, which measures the rate error."""
CLOSED_DIE_FACTOR = 2
"""The closed die is loaded over ``CLOSED_DIE_FACTOR`` × ``LOADING_PERIODS`` (its wall travels
0.40 R_p0, the hydrostatic walls 0.22 R_p0): from 480 to 960 T₁ its wall force still changes by
0.55 % at one row, from 960 to 1920 T₁ by at most 0.20 % (median 0.03 %; ``python
validation/study_fem_rate.py --n 16 --cases 0.3:100e6 --rates 1,0,0 --to 0.6 --periods
480,960,1920``)."""

RATE_LEVEL = 12
RATE_BAND_ROWS = 5
"""Rows (Δρ ≈ 0.001 apart) of the running maximum that widens the loading-rate error to a band:
the pore-closure knee and the first contacts sit within one row of each other at n = 12, 16, 24."""
RATE_SAFETY = 2.0
"""Factor on the n = 12 band for the finer mesh levels, whose loading-rate change is larger in places.
At n = 16 (``python validation/study_fem_rate.py --n 16 --cases NU:SY --periods 30,480
--correct-from 12``, all eight cases; table in the data README) the change from 30 to 480 T₁
leaves the undoubled n = 12 band at 12–24 % of the rows, by up to 0.75 %, and twice the band at
one row in two cases (at most 0.44 %) and at 6 % of the rows of ν = 0.49, σy = 200 MPa (at most
0.12 %); at n = 24 (``--n 24``) twice the band covers every row but 2 % of the rows of ν = 0.45,
σy = 100 MPa (at most 0.27 %) and 6 % of those of both ν = 0.49 cases (at most 0.40 %). The
dataset's band (:func:`rate_columns`) also carries :func:`rate_extrapolation`."""


def slow_case(case, periods=RATE_PERIODS):
    """Name of the slow run (over ``periods`` T₁) of a hydrostatic case."""
    return f"{case}_P{periods:g}"


def case_name(nu, sy):
    return f"hydrostatic_nu{nu:.2f}_sy{sy:g}"


def slow_cases():
    """Names of the slow runs of every hydrostatic case (:func:`slow_case`)."""
    return {slow_case(case_name(nu, sy)) for nu, sy in HYDROSTATIC}


def plan():
    """(case, level, arguments) of every run of the dataset."""
    runs = []
    for nu, sy in HYDROSTATIC:
        for n in LEVELS:
            runs.append((case_name(nu, sy), n, f"hydrostatic --nu {nu} --yield-stress {sy}e6 --n {n} --to 0.78 "
                         f"--loading-periods {LOADING_PERIODS}"))
    for name, rates in TRIAXIAL.items():
        runs.append((triaxial_case_name(name), 16,
                     f"triaxial --rates {rates} --nu 0.3 --yield-stress 100e6 --n 16 "
                     f"--to {triaxial_final_position(name)} --loading-periods {triaxial_loading_periods(name)}"))
    for n in LEVELS:
        runs.append((RIGID_PLASTIC, n, f"hydrostatic --nu 0.3 --yield-stress 10e6 --n {n} --to 0.78 "
                     f"--loading-periods {LOADING_PERIODS}"))
    runs.append((PLATES, 24,  # n = 24: the contact patch is small at first
                 f"triaxial --rates 0,0,1 --start 2,2,1 --nu 0.3 --yield-stress 10e6 --n 24 --to 0.9 "
                 f"--loading-periods {LOADING_PERIODS}"))
    for nu, sy in HYDROSTATIC:
        runs.append((slow_case(case_name(nu, sy)), RATE_LEVEL,
                     f"hydrostatic --nu {nu} --yield-stress {sy}e6 --n {RATE_LEVEL} --to 0.78 "
                     f"--loading-periods {RATE_PERIODS}"))
    return runs


def command(runs, case, n, arguments):
    return f"nice -n 15 python -m fem_reference {arguments} --out {Path(runs) / f'{case}_n{n}'}"


def check_loading_time(directory, arguments):
    """ValueError unless the run in ``directory`` was loaded over the plan's ``--loading-periods``."""
    planned = float(arguments.split("--loading-periods ")[1].split()[0])  # every plan() entry has it
    run = io.read_run_json(directory)["parameters"]["scene"].get("loading_periods")
    if run is None:
        raise ValueError(f"{directory}/run.json has no loading time: not a run of fem_reference's scenes")
    if not math.isclose(run, planned, rel_tol=1e-12):
        raise ValueError(f"{directory} was loaded over {run:g} T₁, the plan says {planned:g} T₁: "
                         "point --runs at the dataset's runs")


def finished(directory):
    outcome = Path(directory) / "outcome.json"
    return outcome.exists() and json.loads(outcome.read_text())["status"] == "finished"


def observed_order(f1, f2, f3, h=(1 / 12, 1 / 16, 1 / 24)):
    """Order p ∈ [0.5, 6] of f(h) = f* + C h^p through three levels, else NaN (not monotone, or
    not in the asymptotic range)."""
    e21, e32 = f2 - f1, f3 - f2
    if e32 == 0.0 or e21 / e32 <= 0.0:
        return math.nan
    ratio = e21 / e32

    def residual(p):
        return (h[0] ** p - h[1] ** p) / (h[1] ** p - h[2] ** p) - ratio

    try:  # orders outside [0.5, 6] say the levels are not in the asymptotic range
        return brentq(residual, 0.5, 6.0)
    except ValueError:
        return math.nan


def richardson(f1, f2, f3, h=(1 / 12, 1 / 16, 1 / 24)):
    """(f*, p, |f3 − f*|/|f*|); where p is undefined, f* = f3 and the error is 2|f3 − f2|/|f3| (p = 1)."""
    p = observed_order(f1, f2, f3, h)
    if math.isnan(p):
        return f3, p, 2.0 * abs(f3 - f2) / abs(f3) if f3 else math.nan
    extrapolated = f3 + (f3 - f2) * h[2] ** p / (h[1] ** p - h[2] ** p)
    return extrapolated, p, abs(f3 - extrapolated) / abs(extrapolated)


def at_positions(rho, positions, values):
    """``values`` of a run whose walls sit at ``positions`` (ρ, falling with time), linearly
    interpolated at ``rho``."""
    return np.interp(rho, positions[::-1], values[::-1])


def relative_change(force, reference):
    """|F − F_ref|/F_ref; 0 where both are 0, inf where only F_ref is."""
    return change_over(np.abs(force - reference), reference)


def change_over(change, scale):
    """change / scale for a scale >= 0: 0 where both are 0, inf where only the scale is."""
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(scale > 0.0, change / scale, np.where(change == 0.0, 0.0, np.inf))


def rate_extrapolation(periods, slow_periods):
    """Factor from the change between loading times P < Q to the rate error of the faster run.

    For a change first order in the loading rate, F(P) = F_∞ + C/P, the error of the faster run is
    F(P) − F_∞ = Q/(Q − P) · (F(P) − F(Q)): 2 for a doubling, 16/15 for 30 against 480 T₁.
    """
    if not slow_periods > periods > 0:
        raise ValueError(f"slow_periods must exceed periods > 0, got periods={periods!r}, slow_periods={slow_periods!r}")
    return slow_periods / (slow_periods - periods)


RATE_BAND_FACTOR = RATE_SAFETY * rate_extrapolation(LOADING_PERIODS, RATE_PERIODS)
"""Factor of the dataset's loading-rate band on the widened n = 12 change (:func:`rate_columns`)."""


def rate_error(rho, force, slow_rho, slow_force, window=RATE_BAND_ROWS, safety=RATE_SAFETY):
    """Loading-rate change of a force curve: ``safety`` × |F − F_slow|/F_slow, widened to a band.

    The slow run's force is interpolated linearly at the rows ``rho`` (its rows sit at other
    ρ, because the 2 T₁ ramp-up is a different share of its loading), and the relative
    difference at each row is replaced by its largest value within ``window`` rows around it,
    so that the band also covers a mesh level whose steep parts (the first contacts, the
    pore-closure knee) sit a row or two away; ``safety`` covers the larger rate error of the
    finer levels (``RATE_SAFETY``); :func:`rate_columns` also extrapolates it to infinitely slow
    loading. 0 where both forces are 0.

    Parameters
    ----------
    rho, force : ndarray
        ρ = w/R_p0 (decreasing) and the face force [N] of the faster run.
    slow_rho, slow_force : ndarray
        The same of the slow run (``RATE_PERIODS``).
    window : int
        Rows of the running maximum (odd).
    safety : float
        Factor on the band, >= 1.
    """
    change = relative_change(force, at_positions(rho, slow_rho, slow_force))
    return safety * maximum_filter1d(change, size=window, mode="nearest")


def rate_columns(rho, force, slow_rho, slow_force, periods=LOADING_PERIODS, slow_periods=RATE_PERIODS):
    """The loading-rate columns of ``convergence_<case>.csv`` at the rows ``rho``: the slow run's
    force ``force_x_n12_P960`` and ``force_x_rate_error``, the loading-rate error of ``force``
    (loaded over ``periods`` T₁): :func:`rate_error` against the run over ``slow_periods`` T₁
    with the safety factor ``RATE_SAFETY`` × :func:`rate_extrapolation`."""
    safety = RATE_SAFETY * rate_extrapolation(periods, slow_periods)
    return {f"force_x_n{RATE_LEVEL}_P{slow_periods:g}": at_positions(rho, slow_rho, slow_force),
            "force_x_rate_error": rate_error(rho, force, slow_rho, slow_force, safety=safety)}


def rows_every(history, stride=2):
    return {name: values[::stride] for name, values in history.items()}


def write_csv(path, columns):
    names = list(columns)
    with open(path, "w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        writer.writerow(names)
        for row in zip(*(columns[name] for name in names)):
            writer.writerow([f"{v:.9g}" for v in row])


def extract(runs):
    """Rewrite every CSV of ``DATA`` (and its README) from the finished runs of the plan in ``runs``.

    Every run is read and checked (loading time, rows at the same ρ) before the first file is
    written, so a failed check leaves ``DATA`` as it was."""
    index = []
    for case, n, arguments in plan():
        directory = Path(runs) / f"{case}_n{n}"
        if not finished(directory):
            continue
        check_loading_time(directory, arguments)
        outcome = json.loads((directory / "outcome.json").read_text())
        index.append({"case": case, "n": n, "command": command(runs, case, n, arguments),
                      "wall_time_seconds": round(outcome["wall_time_seconds"], 1), "steps": outcome["steps"],
                      "warnings": "; ".join(outcome.get("warnings", []))})
    finest, written = {}, {}
    slow = slow_cases()
    for entry in index:
        if entry["case"] not in slow and entry["n"] >= finest.get(entry["case"], {"n": 0})["n"]:
            finest[entry["case"]] = entry
    for case, entry in finest.items():
        entry["file"] = f"{case}.csv"
        written[case] = rows_every(io.read_history(Path(runs) / f"{case}_n{entry['n']}"))
    report, tables = [], {}
    for case in [case_name(nu, sy) for nu, sy in HYDROSTATIC] + [RIGID_PLASTIC]:
        lines, tables[case] = convergence_table(runs, case)
        report += lines
    report += triaxial_summary(runs)
    report += rigid_plastic_summary(runs)
    report += area_revision_check(runs)
    print("\n".join(report))
    DATA.mkdir(parents=True, exist_ok=True)
    for stale in DATA.glob("*.csv"):  # a case whose runs are missing must not keep old files
        stale.unlink()
    for case, entry in finest.items():
        write_csv(DATA / entry["file"], written[case])
    for case, table in tables.items():
        if table is not None:
            write_csv(DATA / f"convergence_{case}.csv", table)
    write_index(index)
    spacing = row_spacing([rows for case, rows in written.items() if case.startswith("hydrostatic_")])
    write_readme(index, report, rate_overview(tables), spacing)
    print(f"wrote {len(finest)} case files, index.csv and README.md to {DATA}")


INDEX_COLUMNS = ("case", "n", "file", "wall_time_seconds", "steps", "warnings", "command")


def write_index(index, data=DATA):
    """``data/index.csv`` from the run entries of :func:`extract` (``file`` empty for a level that is
    only in a convergence table)."""
    with open(data / "index.csv", "w", newline="", encoding="utf-8") as handle:
        writer = csv.DictWriter(handle, INDEX_COLUMNS)
        writer.writeheader()
        for entry in index:
            writer.writerow({"file": entry.get("file", ""), **entry})


def read_entries(data=DATA):
    """The run entries of ``data/index.csv`` as :func:`extract` made them (:func:`write_index`)."""
    from validation.fem_data import read_index

    index = read_index(data)
    for entry in index:
        entry["steps"] = int(entry["steps"])
        if not entry["file"]:
            del entry["file"]
    return index


def read_report(data=DATA):
    """The report lines at the end of ``data/README.md`` (:func:`write_readme`), one per line."""
    lines = (data / "README.md").read_text().split("\n")
    start = lines.index(REPORT_HEADER) + 3  # the header, a blank line, the opening fence
    end = len(lines) - 1 - lines[::-1].index("```")
    return lines[start:end]


def read_rate_sentence_and_spacing(data=DATA):
    """(:func:`rate_overview`, :func:`row_spacing`) of the hydrostatic files in ``data``, as
    :func:`extract` computed them from the runs."""
    from validation.fem_data import read_csv_columns

    cases = [case_name(nu, sy) for nu, sy in HYDROSTATIC]
    tables = {case: read_csv_columns(data / f"convergence_{case}.csv") for case in cases}
    rows = [read_csv_columns(data / f"{case}.csv") for case in cases]
    return rate_overview(tables), row_spacing(rows)


def splice_report(report, case, block, area_line):
    """``report`` (lines) with the :func:`triaxial_block` of ``case`` replaced by ``block`` and its
    line of the area check (:func:`area_check_line`) by ``area_line``; the rest as it was."""
    lines = "\n".join(report).split("\n")
    new = "\n".join(block).split("\n")  # a blank line, then the block's header line
    try:
        start = lines.index(new[1]) - 1
        area = next(k for k, line in enumerate(lines) if line.split()[:1] == [f"{case}_n16"])
    except (ValueError, StopIteration):
        raise ValueError(f"case={case!r} has no triaxial block and area-check line in the report") from None
    end = start + 1
    while end < len(lines) and lines[end]:
        end += 1
    lines[area] = area_line
    return lines[:start] + new + lines[end:]


def check_scene(directory, arguments):
    """ValueError unless the run in ``directory`` is the scene of the plan's command ``arguments``."""
    from fem_reference.__main__ import scene_from_arguments

    planned = scene_from_arguments(arguments.split()).record()["scene"]
    if io.read_run_json(directory)["parameters"]["scene"] != planned:
        raise ValueError(f"{directory} holds another scene than the plan's `{arguments}`")


def replace(runs, case, data=DATA):
    """Rewrite one triaxial run's files in ``data`` from ``runs``, keeping the rest as extracted.

    For a triaxial path whose run changed (the closed die, reloaded over ``CLOSED_DIE_FACTOR`` ×
    480 T₁) when the other runs are not at hand: checks that ``runs/<case>_n16`` is the plan's scene and
    finished, then writes ``<case>.csv``, its row of ``index.csv`` and ``README.md`` (regenerated:
    the run table from ``index.csv``, the loading-rate sentence and row spacing from the
    hydrostatic files, the report with this run's triaxial block and area-check line replaced).
    The hydrostatic and rigid-plastic runs enter convergence tables: they need :func:`extract`.
    """
    cases = [triaxial_case_name(name) for name in TRIAXIAL]
    if case not in cases:
        raise ValueError(f"case must be one of {cases} (the other runs need extract), got {case!r}")
    (_, n, arguments), = [entry for entry in plan() if entry[0] == case]
    directory = Path(runs) / f"{case}_n{n}"
    if not finished(directory):
        raise ValueError(f"{directory} holds no finished run")
    check_scene(directory, arguments)
    outcome = json.loads((directory / "outcome.json").read_text())
    history = io.read_history(directory)
    index = read_entries(data)
    rows = [k for k, entry in enumerate(index) if entry["case"] == case and entry["n"] == n]
    if len(rows) != 1:
        raise ValueError(f"{data}/index.csv has {len(rows)} rows of {case} at n = {n}, expected 1")
    index[rows[0]] = {"case": case, "n": n, "file": f"{case}.csv", "command": command(runs, case, n, arguments),
                      "wall_time_seconds": round(outcome["wall_time_seconds"], 1), "steps": outcome["steps"],
                      "warnings": "; ".join(outcome.get("warnings", []))}
    block, area_line = triaxial_block(case, history), area_check_line(directory, surface_edited())
    report = splice_report(read_report(data), case, block, area_line)
    rate_sentence, spacing = read_rate_sentence_and_spacing(data)
    print("\n".join(block + [area_line]))
    write_csv(data / f"{case}.csv", rows_every(history))
    write_index(index, data)
    write_readme(index, report, rate_sentence, spacing, data)
    print(f"wrote {case}.csv, its row of index.csv and README.md in {data}")


README_HEAD = r"""# FEM reference dataset (fem_reference, issue 4)

Single-particle wall-compression histories from `fem_reference`: the paper's eight hydrostatic
cases, triaxial paths and a rigid-plastic check. E = 10 GPa, R_p0 = 0.5 mm, compressible
neo-Hookean (`quadratic`: p = κ(1 − J), Eq. S-4) with von Mises plasticity on the Kirchhoff
stress, no hardening; one-point hexahedra with the EAS-derived hourglass stiffness and the
Flanagan–Belytschko γ vectors; octant mesh `octant_mesh(n, m = round(2n/3))`. The walls start at
rest touching the poles, ramp up over 2 T₁ and then move at constant rates; the fastest wall
reaches `to`·R_p0 after 480 fundamental periods T₁, the closed die's after 960 T₁ (from there
on, doubling the loading time changes the wall force by less than 0.5 %: Loading rate, below),
mass-proportional damping ξ = 0.05 of the fundamental mode.

**Every value is for the full particle** (the octant's force and contact area × 4, its volume and
energies × 8), SI units. Each CSV holds every second history row: rows are evenly spaced in
time, so after the 2 T₁ ramp-up they are evenly spaced in the fastest wall's position,
Δρ = ROW_SPACING (median) in the hydrostatic CSVs (the other runs' walls travel other distances
in as many rows). Row 0 is the undeformed state. The rows sit at the same ρ at every
mesh level (to within the wall's travel in one time step, which `extract` checks to be below 1 %
of the spacing and prints per case), so levels compare row by row.

Conventions the comparison with the contact law needs:
- ρ = `relative_position_x` = w_x/R_p0 and r̄ = `scaled_position_x` = w_x/R_eq, with
  R_eq = (3V/4π)^(1/3) and V the mesh volume normalised by its **discrete initial value**
  (so R_eq = R_p0 and V = 4πR_p0³/3 at t = 0; the discrete volume of the mesh is in `run.json`:
  `initial_volume_discrete`, and `volume_normalisation` = (4πR_p0³/3)/that).
- `force_x` is the compressive force on one face (−Σ internal force over the nodes in contact);
  `reaction_x` is the symmetry-plane reaction (equal to it in equilibrium).
- `area_x`: contact area with an interpolated boundary (polygons through the contact nodes and
  the point where the free surface continued from the first free node meets the wall);
  `tributary_area_x`: nodal tributary area. On a discrete truncated sphere at n = 24 they bracket
  the exact quarter disc, +0.6 … +1.9 % and −0.7 … −1.4 % (`tests/test_fem_reference_scenes.py`).
- `relative_density` = V_h/(w_x w_y w_z) (mesh volume over cell; exactly 1 when the cell is filled);
  `nominal_relative_density` = V_p0/(8 w_x w_y w_z).
- `average_stress_xx` = −2 force_x w_x / V (Eq. S-2, tension positive); `pressure` = −tr σ/3 (S-3).

## Hourglass energy

The hourglass stiffness is elastic (`fem_reference.hourglass_moduli`: the EAS-derived moduli from
μ and ν), so in an element that flows plastically it resists the non-uniform part of the
deformation more than the material would. Its share of the work is in every CSV
(`hourglass_to_internal`) and, per case and level, in the convergence tables at the end
(`hourglass/internal energy`). In the eight cases it falls from 6–9 % at ρ = 0.98 (and at most
3–6 % from ρ = 0.95 on) at n = 12 to 2–3 % (at most 1.7 %) at n = 24. In the rigid-plastic check
(E/σy = 1000: the flow stress is small against the elastic moduli) it is 33 % at ρ = 0.98 (at
most 22 % from ρ = 0.95 on) at n = 12, 25 % (15 %) at n = 16 and 15 % (8 %) at n = 24, about
halving as n doubles; between two plates (n = 24) it is 28 % and 18 % at a/R = 0.09 and 0.15,
where p/σy = 3.8 and 3.6 exceed Tabor's 2.8–3. `python validation/study_fem_hourglass.py --n 8,12`
(hydrostatic, ν = 0.3, loading over 120 T₁, the hourglass moduli × s with `hourglass_scale`)
measures what that costs: halving the moduli lowers the force of σy = 100 MPa by a median
2.2 % at n = 8 and 0.6 % at n = 12 over ρ ∈ [0.82, 0.98], that of σy = 10 MPa by 9.7 % and
5.2 %, and the latter's offset above the former from 30.8 % to 21.4 % (n = 8) and from 17.6 % to
12.3 % (n = 12). The rigid-plastic hydrostatic run is therefore run at n = 12, 16 and 24 like the
eight cases (its convergence table below), and the validation reports the rigid-plastic offset
of the R_eq collapse at each level.

## Loading rate

The quasi-static criterion: the largest change |ΔF|/F of the wall force over ρ ∈ [0.78, 0.98]
stays below 0.5 % when the loading time is doubled.

`nice -n 15 python validation/study_fem_rate.py --n 12 --cases NU:SY --periods P1,P2,…` compares
wall forces at equal ρ over ρ ∈ [0.78, 0.98] when the loading time is doubled (ξ = 0.05, ramp
2 T₁; the slower run linearly interpolated at the faster run's ρ); `--outputs 4400` repeats it with
ten times finer history rows, which removes the interpolation error where F is steep. The rows
below come from `--periods 15,30,60,120,240,480,960` (ν = 0.3, σy = 100 MPa), `--cases 0.49:100e6
--periods 15,30,60,120,240,480,960`, `--cases 0.4:100e6,0.3:200e6,0.4:200e6 --periods
120,240,480,960`, `--cases 0.45:100e6,0.45:200e6 --periods 240,480,960`, `--cases 0.49:200e6
--periods 480,960`, and at n = 16 `--n 16 --cases 0.3:100e6 --periods 30,120,240,480`:

| mesh, case | P → 2P [T₁] | max \|ΔF\|/F | median | where the max is | max KE/IE at P |
|---|---|---|---|---|---|
| n = 12, ν = 0.3, σy = 100 MPa | 15 → 30 | 2.73 % | 0.92 % | ρ = 0.805 | 1.1e-2 |
| n = 12, ν = 0.3, σy = 100 MPa | **30 → 60** | 1.03 % (1.05 % with 4400 rows) | **0.34 %** | ρ = 0.814 | 2.9e-3 |
| n = 12, ν = 0.3, σy = 100 MPa | 60 → 120 | 0.45 % (0.56 %) | 0.16 % | ρ = 0.965 | 5.4e-4 |
| n = 12, ν = 0.3, σy = 100 MPa | 120 → 240 | 0.27 % | 0.07 % | ρ = 0.801 | 1.4e-4 |
| n = 12, ν = 0.3, σy = 100 MPa | 240 → 480 | 0.21 % | 0.04 % | ρ = 0.965 | 3.2e-5 |
| n = 12, ν = 0.3, σy = 100 MPa | 480 → 960 | 0.25 % | 0.02 % | ρ = 0.972 | 7.3e-6 |
| n = 16, ν = 0.3, σy = 100 MPa | 120 → 240 | 0.32 % | 0.07 % | ρ = 0.979 | 1.3e-4 |
| n = 16, ν = 0.3, σy = 100 MPa | 240 → 480 | 0.24 % | 0.04 % | ρ = 0.974 | 3.3e-5 |
| n = 12, ν = 0.3, σy = 200 MPa | 120 → 240 | 0.21 % | 0.04 % | ρ = 0.966 | 1.2e-4 |
| n = 12, ν = 0.3, σy = 200 MPa | 240 → 480 | 0.09 % | 0.02 % | ρ = 0.942 | 2.7e-5 |
| n = 12, ν = 0.3, σy = 200 MPa | 480 → 960 | 0.18 % | 0.01 % | ρ = 0.963 | 5.3e-6 |
| n = 12, ν = 0.4, σy = 100 MPa | 120 → 240 | 0.35 % | 0.07 % | ρ = 0.808 | 1.1e-4 |
| n = 12, ν = 0.4, σy = 100 MPa | 240 → 480 | 0.19 % | 0.04 % | ρ = 0.802 | 3.0e-5 |
| n = 12, ν = 0.4, σy = 100 MPa | 480 → 960 | 0.38 % | 0.02 % | ρ = 0.966 | 6.5e-6 |
| n = 12, ν = 0.4, σy = 200 MPa | 120 → 240 | 0.18 % | 0.04 % | ρ = 0.971 | 9.7e-5 |
| n = 12, ν = 0.4, σy = 200 MPa | 240 → 480 | 0.21 % | 0.02 % | ρ = 0.964 | 2.5e-5 |
| n = 12, ν = 0.4, σy = 200 MPa | 480 → 960 | 0.16 % | 0.01 % | ρ = 0.967 | 5.1e-6 |
| n = 12, ν = 0.45, σy = 100 MPa | 240 → 480 | 0.36 % | 0.04 % | ρ = 0.966 | 3.3e-5 |
| n = 12, ν = 0.45, σy = 100 MPa | 480 → 960 | 0.33 % | 0.02 % | ρ = 0.969 | 7.7e-6 |
| n = 12, ν = 0.45, σy = 200 MPa | 240 → 480 | 0.19 % | 0.02 % | ρ = 0.965 | 2.3e-5 |
| n = 12, ν = 0.45, σy = 200 MPa | 480 → 960 | 0.24 % | 0.01 % | ρ = 0.971 | 5.4e-6 |
| n = 12, ν = 0.49, σy = 100 MPa | 15 → 30 | 11.3 % | 1.12 % | ρ = 0.804 | 1.8e-2 |
| n = 12, ν = 0.49, σy = 100 MPa | **30 → 60** | 3.85 % (4.04 %) | **0.38 %** | ρ = 0.804 | 4.0e-3 |
| n = 12, ν = 0.49, σy = 100 MPa | 60 → 120 | 2.95 % (1.87 %) | 0.16 % | ρ = 0.805 | 9.7e-4 |
| n = 12, ν = 0.49, σy = 100 MPa | 120 → 240 | 1.55 % | 0.07 % | ρ = 0.805 | 2.2e-4 |
| n = 12, ν = 0.49, σy = 100 MPa | 240 → 480 | 0.92 % | 0.03 % | ρ = 0.805 | 5.7e-5 |
| n = 12, ν = 0.49, σy = 100 MPa | 480 → 960 | 0.24 % | 0.02 % | ρ = 0.805 | 1.4e-5 |
| n = 12, ν = 0.49, σy = 200 MPa | 480 → 960 | 0.27 % | 0.01 % | ρ = 0.957 | 6.4e-6 |

**From 480 T₁ on the criterion holds for every hydrostatic case**: doubling 480 to 960 T₁
changes the force by at most 0.16–0.38 % (median 0.01–0.02 %) in all eight at n = 12. For
ν ≤ 0.4 it holds from 120 T₁ on (at n = 12, and for ν = 0.3, σy = 100 MPa at n = 16 too), for
ν = 0.45 from 240 T₁ (the fastest loading run for it), for ν = 0.49 only from 480 T₁. The median
change is first order in the loading rate (it halves with each doubling); from 240 T₁ on the
largest change mostly no longer falls. For ν = 0.49, σy = 100 MPa it sits at the knee where the
pores close and the force rises tenfold within Δρ ≈ 0.01 (ρ ≈ 0.805): the curves of two loading
times there are shifted by Δρ = 1.3·10⁻³ (30 → 60 T₁) to 1.5·10⁻⁴ (120 → 240 T₁). At 480 → 960
T₁ it sits in the other cases at ρ ≈ 0.96–0.97, where a ring of nodes enters contact while the
force is still small, a discrete event whose timing shifts a little with the rate.

**The triaxial paths change more.** `python validation/study_fem_rate.py --n 16 --cases 0.3:100e6
--rates R --periods 30,480,960` (`--to 0.6` for the closed die; at each row the largest change of
the three walls' forces over the largest wall force): from 30 to 480 T₁ the closed die (1:0:0)
changes by a median 2.00 % (max 2.48 %, 94 % of the rows above 0.5 %, its axial force higher at
99 %), 1:0.5:0.5 by 0.69 % (1.35 %) and 1:1:0.5 by 0.76 % (1.44 %), against 0.64 % (1.50 %) for
the hydrostatic path at n = 16. The closed-die wall travels 0.40 R_p0 in the loading time, the
hydrostatic walls 0.22 R_p0. From 480 to 960 T₁ the closed die changes by a median 0.06 % and at
most 0.55 % (at ρ = 0.973, where nodes enter contact; under 1 % of the rows above 0.5 %),
1:0.5:0.5 by 0.02 % (0.24 %) and 1:1:0.5 by 0.02 % (0.33 %). So the closed die is loaded over
960 T₁ (`CLOSED_DIE_FACTOR` = 2): from 960 to 1920 T₁ (`--periods 480,960,1920`) it changes by a
median 0.03 % and at most 0.20 % (at ρ = 0.972; KE/IE at most 7.6·10⁻⁶ over 960 T₁). Its file
was rewritten from the 960 T₁ run with `python validation/study_fem_dataset.py replace --case
triaxial_closed_die_nu0.30_sy100`, the other files left as extracted. The triaxial paths have no
slow run of their own in the dataset, so the validation's triaxial comparison carries no FEM rate
uncertainty; the previous dataset loaded them over 30 T₁, with the larger error.

**The rigid-plastic check changes most.** With E/σy = 1000 (`--n 16 --cases 0.3:10e6 --periods
30,480,960`) the hydrostatic force changes from 30 to 480 T₁ by a median 5.33 % (max 20.2 % at
ρ = 0.808, 94 % of the rows above 0.5 %). A loading time in units of T₁ fixes the wall speed
relative to the elastic wave speed, so the inertial stresses, of order density × speed², scale
with E, and relative to σy with E/σy: ten times those of the σy = 100 MPa cases. From 480 to
960 T₁ it changes by a median 0.15 % and at most 0.41 %. In the previous dataset
`rigid_plastic_hydrostatic_nu0.30_sy10.csv` was loaded over 30 T₁ and overstated the
quasi-static force at 95 % of its rows (column `F_P > F_2P`), and with it the rigid-plastic
offset of the validation's scaled-force collapse.

**The dataset is loaded over 480 T₁.** The previous one was loaded over 30 T₁, where the
median change on doubling was below 0.5 % (0.34 %, 0.38 %) but the maximum was not (1.0 %,
3.9 %), and 20 % (ν = 0.3) and 34 % (ν = 0.49) of the rows changed by more than 0.5 %; 480 T₁
takes 16 × as many time steps.

**Its remaining loading-rate error is measured.** Each hydrostatic case also has a run at n = 12
over 960 T₁ (`<case>_P960` in `index.csv`). `convergence_<case>.csv` holds its force at the
dataset's rows (`force_x_n12_P960`) and `force_x_rate_error`: four times the largest value of
|F(n = 12, 480 T₁) − F(n = 12, 960 T₁)|/F(n = 12, 960 T₁) within ±2 rows (Δρ = ±0.002: the knee and
the first contacts sit within one row of each other at n = 12, 16 and 24). One factor 2 =
960/(960 − 480) extrapolates the change to infinitely slow loading, the change being first order
in the rate (`rate_extrapolation`); the other, `RATE_SAFETY`, covers the larger change of the
finer meshes (below). The validation (`python -m validation`) adds
`force_x_rate_error` to the Richardson error as the FEM's uncertainty. RATE_OVERVIEW

**A finer mesh changes more, and a correction does not transfer.** This was measured on the
30 T₁ loading, where the changes are large enough to compare: `python
validation/study_fem_rate.py --n 16 --cases NU:SY --periods 30,480 --correct-from 12` repeats the
30 → 480 T₁ comparison at n = 16 for each case (and `--n 12 … --periods 30,480` at n = 12); the
largest change is on every history row (not every second, as in the CSVs), the band columns on the
CSV rows. The band is the n = 12 difference widened over ±2 rows (`rate_error`), undoubled and
doubled; "corrected" is F₁₆(30 T₁) + F₁₂(480 T₁) − F₁₂(30 T₁) against F₁₆(480 T₁):

| case (σy in MPa) | max change n = 12 | n = 16 (median) | n = 16 outside the band | outside 2 × the band | corrected: max (median) |
|---|---|---|---|---|---|
| ν 0.3, σy 100 | 1.32 % | 1.50 % (0.64 %) | 22 % of rows, ≤ 0.75 % | 1 row, 0.44 % (ρ = 0.961) | 1.25 % (0.15 %) |
| ν 0.3, σy 200 | 0.89 % | 1.04 % (0.30 %) | 14 %, ≤ 0.23 % | none | 0.66 % (0.09 %) |
| ν 0.4, σy 100 | 2.20 % | 2.28 % (0.60 %) | 18 %, ≤ 0.43 % | none | 1.29 % (0.14 %) |
| ν 0.4, σy 200 | 0.90 % | 0.93 % (0.31 %) | 14 %, ≤ 0.26 % | none | 0.79 % (0.10 %) |
| ν 0.45, σy 100 | 2.87 % | 2.97 % (0.60 %) | 24 %, ≤ 0.40 % | none | 1.28 % (0.12 %) |
| ν 0.45, σy 200 | 1.38 % | 1.35 % (0.31 %) | 12 %, ≤ 0.40 % | none | 0.76 % (0.11 %) |
| ν 0.49, σy 100 | 4.80 % | 5.53 % (0.61 %) | 13 %, ≤ 0.73 % | 1 row, 0.02 % | 2.47 % (0.25 %) |
| ν 0.49, σy 200 | 2.96 % | 3.14 % (0.33 %) | 21 %, ≤ 0.43 % | 6 % of rows, ≤ 0.12 % | 2.49 % (0.15 %) |

The n = 16 change is larger than the n = 12 one in seven of the eight cases and leaves the plain
n = 12 band at 12–24 % of the rows; twice the band covers it but for one row in two cases (ν = 0.3,
σy = 100 MPa at ρ = 0.961, where a node enters contact) and 6 % of the rows, by at most 0.12 %, for
ν = 0.49, σy = 200 MPa. The correction lowers the median difference to 0.09–0.25 % but the
maximum only to 0.66–2.49 %: the knee and the first
contacts sit at slightly different ρ on each mesh. So the rate difference is an uncertainty of the
dataset, not a correction to it.

At n = 24 the same comparison (`--n 24 --cases NU:SY --periods 30,480 --correct-from 12`) gives:

| case (σy in MPa) | max change n = 12 | n = 24 (median) | n = 24 outside the band | outside 2 × the band | corrected: max (median) |
|---|---|---|---|---|---|
| ν 0.3, σy 100 | 1.32 % | 1.54 % (0.67 %) | 27 % of rows, ≤ 0.42 % | none | 1.27 % (0.14 %) |
| ν 0.3, σy 200 | 0.89 % | 0.72 % (0.31 %) | 17 %, ≤ 0.18 % | none | 0.88 % (0.08 %) |
| ν 0.4, σy 100 | 2.20 % | 2.27 % (0.65 %) | 24 %, ≤ 0.26 % | none | 1.12 % (0.15 %) |
| ν 0.4, σy 200 | 0.90 % | 0.77 % (0.33 %) | 14 %, ≤ 0.19 % | none | 0.87 % (0.09 %) |
| ν 0.45, σy 100 | 2.87 % | 3.35 % (0.63 %) | 33 %, ≤ 0.77 % | 2 % of rows, ≤ 0.27 % | 1.79 % (0.14 %) |
| ν 0.45, σy 200 | 1.38 % | 1.31 % (0.34 %) | 15 %, ≤ 0.19 % | none | 1.36 % (0.10 %) |
| ν 0.49, σy 100 | 4.80 % | 6.88 % (0.64 %) | 21 %, ≤ 1.97 % | 6 % of rows, ≤ 0.40 % | 7.92 % (0.22 %) |
| ν 0.49, σy 200 | 2.96 % | 3.19 % (0.34 %) | 21 %, ≤ 0.61 % | 6 % of rows, ≤ 0.31 % | 1.61 % (0.13 %) |

The plain band misses 14–33 % of the n = 24 rows, as it misses the n = 16 ones; twice the band
covers every row but three of ν = 0.45, σy = 100 MPa (2 %, at ρ = 0.78–0.80, past the knee), by
at most 0.27 %, and 6 % of the rows of both ν = 0.49 cases, by at most 0.40 %: for ν = 0.49 at
n = 24 the factor 2 is slightly short, by less than the median Richardson error (0.7–1.5 %) that
the FEM uncertainty adds to it. For σy = 200 MPa the largest change at n = 24 is smaller than at n = 12, and the
correction raises it: another sign that the maxima are contact events, not a smooth rate effect.

Damping does not help. With plain mass-proportional damping (n = 8, 30 → 60 T₁, `--n 8 --periods
15,30,60 --damping XI`) the largest change for ν = 0.3 / 0.49 is 1.41 % / 3.75 % at ξ = 0.01,
1.21 % / 3.56 % at ξ = 0.05 (the default), 1.92 % / 5.69 % at 0.2, 4.09 % / 9.42 % at 0.5 and
7.15 % / 15.8 % at 1: below 0.05 the dynamic response dominates, above it the drag of the damping
on the compression flow. Damping only the velocity relative to the homogeneous compression the walls
impose was tried and not kept: it made the largest change no smaller at ξ = 0.05 and larger at
higher ξ, and pulled wall force and symmetry-plane reaction apart (the flow into the pores is far
from affine).

Relaxing does not help either. `nice -n 15 python validation/study_fem_relaxation.py --n 12`
branches off at 20 wall positions, holds the walls there for 2 T₁ at damping ratio 1 and records
the relaxed force (it settles to 0.03 % over the last half of the hold). During the hold the force
drops by a median 3.7 % (ν = 0.3) and 2.7 % (ν = 0.49) after loading over 30 T₁, and by 1.8 % and
1.6 % after 60 T₁: the material keeps flowing into the pores on its momentum. So the relaxed forces
of 30 and 60 T₁ differ by a median 1.35 % and 1.10 % (max 1.9 % and 9.8 %), against 0.34 % and
0.33 % (max 0.8 % and 1.1 %) for the forces while loading, at the same 20 positions. Extrapolated
linearly in the rate from the signed medians, both reach the same slow-loading limit to within
0.2 %: the rate error is the momentum of the plastic flow, not an elastic lag that a hold could
remove.

## Columns

| column | unit | meaning |
|---|---|---|
"""


def area_revision_note(report):
    """The README's paragraph on the contact-area code revision the runs used (:func:`area_revision_check`)."""
    check = ("The check at the end of this file recomputes each run's final-row areas from its final "
             "checkpoint with the current code (the final state has faces partly in contact, so the "
             "interpolated-boundary code is exercised).")
    if not any(line.endswith("(earlier surface.py)") for line in report):
        return f"Contact-area columns: every run started after the last edit of `fem_reference/surface.py`. {check}"
    return ("Contact-area columns and code revisions: `fem_reference/surface.py` was last edited while "
            "the dataset was running, so the runs started before that edit (marked `earlier surface.py` "
            "in the check) computed `area_*` and `tributary_area_*` with the previous revision. "
            f"{check} A difference of 0 there means the two revisions agree on that state, but earlier rows "
            "of those runs were not recomputed (that needs the displacement field of every row, i.e. a rerun).")


def row_spacing(histories):
    """Median Δρ between the rows of the hydrostatic case ``histories`` (the CSV columns written)."""
    steps = [np.diff(-rows["relative_position_x"]) for rows in histories]
    return float(np.median(np.concatenate(steps))) if steps else math.nan


def rate_overview(tables):
    """The README's sentence on the dataset's loading-rate error, from the convergence ``tables``
    ({case: the columns of ``convergence_<case>.csv``, or None where none was written}; the
    eight hydrostatic cases only, the others have no slow run)."""
    stats = []
    for nu, sy in HYDROSTATIC:
        table = tables.get(case_name(nu, sy))
        if table is None or "force_x_rate_error" not in table:
            continue
        rho = table["relative_position_x"]
        inside = (rho >= 0.78) & (rho <= 0.98)
        change = relative_change(table[f"force_x_n{RATE_LEVEL}"][inside],
                                 table[f"force_x_n{RATE_LEVEL}_P{RATE_PERIODS}"][inside])
        k = int(np.argmax(change))
        stats.append((f"ν = {nu}, σy = {sy} MPa", np.median(change), change[k], rho[inside][k],
                      np.median(table["force_x_rate_error"][inside]), np.max(table["force_x_rate_error"][inside])))
    if not stats:
        return "(No case has its slow run yet.)"
    label, _, worst, where, _, _ = max(stats, key=lambda row: row[2])
    medians, bands, band_max = [row[1] for row in stats], [row[4] for row in stats], [row[5] for row in stats]
    def percent(*values):
        return "–".join(dict.fromkeys(f"{100 * v:.2f}" for v in values)) + " %"

    return (f"Over ρ ∈ [0.78, 0.98] in the {len(stats)} cases, the difference itself has a median of "
            f"{percent(min(medians), max(medians))} and a maximum of at most {percent(worst)} ({label}, at "
            f"ρ = {where:.3f}); `force_x_rate_error` has a median of {percent(min(bands), max(bands))} and a "
            f"maximum of at most {percent(max(band_max))} (per case in the convergence tables at the end of "
            "this file).")


def write_readme(index, report, rate_sentence, spacing, data=DATA):
    """``data/README.md``: the head (with the loading-rate sentence and the median row spacing filled
    in), the column documentation, the run index and the ``report`` lines."""
    from fem_reference import COLUMN_DOCS

    head = README_HEAD.replace("RATE_OVERVIEW", rate_sentence)
    lines = [head.replace("ROW_SPACING", f"{spacing:.5f}")]
    lines += [f"| `{name}` | {unit} | {meaning} |" for name, unit, meaning in COLUMN_DOCS]
    lines += ["", "## Files", "",
              "`<case>.csv`: the history at the finest level run (column n of the table below); "
              "`convergence_<case>.csv`: force_x, area_x, tributary_area_x and equivalent_radius at "
              "n = 12, 16, 24 (`<q>_n12` …), the Richardson value `<q>_extrapolated`, the observed "
              "order `<q>_order` (NaN where the three levels are not monotone or the order falls outside "
              "[0.5, 6]) and the error estimate `<q>_error` = |q(24) − q*|/|q*| (where the order is NaN: "
              "q* = q(24) and the error 2|q(24) − q(16)|/|q(24)|), and the same for `force_x_smoothed`, "
              "the force averaged over 11 rows; where only two levels are finished, "
              "`convergence_<case>.csv` holds them and `<q>_difference` = |q(fine) − q(coarse)|/|q(fine)| "
              "instead (no Richardson value); both also hold "
              f"`force_x_n{RATE_LEVEL}_P{RATE_PERIODS}` and `force_x_rate_error` (Loading rate, above); "
              f"`index.csv`: this table (the slow runs as cases `<case>_P{RATE_PERIODS}`).", "",
              area_revision_note(report), "",
              "Regenerate a run with its command (it is resumable: `python -m fem_reference --resume DIR`), "
              "then the files with `python validation/study_fem_dataset.py extract`, which also prints "
              "the convergence tables. Wall times are on the shared 2-core machine (other jobs running, "
              "niced, one numba thread), so they overstate the cost on a quiet machine.", "",
              "| file | case | n | wall time [min] | steps | warnings of the run's end checks | command |",
              "|---|---|---|---|---|---|---|"]
    for entry in index:
        lines.append(f"| {entry.get('file', '(level of convergence_…)')} | {entry['case']} | {entry['n']} | "
                     f"{entry['wall_time_seconds'] / 60:.1f} | {entry['steps']} | {entry['warnings'] or 'none'} | "
                     f"`{entry['command']}` |")
    lines += ["", REPORT_HEADER, "", "```"] + report + ["```"]
    (data / "README.md").write_text("\n".join(lines) + "\n")


REPORT_HEADER = "## Convergence and checks (as printed by `python validation/study_fem_dataset.py extract`)"


def convergence_table(runs, case):
    """Report lines and the columns of ``convergence_<case>.csv`` for one hydrostatic case:
    Richardson over the three levels, or :func:`two_level_table` while a level is unfinished."""
    histories = {}
    for n in LEVELS:
        directory = Path(runs) / f"{case}_n{n}"
        if finished(directory):
            histories[n] = rows_every(io.read_history(directory))
    if len(histories) < 3:
        return two_level_table(runs, case, histories)
    rho = histories[LEVELS[-1]]["relative_position_x"]
    deviation = check_same_rows(case, histories)
    table = {"relative_position_x": rho}
    for name in QUANTITIES + ("force_x_smoothed",):
        if name == "force_x_smoothed":
            levels = [moving_average(histories[n]["force_x"]) for n in LEVELS]
        else:
            levels = [histories[n][name] for n in LEVELS]
        for n, values in zip(LEVELS, levels):
            table[f"{name}_n{n}"] = values
        fits = np.array([richardson(*f) if f[2] != 0 else (0.0, math.nan, math.nan) for f in zip(*levels)])
        table[f"{name}_extrapolated"], table[f"{name}_order"], table[f"{name}_error"] = fits.T
    table.update(slow_run_columns(runs, case, histories, rho))
    rate = table.get("force_x_rate_error", np.full(rho.shape, np.nan))
    out = [f"\n{case}: Richardson from n = {LEVELS} (error = |f(n=24) − f*|/|f*|; F̃: force averaged over 11 rows; "
           f"rate: loading-rate error, n = {RATE_LEVEL} over {LOADING_PERIODS} against {RATE_PERIODS} T₁; "
           f"the levels' rows agree in ρ to {deviation:.1e})"]
    out.append("  ρ      F12 [N]   F16 [N]   F24 [N]   F* [N]    p     err F    err F̃   rate     A24 [mm²]  p_A   err A    err R_eq")
    for target in TABLE_RHO:
        i = int(np.argmin(np.abs(rho - target)))
        out.append(f"  {rho[i]:.3f}  " + "  ".join(f"{table[f'force_x_n{n}'][i]:8.3f}" for n in LEVELS)
              + f"  {table['force_x_extrapolated'][i]:8.3f}  {table['force_x_order'][i]:4.2f}  "
              f"{table['force_x_error'][i]:6.2%}  {table['force_x_smoothed_error'][i]:6.2%}  {rate[i]:6.2%}   "
              f"{table['area_x_n24'][i] * 1e6:8.4f}   "
              f"{table['area_x_order'][i]:4.2f}  {table['area_x_error'][i]:6.2%}   "
              f"{table['equivalent_radius_error'][i]:.1e}")
    out += rate_summary(rho, table)
    out.append(hourglass_summary(histories))
    for low, high in ((0.78, 0.98), (0.78, 0.95)):
        inside = (rho >= low) & (rho <= high)
        for name in ("force_x", "force_x_smoothed", "area_x"):
            out.append(f"  {name:17s} ρ ∈ [{low}, {high}]: error median {np.nanmedian(table[f'{name}_error'][inside]):.2%}, "
                  f"max {np.nanmax(table[f'{name}_error'][inside]):.2%}; observed order median "
                  f"{np.nanmedian(table[f'{name}_order'][inside]):.2f} "
                  f"({np.isnan(table[f'{name}_order'][inside]).mean():.0%} of rows not monotone)")
    return out, table


def hourglass_summary(histories):
    """One line: the hourglass energy over the internal energy at ρ = 0.98 and its maximum over
    ρ ∈ [0.78, 0.95], per level (the stabilisation's share of the work, which refinement lowers)."""
    cells = []
    for n, h in histories.items():
        rho, share = h["relative_position_x"], h["hourglass_to_internal"]
        inside = (rho >= 0.78) & (rho <= 0.95)
        cells.append(f"n = {n}: {share[np.argmin(np.abs(rho - 0.98))]:.1%}, {share[inside].max():.1%}")
    return "  hourglass/internal energy at ρ = 0.98 and max over ρ ∈ [0.78, 0.95]: " + "; ".join(cells)


def slow_run_columns(runs, case, histories, rho):
    """:func:`rate_columns` of the n = 12 level against the case's slow run in ``runs``; {} while
    the slow run or that level is unfinished."""
    directory = Path(runs) / f"{slow_case(case)}_n{RATE_LEVEL}"
    if RATE_LEVEL not in histories or not finished(directory):
        return {}
    slow = io.read_history(directory)
    return rate_columns(rho, histories[RATE_LEVEL]["force_x"], slow["relative_position_x"], slow["force_x"])


def rate_summary(rho, table):
    """Lines on the loading-rate error over ρ ∈ [0.78, 0.98], if the table has it."""
    if "force_x_rate_error" not in table:
        return [f"  loading-rate error: the slow n = {RATE_LEVEL} run ({RATE_PERIODS} T₁) is not finished"]
    inside = (rho >= 0.78) & (rho <= 0.98)
    change = relative_change(table[f"force_x_n{RATE_LEVEL}"][inside], table[f"force_x_n{RATE_LEVEL}_P{RATE_PERIODS}"][inside])
    band = table["force_x_rate_error"][inside]
    return [f"  loading-rate error ρ ∈ [0.78, 0.98], |F(n={RATE_LEVEL}, {LOADING_PERIODS} T₁) − F(n={RATE_LEVEL}, {RATE_PERIODS} T₁)|/F: "
            f"median {np.median(change):.2%}, max {change.max():.2%} at ρ = {rho[inside][np.argmax(change)]:.3f}, "
            f"{np.mean(change > 0.005):.0%} of rows > 0.5 %; as the uncertainty ({RATE_BAND_FACTOR:g} × max over {RATE_BAND_ROWS} rows): "
            f"median {np.median(band):.2%}"]


def check_same_rows(case, histories, fraction=0.01):
    """Largest spread in ρ of the levels' rows of ``case`` (max − min over the levels, row by row);
    ValueError if it exceeds
    ``fraction`` of the median row spacing (rows are written at the step nearest to their time,
    so they differ by up to one step's wall travel, and the time step differs between levels)."""
    rows = [h["relative_position_x"] for h in histories.values()]
    if any(r.shape != rows[0].shape for r in rows):
        raise ValueError(f"{case}: the mesh levels have different numbers of rows (--outputs)")
    deviation = float(np.max(np.ptp(np.stack(rows), axis=0)))
    allowed = fraction * np.median(np.abs(np.diff(rows[0])))
    if deviation > allowed:
        raise ValueError(f"{case}: the mesh levels' rows differ by up to {deviation:.1e} in ρ, more than "
                         f"{allowed:.1e}; were they loaded alike (--loading-periods)?")
    return deviation


def two_level_table(runs, case, histories):
    """Where only two levels are finished: the columns of ``convergence_<case>.csv``, both levels and the
    relative difference ``<q>_difference`` = |q(fine) − q(coarse)|/|q(fine)| (no Richardson value).
    Returns the report lines and those columns (None where fewer than two levels are finished)."""
    out = [f"\n{case}: levels {sorted(histories)} finished; Richardson needs {LEVELS}"]
    if len(histories) < 2:
        return out, None
    out[0] += f" (their rows agree in ρ to {check_same_rows(case, histories):.1e})"
    coarse, fine = sorted(histories)[:2]
    rho = histories[fine]["relative_position_x"]
    table = {"relative_position_x": rho}
    for name in QUANTITIES:
        table[f"{name}_n{coarse}"], table[f"{name}_n{fine}"] = histories[coarse][name], histories[fine][name]
        with np.errstate(invalid="ignore", divide="ignore"):
            table[f"{name}_difference"] = np.abs(histories[fine][name] - histories[coarse][name]) / np.abs(histories[fine][name])
    table.update(slow_run_columns(runs, case, histories, rho))
    out.append(f"  ρ      F{coarse} [N]   F{fine} [N]   |ΔF|/F   A{fine} [mm²]  |ΔA|/A")
    for target in TABLE_RHO:
        i = int(np.argmin(np.abs(rho - target)))
        out.append(f"  {rho[i]:.3f}  {table[f'force_x_n{coarse}'][i]:8.3f}  {table[f'force_x_n{fine}'][i]:8.3f}  "
                   f"{table['force_x_difference'][i]:6.2%}   {table[f'area_x_n{fine}'][i] * 1e6:8.4f}   "
                   f"{table['area_x_difference'][i]:6.2%}")
    inside = (rho >= 0.78) & (rho <= 0.98)
    for name in ("force_x", "area_x"):
        difference = table[f"{name}_difference"][inside]
        out.append(f"  |{name}(n={fine}) − {name}(n={coarse})|/{name} over ρ ∈ [0.78, 0.98]: "
                   f"median {np.nanmedian(difference):.2%}, max {np.nanmax(difference):.2%}")
    return out + rate_summary(rho, table) + [hourglass_summary(histories)], table


def moving_average(values, window=SMOOTHING_ROWS):
    """Centred moving average over ``window`` rows (shorter at the ends): the force curve without
    the steps of nodes entering contact, whose timing differs from level to level."""
    kernel = np.ones(window)
    return np.convolve(values, kernel, "same") / np.convolve(np.ones_like(values), kernel, "same")


def triaxial_loading_periods(name, periods=LOADING_PERIODS):
    """Loading time [T₁] of the triaxial path ``name`` (a key of ``TRIAXIAL``) in a dataset loaded
    over ``periods`` T₁: ``CLOSED_DIE_FACTOR`` × ``periods`` for the closed die."""
    return CLOSED_DIE_FACTOR * periods if name == "closed_die" else periods


def triaxial_summary(runs):
    """Forces, areas and densities of the triaxial runs at selected positions of the fastest wall."""
    out = []
    for name in TRIAXIAL:
        directory = Path(runs) / f"{triaxial_case_name(name)}_n16"
        if finished(directory):
            out += triaxial_block(triaxial_case_name(name), io.read_history(directory))
    return out


def triaxial_block(case, h):
    """The report lines of one triaxial run (history ``h``) in :func:`triaxial_summary`."""
    out = [f"\n{case} (n = 16): forces on the x, y, z faces, interpolated areas, densities",
           "  ρ_x     ρ_y     ρ_z     F_x [N]   F_y [N]   F_z [N]   A_x [mm²] A_y [mm²] A_z [mm²]  D       D0"]
    rho = h["relative_position_x"]
    for target in (0.95, 0.9, 0.85, 0.8, 0.78, 0.7, 0.6):
        if target < rho.min() - 1e-3:
            continue
        i = int(np.argmin(np.abs(rho - target)))
        out.append("  " + "  ".join(f"{h[f'relative_position_{a}'][i]:.4f}" for a in "xyz") + "  "
                   + "  ".join(f"{h[f'force_{a}'][i]:8.2f}" for a in "xyz") + "  "
                   + "  ".join(f"{h[f'area_{a}'][i] * 1e6:8.4f}" for a in "xyz")
                   + f"  {h['relative_density'][i]:.4f}  {h['nominal_relative_density'][i]:.4f}")
    return out


def area_revision_check(runs):
    """Recompute the final row's contact areas of every finished run from its final checkpoint with
    the current ``fem_reference.surface`` code: the runs started before its last edit used an
    earlier revision, and this shows whether their area columns still agree with it."""
    edited = surface_edited()
    out = ["\ncontact areas of the final row recomputed from the final checkpoint with the current surface.py "
           f"(last edited {_utc(edited)}):",
           "  run                                        started   max |ΔA|/A over the 6 area columns"]
    slow = slow_cases()  # their areas are not in the dataset
    for case, n, _ in plan():
        directory = Path(runs) / f"{case}_n{n}"
        if case in slow or not finished(directory) or not (directory / "checkpoint.npz").exists():
            continue
        out.append(area_check_line(directory, edited))
    return out


def surface_edited():
    """When ``fem_reference/surface.py`` last changed (:func:`last_edit`)."""
    return last_edit(Path(__file__).resolve().parents[1] / "fem_reference" / "surface.py")


def area_check_line(directory, edited):
    """The line of :func:`area_revision_check` for the finished run in ``directory``: the largest
    relative difference of its six final-row area columns from those recomputed from its final
    checkpoint, flagged if the run started before ``edited`` (:func:`surface_edited`)."""
    from fem_reference import ContactSurface
    from fem_reference.scenes import Scene

    scene, _ = Scene.from_run(directory)
    sim = scene.simulation()
    sim.load_state(io.load_npz(directory / "checkpoint.npz"))
    surface = ContactSurface(scene.mesh.points, scene.mesh.cells, scene.mesh.radius)
    areas = np.concatenate(surface.areas(sim.displacement, sim.contact, sim.walls.position(sim.time)))
    last = io.read_history(directory)
    stored = np.array([last[f"{kind}_{a}"][-1] for kind in ("area", "tributary_area") for a in "xyz"])
    with np.errstate(invalid="ignore", divide="ignore"):
        difference = np.where(stored > 0, np.abs(4.0 * areas - stored) / stored, np.abs(4.0 * areas - stored))
    started = os.path.getmtime(directory / "run.json")
    flag = "  (earlier surface.py)" if started < edited else ""
    return f"  {directory.name:42s} {_utc(started)[11:19]}  {difference.max():.1e}{flag}"


def last_edit(path):
    """When ``path`` last changed [s since the epoch]: its last commit if it is in a git checkout with
    no uncommitted change (a checkout resets the modification time), else its modification time."""
    path = Path(path)
    try:
        git = ["git", "-C", str(path.parent)]
        dirty = subprocess.run(git + ["status", "--porcelain", "--", path.name], capture_output=True, text=True, check=True)
        committed = subprocess.run(git + ["log", "-1", "--format=%ct", "--", path.name], capture_output=True, text=True, check=True)
    except (OSError, subprocess.CalledProcessError):
        return os.path.getmtime(path)
    if dirty.stdout.strip() or not committed.stdout.strip():
        return os.path.getmtime(path)
    return float(committed.stdout)


def _utc(seconds):
    return time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime(seconds))


def rigid_plastic_summary(runs, yield_stress=10e6):
    """Mean contact pressure p = F/A over σy of the E/σy = 1000 runs (fem.md §6 item 7)."""
    out = []
    plates = Path(runs) / f"{PLATES}_n24"
    if finished(plates):
        h = io.read_history(plates)
        radius = h["equivalent_radius"][0]
        contact = np.sqrt(h["area_z"] / np.pi) / radius
        out.append("\nrigid-plastic check, two plates, E/σy = 1000 (n = 24): Tabor plateau p/σy ≈ 2.8–3")
        out.append("  a/R     δ/R      p/σy (interpolated A)   p/σy (tributary A)   hourglass/internal energy")
        for target in (0.05, 0.1, 0.15, 0.2, 0.3, 0.4):
            i = int(np.argmin(np.abs(contact - target)))
            out.append(f"  {contact[i]:.3f}   {1 - h['relative_position_z'][i]:.4f}   "
                  f"{h['force_z'][i] / h['area_z'][i] / yield_stress:8.3f}               "
                  f"{h['force_z'][i] / h['tributary_area_z'][i] / yield_stress:8.3f}             "
                  f"{h['hourglass_to_internal'][i]:8.1%}")
    levels = {n: io.read_history(Path(runs) / f"{RIGID_PLASTIC}_n{n}") for n in LEVELS
              if finished(Path(runs) / f"{RIGID_PLASTIC}_n{n}")}
    if levels:
        out.append("\nrigid-plastic check, hydrostatic, E/σy = 1000, at each finished level: F̄/σy = F/(R_eq² σy), "
                   "p/σy and the hourglass energy over the internal energy")
        out.append("  ρ     " + "".join(f"   F̄/σy n={n:<2d}  p/σy    hg/IE" for n in levels))
        for target in TABLE_RHO:
            cells = []
            for h in levels.values():
                i = int(np.argmin(np.abs(h["relative_position_x"] - target)))
                cells.append(f"   {h['force_x'][i] / h['equivalent_radius'][i] ** 2 / yield_stress:10.4f}  "
                             f"{h['force_x'][i] / h['area_x'][i] / yield_stress:6.3f}  {h['hourglass_to_internal'][i]:6.1%}")
            out.append(f"  {target:.3f}" + "".join(cells))
    return out


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("action", choices=("commands", "extract", "replace"))
    parser.add_argument("--runs", default=RUNS)
    parser.add_argument("--case", help="replace: the triaxial case whose files to rewrite")
    args = parser.parse_args()
    if args.action == "commands":
        for case, n, arguments in plan():
            print(command(args.runs, case, n, arguments))
    elif args.action == "replace":
        replace(args.runs, args.case)
    else:
        print(f"load average {os.getloadavg()}")
        extract(args.runs)


if __name__ == "__main__":
    main()
