"""validation.mdr: LAMMPS's MDR model on one particle between moving walls.

The input the module writes is checked without LAMMPS (walls on the schedule, the coefficients
LAMMPS requires to agree); with LAMMPS (skipped without the wheel), short runs check symmetry, the
elastic (Hertz) limit of MDR's wall contact, the batch of scenes in one process against single
runs, the cache, and the closed die's lateral walls. A missing LAMMPS is a clear error.
"""

import importlib.util
import re

import numpy as np
import pytest

from validation import mdr
from validation.cases import HYDROSTATIC_CASES, RADIUS
from validation.fem_data import dataset_curve

MODEL = mdr.MdrModel(E=10e9, nu=0.3, yield_stress=100e6)


@pytest.fixture
def lammps():
    pytest.importorskip("lammps")
    mdr.lammps_version.cache_clear()


def _variables(text):
    """The ``variable NAME equal EXPR`` lines of an input, as {name: expression}."""
    return dict(re.findall(r"^variable (\w+) equal (.+)$", text, re.MULTILINE))


def _evaluate(expression, variables, load):
    """Evaluate an input's equal-style expression at the load s (v_load)."""
    python = re.sub(r"v_(\w+)", lambda m: f"({_evaluate(variables[m.group(1)], variables, load)})"
                    if m.group(1) != "load" else repr(load), expression)
    return eval(python, {"__builtins__": {}})  # the module writes only numbers, v_ names and + - * ( )


def test_input_puts_the_walls_on_the_schedule():
    schedule = mdr.WallSchedule.triaxial((1.0, 0.5, 0.25), 0.8, start=RADIUS)
    text = mdr.MdrScene(MODEL, schedule, radius=0.9 * RADIUS, steps=1000).input()
    variables = _variables(text)
    planes = re.findall(r"^region (w[xyz][pm]) plane (\S+) (\S+) (\S+) (\S+) (\S+) (\S+) side in move (\S+) (\S+) (\S+)",
                        text, re.MULTILINE)
    assert len(planes) == 6
    for load in (0.0, 0.37, 1.0):
        expected = schedule.positions(load)[0]
        for name, *numbers in planes:
            k = "xyz".index(name[1])
            point, normal, move = np.array(numbers[:3], float), np.array(numbers[3:6], float), numbers[6:]
            sign = 1.0 if name[2] == "p" else -1.0
            assert normal[k] == -sign and np.count_nonzero(normal) == 1  # facing the centre
            shift = _evaluate(variables[move[k][2:]], variables, load)
            assert all(m == "NULL" for j, m in enumerate(move) if j != k)
            assert sign * (point[k] + shift) == pytest.approx(expected[k], rel=1e-14)
        for k, axis in enumerate("xyz"):  # the distances the output rows report
            assert _evaluate(variables[f"w{axis}"], variables, load) == pytest.approx(expected[k], rel=1e-14)
    assert f"set atom 1 diameter {2 * 0.9 * RADIUS:.17g} density 1000" in text
    coefficients = MODEL.coefficients()
    assert f"pair_coeff * * {coefficients}" in text and text.count(f"granular {coefficients} region") == 6
    assert "newton off" in text and "atom_style sphere 1" in text
    assert "fix nve" not in text and "nve/sphere" not in text  # symmetric scene: not integrated


def test_bad_input_names_the_parameter():
    with pytest.raises(ValueError, match="psi_b"):
        mdr.MdrModel(10e9, 0.3, 100e6, psi_b=1.5)
    with pytest.raises(ValueError, match="nu"):
        mdr.MdrModel(10e9, 0.6, 100e6)
    with pytest.raises(ValueError, match="walls move in"):
        mdr.WallSchedule((RADIUS,) * 3, (RADIUS, 1.1 * RADIUS, RADIUS))
    with pytest.raises(ValueError, match="rates"):
        mdr.WallSchedule.triaxial((0.0, 0.0, 0.0), 0.8)
    with pytest.raises(ValueError, match="steps"):
        mdr.MdrScene(MODEL, mdr.WallSchedule.hydrostatic(0.8), steps=5)
    schedule = mdr.WallSchedule.triaxial((1.0, 0.5, 0.5), 0.8)
    with pytest.raises(ValueError, match="leave the schedule"):
        schedule.load_of([[0.9 * RADIUS, 0.9 * RADIUS, 0.95 * RADIUS]])
    with pytest.raises(ValueError, match="beyond the schedule"):
        schedule.load_of([[0.7 * RADIUS, 0.85 * RADIUS, 0.85 * RADIUS]])


def test_missing_lammps_is_a_clear_error(monkeypatch, tmp_path):
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "lammps" else real(name, *a))
    mdr.lammps_version.cache_clear()
    try:
        scene = mdr.MdrScene(MODEL, mdr.WallSchedule.hydrostatic(0.9), steps=100)
        for cache in (False, tmp_path):
            with pytest.raises(mdr.MdrUnavailable, match="need LAMMPS.*pip install"):
                mdr.run_scenes([scene], cache_dir=cache)
    finally:
        mdr.lammps_version.cache_clear()


def test_hydrostatic_walls_are_equal_and_the_cache_returns_the_run(lammps, tmp_path):
    schedule = mdr.WallSchedule.hydrostatic(0.85)
    first = mdr.run_mdr(MODEL, schedule, steps=3000, output_every=30, cache_dir=tmp_path)
    forces = first.wall_forces
    assert forces.shape == (101, 6) and forces[-1, 0] > 50.0
    np.testing.assert_allclose(forces, forces[:, :1].repeat(6, axis=1), rtol=1e-12, atol=0.0)
    np.testing.assert_allclose(first.wall_position, schedule.positions(first.load), rtol=1e-14)
    assert np.all(np.diff(first.free_radius) >= 0.0) and first.free_radius[-1] > RADIUS  # volume conservation
    assert first.psi[0] == 1.0 and np.all(np.diff(first.psi) <= 1e-12)
    again = mdr.run_mdr(MODEL, schedule, steps=3000, output_every=30, cache_dir=tmp_path)
    assert again.cached and not first.cached
    for name, value in first.arrays().items():
        np.testing.assert_array_equal(again.arrays()[name], value, err_msg=name)


def test_small_overlaps_follow_mdrs_elastic_hertz_limit(lammps):
    """Before yield, MDR's wall contact is Hertz against a rigid flat: F = (4/3) E* √R δ^(3/2),
    E* = E/(1 − ν²), to O(δ/R) (MDR's elliptical indenter): within 0.1 % for δ/R < 0.003 (measured 0.02 %)."""
    radius = 0.996 * RADIUS  # the walls start beyond the particle: contact at w = radius
    schedule = mdr.WallSchedule.hydrostatic(0.99, start=RADIUS)
    history = mdr.run_mdr(MODEL, schedule, radius=radius, steps=2000, output_every=10, cache_dir=False)
    overlap = radius - history.wall_position[:, 0]
    hertz = 4.0 / 3.0 * MODEL.E / (1.0 - MODEL.nu**2) * np.sqrt(radius) * np.clip(overlap, 0.0, None) ** 1.5
    np.testing.assert_array_equal(history.force[overlap <= 0.0], 0.0)
    # yield when the Hertz mean pressure 4E*√δ/(3π√R) exceeds Y(1.75 e^(−4.4δ/R) + 1): δ/R ≈ 0.0035
    elastic = (overlap > 1e-4 * radius) & (overlap < 0.003 * radius)
    assert elastic.sum() > 20
    np.testing.assert_allclose(history.force[elastic, 0], hertz[elastic], rtol=1e-3)
    assert history.free_radius[elastic].max() == radius  # no plastic flow, no radius growth yet


def test_scenes_in_one_process_equal_single_runs(lammps):
    a = mdr.MdrScene(MODEL, mdr.WallSchedule.hydrostatic(0.85), steps=1000, output_every=100)
    b = mdr.MdrScene(mdr.MdrModel(10e9, 0.49, 200e6, psi_b=0.3), mdr.WallSchedule.triaxial((1, 0, 0), 0.7),
                     steps=1000, output_every=100)
    timing = mdr.BatchTiming()
    batch = mdr.run_scenes([a, b, a], cache_dir=False, timing=timing)
    assert timing.scenes == 3 and timing.wall_time > 0.0 and timing.cpu_time > 0.0
    single = mdr.run_scenes([b], cache_dir=False)[0]
    np.testing.assert_array_equal(batch[0].wall_forces, batch[2].wall_forces)
    np.testing.assert_array_equal(batch[1].wall_forces, single.wall_forces)
    assert all(np.isfinite(h.loop_time) and h.loop_time > 0.0 for h in batch)


def test_closed_die_lateral_walls_are_pushed_by_the_growing_radius(lammps):
    scene = mdr.triaxial_scene("closed_die", steps=2000, output_every=20)
    history = mdr.run_scenes([scene], cache_dir=False)[0]
    assert np.all(history.wall_position[:, 1:] == RADIUS)  # the lateral walls hold
    force = history.force
    np.testing.assert_allclose(force[:, 1], force[:, 2], rtol=1e-12)
    touching = history.free_radius > RADIUS
    assert np.all(force[~touching, 1] == 0.0) and np.all(force[touching, 1] > 0.0) and touching[-1]
    assert np.all(force[touching, 0] > force[touching, 1])


def test_rows_against_the_fem_dataset(lammps):
    case = HYDROSTATIC_CASES[0]
    curve = dataset_curve(case.name)
    (row,) = mdr.hydrostatic_rows({case.name: curve}, cases=[case], steps=2000, cache_dir=False)
    scene = mdr.hydrostatic_scene(case, curve, steps=2000)
    assert scene.radius == pytest.approx(curve.radius_scale * RADIUS) and scene.schedule.start == (RADIUS,) * 3
    for key in ("law", "case", "split", "rows", "median", "max", "rho_of_max", "median_dense", "max_dense",
                "bulk_onset_rho", "median_before_bulk", "median_after_bulk"):
        assert key in row, key
    assert row["split"] == "held-out" and row["rows"] == int((curve.window(0.78, 0.98) & (curve.force > 0)).sum())
    assert 0.78 < row["bulk_onset_rho"] < 0.98 and row["max"] >= row["median"] > 0.0
    assert row["median_before_bulk"] < row["median_after_bulk"]
    triaxial = dataset_curve("triaxial_closed_die_nu0.30_sy100")
    rows = mdr.triaxial_rows({"closed_die": (triaxial.history, triaxial.source)}, steps=2000, cache_dir=False)
    assert [r["wall"] for r in rows] == ["x", "y", "z"] and rows[1]["median"] == rows[2]["median"]


@pytest.mark.parametrize("message", ["ERROR: Illegal model type mdr (src/GRANULAR/granular_model.cpp:159)",
                                     "ERROR: Unrecognized pair style 'granular' (src/force.cpp:275)",
                                     "ERROR: Unrecognized fix style 'wall/gran/region' (src/modify.cpp:915)"])
def test_a_lammps_without_mdr_is_a_clear_error(monkeypatch, message):
    from dem_contact.lammps import build

    def fail(*args, **kwargs):
        raise build.LammpsError(f"LAMMPS failed in somewhere (exit status 1):\n{message}")

    monkeypatch.setattr(build, "run_lammps", fail)
    monkeypatch.setattr(mdr, "lammps_version", lambda: "22 Jul 2025")
    with pytest.raises(mdr.MdrUnavailable, match="lacks the MDR model"):
        mdr.run_scenes([mdr.MdrScene(MODEL, mdr.WallSchedule.hydrostatic(0.9), steps=100)], cache_dir=False)


def test_cli_without_lammps_prints_one_line(monkeypatch, capsys):
    monkeypatch.setattr(mdr, "lammps_version", lambda: (_ for _ in ()).throw(mdr.MdrUnavailable("no LAMMPS\nmore")))
    with pytest.raises(SystemExit) as stop:
        mdr.main([])
    assert stop.value.code == 1 and capsys.readouterr().err == "MDR unavailable: no LAMMPS\n"
