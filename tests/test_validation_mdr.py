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


# --- walls of any normal, piecewise linear in the load ---------------------------------------------


def _run(walls, model=MODEL, **options):
    return mdr.run_scenes([mdr.PlaneScene(model, walls, **options)], cache_dir=False)[0]


def test_plane_walls_reproduce_the_six_wall_scene(lammps):
    schedule = mdr.WallSchedule.triaxial((1.0, 0.5, 0.25), 0.8)
    old, new = mdr.run_scenes([mdr.MdrScene(MODEL, schedule, steps=2000, output_every=20),
                               mdr.PlaneScene(MODEL, mdr.PlaneWalls.from_schedule(schedule), steps=2000,
                                              output_every=20)], cache_dir=False)
    assert new.families == ("x", "x", "y", "y", "z", "z") and old.wall_forces[-1, 0] > 40.0
    for name in ("load", "wall_forces", "free_radius", "psi"):
        np.testing.assert_array_equal(getattr(new, name), getattr(old, name), err_msg=name)
    np.testing.assert_array_equal(new.distances, np.repeat(old.wall_position, 2, axis=1))
    np.testing.assert_array_equal(new.family_forces, old.force)


def test_oblique_plates_carry_the_force_of_axis_plates(lammps):
    """Two plates ±n at d(s) in, hold, in again: the same forces for n = (1, 2, 2)/3 as for n = x."""
    loads, distances = (0.0, 0.4, 0.6, 1.0), np.array([1.0, 0.9, 0.9, 0.8])[:, None] * RADIUS
    forces = []
    for normal in ((1.0, 0.0, 0.0), (1.0, 2.0, 2.0)):
        walls = mdr.PlaneWalls(np.array([normal, np.negative(normal)]), loads, distances.repeat(2, axis=1))
        forces.append(_run(walls, steps=2000, output_every=20).wall_forces)
    axis, oblique = forces
    hold = slice(41, 60)  # rows 40 … 60 lie in the hold: MDR's force stays (or relaxes), it does not grow
    assert axis[-1, 0] > 30.0 and np.all(np.diff(axis[hold, 0]) <= 1e-9 * axis[hold, 0].max())
    np.testing.assert_allclose(oblique, axis, rtol=1e-9, atol=1e-9 * axis.max())
    np.testing.assert_array_equal(axis[:, 0], axis[:, 1])


@pytest.mark.parametrize("kind, families, walls",
                         [("bcc", ("111", "x", "y", "z"), 14), ("fcc", ("110", "101", "011"), 12)])
def test_lattice_cells_load_equivalent_walls_equally(lammps, kind, families, walls):
    from fem_reference.lattices import LATTICES

    nearest = np.array([1.0, 0.85]) * RADIUS
    cell = mdr.PlaneWalls.lattice(kind, (0.0, 1.0), nearest)
    assert cell.n_walls == walls and cell.family_names == families
    counts = [len(cell.members(f)) for f in families]
    assert counts == ([8, 2, 2, 2] if kind == "bcc" else [4, 4, 4])
    np.testing.assert_allclose(np.linalg.norm(cell.normals, axis=1), 1.0, rtol=1e-15)
    for family, normal, ratio in zip(LATTICES[kind].wall_names, LATTICES[kind].normals, LATTICES[kind].distance_ratios):
        members = cell.members(family)
        np.testing.assert_allclose(np.abs(cell.normals[members]), np.repeat([normal], len(members), 0), rtol=1e-15)
        np.testing.assert_allclose(cell.distances[:, members], ratio * nearest[:, None].repeat(len(members), 1))
    history = _run(cell, steps=2000, output_every=20)
    assert history.family_spread() < 1e-12
    nn = history.family_forces[:, 0]
    assert nn[-1] > 50.0
    if kind == "bcc":  # a {100} wall pushes once MDR's apparent radius reaches it, not before
        d100 = history.distances[:, cell.members("x")[0]]
        far = history.free_radius < d100 * (1.0 - 1e-9)
        assert np.all(history.family_forces[far, 1:] == 0.0) and np.all(history.family_forces[~far, 1:] > 0.0)
        assert np.any(~far) and np.any(far & (nn > 0.0))


def test_plane_scenes_are_cached_with_their_families(lammps, tmp_path):
    cell = mdr.PlaneWalls.lattice("fcc", (0.0, 1.0), np.array([1.0, 0.9]) * RADIUS)
    first, again = (mdr.run_mdr(MODEL, cell, steps=400, output_every=20, cache_dir=tmp_path) for _ in range(2))
    assert isinstance(again, mdr.PlaneHistory) and again.cached and not first.cached
    assert again.families == cell.families and again.family_names == ("110", "101", "011")
    for name, value in first.arrays().items():
        np.testing.assert_array_equal(again.arrays()[name], value, err_msg=name)


def _knotted_walls():
    """Three axis pairs: x in, held, in again; y held free, in, then out; z static, far away."""
    loads = (0.0, 0.25, 0.5, 1.0)
    distances = np.array([[1.0, 1.1, 2.0], [0.95, 1.1, 2.0], [0.95, 0.9, 2.0], [0.85, 0.95, 2.0]]) * RADIUS
    return mdr.PlaneWalls.cell(("x", "y", "z"), loads, distances)


def test_the_written_displacements_are_the_interpolant():
    """Evaluate the input's K/G vectors and move variables with numpy: the regions follow the knots."""
    walls = _knotted_walls()
    text = mdr.PlaneScene(MODEL, walls, steps=1000).input()
    vectors = {name: np.array(values.split(","), float)
               for name, values in re.findall(r"^variable (\w+) vector \[(.+)\]$", text, re.MULTILINE)}
    variables = _variables(text)
    planes = re.findall(r"^region (w\d+) plane (\S+) (\S+) (\S+) (\S+) (\S+) (\S+) side in"
                        r"(?: move (\S+) (\S+) (\S+))?", text, re.MULTILINE)
    assert len(planes) == walls.n_walls and re.search(r"^region w4 .* side in units box$", text, re.MULTILINE)
    for load in np.linspace(0.0, 1.0, 41).tolist():
        def value(expression):  # the module writes numbers, v_load, sum(v_T<g>) and + - * ( )
            python = re.sub(r"sum\(v_T(\d+)\)", lambda m: repr(float(np.sum(vectors[f"G{m[1]}"] * (
                np.abs(load - vectors[f"K{m[1]}"]) - vectors[f"K{m[1]}"])))), expression)
            return eval(python.replace("v_load", repr(load)), {"__builtins__": {}})
        expected = walls.positions(load)[0]
        for j, (name, *numbers) in enumerate(planes):
            point, facing, move = np.array(numbers[:3], float), np.array(numbers[3:6], float), numbers[6:]
            np.testing.assert_allclose(-facing, walls.normals[j], rtol=0, atol=1e-16)
            shift = np.array([0.0 if not m or m == "NULL" else value(variables[m[2:]]) for m in move])
            assert walls.normals[j] @ (point + shift) == pytest.approx(expected[j], rel=1e-14)


def test_piecewise_walls_are_at_their_knots_in_lammps(lammps):
    walls = _knotted_walls()
    radius = 0.99 * RADIUS
    history = _run(walls, radius=radius, steps=1000, output_every=25)
    knots = [int(round(s * 40)) for s in walls.loads]  # output rows at the knots
    np.testing.assert_allclose(history.distances[knots], walls.distances, rtol=1e-14)
    np.testing.assert_allclose(history.distances, walls.positions(history.load), rtol=1e-14)
    np.testing.assert_array_equal(history.distances[:, 4:], 2.0 * RADIUS)
    force = history.wall_forces
    assert np.all(force[:, 4:] == 0.0) and np.all(force[history.distances[:, 0] > radius, 0] == 0.0)
    assert np.all(force[history.distances[:, 0] < 0.999 * radius, 0] > 0.0)
    loading = history.load <= 0.5  # y moves in until s = 0.5, then out (and lets go: MDR's plastic set)
    y_free = history.free_radius < history.distances[:, 2] * (1.0 - 1e-9)
    assert np.all(force[y_free & loading, 2] == 0.0) and np.all(force[~y_free & loading, 2] > 0.0)
    assert np.any(~y_free & loading) and force[-1, 2] < force[20, 2]


def test_plane_walls_bad_input_names_the_parameter():
    good = {"normals": [[1, 0, 0], [-1, 0, 0]], "loads": [0, 1], "distances": [[RADIUS] * 2, [0.9 * RADIUS] * 2]}
    for name, value, message in [("loads", [0, 0.5], "loads must rise"), ("loads", [0.2, 1], "loads must rise"),
                                 ("distances", [[RADIUS, 0.0], [RADIUS] * 2], "distances must be > 0"),
                                 ("normals", [[0, 0, 0], [1, 0, 0]], "normals must be nonzero"),
                                 ("normals", [[1, 0, 0], [2, 0, 0]], "normals must be distinct"),
                                 ("distances", [[RADIUS] * 3] * 2, "distances must have shape")]:
        with pytest.raises(ValueError, match=message):
            mdr.PlaneWalls(**{**good, name: value})
    with pytest.raises(ValueError, match="families"):
        mdr.PlaneWalls(**good, families=("a",))
    with pytest.raises(ValueError, match="wall name"):
        mdr.wall_normal("w")
    with pytest.raises(ValueError, match="kind"):
        mdr.PlaneWalls.lattice("hcp", (0, 1), (RADIUS, 0.9 * RADIUS))
    with pytest.raises(ValueError, match="walls must be PlaneWalls"):
        mdr.PlaneScene(MODEL, mdr.WallSchedule.hydrostatic(0.9))


# --- FEM wall paths ---------------------------------------------------------------------------


def _synthetic_history(names, path, rows=120, t0=True, radius=RADIUS):
    """An fem_reference-like history along the straight stages ``path`` (list of (ρ per wall) corners),
    each stage ramped up and down in time (rows bunch up near the corners, as the FEM's ramps do)."""
    corners = np.asarray(path, float) * radius
    u = np.linspace(0.0, 1.0, rows + 1)
    share = np.clip(u * (len(corners) - 1), 0.0, len(corners) - 1 - 1e-12)
    stage = np.floor(share).astype(int)
    local = share - stage
    eased = local - np.sin(2 * np.pi * local) / (2 * np.pi)  # slow at both ends of each stage
    positions = corners[stage] + eased[:, None] * (corners[stage + 1] - corners[stage])
    positions[-1] = corners[-1]
    history = {"time": u * 1e-3}
    for k, name in enumerate(names):
        history[f"wall_position_{name}"] = positions[:, k]
        history[f"relative_position_{name}"] = positions[:, k] / radius
    history["relative_density"] = np.linspace(0.52, 0.95, rows + 1)
    if not t0:
        history = {key: value[1:] for key, value in history.items()}
    return history


def test_fem_walls_follow_a_two_stage_path_from_first_contact():
    corners = [(1.0, 1.0, 1.0), (0.78, 1.0, 1.0), (0.78, 0.78, 0.78)]  # closed die, then y and z in
    full = _synthetic_history("xyz", corners)
    walls, loads = mdr.fem_walls(full)
    assert walls.loads.size == 3 and walls.loads[1] == pytest.approx(0.5, abs=1e-12)
    np.testing.assert_allclose(walls.distances[:, walls.members("x")[0]], [RADIUS, 0.78 * RADIUS, 0.78 * RADIUS])
    assert mdr.path_deviation(walls, loads, full) < 1e-6 * RADIUS and loads[0] == 0.0 and loads[-1] == 1.0
    later = {key: value[1:] for key, value in full.items()}  # as FemCurve keeps it: no t = 0 row
    walls2, loads2 = mdr.fem_walls(later)
    np.testing.assert_allclose(walls2.distances[0], RADIUS, rtol=1e-12)  # back to first contact
    np.testing.assert_allclose(loads2, loads[1:], atol=1e-12)
    plates = _synthetic_history("xyz", [(1.0, 1.0, 2.0), (0.78, 0.78, 2.0)], t0=False)
    walls3, _ = mdr.fem_walls(plates)
    assert walls3.loads.size == 2 and np.all(walls3.distances[:, walls3.members("z")] == 2.0 * RADIUS)
    np.testing.assert_allclose(walls3.distances[0, walls3.members("x")], RADIUS, rtol=1e-12)
    with pytest.raises(ValueError, match="max_knots"):
        mdr.fem_walls(full, max_knots=2)
    with pytest.raises(ValueError, match="wall_position"):
        mdr.fem_walls({"time": np.zeros(3)})


def test_fem_walls_of_a_lattice_history_are_its_cell():
    start = np.array([1.0] + [2.0 / np.sqrt(3.0)] * 3)  # the 111 wall touching, the {100} walls free
    history = _synthetic_history(("111", "x", "y", "z"), [start, 0.85 * start], t0=False)
    walls, _ = mdr.fem_walls(history)
    cell = mdr.PlaneWalls.lattice("bcc", (0.0, 1.0), np.array([1.0, 0.85]) * RADIUS)
    assert walls.families == cell.families and mdr.lattice_kind(history) == "bcc"
    np.testing.assert_allclose(walls.normals, cell.normals, rtol=1e-15, atol=1e-16)
    np.testing.assert_allclose(walls.distances, cell.distances, rtol=1e-12)


def test_fem_rows_follow_the_window_and_floor_rules(lammps):
    """On synthetic histories whose FEM forces are 1.25 × MDR's along the same path, every row has
    |e| = 0.2; the rows counted are those of the lead wall's window with F_FEM > 1 % of its largest."""
    options = {"steps": 2000, "output_every": 10}
    die = _synthetic_history("xyz", [(1.0, 1.0, 1.0), (0.78, 1.0, 1.0), (0.78, 0.78, 0.78)], t0=False)
    start = np.array([1.0] + [2.0 / np.sqrt(3.0)] * 3)
    lattice = _synthetic_history(("111", "x", "y", "z"), [start, 0.85 * start], t0=False)
    expected = {}
    for name, fem, case in (("closed_die_then_lateral", die, mdr.TRIAXIAL_CASE),
                            ("lattice_bcc_nu0.49_sy200", lattice, mdr.case_of("lattice_bcc_nu0.49_sy200"))):
        scene, loads = mdr.fem_scene(fem, case, **options)  # the scene the row builders will make
        history = _run(scene.walls, model=scene.model, radius=scene.radius, **options)
        forces = 1.25 * history.force_at(loads)  # synthetic FEM forces
        for k, wall in enumerate(history.family_names):
            fem[f"force_{wall}"] = forces[:, k]
        lead = np.min([fem[f"relative_position_{w}"] for w in history.family_names], axis=0)
        expected[name] = {wall: int(np.sum((lead >= lead.min() - 1e-12) & (lead <= 0.98 + 1e-12)
                                           & (forces[:, k] > 0.01 * forces[:, k].max())))
                          for k, wall in enumerate(history.family_names)}
    rows = mdr.path_rows({"closed_die_then_lateral": (die, "synthetic")}, cache_dir=False, **options)
    rows += mdr.lattice_rows({"lattice_bcc_nu0.49_sy200": (lattice, "synthetic")}, psi_b=0.5, cache_dir=False,
                             **options)
    assert [(r["path"], r["wall"]) for r in rows] == [(n, w) for n in expected for w in expected[n]]
    for row in rows:
        assert row["rows"] == expected[row["path"]][row["wall"]] > 10, row
        assert row["median"] == pytest.approx(0.2, abs=1e-9) and row["max"] == pytest.approx(0.2, abs=1e-9)
        assert row["fem_force_end"] == pytest.approx(1.25 * row["law_force_end"], rel=1e-12)
        assert row["family_spread"] < 1e-12 and row["path_deviation"] < 1e-6 and row["knots"] >= 2
    assert rows[-1]["lattice"] == "bcc" and rows[-1]["material"] == "ν=0.49, σy=200"
    assert {r["knots"] for r in rows if r["path"] == "closed_die_then_lateral"} == {3}


def test_fem_rows_agree_with_the_linear_scene_on_the_dataset(lammps):
    """The dataset's proportional closed die through the general walls: the numbers of triaxial_rows."""
    triaxial = dataset_curve("triaxial_closed_die_nu0.30_sy100")
    histories = {"closed_die": (triaxial.history, triaxial.source)}
    old = mdr.triaxial_rows(histories, steps=2000, cache_dir=False)
    new = mdr.path_rows(histories, steps=2000, cache_dir=False)
    assert [r["wall"] for r in new] == [r["wall"] for r in old] == ["x", "y", "z"]
    for a, b in zip(old, new):
        assert b["rows"] == a["rows"] and b["knots"] == 2
        for key in ("median", "max", "median_before_bulk", "law_force_end"):
            assert b[key] == pytest.approx(a[key], rel=1e-4, abs=1e-6), key


def test_dataset_histories_read_any_walls(tmp_path):
    from validation.fem_data import discrete_radius_scale, write_csv

    fcc = _synthetic_history(("110", "101", "011"), [(1.0,) * 3, (0.88,) * 3])
    die = _synthetic_history("xyz", [(1.0, 1.0, 1.0), (0.78, 1.0, 1.0), (0.78, 0.78, 0.78)])
    write_csv(tmp_path / "lattice_fcc_nu0.30_sy100.csv", fcc)
    write_csv(tmp_path / "triaxial_closed_die_then_lateral_nu0.30_sy100.csv", die)
    (tmp_path / "index.csv").write_text(
        "case,n,file,wall_time_seconds,steps,warnings,command\n"
        "lattice_fcc_nu0.30_sy100,12,lattice_fcc_nu0.30_sy100.csv,1,1,,x\n"
        "lattice_fcc_nu0.30_sy100_P960,12,,1,1,,x\n"
        "triaxial_closed_die_then_lateral_nu0.30_sy100,16,triaxial_closed_die_then_lateral_nu0.30_sy100.csv,1,1,,x\n")
    lattices = mdr.dataset_histories(tmp_path, "lattice")
    (history, source, scale), = lattices.values()
    assert list(lattices) == ["lattice_fcc_nu0.30_sy100"] and source == "dataset n=12"
    assert scale == discrete_radius_scale(12) and mdr.lattice_kind(history) == "fcc"
    np.testing.assert_allclose(history["wall_position_110"], fcc["wall_position_110"], rtol=1e-8)
    assert list(mdr.dataset_histories(tmp_path, "triaxial")) == ["closed_die_then_lateral"]
    assert mdr.dataset_histories(tmp_path / "none", "lattice") == {}
