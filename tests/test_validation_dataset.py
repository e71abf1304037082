"""The dataset's estimators against closed forms: Richardson extrapolation and the loading-rate
error band (``validation.fem_data``); the loading-rate comparison over three walls
(``validation/studies/study_fem_rate.py``); that a finished run is reused only for its own
scene (``validation.fem_data.run_scene``); and the checks ``extract`` makes before it compares
mesh levels (rows at the same ρ, the planned loading time); the rigid-plastic offset per mesh
level; and the ``--full`` mode's rebuilt reference files."""

import math

import numpy as np
import pytest

from validation.fem_data import (
    RATE_BAND_ROWS, RATE_SAFETY, observed_order, rate_columns, rate_error, rate_extrapolation, richardson,
)


@pytest.mark.parametrize("order", [1.0, 1.5, 2.0])
def test_richardson_recovers_limit_and_order_of_a_power_law(order):
    h = (1 / 12, 1 / 16, 1 / 24)  # the dataset's levels: unequal refinement ratios 4/3 and 3/2
    limit, constant = 3.7, -2.5
    values = [limit + constant * step**order for step in h]
    extrapolated, p, error = richardson(*values, h=h)
    assert p == pytest.approx(order, rel=1e-9)
    assert extrapolated == pytest.approx(limit, rel=1e-12)
    assert error == pytest.approx(abs(values[2] - limit) / limit, rel=1e-9)


def test_richardson_falls_back_where_the_levels_are_not_monotone():
    assert math.isnan(observed_order(1.0, 1.2, 1.1))
    extrapolated, p, error = richardson(1.0, 1.2, 1.1)
    assert math.isnan(p) and extrapolated == 1.1 and error == pytest.approx(2 * 0.1 / 1.1)


def test_rate_error_of_a_lagging_exponential_is_the_closed_form():
    # slow run F = exp(−aρ) on its own rows; the fast one lags by λ: F_fast(ρ) = exp(−a(ρ − λ))
    a, lag = 200.0, 1.5e-4
    rho = np.linspace(0.98, 0.78, 201)
    slow_rho = np.linspace(1.0, 0.78, 4001)
    band = rate_error(rho, np.exp(-a * (rho - lag)), slow_rho, np.exp(-a * slow_rho), safety=1.0)
    expected = math.expm1(a * lag)
    interpolation = a**2 * (slow_rho[0] - slow_rho[1]) ** 2 / 8  # linear interpolation of exp(−aρ)
    assert np.allclose(band, expected, rtol=0, atol=interpolation)
    scaled = rate_error(rho, np.exp(-a * (rho - lag)), slow_rho, np.exp(-a * slow_rho))
    assert np.allclose(scaled, RATE_SAFETY * band, rtol=1e-15, atol=0)


def test_rate_error_band_spreads_a_one_row_difference_over_the_window():
    rho = np.linspace(0.98, 0.78, 101)
    force = np.ones_like(rho)
    force[50] = 1.02
    band = rate_error(rho, force, rho.copy(), np.ones_like(rho), safety=1.0)
    half = RATE_BAND_ROWS // 2
    assert np.allclose(band[50 - half:51 + half], 0.02)
    assert np.all(band[:50 - half] == 0.0) and np.all(band[51 + half:] == 0.0)


def test_rate_error_is_zero_where_both_forces_vanish_and_infinite_where_only_the_slow_one_does():
    rho = np.array([1.0, 0.99, 0.98])
    band = rate_error(rho, np.array([0.0, 0.0, 1.0]), rho.copy(), np.array([0.0, 0.0, 0.0]), window=1)
    assert band[0] == 0.0 and band[1] == 0.0 and band[2] == np.inf


def test_a_finished_run_of_another_scene_is_refused_not_read_back(tmp_path):
    """run_scene reads a finished run back only if its run.json is this scene's (loading time included)."""
    from fem_reference import Material, hydrostatic, octant_mesh
    from validation.fem_data import run_scene

    material, mesh = Material(E=10e9, nu=0.3, yield_stress=100e6), octant_mesh(radius=0.5e-3, n=2, m=1)
    scene = hydrostatic(material, mesh, to=0.95, loading_periods=4.0, outputs=4)
    history, _ = run_scene(scene, tmp_path)
    again, _ = run_scene(scene, tmp_path)
    assert np.array_equal(again["force_x"], history["force_x"])
    slower = hydrostatic(material, mesh, to=0.95, loading_periods=8.0, outputs=4)
    with pytest.raises(ValueError, match="holds a finished run of another scene"):
        run_scene(slower, tmp_path)
    with pytest.raises(ValueError, match="holds a finished run of another scene"):
        run_scene(scene, tmp_path, frames=2)


def test_rate_comparison_takes_the_largest_change_of_the_three_walls():
    """study_fem_rate.compare on a triaxial-shaped history: the row's change is the largest change
    of the three walls over the largest wall force; a barely touched wall's large relative change
    counts at its own small size, and a wall out of contact in both runs not at all."""
    from validation.studies.study_fem_rate import compare

    rho = np.linspace(1.0, 0.6, 401)
    slow = {"relative_position_x": rho, "force_x": 2.0 - rho, "force_y": 3.0 - rho,
            "force_z": 1e-3 * (1.0 - rho)}
    fast = {**slow, "force_y": 1.01 * slow["force_y"], "force_z": 1.5 * slow["force_z"]}
    worst, median, _, shift, above, higher = compare(slow, fast, axis="x", low=0.6)
    assert worst == pytest.approx(0.01, rel=1e-12) and median == pytest.approx(0.01, rel=1e-12)
    assert above == 1.0 and shift == 0.0 and higher == 0.0  # the x wall did not change
    assert compare(slow, {**slow, "force_x": 1.001 * slow["force_x"]}, axis="x", low=0.6)[5] == 1.0
    assert compare(slow, {**slow, "force_z": 0.0 * rho}, axis="x", low=0.6)[0] == pytest.approx(0.4e-3 / 2.4)
    assert compare(slow, slow, axis="x", low=0.6)[0] == 0.0


def test_extract_compares_levels_only_where_their_rows_sit_at_the_same_wall_position():
    """check_same_rows passes rows that differ by a small fraction of their spacing (it returns
    the largest difference) and refuses larger differences or unequal row counts."""
    from validation.studies.study_fem_dataset import check_same_rows

    rho = np.linspace(1.0, 0.78, 221)  # spacing 1e-3
    shifted = rho + 5e-6 * np.sin(np.arange(rho.size))
    assert check_same_rows("case", {12: {"relative_position_x": rho},
                                    24: {"relative_position_x": shifted}}) == pytest.approx(5e-6, rel=1e-2)
    with pytest.raises(ValueError, match="differ by up to 2.0e-05"):
        check_same_rows("case", {12: {"relative_position_x": rho}, 24: {"relative_position_x": rho + 2e-5}})
    with pytest.raises(ValueError, match="different numbers of rows"):
        check_same_rows("case", {12: {"relative_position_x": rho}, 24: {"relative_position_x": rho[:-1]}})


def test_extract_refuses_a_run_loaded_over_another_time_than_the_plan(tmp_path):
    """check_loading_time reads run.json's loading time and compares it with the planned command's."""
    import json

    from validation.studies.study_fem_dataset import check_loading_time

    (tmp_path / "run.json").write_text(json.dumps({"parameters": {"scene": {"loading_periods": 30.0}}}))
    check_loading_time(tmp_path, "hydrostatic --nu 0.3 --n 12 --loading-periods 30 --to 0.78")
    with pytest.raises(ValueError, match="loaded over 30 T₁, the plan says 480 T₁"):
        check_loading_time(tmp_path, "hydrostatic --nu 0.3 --n 12 --loading-periods 480 --to 0.78")


@pytest.mark.parametrize("periods, slow_periods", [(30.0, 480.0), (480.0, 960.0)])
def test_rate_extrapolation_recovers_the_quasi_static_limit_of_a_first_order_change(periods, slow_periods):
    """F(P) = F_∞ + C/P: the change F(P) − F(Q) times the factor is F(P) − F_∞ exactly; the
    dataset's band is that factor × RATE_SAFETY × the widened change."""
    def force(loading_periods):
        return 50.0 + 300.0 / loading_periods

    limit = 50.0
    factor = rate_extrapolation(periods, slow_periods)
    assert factor * (force(periods) - force(slow_periods)) == pytest.approx(force(periods) - limit, rel=1e-12)
    rho = np.linspace(0.98, 0.78, 41)
    columns = rate_columns(rho, np.full_like(rho, force(periods)), rho.copy(), np.full_like(rho, force(slow_periods)),
                           periods=periods, slow_periods=slow_periods)
    change = (force(periods) - force(slow_periods)) / force(slow_periods)
    assert np.allclose(columns["force_x_rate_error"], RATE_SAFETY * factor * change, rtol=1e-12, atol=0)
    assert np.all(columns[f"force_x_n12_P{slow_periods:g}"] == force(slow_periods))
    with pytest.raises(ValueError, match="slow_periods must exceed periods"):
        rate_extrapolation(slow_periods, periods)


def test_rigid_plastic_offset_by_level_recovers_a_known_offset_per_level(tmp_path):
    """Synthetic convergence tables: every elastoplastic case F̄/σy = g(r̄) at each level, the
    rigid-plastic run (1 + c_n) g(r̄); the offset at level n must be c_n exactly (up to the CSV's
    nine digits), with R_eq differing per case and level."""
    from validation.cases import HYDROSTATIC_CASES, RADIUS
    from validation.fem_data import discrete_radius_scale, write_csv
    from validation.hydrostatic_comparison import RIGID_PLASTIC, rigid_plastic_offset_by_level

    rho = np.linspace(1.0, 0.78, 221)
    offsets = {12: 0.12, 16: 0.08, 24: 0.05}

    def table(yield_stress, factor, shrink):
        columns = {"relative_position_x": rho}
        for n, c in offsets.items():
            radius = RADIUS * (1.0 - shrink * (1.0 - rho))  # R_eq (unscaled) shrinks with the load
            r_bar = rho * RADIUS / (discrete_radius_scale(n) * radius)
            scaled_force = np.exp(3.0 * (1.0 - r_bar)) * (1.0 + c * factor)
            columns[f"force_x_n{n}"] = scaled_force * yield_stress * (discrete_radius_scale(n) * radius) ** 2
            columns[f"equivalent_radius_n{n}"] = radius
        return columns

    for k, case in enumerate(HYDROSTATIC_CASES):
        write_csv(tmp_path / f"convergence_{case.name}.csv", table(case.yield_stress, 0.0, 0.01 * k))
    assert rigid_plastic_offset_by_level(tmp_path) == {}  # no rigid-plastic table yet
    write_csv(tmp_path / f"convergence_{RIGID_PLASTIC[0]}.csv", table(RIGID_PLASTIC[1].yield_stress, 1.0, 0.0))
    found = rigid_plastic_offset_by_level(tmp_path)
    assert list(found) == [12, 16, 24]
    for n, c in offsets.items():
        assert found[n] == pytest.approx(c, abs=1e-6)


@pytest.mark.filterwarnings("ignore::fem_reference.quality.QualityWarning")  # 6 T₁ on 2–4 elements: not quasi-static
def test_full_mode_reference_data_has_the_rigid_plastic_run_at_every_level(tmp_path):
    """``--full`` rebuilds the dataset's files: the rigid-plastic run at each hydrostatic level, the
    finest as its CSV, and its convergence table (tiny meshes and a short loading here)."""
    from validation.fem_data import read_csv_columns, read_index
    from validation.rebuilt_dataset import write_reference_data
    from validation.pipeline import Mode

    mode = Mode("test", (2, 3, 4), 2, 2, "quick", False, 6.0)
    out = write_reference_data({}, tmp_path / "data", mode, tmp_path / "runs", log=lambda *_: None)
    stem = "rigid_plastic_hydrostatic_nu0.30_sy10"
    rows = [row for row in read_index(out) if row["case"] == stem]
    assert [row["n"] for row in rows] == [2, 3, 4] and [bool(row["file"]) for row in rows] == [False, False, True]
    table = read_csv_columns(out / f"convergence_{stem}.csv")
    finest = read_csv_columns(out / f"{stem}.csv")
    assert {f"force_x_n{n}" for n in (2, 3, 4)} <= set(table)
    np.testing.assert_allclose(table["force_x_n4"], finest["force_x"][: len(table["force_x_n4"])], rtol=1e-8)


def test_committed_readme_and_index_are_rebuilt_byte_for_byte_from_the_dataset_files(tmp_path):
    """``replace`` regenerates the data README from index.csv, its report block and the hydrostatic
    files: on the committed dataset that must give back the committed README and index exactly."""
    from validation.studies.study_fem_dataset import (
        DATA, read_entries, read_rate_sentence_and_spacing, read_report, write_index, write_readme,
    )

    index = read_entries()
    write_index(index, tmp_path)
    write_readme(index, read_report(), *read_rate_sentence_and_spacing(), data=tmp_path)
    assert (tmp_path / "README.md").read_text() == (DATA / "README.md").read_text()
    assert (tmp_path / "index.csv").read_text() == (DATA / "index.csv").read_text()


def test_splice_report_replaces_one_triaxial_block_and_its_area_line_only():
    from validation.cases import triaxial_case_name
    from validation.studies.study_fem_dataset import splice_report, triaxial_block

    case, other = triaxial_case_name("closed_die"), triaxial_case_name("1-1-0.5")
    rho = np.linspace(1.0, 0.6, 41)
    history = {f"{kind}_{a}": np.full_like(rho, value) for kind, value in (("force", 7.0), ("area", 2e-7))
               for a in "xyz"}
    history.update({name: rho for name in ("relative_position_x", "relative_position_y", "relative_position_z",
                                           "relative_density", "nominal_relative_density")})

    def block(name, force):
        return triaxial_block(name, {**history, "force_x": np.full_like(rho, force)})

    def report(force, area_time):
        lines = ["", "hydrostatic table", "  0.98  1.0"] + block(case, force) + block(other, 7.0)
        lines += ["", "areas:", f"  {case}_n16   {area_time}  0.0e+00", f"  {other}_n16   04:00:00  0.0e+00"]
        return "\n".join(lines).split("\n")

    spliced = splice_report(report(7.0, "04:00:00"), case, block(case, 9.0), f"  {case}_n16   05:00:00  0.0e+00")
    assert spliced == report(9.0, "05:00:00")
    with pytest.raises(ValueError, match="has no triaxial block"):
        splice_report(report(7.0, "04:00:00")[:3], case, block(case, 9.0), "")


def test_replace_takes_only_the_plans_scene_of_a_triaxial_case(tmp_path):
    """check_scene compares run.json's scene with the one the plan's command line builds;
    replace refuses the cases that enter convergence tables."""
    import json

    from fem_reference.__main__ import scene_from_arguments
    from validation.studies.study_fem_dataset import check_scene, replace

    arguments = "triaxial --rates 1,0,0 --nu 0.3 --yield-stress 100e6 --n 2 --to 0.9 --loading-periods 960"
    record = scene_from_arguments(arguments.split()).record()
    (tmp_path / "run.json").write_text(json.dumps({"parameters": record}))
    check_scene(tmp_path, arguments)
    with pytest.raises(ValueError, match="holds another scene than the plan's"):
        check_scene(tmp_path, arguments.replace("960", "480"))
    with pytest.raises(ValueError, match="case must be one of"):
        replace(tmp_path, "hydrostatic_nu0.30_sy100")
