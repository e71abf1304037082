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

    python -m validation.studies.study_fem_dataset commands [--runs runs/fem480]
    python -m validation.studies.study_fem_dataset extract  [--runs runs/fem480]
    python -m validation.studies.study_fem_dataset replace --case triaxial_closed_die_nu0.30_sy100 [--runs …]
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

from densecontact import io
from validation.cases import triaxial_case_name, triaxial_final_position
from validation.fem_data import (
    DATA_DIR as DATA, LEVELS, LOADING_PERIODS, RATE_BAND_FACTOR, RATE_BAND_ROWS, RATE_LEVEL, RATE_PERIODS,
    RIGID_PLASTIC, finished, relative_change, rate_columns, richardson, slow_case, triaxial_loading_periods,
    write_csv,
)

HYDROSTATIC = [(nu, sy) for nu in (0.3, 0.4, 0.45, 0.49) for sy in (100, 200)]
TRIAXIAL = {"closed_die": "1,0,0", "1-0.5-0.5": "1,0.5,0.5", "1-1-0.5": "1,1,0.5"}
QUANTITIES = ("force_x", "area_x", "tributary_area_x", "equivalent_radius")
PLATES = "rigid_plastic_plates_nu0.30_sy10"
SMOOTHING_ROWS = 11  # of the CSV rows, Δρ ≈ 0.001 apart
RUNS = "runs/fem480"
"""Where the runs are, relative to the repository root (default of ``--runs``; the commands in
``index.csv`` name that directory)."""
TABLE_RHO = (0.98, 0.95, 0.90, 0.85, 0.82, 0.81, 0.80, 0.79, 0.78)
README_HEAD = Path(__file__).resolve().parents[1] / "templates" / "fem_data_readme_head.md"
"""The data README up to its column table, with ``RATE_OVERVIEW`` and ``ROW_SPACING`` to fill in."""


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


def rows_every(history, stride=2):
    return {name: values[::stride] for name, values in history.items()}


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
    kept, block = lattice_part()
    index += kept
    report += block
    DATA.mkdir(parents=True, exist_ok=True)
    for stale in DATA.glob("*.csv"):  # a case whose runs are missing must not keep old files
        if stale.stem.removeprefix("convergence_") not in {entry["case"] for entry in kept}:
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


def lattice_part(data=DATA):
    """The index rows and report block of the cases beyond the simple-cubic cell
    (``validation.studies.study_fem_lattice add`` writes them), which :func:`extract` keeps."""
    from validation.studies import study_fem_lattice

    if not (data / "index.csv").exists():
        return [], []
    own = {case for case, *_ in study_fem_lattice.plan()}
    report = read_report(data)
    block = report[len(study_fem_lattice.without_block(report)):]
    return [entry for entry in read_entries(data) if entry["case"] in own], block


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

    head = README_HEAD.read_text(encoding="utf-8").replace("RATE_OVERVIEW", rate_sentence)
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
              "then the files with `python -m validation.studies.study_fem_dataset extract`, which also prints "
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


REPORT_HEADER = "## Convergence and checks (as printed by `python -m validation.studies.study_fem_dataset extract`)"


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


def check_same_rows(case, histories, fraction=0.01, position="relative_position_x"):
    """Largest spread in ρ (the column ``position``) of the levels' rows of ``case`` (max − min over
    the levels, row by row); ValueError if it exceeds ``fraction`` of the median row spacing over
    the rows where that wall moves (rows are written at the step nearest to their time, so they
    differ by up to one step's wall travel, and the time step differs between levels; a wall at
    rest in a stage of its path does not set the spacing)."""
    rows = [h[position] for h in histories.values()]
    if any(r.shape != rows[0].shape for r in rows):
        raise ValueError(f"{case}: the mesh levels have different numbers of rows (--outputs)")
    deviation = float(np.max(np.ptp(np.stack(rows), axis=0)))
    travel = np.abs(np.diff(rows[0]))
    allowed = fraction * np.median(travel[travel > 0])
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
    return last_edit(Path(__file__).resolve().parents[2] / "fem_reference" / "surface.py")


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
    """Mean contact pressure p = F/A over σy of the E/σy = 1000 runs (docs/fem.md §6 item 7)."""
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
