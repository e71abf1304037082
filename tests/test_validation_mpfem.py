"""The multi-particle FEM dataset and the DEM comparison's measures (validation.mpfem_comparison)."""

import csv

import numpy as np
import pytest

from fem_reference.packing import Packing as FemPacking
from validation import mpfem_comparison as mc


@pytest.fixture(scope="module")
def cases():
    return mc.load_cases()


def test_every_case_of_the_dataset_is_a_finished_run_to_full_compaction(cases):
    assert sorted(cases) == sorted(mc.CASES)
    with open(mc.DATA_DIR / "index.csv") as handle:
        index = {row["case"]: row for row in csv.DictReader(handle)}
    for name, case in cases.items():
        h = case.history
        if index[name]["status"] == "finished":
            assert h["relative_density"][-1] == pytest.approx(0.95, abs=2e-3), name
        else:  # seed 6's closed die stopped (a node passed the contact search depth, docs/validation.md §10)
            assert index[name]["status"].startswith("failed") and h["relative_density"][-1] > 0.92, name
        assert case.path == name.split("_", 1)[1]
        assert "python -m fem_reference packing" in index[name]["command"]
        # the cell stress two ways: the contacts' virial and the elements' mean stress
        element = (h["element_stress_xx"] + h["element_stress_yy"] + h["element_stress_zz"])[-1]
        contact = (h["stress_xx"] + h["stress_yy"] + h["stress_zz"])[-1]
        assert contact == pytest.approx(element, rel=0.05), name
        # no interpenetration beyond 1 % of the mean radius (the penalty's tolerance, docs/fem.md §7.3)
        assert h["max_penetration"].max() < 0.01 * np.mean(case.radii), name
        if case.path == "closed_die":  # only L_x moves
            assert h["length_y"][-1] == h["length_y"][0] and h["length_x"][-1] < 0.7 * h["length_x"][0]


def test_the_dem_twin_has_the_discrete_spheres_density(cases):
    case = next(iter(cases.values()))
    fem = FemPacking(case.centres, case.radii, case.lengths, n=case.level, m=case.parameters["mesh"]["m"])
    dem = mc.dem_packing(case)
    assert dem.n == case.radii.size * 8
    assert dem.relative_density == pytest.approx(fem.relative_density, rel=1e-9)


def _as_dem(case, scale=1.0):
    """The FEM's own stresses as a DEM history (compression positive), scaled."""
    h = case.history
    return {"relative_density": h["relative_density"],
            **{f"stress_{a}{a}": -scale * h[f"stress_{a}{a}"] for a in "xyz"}}


@pytest.mark.parametrize("scale", [1.0, 1.1, 0.8])
def test_stress_errors_of_a_scaled_copy_of_the_fem_are_the_scale(cases, scale):
    for case in cases.values():
        errors = mc.stress_errors(case, _as_dem(case, scale))
        assert errors["median"] == pytest.approx(abs(scale - 1.0), abs=1e-12)
        assert errors["max"] == pytest.approx(abs(scale - 1.0), abs=1e-12)
        if case.path == "closed_die":  # a uniform scale leaves K = σ_l/σ_a unchanged
            assert errors["ratio_max"] == pytest.approx(0.0, abs=1e-12)


def test_force_summary_counts_contacts_per_particle_and_the_spread():
    z, mean, cv = mc.force_summary([1.0, 3.0, 0.0, -1.0], particles=4)
    assert (z, mean, cv) == (1.0, 2.0, 0.5)  # two force-carrying contacts, two ends each
    assert mc.force_summary([], particles=4) == (0.0, 0.0, 0.0)


def test_fem_contact_forces_are_the_pair_force_magnitudes_of_the_nearest_row(cases):
    case = next(iter(cases.values()))
    row = int(np.argmin(np.abs(case.history["relative_density"] - 0.9)))
    forces = mc.fem_contact_forces(case, 0.9)
    assert forces.size == int(case.history["contacts"][row])
    assert np.all(forces > 0)


def test_a_check_file_name_outside_the_list_is_refused(tmp_path):
    with pytest.raises(ValueError, match="name"):
        mc.write_check("mesh.csv", "s2_hydrostatic", tmp_path, tmp_path, data_dir=tmp_path)
