"""The multi-particle FEM dataset and the DEM comparison's measures (validation.mpfem_comparison)."""

import csv

import math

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
        assert index[name]["status"] == "finished", name
        assert h["relative_density"][-1] == pytest.approx(0.95, abs=2e-3), name
        assert abs(h["energy_balance_error"][-1]) < 0.01, name  # PACKING_LIMITS (docs/fem.md §7.6)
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


def test_mesh_order_recovers_the_order_and_the_limit_of_an_h_squared_error():
    levels = np.array(mc.MESH_LEVELS, dtype=float)
    stresses = 1e8 + 3e8 * levels**-2.0
    order, limit = mc.mesh_order(*stresses)
    assert order == pytest.approx(2.0, rel=1e-9) and limit == pytest.approx(1e8, rel=1e-9)
    assert all(math.isnan(v) for v in mc.mesh_order(1.0, 2.0, 1.5))  # not monotone


def test_anisotropy_splits_k_into_fabric_and_force():
    normals = np.eye(3)  # one contact along each axis, the axial one twice as loaded
    fabric, force, ratio = mc.anisotropy(normals, [2.0, 1.0, 1.0])
    assert (fabric, force, ratio) == (1.0, 0.5, 2.0)
    branch = mc.contact_normals(np.array([[0.1, 0.5, 0.5], [0.9, 0.5, 0.5]]), np.ones(3), [0], [1])
    np.testing.assert_allclose(branch, [[-1.0, 0.0, 0.0]])  # the minimum image, across x


def test_limit_note_measures_each_law_against_the_richardson_limit(tmp_path):
    stress = {n: 1e8 + 3e8 * n**-2.0 for n in mc.MESH_LEVELS}  # an h² error, limit 1e8 Pa
    header = "case,first,second,density,first_stress_pa,second_stress_pa,relative_difference\n"
    for name, (first, second) in {"convergence.csv": (4, 6), "convergence_fine.csv": (6, 8)}.items():
        rows = "".join(f"s2_hydrostatic,a,b,{d},{stress[first]},{stress[second]},0\n" for d in (0.8, 0.9))
        (tmp_path / name).write_text(header + rows)
    history = {"relative_density": np.array([0.7, 1.0]), **{f"stress_{a}{a}": np.full(2, 1.1e8) for a in "xyz"}}  # compression > 0
    note = mc.limit_note({"s2_hydrostatic": {"some law": history}}, tmp_path)
    assert "some law +10.0% … +10.0%" in note
    assert mc.limit_note({}, tmp_path) == ""
