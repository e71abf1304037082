"""The dataset's `add` action (validation.studies.study_fem_lattice): tiny lattice runs into a copy
of the committed dataset, checked file by file against the runs they come from."""

import json
import shutil

import numpy as np
import pytest

from densecontact import io
from fem_reference.__main__ import scene_from_arguments
from validation import fem_data, lattice_comparison
from validation.fem_data import DATA_DIR, read_csv_columns, read_index
from validation.studies import study_fem_dataset, study_fem_lattice

CASE = "lattice_fcc_nu0.30_sy100"
pytestmark = pytest.mark.filterwarnings("ignore::fem_reference.QualityWarning")  # n = 4, 6 are coarse by design
ARGUMENTS = "lattice --kind fcc --nu 0.3 --yield-stress 100e6 --n {n} --loading-periods {p} --outputs 10"


def tiny_plan():
    """Two coarse levels and a slow run at the coarse level: the plan's shape at a tiny cost."""
    return [(CASE, 4, ARGUMENTS.format(n=4, p=24), ("fcc", 0.3)),
            (CASE, 6, ARGUMENTS.format(n=6, p=24), ("fcc", 0.3)),
            (f"{CASE}_P480", 4, ARGUMENTS.format(n=4, p=48), ("fcc", 0.3))]


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    directory = tmp_path_factory.mktemp("runs")
    for case, n, arguments, _ in tiny_plan():
        scene_from_arguments(arguments.split()).run(out=directory / f"{case}_n{n}", progress=False)
    return directory


@pytest.fixture
def data(tmp_path, monkeypatch):
    monkeypatch.setattr(study_fem_lattice, "plan", tiny_plan)
    monkeypatch.setattr(fem_data, "RATE_LEVEL", 4)
    copy = tmp_path / "fem"
    shutil.copytree(DATA_DIR, copy)
    return copy


def test_add_writes_the_finest_level_the_level_differences_and_the_rate_error(runs, data):
    before = read_index(data)
    study_fem_lattice.add(runs, data)
    fine = io.read_history(runs / f"{CASE}_n6")
    coarse = io.read_history(runs / f"{CASE}_n4")
    written = read_csv_columns(data / f"{CASE}.csv")
    np.testing.assert_allclose(written["force_110"], fine["force_110"][::2], rtol=1e-8)
    table = read_csv_columns(data / f"convergence_{CASE}.csv")
    loaded = fine["force_110"][::2] > 0
    f_fine, f_coarse = fine["force_110"][::2][loaded], coarse["force_110"][::2][loaded]
    np.testing.assert_allclose(table["force_110_difference"][loaded], np.abs(f_fine - f_coarse) / f_fine, rtol=1e-6)
    assert np.all(np.isfinite(table["force_110_rate_error"][loaded]))
    bands, kind = lattice_comparison.fem_uncertainty(CASE, written, data)  # what the validation reads
    assert kind == "levels + rate"
    np.testing.assert_allclose(bands["110"], table["force_110_difference"] + table["force_110_rate_error"])
    after = read_index(data)
    own = {CASE, f"{CASE}_P480"}
    assert [row for row in after if row["case"] not in own] == [row for row in before if row["case"] not in own]
    new = [row for row in after if row["case"] in own]
    assert [(row["case"], row["n"], row["file"]) for row in new] == [
        (CASE, 4, ""), (CASE, 6, f"{CASE}.csv"), (f"{CASE}_P480", 4, "")]
    readme = (data / "README.md").read_text()
    assert readme.count(study_fem_lattice.REPORT_BLOCK) == 1
    assert "levels n = [4, 6], the file from n = 6" in readme
    symmetry = readme.split("equivalent walls 110, 101, 011: largest force difference ")[1].split()[0]
    assert float(symmetry) < 1e-10  # the lattice's symmetry, to round-off


def test_add_twice_gives_the_same_files_and_extract_keeps_them(runs, data):
    study_fem_lattice.add(runs, data)
    first = {path.name: path.read_bytes() for path in data.iterdir()}
    study_fem_lattice.add(runs, data)
    assert {path.name: path.read_bytes() for path in data.iterdir()} == first
    rows, block = study_fem_dataset.lattice_part(data)
    assert [row["case"] for row in rows] == [CASE, CASE, f"{CASE}_P480"]
    assert block[1] == study_fem_lattice.REPORT_BLOCK


def test_add_without_finished_runs_is_a_value_error(tmp_path, data):
    with pytest.raises(ValueError, match="runs="):
        study_fem_lattice.add(tmp_path, data)


def test_one_level_and_the_slow_run_give_the_loading_rate_band_alone(runs, data, monkeypatch):
    monkeypatch.setattr(study_fem_lattice, "plan", lambda: [tiny_plan()[0], tiny_plan()[2]])
    study_fem_lattice.add(runs, data)
    table = read_csv_columns(data / f"convergence_{CASE}.csv")
    assert "force_110_difference" not in table and "force_110_rate_error" in table
    bands, kind = lattice_comparison.fem_uncertainty(CASE, read_csv_columns(data / f"{CASE}.csv"), data)
    assert kind == "rate" and set(bands) == {"110", "101", "011"}
    np.testing.assert_array_equal(bands["101"], table["force_110_rate_error"])


def test_a_run_that_diverged_only_once_its_cell_was_full_is_usable(runs, tmp_path, monkeypatch):
    stopped = tmp_path / "stopped"
    shutil.copytree(runs / f"{CASE}_n6", stopped)
    outcome = json.loads((stopped / "outcome.json").read_text())
    outcome["status"] = "failed: run stopped at step 9 (t = 1e-6 s): inverted element 3"
    (stopped / "outcome.json").write_text(json.dumps(outcome))
    last = io.read_history(stopped)["relative_density"][-1]
    monkeypatch.setattr(study_fem_lattice, "FULL_CELL", last)
    assert study_fem_lattice.usable(stopped)
    monkeypatch.setattr(study_fem_lattice, "FULL_CELL", last + 1e-6)  # diverged before the cell was full
    assert not study_fem_lattice.usable(stopped)
    assert study_fem_lattice.usable(runs / f"{CASE}_n6") and not study_fem_lattice.usable(tmp_path)


def test_rows_are_kept_while_the_equivalent_walls_agree():
    force = np.array([0.0, 1.0, 2.0, 3.0, 4.0])
    history = {"time": force, "force_110": force, "force_101": force.copy(), "force_011": force.copy()}
    assert study_fem_lattice.symmetric_rows(CASE, history) == 5
    history["force_011"][3] *= 1 + 1e-6  # an element inverting on a cell edge breaks the symmetry
    assert study_fem_lattice.symmetric_rows(CASE, history) == 3
    assert study_fem_lattice.symmetric_rows("triaxial_1-0.2-0.2_nu0.30_sy100", history) == 5
