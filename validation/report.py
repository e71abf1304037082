"""``REPORT.md``: the tables, verdicts and figures of one run of the main job.

Every number in the report is computed by the run that writes it; the verdicts (goal met or
missed, by how much, where) are derived from the error tables, never typed in.
"""

import datetime
import os
import platform
import subprocess
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from densecontact import __version__
from densecontact.io import atomic_write_text

from .candidates import CANDIDATES, DEFAULT_LAW
from .cases import DENSE, ERROR_WINDOW, HELD_OUT, HYDROSTATIC_CASES, TRAINING
from .fem_data import LOADING_PERIODS, RATE_BAND_FACTOR, RATE_LEVEL, RATE_PERIODS, RATE_SAFETY

RATE_EXTRAPOLATION = RATE_BAND_FACTOR / RATE_SAFETY

GOAL_MEDIAN, GOAL_MAX = 0.05, 0.10
BASELINES = tuple(c.name for c in CANDIDATES if c.kind == "baseline")


@dataclass
class Context:
    """Everything the report needs from the stages."""

    mode: str
    data_dir: Path
    present: list
    missing: list
    hydrostatic: object
    triaxial: tuple
    cost_rows: list
    cost_figure: Path
    matrix: list
    snapshots: list
    stage_times: dict
    load_before: tuple
    total_time: float
    figures_dir: Path
    onset_profile: list
    mdr: object
    lattice: tuple = ((), None, {})
    mpfem: object = None


def _pct(value, digits=1):
    if value is not None and np.isposinf(value):
        return "∞"
    return "n/a" if value is None or not np.isfinite(value) else f"{100 * value:.{digits}f} %"


def _table(header, rows):
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(v) for v in row) + " |" for row in rows]
    return "\n".join(lines)


def _figure(context, path, caption, report_dir):
    relative = os.path.relpath(path, report_dir)
    return f"![{caption}]({relative})\n\n*{caption}*"


def _git_commit(directory):
    try:
        out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=directory, capture_output=True,
                             text=True, timeout=10)
        dirty = subprocess.run(["git", "status", "--porcelain"], cwd=directory, capture_output=True,
                               text=True, timeout=10)
        if out.returncode == 0:
            return out.stdout.strip() + (" (with uncommitted changes)" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        pass
    return "unknown"


# -- sections ------------------------------------------------------------------------------------

def header(context, report_dir):
    now = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    command = "python -m validation" + (" --full" if context.mode == "full" else "")
    timings = _table(["stage", "wall time [s]"],
                     [[name, f"{seconds:.1f}"] for name, seconds in context.stage_times.items()]
                     + [["**total**", f"**{context.total_time:.1f}**"]])
    load = ", ".join(f"{x:.2f}" for x in context.load_before)
    return f"""# densecontact validation report

Written by `{command}` ({context.mode} mode) on {now}: densecontact {__version__}, git
{_git_commit(report_dir)}, Python {platform.python_version()}, {os.cpu_count()} cores, load average
before the run {load} (1, 5, 15 min). Every number and figure below comes from this run.

{timings}
"""


def summary_section(context):
    """The accuracy goal checked for the default law, in plain words with the numbers (from the tables)."""
    result = context.hydrostatic
    default_met, default_text = goal_verdict(result, DEFAULT_LAW)
    a_g_met, a_g_text = goal_verdict(result, "Model A+G")
    lo, hi = ERROR_WINDOW
    lines = [f"- {s}" for s in default_text] + [f"- {s}" for s in a_g_text]
    alpha3 = [r["median"] for r in _rows_for(result, "Model A+G (α=3, β=1)", HELD_OUT)]
    paper = (f" With the paper's α = 3, β = 1 Model A+G is {_pct(min(alpha3), 0)}–{_pct(max(alpha3), 0)} too stiff "
             "(median error on the held-out cases)." if alpha3 else "")
    verdict = (("The default law **meets** the goal" if default_met else "The default law **misses** the goal")
               + ("; Model A+G with calibrated α, β meets it too." if a_g_met else
                  "; Model A+G with calibrated α, β misses it.") + paper)
    return f"""## Summary: the default law against the accuracy goal

Goal: the default law `FrenningLaw(E, nu, yield_stress, radius)`, i.e. the state-dependent pressure
(P-1) with the parameters shipped in `dem_contact/data/frenning_defaults.json` (fitted on the
{len(TRAINING)} training cases by `python -m validation.default_law`), within {GOAL_MEDIAN:.0%} median and
{GOAL_MAX:.0%} maximum relative force error of the FEM over ρ ∈ [{lo}, {hi}] on the held-out hydrostatic
cases, and better than every baseline above D = {DENSE}. {verdict}

{chr(10).join(lines)}

Why (P-1) is the default (§1): the FEM's mean contact pressure is not a constant α σy; it rises
while a small contact is partly elastic, falls as the flattened sphere spreads and rises again as
confinement closes the pores, and (P-1) follows those three regimes with three fitted numbers.
The paper's Model A+G stays available as `FrenningLaw(..., pressure="hardness", alpha=3.0, beta=1.0)`.
"""


def data_section(context):
    from .fem_data import read_index

    index = {row["case"]: row for row in read_index(context.data_dir) if row.get("file")}
    rows = [[stem, index[stem]["n"] if stem in index else "?"] for stem in context.present]
    missing = ", ".join(f"`{m}`" for m in context.missing) or "none"
    fallback = [name for name, source in context.hydrostatic.sources.items() if not source.startswith("dataset")]
    note = ("the hydrostatic cases without a dataset file are compared with this run's own coarse octant "
            f"(marked *quick run* in the tables): {', '.join(fallback)}." if fallback else
            "every hydrostatic case has its dataset file.")
    return f"""## FEM reference data

Read from `{os.path.relpath(context.data_dir, Path.cwd()) if context.mode == 'quick' else context.data_dir}`
(mesh level n per file below; n = 24 is the paper's 41 472-element octant). Missing: {missing};
{note}

{_table(["file", "mesh level n"], rows)}
"""


def _rows_for(result, law, cases):
    return [result.row(law, c.name) for c in cases if any(r["law"] == law and r["case"] == c.name for r in result.rows)]


def goal_verdict(result, law, cases=HELD_OUT):
    """(met, sentences) of the issue's goal for ``law`` on ``cases``."""
    rows = _rows_for(result, law, cases)
    if not rows:
        return False, [f"{law}: no FEM data for the held-out cases."]
    worst_median = max(rows, key=lambda r: r["median"])
    worst_max = max(rows, key=lambda r: r["max"])
    accuracy = worst_median["median"] <= GOAL_MEDIAN and worst_max["max"] <= GOAL_MAX
    sentences = [
        f"**{law}** on the {len(rows)} held-out cases: median error up to {_pct(worst_median['median'])} "
        f"({worst_median['label']}), maximum {_pct(worst_max['max'])} ({worst_max['label']}, at "
        f"ρ = {worst_max['rho_of_max']:.3f}, F_law/F_FEM − 1 = {worst_max['signed_error_at_max']:+.1%}). "
        + ("Accuracy goal (5 % / 10 %) **met**." if accuracy else "Accuracy goal (5 % / 10 %) **missed**: "
           + ", ".join(f"{part} {'met' if excess <= 0 else 'missed by ' + _pct(excess)}" for part, excess in
                       (("median", worst_median["median"] - GOAL_MEDIAN), ("maximum", worst_max["max"] - GOAL_MAX)))
           + ".")]
    known = [r for r in rows if np.isfinite(r["max_beyond_uncertainty"])]
    if known:
        worst = max(known, key=lambda r: r["max_beyond_uncertainty"])
        sentences.append(
            f"Less the FEM's own uncertainty (Richardson or n = 12/16 difference, plus the loading-rate error; known for "
            f"{len(known)} of the {len(rows)} cases), the largest error is {_pct(max(0.0, worst['max_beyond_uncertainty']))} "
            f"({worst['label']}): the part of the maximum the FEM can resolve.")
    beaten = []
    for row in rows:
        baselines = [result.row(b, row["case"]) for b in BASELINES]
        best = min(baselines, key=lambda r: r["median_dense"])
        beaten.append((row["median_dense"] < best["median_dense"] and row["max_dense"] < min(b["max_dense"] for b in baselines), row, best))
    dense_ok = all(b for b, _, _ in beaten)
    detail = "; ".join(f"{row['label']}: {_pct(row['median_dense'])} vs best baseline {_pct(best['median_dense'])} ({best['law']})"
                       for _, row, best in beaten)
    sentences.append(("Above D = 0.9 it is **better than every baseline** (median and maximum) on every held-out case"
                      if dense_ok else "Above D = 0.9 it is **not** better than every baseline on every held-out case")
                     + f" (median errors: {detail}).")
    return accuracy and dense_ok, sentences


def law_names(result):
    """Row order of the error tables: the candidates, then the MDR rows of this run."""
    return [c.name for c in CANDIDATES] + list(dict.fromkeys(r["law"] for r in result.rows if r.get("kind") == "MDR"))


def error_table(result, cases, dense=False):
    header = ["law"] + [f"{c.label}{' (T)' if c in TRAINING else ''}" for c in cases]
    key_median, key_max = ("median_dense", "max_dense") if dense else ("median", "max")
    rows = []
    for name in law_names(result):
        cells = []
        for case in cases:
            try:
                row = result.row(name, case.name)
            except KeyError:
                cells.append("–")
                continue
            cells.append(f"{_pct(row[key_median])} / {_pct(row[key_max])}")
        rows.append([name] + cells)
    return _table(header, rows)


def mdr_section(context):
    """MDR beside the default law on the hydrostatic cases: the ψ_b sweep and a plain verdict per case."""
    anchor = context.mdr
    if anchor.unavailable:
        return f"""### Against LAMMPS's MDR model

MDR rows are missing from this run: {anchor.unavailable}. Install the `lammps` extra
(`pip install -e ".[lammps]"`) to add them.
"""
    result = context.hydrostatic
    sweep = _table(["ψ_b", "pooled median |e|, training cases"] + [c.label for c in TRAINING],
                   [[f"{v:g}" + (" (best)" if v == anchor.best_psi_b else ""), _pct(t["median"], 2)]
                    + [f"{_pct(t['cases'][c.name][0])} / {_pct(t['cases'][c.name][1])}" for c in TRAINING
                       if c.name in t["cases"]] for v, t in anchor.sweep.items()])
    verdicts = []
    labels = [label for label in anchor.labels if any(r["law"] == label for r in anchor.hydrostatic)]
    for label in labels:
        better, worse = [], []
        for case in HELD_OUT:
            try:
                ours, theirs = result.row(DEFAULT_LAW, case.name), result.row(label, case.name)
            except KeyError:
                continue
            text = (f"{case.label}: {_pct(ours['median'])} / {_pct(ours['max'])} against "
                    f"{_pct(theirs['median'])} / {_pct(theirs['max'])}")
            (better if ours["median"] <= theirs["median"] and ours["max"] <= theirs["max"] else worse).append(text)
        verdicts.append(f"- Against **{label}**: the default law is better (median and maximum) on "
                        f"{len(better)} of {len(better) + len(worse)} held-out cases"
                        + (f" ({'; '.join(better)})" if better else "")
                        + (f"; it is **worse** on {'; '.join(worse)}" if worse else "") + ".")
    onsets = [r for r in anchor.hydrostatic if r["law"] == labels[0] and np.isfinite(r["bulk_onset_density"])]
    after = [r["max_after_bulk"] for r in onsets if np.isfinite(r["max_after_bulk"])]
    before = [r["median_before_bulk"] for r in onsets if np.isfinite(r["median_before_bulk"])]
    switch = ("" if not onsets else
              f" At ψ_b = 0.5 MDR's bulk response starts at D = {min(r['bulk_onset_density'] for r in onsets):.3f}–"
              f"{max(r['bulk_onset_density'] for r in onsets):.3f}; before it MDR's median error is "
              f"{_pct(min(before))}–{_pct(max(before))}, after it its largest error is {_pct(min(after), 0)}–"
              f"{_pct(max(after), 0)} (stiffest at ν = 0.49).")
    return f"""### Against LAMMPS's MDR model

LAMMPS's MDR model (Zunker & Kamrin 2024, `pair_style granular` normal model `mdr`, walls by
`fix wall/gran/region`; `validation/mdr.py`) on the same single-particle scenes, for a particle of
the FEM's discrete radius, at ψ_b = 0.5 (LAMMPS's examples) and at the ψ_b of least pooled median
error on the training cases:

{sweep}

{chr(10).join(verdicts)}{switch}
"""


def calibration_table(result):
    rows = []
    shipped = shipped_record()
    for candidate in CANDIDATES:
        calibration = result.calibrations[candidate.name]
        if candidate.name == DEFAULT_LAW:
            values = ("shipped: " + ", ".join(f"{k} = {calibration.parameters[k]:.4g}" for k in shipped["free"])
                      + " (fixed: " + ", ".join(f"{k} = {v:.4g}" for k, v in shipped["fixed"].items()) + ")")
            rows.append([candidate.name, values, f"{shipped['rms_log_error']:.3f}"])
            continue
        values = ", ".join(f"{k} = {calibration.parameters[k]:.4g}" for k in candidate.free) or "(not calibrated)"
        rms = f"{calibration.rms_log_error:.3f}" if candidate.free else "–"
        rows.append([candidate.name, values, rms])
    return _table(["law", "calibrated on the training cases", "RMS ln(F_law/F_FEM), training"], rows)


def shipped_record():
    """The defaults file of the default law (parameters, what was free and fixed, the fit's error)."""
    import json

    from .default_law import SHIPPED

    return json.loads(SHIPPED.read_text())


def resolvability_table(result):
    rows = []
    for case in HYDROSTATIC_CASES:
        try:
            a_g, p1 = result.row("Model A+G", case.name), result.row(DEFAULT_LAW, case.name)
        except KeyError:
            continue
        rows.append([case.label, a_g["fem_source"], _pct(a_g["fem_uncertainty_median"]),
                     _pct(a_g["resolvable_fraction"], 0), _pct(p1["resolvable_fraction"], 0)])
    return _table(["case", "FEM", "FEM uncertainty (median)", "rows resolvable, Model A+G",
                   "rows resolvable, default (P-1)"], rows)


def hydrostatic_section(context, report_dir):
    result = context.hydrostatic
    collapse = result.collapse
    _, a_g_text = goal_verdict(result, "Model A+G")
    _, p1_text = goal_verdict(result, DEFAULT_LAW)
    _, default_text = goal_verdict(result, "Model A+G (α=3, β=1)")
    p1 = result.calibrations[DEFAULT_LAW].parameters
    figures = result.figures
    offset = collapse.get("rigid_plastic_offset", float("nan"))
    rigid_text = ("" if not np.isfinite(offset) else
                  f"The nearly rigid-plastic run (E/σy = 1000, grey) lies {_pct(abs(offset))} "
                  f"{'above' if offset > 0 else 'below'} the mean of the eight reduced curves (median over the same "
                  "r̄ range): the R_eq reduction collapses the elastoplastic cases onto one curve, but "
                  + ("not quite onto the rigid-plastic one; a law calibrated on rigid-plastic data would need that "
                     "offset." if abs(offset) > 0.05 else "onto the rigid-plastic one within 5 %."))
    by_level = collapse.get("rigid_plastic_offset_by_level", {})
    if len(by_level) > 1:
        sizes = [abs(v) for v in by_level.values()]
        shrinks = all(fine < coarse for coarse, fine in zip(sizes, sizes[1:]))
        rigid_text += (" With every curve at one mesh level the offset is "
                       + ", ".join(f"{_pct(v)} at n = {n}" for n, v in by_level.items())
                       + (": it shrinks as the mesh is refined, so part of it is discretisation error (the "
                          "rigid-plastic run's hourglass energy is a much larger share of its internal energy than "
                          "in the eight cases; data README)." if shrinks else
                          ": it does not shrink steadily as the mesh is refined."))
    if "rigid_plastic_offset_extrapolated" in collapse:
        value, order = collapse["rigid_plastic_offset_extrapolated"]
        rigid_text += (f" Extrapolated from the three levels (Richardson, observed order {order:.2f}) it is {_pct(value)}."
                       if np.isfinite(order) else " The three levels are not monotone, so it is not extrapolated.")
    profile = "; ".join(f"D = {d:g}: {m:.2f} ({lo:.2f}–{hi:.2f})" for d, (m, lo, hi) in result.pressure_profile.items())
    alpha3 = [r["median"] for r in _rows_for(result, "Model A+G (α=3, β=1)", HELD_OUT)]
    alpha3 = f"{_pct(min(alpha3), 0)}–{_pct(max(alpha3), 0)}" if alpha3 else "n/a"
    profile_text = onset_text(context.onset_profile)
    lo, hi = ERROR_WINDOW
    return f"""## 1. Hydrostatic comparison: the law against the eight FEM octants

Calibration on the training cases {', '.join(c.label for c in TRAINING)} (the κ/σy pairs of
model.md §8.2 kept on one side), errors on the held-out cases {', '.join(c.label for c in HELD_OUT)}.
The error of a law at an FEM row is F_law(ρ)/F_FEM(ρ) − 1 at the same wall position ρ = w/R_p0,
for the FEM's discrete particle (its faceted mesh holds less volume than the sphere; the law is
evaluated for a particle of that volume, see `validation/fem_data.py`); tables give median / max
of |error| over ρ ∈ [{lo}, {hi}] and over the rows with D > {DENSE}.

**Does R_eq collapse the curves?** Across the eight cases, the spread (std/mean) of
F̄/σy = F/(σy R_eq²) at fixed r̄ = w/R_eq is {_pct(collapse['reduced'])} (median over
0.82 ≤ r̄ ≤ 0.98), against {_pct(collapse['nominal'])} for F/(σy R_p0²) at fixed ρ: the reduction
{'collapses' if collapse['reduced'] < collapse['nominal'] else 'does not collapse'} the elastoplastic curves
(left panel below); what is left is the elastic–plastic onset, which depends on E/σy (the σy = 200 MPa
curves, dashed, lie below at small contacts), not on κ. {rigid_text}

{_figure(context, figures['scaled_force'], 'F̄/σy against r̄ (left) and F/(σy R_p0²) against ρ (right) for the eight cases, with the master curves', report_dir)}

**The pressure is not a constant.** The FEM's mean contact pressure on its measured contact area,
p/σy = F/(σy A_FEM), median over the cases (range): {profile}. It rises while the contact is
partly elastic, falls as the flattened sphere spreads and rises again as confinement closes the
pores — p/σy depends on the contact state, as model.md §6.1 (EVIDENCE) expected, and stays well
below the textbook hardness 3: with α = 3, β = 1 Model A+G overpredicts the force, median error
{alpha3} on the held-out cases.

{_figure(context, figures['pressure'], 'p/σy against D: FEM (measured area, left; model area, right) and the laws', report_dir)}

{_figure(context, figures['cell_stress'], 'Σ/σy against ln(1/(1 − D)), with the slope 2/3 of (M-27)', report_dir)}

### Calibrated parameters

{calibration_table(result)}

### Errors, ρ ∈ [{lo}, {hi}] (median / max; held-out cases, (T) = training)

{error_table(result, HELD_OUT)}

All eight cases:

{error_table(result, HYDROSTATIC_CASES)}

### Errors above D = {DENSE} (median / max)

{error_table(result, HYDROSTATIC_CASES, dense=True)}

### Against the goal

{chr(10).join('- ' + s for s in default_text)}
{chr(10).join('- ' + s for s in a_g_text)}
{chr(10).join('- ' + s for s in p1_text)}

{mdr_section(context)}
### Which differences are resolvable

The FEM's uncertainty is its Richardson error estimate (n = 12, 16, 24) plus its loading-rate
error: how far the n = {RATE_LEVEL} run over the dataset's {LOADING_PERIODS} T₁ lies from one over {RATE_PERIODS} T₁,
widened to the largest value within ±2 rows (±0.002 in ρ) and multiplied by {RATE_EXTRAPOLATION:g} (to infinitely slow
loading, the change being first order in the rate) and by {RATE_SAFETY:g} (finer meshes change more); a row is
*resolvable* where the law's error exceeds the sum (n/a: no convergence table for that case).

{resolvability_table(result)}

{_figure(context, figures['forces'], 'Face force against ρ per case', report_dir)}

{_figure(context, figures['errors'], 'Relative force error against ρ per case (grey bands: ±5 %, ±10 %)', report_dir)}

### The default law: the state-dependent pressure (P-1)

`FrenningLaw(E, nu, yield_stress, radius)` keeps the geometry (Ā of (M-10)/(M-16)), the R_eq
correction (M-31) and the bulk branch (M-33) of the Frenning law and replaces its constant
pressure by (P-1) (docs/model.md):

    f(r̄) = F̄/σy = max{{ min[p_c(x), p_s(ā)] Ā(r̄),  4 r̄² Σ_G/σy }}              (P-1)
    p_c(x) = max{{(2/3)[1 + ln(x/3)], min(4x/(3π), 1.1)}},   x = (E*/σy) ā,  ā = √(Ā/π)
    p_s(ā) = h [1 − exp(−k ā^(−m))]
    Σ_G/σy = β (2/3) ln[(1 − D₀)/(1 − D)]  for D > D₀,   D = π/(6 r̄³)

with the shipped h = {p1['hardness']:.4g}, k = {p1['softening']:.4g}, β = {p1['beta']:.4g} (fitted on the training cases),
m = {p1['exponent']:.3g} (fixed: Jackson & Green's value; h, k and m are nearly degenerate on these data) and
D₀ = {p1['onset_density']:.4g} = π/6 (fixed: the cell's density at first contact). {profile_text} β comes out
within {_pct(abs(p1['beta'] - 1.0))} of the hollow sphere's 1 of (M-27) without being told. The kernels (numba, the LAMMPS
plug-in, the tabulated law) and the numpy twins are checked against each other in the tests; the
plain-numpy bisection of `validation/pressure_model.py` is the law's independent twin.
"""


def onset_text(profile):
    """The onset-density profile in one sentence: the training error at fixed D₀ (h, k, β refitted)."""
    if not profile:
        return ""
    parts = ", ".join(f"{row['rms_log_error']:.4f} at D₀ = {row['onset_density']:.3g}" for row in profile)
    falls = all(b["rms_log_error"] < a["rms_log_error"] for a, b in zip(profile, profile[1:]))
    return (f"Refitting h, k, β at fixed D₀ gives the training RMS of ln(F_law/F_FEM) {parts}: "
            + ("it falls monotonically all the way down to π/6, so the data put D₀ at the physical end of its "
               "range, and it is fixed there rather than left to a bound of the fit." if falls else
               "it does **not** fall monotonically towards π/6 in this run; the fixed D₀ should be revisited."))


TRIAXIAL_GOAL = (0.05, 0.15)
"""The particle-state law's goal on every held-out triaxial wall: median and maximum |e|."""


def state_law_verdict(rows):
    """The particle-state law against its triaxial goal, wall by wall, training and held out apart."""
    from .triaxial_comparison import STATE_LAW

    mine = [r for r in rows if r["law"] == STATE_LAW]
    if not mine:
        return ""
    held = [r for r in mine if r.get("split") == "held-out"]
    training = [r for r in mine if r.get("split") == "training"]
    missed = [r for r in held if r["median"] > TRIAXIAL_GOAL[0] or r["max"] > TRIAXIAL_GOAL[1]]
    described = lambda r: f"{r['path']} {r['wall']} ({_pct(r['median'])} / {_pct(r['max'])})"  # noqa: E731
    text = (f"**{STATE_LAW}** (calibrated on the hydrostatic training cases and on "
            f"{', '.join(sorted({r['path'] for r in training})) or 'no triaxial path'}): on the "
            f"{len(held)} held-out walls the goal (median ≤ {TRIAXIAL_GOAL[0]:.0%}, max ≤ {TRIAXIAL_GOAL[1]:.0%}) is "
            + ("**met** on every one." if not missed else
               f"**missed** on {len(missed)}: {', '.join(described(r) for r in missed)}; met on the others.")
            + (f" On its training path: {', '.join(described(r) for r in training)}." if training else ""))
    return text


TRIAXIAL_PATH_TEXT = {
    "closed_die": "1:0:0 (closed die: the lateral walls held at first contact)",
    "1-0.5-0.5": "1:0.5:0.5",
    "1-1-0.5": "1:1:0.5",
    "plates_1-1-0": "1:1:0 (plates: z never touches)",
    "1-0.2-0.2": "1:0.2:0.2 (strongly deviatoric)",
    "closed_die_then_lateral": "1:0:0 then 0:1:1 (the closed die to ρ_x = 0.78, then its lateral walls in to 0.78)",
}


def triaxial_paths_text(rows):
    """The loading paths of the triaxial ``rows`` in words, in the order they appear."""
    paths = list(dict.fromkeys(r["path"] for r in rows))
    named = [TRIAXIAL_PATH_TEXT.get(path, path) for path in paths]
    return ", ".join(named[:-1]) + " and " + named[-1] if len(named) > 1 else named[0]


def triaxial_section(context, report_dir):
    rows, figure, sources = context.triaxial
    if not rows:
        return "## 2. Beyond the simple-cubic cell\n\nNo triaxial FEM data was available.\n"
    table = _table(["path", "wall", "law", "FEM", "median |e|", "max |e|", "F_FEM end [N]", "F_law end [N]"],
                   [[r["path"], r["wall"], r["law"] + (" (training)" if r.get("split") == "training" else ""),
                     r["fem_source"], _pct(r["median"]), _pct(r["max"]),
                     f"{r['fem_force_end']:.1f}", f"{r['law_force_end']:.1f}"] for r in rows])
    worst = {}
    for r in rows:
        if r["law"].startswith("Model A+G"):
            key = (r["path"], r["wall"])
            worst[key] = min(worst.get(key, np.inf), r["median"])
    bad = [f"{path} wall {wall} ({_pct(v)})" for (path, wall), v in worst.items() if v > GOAL_MEDIAN]
    plain = ("The hydrostatic law does **not** carry over to: " + ", ".join(bad) + " (median error of the "
             "better of the two Model A+G variants above 5 %)." if bad else
             "Both Model A+G variants stay within 5 % median error on every triaxial wall.")
    return f"""## 2. Beyond the simple-cubic cell: triaxial paths, lattice dies, random packings

### Triaxial paths (ν = 0.3, σy = 100 MPa)

Walls at rates {triaxial_paths_text(rows)}. *local*: each wall on its own, F_k = F_law(w_k) (a stateless or tabulated engine);
*particle R_eq*: one R_eq from the particle's virial, each face R_eq² σy f(w_k/R_eq); the
*particle-state law* (`dem_contact.ParticleStateLaw`, docs/model.md §9.5): the particle's contacts
seen together, a ball of free radius R clipped by its cell with volume conservation over all
contacts, the state-dependent pressure on indented contacts, the bulge pressure on contacts the
particle bulges against, Gurson's porous-cell stress as confinement, and, where the contacts
leave a direction free (the plates), the free-flow pressure and contact areas of (M-54)–(M-56). Every law is evaluated
for the FEM's discrete particle (radius s R_p0). Errors over the rows where the fastest wall is at
ρ ∈ [its final ρ, 0.98] (0.78; closed die 0.6, 1:0.2:0.2 0.65) and the wall's FEM force exceeds 1 % of its largest value.

{state_law_verdict(rows)}

{plain} Both local variants see each contact only through its own distance, so a wall that has
not reached the particle's initial radius carries no force, while the FEM particle, flattened
along x, bulges against it. ∞ / inf: with one particle R_eq, a face pushed past the full-density
end of the master curve (w/R_eq < r̄_d, reached in the closed die) has no finite force in the
hydrostatic law. {mdr_triaxial_verdict(rows)}

{table}

{_figure(context, figure, 'Triaxial paths: FEM wall forces (thick, colour = wall) and the laws (particle-state law solid; Model A+G dashed: local, dotted: particle R_eq; P-1 dash-dot: local, dash-dot-dot: particle R_eq)', report_dir) if figure else ''}
"""


def lattice_walls(rows):
    """(case, wall) pairs of the lattice rows, one per family of equivalent faces (bcc: 111, x; fcc: 110)."""
    from .lattice_comparison import FAMILIES, lattice_kind

    keys = dict.fromkeys((r["case"], r["wall"]) for r in rows)
    return [(c, w) for c, w in keys if w in FAMILIES[lattice_kind(c)]]


def lattice_table(rows, dense=False):
    """Cases × laws: median / max |e| of each law per face family (``dense``: rows above D = 0.9)."""
    suffix = "_dense" if dense else ""
    laws = list(dict.fromkeys(r["law"] for r in rows))
    cell = {(r["case"], r["wall"], r["law"]): r for r in rows}
    body = []
    for case, wall in lattice_walls(rows):
        entries = [cell.get((case, wall, law)) for law in laws]
        first = next(e for e in entries if e)
        fem = (f"{_pct(first['fem_uncertainty'])} / {_pct(first['fem_uncertainty_max'])} ({first['fem_uncertainty_kind']})"
               if np.isfinite(first.get("fem_uncertainty", np.nan)) else "–")
        body.append([case.replace("lattice_", ""), wall, fem]
                    + [f"{_pct(e['median' + suffix])} / {_pct(e['max' + suffix])}" if e else "" for e in entries])
    return _table(["case", "face", "FEM uncertainty"] + [law.replace(", local", " (local)") for law in laws], body)


def lattice_verdict(rows):
    """The particle-state law on the lattice faces: its goal, the best local law, and each MDR row set."""
    from .lattice_comparison import STATE

    walls = lattice_walls(rows)
    cell = {(r["case"], r["wall"], r["law"]): r for r in rows}
    ours = [cell[(c, w, STATE)] for c, w in walls if (c, w, STATE) in cell]
    if not ours:
        return ""
    missed = [r for r in ours if r["median"] > TRIAXIAL_GOAL[0] or r["max"] > TRIAXIAL_GOAL[1]]
    described = lambda r: f"{r['case'].replace('lattice_', '')} {r['wall']} ({_pct(r['median'])} / {_pct(r['max'])})"  # noqa: E731
    local = [r for r in rows if r["law"].endswith(", local")]
    best_local = {}
    for r in local:
        key = (r["case"], r["wall"])
        if key in walls and r["median"] < best_local.get(key, {"median": np.inf})["median"]:
            best_local[key] = r
    text = (f"**{STATE}** (every lattice case is held out): the goal (median ≤ {TRIAXIAL_GOAL[0]:.0%}, "
            f"max ≤ {TRIAXIAL_GOAL[1]:.0%}) is " + (f"**met** on all {len(ours)} face families." if not missed else
            f"**missed** on {len(missed)} of {len(ours)} face families: {', '.join(described(r) for r in missed)}."))
    if best_local:
        medians = [r["median"] for r in best_local.values()]
        text += (f" The best local law per face has median errors {_pct(min(medians))}–{_pct(max(medians))}: a law "
                 "that sees each face only through its own distance misses what the other faces do to the particle.")
    for label in dict.fromkeys(r["law"] for r in rows if r["law"].startswith("MDR")):
        keys = [(r["case"], r["wall"]) for r in ours if (r["case"], r["wall"], label) in cell]
        better = [k for k in keys if cell[(*k, STATE)]["median"] <= cell[(*k, label)]["median"]
                  and cell[(*k, STATE)]["max"] <= cell[(*k, label)]["max"]]
        worse = [f"{c.replace('lattice_', '')} {w}" for c, w in keys if (c, w) not in better]
        text += (f" Against **{label}** it is better (median and maximum) on {len(better)} of {len(keys)}"
                 + (f"; not on {', '.join(worse)}." if worse else "."))
    return text


def lattice_section(context, report_dir):
    rows, figure, sources = context.lattice
    if not rows:
        return ("### Lattice dies (BCC, FCC)\n\nThe dataset holds no lattice case yet "
                "(`python -m validation.studies.study_fem_lattice commands` lists the runs).\n")
    return f"""### Lattice dies (BCC, FCC)

One particle in its Voronoi cell under isotropic compression (`fem_reference.lattice`): BCC, a
truncated octahedron with 8 {{111}} faces and 6 {{100}} faces that the particle reaches later
(coordination 8 → 14); FCC, a rhombic dodecahedron with 12 {{110}} faces. FEM: {', '.join(sorted(set(sources.values())))}.
Each local law sees each face at its own distance (calibrated on the hydrostatic training
cases); the particle-state law takes all the cell's planes at once. Errors |F_law/F_FEM − 1| per
face family over the rows with the nearest-neighbour faces at ρ ≤ 0.98 and the FEM face force
above 1 % of its largest value (median / max; CSV: `report/lattice_errors.csv`, every face).
*FEM uncertainty* (median / max over the window): the face force's relative difference between
the case's two mesh levels (*levels*) plus the loading-rate error of its nearest-neighbour face
(*rate*), where each was run (the dataset's `convergence_<case>.csv`; – where neither was).

{lattice_verdict(rows)}

{lattice_table(rows)}

Above D = 0.9 (median / max):

{lattice_table(rows, dense=True)}

{_figure(context, figure, 'Lattice dies: FEM face forces (thick) and the laws (particle-state law solid, the default law local dashed, MDR dotted); BCC: black {111}, blue {100}', report_dir) if figure else ''}
"""


def mpfem_section(context, report_dir):
    result = context.mpfem
    if result is None or not result.cases:
        return ("### Random packings: the multi-particle FEM\n\nThe dataset holds no multi-particle FEM run "
                "(`validation/data/mpfem/`).\n")
    from .mpfem_comparison import DENSE_WINDOW, FORCE_DENSITIES, MEAN_STRESS_GOAL, RATIO_GOAL, STRESS_WINDOW

    low, high = STRESS_WINDOW
    stress = _table(["case", "law", "mean stress median", "max", f"D ≥ {DENSE_WINDOW[0]}: median", "max",
                     "K = σ_l/σ_a: max |ΔK|", "K end (FEM → law)"],
                    [[r["case"], r["law"], _pct(r["median"]), _pct(r["max"]), _pct(r["dense_median"]),
                      _pct(r["dense_max"]),
                      f"{r['ratio_max']:.3f}" if "ratio_max" in r else "–",
                      f"{r['ratio_fem_end']:.3f} → {r['ratio_end']:.3f}" if "ratio_max" in r else "–"]
                     for r in result.stress_rows])
    forces = _table(["case", "law", "D", "Z FEM", "Z law", "mean force FEM [N]", "law [N]", "CV FEM", "CV law"],
                    [[r["case"], r["law"], f"{r['density']:.2f}", f"{r['fem_z']:.2f}", f"{r['z']:.2f}",
                      f"{r['fem_mean']:.3g}", f"{r['mean']:.3g}", f"{r['fem_cv']:.2f}", f"{r['cv']:.2f}"]
                     for r in result.force_rows])
    anisotropy = _table(["case", "D", "", "K fabric", "K force-weighted", "axial/lateral mean force"],
                        [[r["case"], f"{r['density']:.2f}", r["law"], f"{r['fabric']:.3f}", f"{r['force']:.3f}",
                          f"{r['ratio']:.2f}"] for r in result.anisotropy_rows])
    figures = "\n\n".join(_figure(context, path, f"MPFEM {path.stem[6:].replace('_', ' ')}: mean stress (and "
                                                  "lateral/axial ratio) against D, the FEM (thick) and the laws",
                                    report_dir) for path in result.figures)
    index = "; ".join(f"{c.name}: n = {c.level}, {c.wall_time / 60:.0f} min" for c in result.cases.values())
    return f"""### Random packings: the multi-particle FEM

Sixteen jammed, rattler-free spheres (10 % polydisperse; `dem_mini.jamming`) meshed whole and
compressed in a periodic cell to D = 0.95 (`fem_reference.packing`, docs/fem.md §7; {index};
the commands in `validation/data/mpfem/index.csv`). dem_mini runs every law on the same packing
(radii of the discrete spheres, tiled 2 × 2 × 2) along the same path (hydrostatic, or closed die:
L_x only), and LAMMPS's MDR where its rows are given. Errors of the mean stress |p/p_FEM − 1|
over D ∈ [{low}, {high}] (median / max); for the closed die the largest difference of
K = σ_lateral/σ_axial. Goal: mean stress within {_pct(MEAN_STRESS_GOAL, 0)}, K within {RATIO_GOAL}.
{result.verdict}

{stress}

Contact forces at D = {', '.join(f'{d:g}' for d in FORCE_DENSITIES)}: force-carrying contacts
per particle Z, mean normal force and its coefficient of variation (FEM: every contact pair and
image at the history row nearest D).

{forces}

Where the closed die's anisotropy lives: K split into the contact fabric (every contact alike,
n_l² = (n_y² + n_z²)/2 over n_x²) and the force-weighted one, and the mean force of the axial
contacts (|n_x| > cos 45°) over that of the others (FEM: normals along the pair force; the
dem_mini twins: branch vectors; MDR's runs give no normals).

{anisotropy}

{figures}

{result.notes}
"""


def mdr_triaxial_verdict(rows):
    """Wall by wall: the particle-state law against each MDR row set (median and maximum |e|)."""
    from .triaxial_comparison import STATE_LAW

    ours = {(r["path"], r["wall"]): r for r in rows if r["law"] == STATE_LAW}
    labels = list(dict.fromkeys(r["law"] for r in rows if r["law"].startswith("MDR")))
    sentences = []
    for label in labels:
        theirs = {(r["path"], r["wall"]): r for r in rows if r["law"] == label}
        keys = [k for k in ours if k in theirs]
        better = [k for k in keys if ours[k]["median"] <= theirs[k]["median"] and ours[k]["max"] <= theirs[k]["max"]]
        worse = [f"{p} {w} (median {_pct(ours[(p, w)]['median'])} / max {_pct(ours[(p, w)]['max'])} against "
                 f"{_pct(theirs[(p, w)]['median'])} / {_pct(theirs[(p, w)]['max'])})"
                 for (p, w) in keys if (p, w) not in better]
        sentences.append(f"Against **{label}** the particle-state law is better (median and maximum) on "
                         f"{len(better)} of {len(keys)} walls" + (f"; not on {', '.join(worse)}." if worse else "."))
    return " ".join(sentences)


def cost_section(context, report_dir):
    rows = [[r["system"], r["case"], r["label"], f"{r['cost']:.3g} {r['cost_unit']}", _pct(r["error_median"], 2),
             _pct(r["error_max"], 2), r["reference"]] for r in context.cost_rows]
    return f"""## 3. Error against run time

{_figure(context, context.cost_figure, 'Error against cost: FEM mesh levels, law kernels, DEM rate and time step', report_dir)}

{_table(["system", "case", "setting", "cost", "median error", "max error", "against"], rows)}

FEM wall times of the dataset levels are those recorded in its `index.csv` (runs made niced on a
shared machine, so they overstate the cost on an idle one); the quick-run levels are timed here.
Law costs are medians of interleaved repeats in one numba loop on one core of this machine.
{_dem_note(context.cost_rows)}
"""


def _dem_note(rows):
    """Whether the DEM P(D) differences shrink with the time step, or are the packing's own noise."""
    from .error_vs_cost import dt_study_prefix

    by_factor, prefix = {}, dt_study_prefix(rows)
    for row in rows:
        if row["system"] == "DEM" and row["setting"].startswith(prefix):
            by_factor[float(row["setting"].split("dt=")[1])] = row["error_median"]
    if len(by_factor) < 2:
        return ""
    factors = sorted(by_factor)
    monotone = all(by_factor[a] <= by_factor[b] for a, b in zip(factors, factors[1:]))
    values = ", ".join(f"factor {f:g}: {_pct(by_factor[f], 2)}" for f in factors)
    if monotone:
        return f"DEM P(D) differences against the reference grow with the time-step factor ({values})."
    return (f"DEM P(D) differences against the reference do **not** shrink with the time step ({values}): "
            "at this packing size they are the run-to-run variability of the granular trajectory (a "
            "different step gives a different but equally valid packing), not an integration error; "
            "only the trend with the inertial number I is a resolved rate effect.")


def matrix_section(context):
    counts = {}
    for row in context.matrix:
        counts[row.outcome] = counts.get(row.outcome, 0) + 1
    summary = ", ".join(f"{k}: {v}" for k, v in sorted(counts.items()))
    silent = [r for r in context.matrix if r.outcome == "SILENTLY WRONG"]
    verdict = ("**No row is silently wrong.**" if not silent else
               f"**{len(silent)} row(s) silently wrong:** " + "; ".join(f"{r.system} {r.case} {r.condition}" for r in silent))
    table = _table(["system", "case", "condition", "outcome", "detail"],
                   [[r.system, r.case, r.condition, r.outcome, r.detail.replace("|", "/")] for r in context.matrix])
    return f"""## 4. Stability matrix

Outcomes: {summary}. {verdict} (Definitions of *passed*, *detected*, *refused* and the
silently-wrong checks: `validation/stability_matrix.py`.)

{table}
"""


def snapshot_section(context, report_dir):
    captions = {"octant_von_mises.png": "Deformed FEM octant coloured by von Mises stress",
                "octant_plastic_strain.png": "Deformed FEM octant coloured by equivalent plastic strain",
                "packing_pressure.png": "Compressed DEM packing coloured by particle pressure κ(1 − (R_eq/R_p0)³)"}
    parts = [_figure(context, p, captions.get(Path(p).name, Path(p).name), report_dir) for p in context.snapshots]
    return "## 5. Snapshots\n\n" + "\n\n".join(parts) + "\n"


def rate_limit(result):
    """The limits item on the FEM reference's loading-rate error, from the error rows."""
    rows = [r for r in result.rows if r["law"] == result.rows[0]["law"] and np.isfinite(r["fem_rate_error_max"])]
    if not rows:
        return ("The FEM reference's loading-rate error is not known here: its convergence tables hold no "
                "slow runs (validation/data/fem/README.md, Loading rate).")
    medians = [r["fem_rate_error_median"] for r in rows]
    worst = max(rows, key=lambda r: r["fem_rate_error_max"])
    return (f"The FEM reference is loaded over {LOADING_PERIODS} T₁ (doubling that changes the wall force by less "
            f"than 0.5 % at n = {RATE_LEVEL}). Its remaining loading-rate error, estimated as {RATE_BAND_FACTOR:g} times the "
            f"largest difference within ±2 rows (±0.002 in ρ) from runs over {RATE_PERIODS} T₁ (n = {RATE_LEVEL}), is a "
            f"median {_pct(min(medians), 2)}–{_pct(max(medians), 2)} per case and at most "
            f"{_pct(worst['fem_rate_error_max'])} ({worst['label']}). It is part of the FEM uncertainty above "
            "(validation/data/fem/README.md, Loading rate).")


def limits_section(context):
    result = context.hydrostatic
    coarse = [c for c, s in result.sources.items() if not s.startswith("dataset")]
    levels = sorted({s for s in result.sources.values()})
    items = [
        f"FEM levels used as reference: {', '.join(levels)}. Cases below n = 24 carry larger mesh errors, "
        "mostly at the first contact (ρ > 0.97) and near full density.",
        rate_limit(result),
        "The calibration is a least-squares fit of ln F over ρ ∈ [0.78, 0.98] on four cases; the held-out "
        "cases share their materials' ranges (ν 0.3–0.49, E/σy 50–100): extrapolation to E/σy ≫ 100 "
        "(the rigid-plastic limit) is not tested by the error table.",
        "The particle-state law's one triaxial parameter (the bulge pressure c_b) is fitted on the closed die, "
        "the dataset's only path with contacts made by bulging; every other triaxial path and every lattice "
        "case is held out, but all of them are one material (triaxial: ν = 0.3, σy = 100 MPa) or four "
        "(lattices), at one mesh level.",
        "The DEM time-step and rate study uses 200 spheres in quick mode: its P(D) differences of a few "
        "percent are partly the run-to-run variability of so small a packing (§3 says whether they shrink "
        "with the step in this run), and dem_mini's strain-rate cap (1e-4 per step) keeps the inertial "
        "number from exceeding ≈ 0.002; `--full` uses 2000 spheres.",
        "Where the held-out maximum errors sit: " + "; ".join(
            f"{law} at ρ = " + ", ".join(f"{r['rho_of_max']:.3f}" for r in _rows_for(result, law, HELD_OUT))
            for law in ("Model A+G", DEFAULT_LAW))
        + ". ρ ≈ 0.98 is the first contact (few elements touch the wall; the FEM levels differ most "
          "there), ρ ≈ 0.80–0.85 impingement and the start of pore closure.",
    ]
    if context.mode == "quick":
        items.append("`--full` (FEM rebuilt at n = 12, 16, 24, N = 2000 packings) has not been run end to end "
                     "on this machine; the reference data here are the committed dataset's.")
    if coarse:
        items.insert(0, f"Cases compared with this run's coarse octant because their dataset file was missing: "
                        f"{', '.join(coarse)} — their errors include the coarse mesh's own error.")
    return "## 6. What is weak or missing\n\n" + "\n".join(f"- {i}" for i in items) + "\n"


def write(context, path):
    """Write ``REPORT.md`` at ``path``; return the path."""
    path = Path(path)
    report_dir = path.parent
    text = "\n".join([
        header(context, report_dir), summary_section(context), data_section(context), hydrostatic_section(context, report_dir),
        triaxial_section(context, report_dir), lattice_section(context, report_dir), mpfem_section(context, report_dir),
        cost_section(context, report_dir), matrix_section(context),
        snapshot_section(context, report_dir), limits_section(context),
    ])
    atomic_write_text(path, text)
    return path
