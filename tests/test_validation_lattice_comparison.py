"""The lattice comparison: the cells' planes, the laws' forces on them, the error rows and the report."""

import numpy as np
import pytest
from scipy.spatial import ConvexHull, HalfspaceIntersection

from fem_reference.lattices import LATTICES
from validation import lattice_comparison as lc
from validation import report
from validation.cases import Case


@pytest.mark.parametrize("kind, planes", [("bcc", 14), ("fcc", 12)])
def test_cell_planes_bound_the_voronoi_cell_of_the_lattice(kind, planes):
    cell = lc.cell_planes(kind)
    assert cell.normals.shape == (planes, 3)
    np.testing.assert_allclose(np.linalg.norm(cell.normals, axis=1), 1.0, rtol=0, atol=1e-15)
    # the plane distances of fem_reference's lattice: every wall of its octant is a plane of the cell
    lattice = LATTICES[kind]
    ratio = dict(zip(lattice.wall_names, lattice.distance_ratios))
    distances = np.array([ratio[w] for w in cell.walls])
    for name, normal in zip(lattice.wall_names, lattice.normals):
        np.testing.assert_allclose(cell.normals[cell.representative[name]], normal, atol=1e-15)
    # the full cell's volume, from the planes alone, is the lattice's V_cell/d_nn³
    hull = HalfspaceIntersection(np.c_[cell.normals, -distances], np.zeros(3)).intersections
    assert ConvexHull(hull).volume == pytest.approx(lattice.cell_factor, rel=1e-12)
    # and the octant holds an eighth of it
    assert len(set(cell.walls)) == len(lattice.wall_names)


def test_planes_beyond_the_particle_carry_no_force():
    law = lc.ParticleStateLaw(10e9, 0.3, 100e6, 0.5e-3)
    cell = lc.cell_planes("fcc")
    state = law.cell_forces(cell.normals, np.full(12, 1.01 * 0.5e-3))
    assert np.all(state["force"] == 0.0)


def _synthetic_history(kind, rows=12):
    """A lattice history along the FEM's homothetic path, with its face forces from the particle-state law."""
    lattice = LATTICES[kind]
    rho = np.linspace(0.995, 0.87, rows)
    radius = 0.5e-3
    history = {"time": np.linspace(1e-6, 1e-5, rows),
               "relative_density": np.array([lattice.nominal_density(r) for r in rho])}
    for name, ratio in zip(lattice.wall_names, lattice.distance_ratios):
        history[f"wall_position_{name}"] = ratio * rho * radius
        history[f"relative_position_{name}"] = ratio * rho
    case = Case(0.3, 100e6, radius=radius)
    forces = lc.state_forces(lc.ParticleStateLaw(case.E, case.nu, case.yield_stress, radius), history, kind, radius)
    for name in lattice.wall_names:
        history[f"force_{name}"] = 1.25 * forces[name]
    return history, case


class _Fixed:
    def __init__(self, parameters):
        self.parameters = parameters


def test_error_rows_measure_the_ratio_of_law_and_fem_forces():
    history, case = _synthetic_history("bcc")
    rows = lc.error_rows("lattice_bcc_nu0.30_sy100", history, case, {}, "synthetic")
    state = {r["wall"]: r for r in rows if r["law"] == lc.STATE}
    assert set(state) == {"111", "x", "y", "z"}
    used = lc.used_rows(history, "111", "bcc")
    assert state["111"]["rows"] == used.sum() > 5
    assert state["111"]["median"] == pytest.approx(0.2, rel=1e-12)  # F_law / (1.25 F_law) − 1
    assert state["111"]["max"] == pytest.approx(0.2, rel=1e-12)
    dense = history["relative_density"] > lc.DENSE
    assert state["111"]["rows_dense"] == (used & dense).sum()
    # every law of the table, each face family
    assert {r["law"] for r in rows} == {f"{name}, local" for name in lc.LAWS} | {lc.STATE}
    # x, y, z are equivalent by symmetry: the law's forces agree to round-off, and the {100} faces load
    assert state["x"]["law_force_end"] > 0.0
    for wall in "yz":
        assert state[wall]["law_force_end"] == pytest.approx(state["x"]["law_force_end"], rel=1e-12)


def test_local_laws_see_each_face_at_its_own_distance():
    history, case = _synthetic_history("bcc", rows=6)
    from validation.candidates import candidate

    law = candidate(lc.LAWS[0]).law(case)
    forces = lc.local_forces(law, history, "bcc")
    np.testing.assert_array_equal(forces["111"], law.wall_force(history["wall_position_111"]))
    # the {100} faces start at 2/√3 d_nn > R: a local law leaves them at 0 N along this whole path
    assert np.all(forces["x"] == 0.0)


def test_case_names_give_the_material_and_bad_names_say_what_is_expected():
    case = lc.case_of("lattice_fcc_nu0.49_sy200", radius_scale=0.99)
    assert (case.nu, case.yield_stress, case.radius) == (0.49, 200e6, pytest.approx(0.99 * 0.5e-3))
    with pytest.raises(ValueError, match="case_name"):
        lc.case_of("lattice_fcc")
    with pytest.raises(ValueError, match="kind"):
        lc.cell_planes("hcp")


def _row(case, wall, law, median, maximum):
    return {"case": case, "wall": wall, "law": law, "median": median, "max": maximum,
            "median_dense": median, "max_dense": maximum}


def test_report_states_the_goal_and_the_mdr_comparison_face_by_face():
    rows = [{**_row("lattice_bcc_nu0.30_sy100", "111", lc.STATE, 0.03, 0.10), "fem_uncertainty": 0.01,
             "fem_uncertainty_max": 0.04, "fem_uncertainty_kind": "levels + rate"},
            _row("lattice_bcc_nu0.30_sy100", "x", lc.STATE, 0.12, 1.0),
            _row("lattice_bcc_nu0.30_sy100", "y", lc.STATE, 0.12, 1.0),
            _row("lattice_bcc_nu0.30_sy100", "111", f"{lc.LAWS[0]}, local", 0.35, 0.8),
            _row("lattice_bcc_nu0.30_sy100", "x", f"{lc.LAWS[0]}, local", 1.0, 1.0),
            _row("lattice_bcc_nu0.30_sy100", "111", "MDR (LAMMPS), ψ_b=0.5", 0.05, 0.5),
            _row("lattice_bcc_nu0.30_sy100", "x", "MDR (LAMMPS), ψ_b=0.5", 0.10, 2.0)]
    text = report.lattice_verdict(rows)
    assert "**missed** on 1 of 2 face families: bcc_nu0.30_sy100 x (12.0 % / 100.0 %)" in text
    assert "better (median and maximum) on 1 of 2; not on bcc_nu0.30_sy100 x." in text
    assert "median errors 35.0 %–100.0 %" in text
    table = report.lattice_table(rows)
    assert "| bcc_nu0.30_sy100 | 111 | 1.0 % / 4.0 % (levels + rate) | 3.0 % / 10.0 % | 35.0 % / 80.0 % | 5.0 % / 50.0 % |" in table
    assert "| bcc_nu0.30_sy100 | x | – | 12.0 % / 100.0 % |" in table  # no convergence table: no band
    assert "| y |" not in table  # one row per family of equivalent faces
    assert len(table.splitlines()) == 4  # header, rule, 111, x
