"""A reduced quick validation: calibrate on the training octants, check the held-out error bounds.

This is the accuracy regression test of the contact laws against the committed FEM dataset
(``validation/data/fem/``): the same calibration and error measures as ``python -m validation``
(:mod:`validation.hydrostatic_comparison`), for the laws that carry the report's verdicts. A change
in ``dem_contact`` (formulas, the R_eq solve, the bulk branch) or in the dataset that moves the
errors past the accepted bounds fails here. The accuracy goal is 5 % median and 10 % maximum
over ρ ∈ [0.78, 0.98] on held-out data, and better than every baseline above D = 0.9. The default
law (the state-dependent pressure P-1 with its shipped calibration) meets it (median 1.5–3.1 %,
maximum 6.1–7.5 %) and is held to it. Model A+G misses the goal (median 5–7 %, maximum 11–20 %)
and is held to the bounds it was accepted with (REPORT.md), so it cannot silently get worse.
"""

import numpy as np
import pytest

from validation.calibration import calibrate
from validation.candidates import DEFAULT_LAW, candidate
from validation.cases import HELD_OUT, HYDROSTATIC_CASES, TRAINING
from validation.fem_data import DATA_DIR, RATE_LEVEL, RATE_PERIODS, convergence
from validation.hydrostatic_comparison import error_rows, fem_uncertainty, hydrostatic_curves

DEFAULT_ACCEPTED = (0.05, 0.10)
"""Held-out (median, maximum) error bounds of the default law (P-1): the accuracy goal."""
MODEL_A_G_ACCEPTED = (0.07, 0.25)
"""Held-out (median, maximum) error bounds Model A+G (calibrated α, β) was accepted with."""
BASELINES = ("Storåkers", "Thornton–Ning", "Truncated geometry",  # α calibrated like the law's
             "Storåkers (α=3)", "Thornton–Ning (p_y=3σy)", "Truncated geometry (α=3)")  # textbook values
LAWS = ("Model A+G", DEFAULT_LAW) + BASELINES


@pytest.fixture(scope="module")
def comparison():
    curves = hydrostatic_curves(DATA_DIR)
    missing = [c.name for c in HYDROSTATIC_CASES if c.name not in curves]
    assert not missing, f"FEM dataset files missing: {missing}"
    candidates = [candidate(name) for name in LAWS]
    calibrations = {c.name: calibrate(c, TRAINING, curves, stride=4) for c in candidates}
    rows = error_rows(curves, calibrations, DATA_DIR, candidates)
    table = {(r["law"], r["case"]): r for r in rows}
    return curves, calibrations, table


def test_calibration_uses_only_the_training_cases(comparison):
    _, calibrations, table = comparison
    training = {c.name for c in TRAINING}
    for calibration in calibrations.values():
        assert set(calibration.training) == training
    assert all(r["split"] == ("training" if r["case"] in training else "held-out") for r in table.values())
    assert not training & {c.name for c in HELD_OUT}


@pytest.mark.parametrize("case", HELD_OUT, ids=lambda c: c.name)
def test_default_law_within_accepted_bounds_on_held_out_cases(comparison, case):
    _, _, table = comparison
    row = table[(DEFAULT_LAW, case.name)]
    assert row["rows"] > 100
    assert row["median"] <= DEFAULT_ACCEPTED[0], row
    assert row["max"] <= DEFAULT_ACCEPTED[1], row
    for baseline in BASELINES:
        other = table[(baseline, case.name)]
        assert row["median_dense"] < other["median_dense"], (baseline, row, other)
        assert row["max_dense"] < other["max_dense"], (baseline, row, other)


@pytest.mark.parametrize("case", HELD_OUT, ids=lambda c: c.name)
def test_model_a_g_stays_within_its_accepted_bounds(comparison, case):
    _, _, table = comparison
    row = table[("Model A+G", case.name)]
    assert row["median"] <= MODEL_A_G_ACCEPTED[0], row
    assert row["max"] <= MODEL_A_G_ACCEPTED[1], row
    for baseline in BASELINES:  # every baseline is much worse above D = 0.9
        assert row["median_dense"] < table[(baseline, case.name)]["median_dense"]


def test_calibrated_frenning_pressure_is_below_the_textbook_hardness(comparison):
    """docs/model.md §6.1 EVIDENCE: constant α = 3 overpredicts; the FEM supports α ≈ 2 (p/σy plateau)."""
    _, calibrations, _ = comparison
    alpha = calibrations["Model A+G"].parameters["alpha"]
    assert 1.7 < alpha < 2.3


def test_fem_uncertainty_has_both_parts_where_a_convergence_table_exists(comparison):
    """Discretisation and loading-rate parts are finite, and the rate part bounds the stored
    n = 12 difference between the dataset's loading time and the slow run at every row."""
    curves, _, _ = comparison
    for case in HYDROSTATIC_CASES:
        table = convergence(case.name, DATA_DIR)
        if table is None:
            continue
        curve = curves[case.name]
        inside = curve.window(0.78, 0.98) & (curve.force > 0)
        discretisation, rate = (part[inside] for part in fem_uncertainty(case.name, curve, DATA_DIR))
        assert np.all(np.isfinite(discretisation)) and np.all(discretisation >= 0.0)
        assert np.all(np.isfinite(rate)) and rate.max() > 0.0
        rows = (table["relative_position_x"] <= 0.98) & (table["relative_position_x"] >= 0.78)
        slow = table[f"force_x_n{RATE_LEVEL}_P{RATE_PERIODS}"][rows]
        change = np.abs(table[f"force_x_n{RATE_LEVEL}"][rows] - slow) / slow
        assert np.all(table["force_x_rate_error"][rows] >= change - 1e-7)  # CSV: 9 digits


def test_report_verdict_is_derived_from_the_error_rows(comparison):
    """The report's goal sentences quote the table's worst held-out numbers and its baseline check."""
    from validation.hydrostatic_comparison import HydrostaticResult
    from validation.report import goal_verdict

    _, calibrations, table = comparison
    result = HydrostaticResult(calibrations, list(table.values()), {}, {}, {}, {})
    met, sentences = goal_verdict(result, "Model A+G")
    rows = [table[("Model A+G", c.name)] for c in HELD_OUT]
    worst = max(rows, key=lambda r: r["max"])
    assert f"maximum {100 * worst['max']:.1f} %" in sentences[0]
    assert met == (max(r["median"] for r in rows) <= 0.05 and worst["max"] <= 0.10
                   and "**better than every baseline**" in sentences[-1])
