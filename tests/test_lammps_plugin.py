"""The LAMMPS plug-in and table export, checked through LAMMPS itself.

The plug-in is built into a temporary directory (as CI must); every force comes from a LAMMPS
``run 0`` on isolated pairs and is compared with dem_contact's numba engine at the distances LAMMPS
used. Bad input must stop LAMMPS with a clear error.
"""

import tempfile
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("lammps")

from dem_contact import FrenningLaw, HertzLaw, tabulate  # noqa: E402
from dem_contact import lammps as dcl  # noqa: E402
from dem_contact.lammps.table import lammps_interpolation  # noqa: E402

RADIUS = 50e-6
MATERIAL = {"E": 10e9, "nu": 0.3, "yield_stress": 200e6, "radius": RADIUS}


@pytest.fixture(scope="module")
def plugin():
    """Built once into the system's temporary directory (shared with test_lammps_runner.py; rebuilt
    when the sources, flags or LAMMPS version change: ``build.json`` holds their fingerprint)."""
    return dcl.build_plugin(Path(tempfile.gettempdir()) / "densecontact-lammps-tests")


LAWS = {
    "hertz": HertzLaw(E=10e9, nu=0.3, radius=RADIUS),
    "frenning": FrenningLaw(**MATERIAL),
    "frenning_tabulated": tabulate(FrenningLaw(**MATERIAL)),
    "frenning_particle": FrenningLaw(**MATERIAL, variant="particle"),
    "frenning_particle_model_ag": FrenningLaw(**MATERIAL, variant="particle", pressure="hardness"),
}


@pytest.mark.parametrize("name", list(LAWS))
def test_plugin_forces_equal_dem_contact_on_a_sweep(plugin, name, tmp_path):
    law = LAWS[name]
    radius_i, radius_j, distance = dcl.sweep_pairs(60, RADIUS, 0.55 if name == "hertz" else 0.72, seed=len(name))
    rng = np.random.default_rng(3)
    req_i, req_j = radius_i.copy(), radius_j.copy()
    if law.uses_equivalent_radius:  # distinct R_eq on both sides, equal on every fourth pair
        req_i *= rng.uniform(0.97, 1.0, distance.size)
        req_j *= rng.uniform(0.97, 1.0, distance.size)
        req_j[::4] = req_i[::4] * radius_j[::4] / radius_i[::4]
    sweep = dcl.lammps_pair_forces(law, distance, radius_i, radius_j, req_i, req_j, plugin=plugin,
                                   directory=tmp_path)
    assert np.allclose(sweep.distance, distance, rtol=1e-12)
    reference = dcl.engine_pair_forces(law, sweep.distance, radius_i, radius_j, req_i, req_j)
    assert np.count_nonzero(reference.force) >= 0.9 * distance.size
    np.testing.assert_allclose(sweep.force, reference.force, rtol=1e-10, atol=0.0)
    if law.uses_equivalent_radius:  # the R_eq update after the force pass, per particle
        assert np.count_nonzero(reference.req_i != req_i) > 0.5 * distance.size
        np.testing.assert_allclose(sweep.req_i, reference.req_i, rtol=1e-10, atol=0.0)
        np.testing.assert_allclose(sweep.req_j, reference.req_j, rtol=1e-10, atol=0.0)


def test_pair_table_file_is_what_lammps_interpolates(tmp_path):
    law = FrenningLaw(**MATERIAL)
    table = dcl.write_pair_table(tmp_path / "frenning.table", law, 4000)
    rng = np.random.default_rng(5)
    distance = rng.uniform(table.min_distance, table.cutoff, 80)
    sweep = dcl.lammps_pair_forces(law, distance, RADIUS, RADIUS, pair_commands=table.commands,
                                   directory=tmp_path)
    rows = np.loadtxt(table.path, skiprows=7)
    assert rows.shape == (4000, 4) and rows[-1, 1] == table.cutoff and rows[-1, 3] == 0.0
    replica = lammps_interpolation(rows[:, 3], table.min_distance, table.cutoff, sweep.distance)
    np.testing.assert_allclose(sweep.force, replica, rtol=1e-12)
    exact = law.force(2 * RADIUS - sweep.distance)
    significant = exact >= 1e-3 * law.force(2 * RADIUS - table.min_distance)
    assert np.all(np.abs(sweep.force - exact)[significant] <= table.max_relative_error * exact[significant])
    assert 1e-6 < table.max_relative_error < 1e-3
    with pytest.raises(dcl.LammpsError, match="Pair distance < table inner cutoff"):
        dcl.lammps_pair_forces(law, [0.99 * table.min_distance], RADIUS, RADIUS, pair_commands=table.commands,
                               directory=tmp_path)


def test_pair_table_error_falls_with_points_and_energy_is_the_work_integral(tmp_path):
    law = HertzLaw(E=10e9, nu=0.3, radius=RADIUS)
    coarse = dcl.write_pair_table(tmp_path / "a.table", law, 500)
    fine = dcl.write_pair_table(tmp_path / "b.table", law, 4000)
    # linear interpolation: second order where F is smooth (8x the points: 64x less), order 1.5 at the
    # contact onset where F ~ delta^(3/2) (8^1.5 = 22.6x)
    assert fine.max_relative_error < coarse.max_relative_error / 40
    assert fine.max_error_over_max_force < coarse.max_error_over_max_force / 20
    rows = np.loadtxt(fine.path, skiprows=7)
    overlap = 2 * RADIUS - rows[:, 1]
    e_star, r_star = 10e9 / (2 * (1 - 0.3**2)), RADIUS / 2  # E = (8/15) E* sqrt(R*) delta^(5/2)
    np.testing.assert_allclose(rows[:, 2], 8 / 15 * e_star * np.sqrt(r_star) * overlap**2.5, rtol=1e-12,
                               atol=1e-14 * rows[0, 2])
    with pytest.raises(ValueError, match="stateless"):
        dcl.write_pair_table(tmp_path / "c.table", FrenningLaw(**MATERIAL, variant="particle"))


def _two_atoms(plugin, law, tmp_path, distance, extra=""):
    """A LAMMPS input with two atoms at ``distance`` under ``law`` that runs 0 steps."""
    dcl.write_law_file(tmp_path / "law.dclaw", law)
    text = (f"units si\natom_style sphere\nboundary f f f\nregion box block -1e-3 1e-3 -1e-3 1e-3 -1e-3 1e-3\n"
            f"create_box 1 box\ncreate_atoms 1 single 0 0 0\ncreate_atoms 1 single {float(distance)!r} 0 0\n"
            f"set type 1 diameter {2 * RADIUS!r}\nplugin load {plugin}\n{extra}"
            f"pair_style {dcl.pair_style(law)}\npair_coeff * * law.dclaw\nrun 0\n")
    return dcl.run_lammps(text, tmp_path)


def test_missing_per_particle_state_is_a_clear_error(plugin, tmp_path):
    law = FrenningLaw(**MATERIAL, variant="particle")
    with pytest.raises(dcl.LammpsError, match=r"property/atom d_req ghost yes"):
        _two_atoms(plugin, law, tmp_path / "missing", 1.9 * RADIUS)
    with pytest.raises(dcl.LammpsError, match=r"no valid equivalent radius d_req.*set group all d_req"):
        _two_atoms(plugin, law, tmp_path / "unset", 1.9 * RADIUS, "fix q all property/atom d_req ghost yes\n")
    with pytest.raises(dcl.LammpsError, match=r"d_req on ghost atoms"):
        _two_atoms(plugin, law, tmp_path / "ghost", 1.9 * RADIUS, "fix q all property/atom d_req\n")
    ok = _two_atoms(plugin, law, tmp_path / "set", 1.9 * RADIUS, "fix q all property/atom d_req ghost yes\n"
                    "variable r atom radius\nset group all d_req v_r\n")
    assert "Loop time" in ok


def test_plugin_built_for_another_lammps_version_refuses_to_load(tmp_path):
    other = dcl.build_plugin(tmp_path / "old", lammps_version=20200101, flags=("-O0",))  # loads, never runs
    with pytest.raises(dcl.LammpsError, match=r"built for LAMMPS version 20200101 but is loaded into LAMMPS "
                                              r"version \d{8}.*python -m dem_contact.lammps build"):
        dcl.run_lammps(f"plugin load {other}\n", tmp_path / "run")


def test_overlaps_beyond_the_law_range_stop_lammps(plugin, tmp_path):
    frenning = tabulate(FrenningLaw(**MATERIAL))
    floor = frenning.params[12]  # rho_floor: the particle would lose more than half its volume
    _two_atoms(plugin, frenning, tmp_path / "inside", 2 * 1.001 * floor * RADIUS)
    with pytest.raises(dcl.LammpsError, match=r"beyond the range of the law.*below half its volume"):
        _two_atoms(plugin, frenning, tmp_path / "beyond", 2 * 0.999 * floor * RADIUS)
    with pytest.raises(dcl.LammpsError, match=r"dc/hertz.*more than the smaller radius"):
        _two_atoms(plugin, HertzLaw(E=10e9, nu=0.3, radius=RADIUS), tmp_path / "hertz", 0.9 * RADIUS)


def test_law_file_must_match_the_pair_style(plugin, tmp_path):
    dcl.write_law_file(tmp_path / "law.dclaw", LAWS["frenning_tabulated"])
    text = (f"units si\natom_style sphere\nregion box block 0 1 0 1 0 1\ncreate_box 1 box\nplugin load {plugin}\n"
            "pair_style dc/hertz\npair_coeff * * law.dclaw\n")
    with pytest.raises(dcl.LammpsError, match=r"law id 6, but pair_style dc/hertz needs law id 0"):
        dcl.run_lammps(text, tmp_path)
    with pytest.raises(ValueError, match="plug-in provides"):
        dcl.pair_style(object())


def test_damping_fix_applies_dem_minis_cundall_rule(plugin, tmp_path):
    """Two Hertz spheres in contact, one velocity Verlet step with fix dc/damping, against the rule
    written out here: the set-up forces damped with the current velocity, the step's forces with
    the velocity predicted at the full step, F (1 - gamma sign(F v)) per component."""
    law, gamma, dt, mass = HertzLaw(E=10e9, nu=0.3, radius=RADIUS), 0.7, 2e-9, 1000 * 4 / 3 * np.pi * RADIUS**3
    x = np.array([[0.0, 0.0, 0.0], [1.98 * RADIUS, 1e-7, 0.0]])
    v = np.array([[0.3, -0.2, 0.0], [-0.5, 0.0, 0.1]])  # components of both signs against the forces

    def forces(x):
        d = x[1] - x[0]
        r = np.linalg.norm(d)
        f = law.force(np.array([2 * RADIUS - r]))[0] * d / r  # on atom 1, away from atom 0
        return np.array([-f, f])

    def damp(f, v_pred):
        return f * (1 - gamma * np.sign(f * v_pred))

    f0 = damp(forces(x), v)
    half = v + 0.5 * dt * f0 / mass
    x1 = x + dt * half
    f1 = forces(x1)
    v1 = half + 0.5 * dt * damp(f1, half + 0.5 * dt * f1 / mass) / mass
    dcl.write_law_file(tmp_path / "law.dclaw", law)
    text = ("units si\natom_style sphere\natom_modify map array\nboundary f f f\n"
            "region box block -1e-3 1e-3 -1e-3 1e-3 -1e-3 1e-3\ncreate_box 1 box\n"
            + "".join(f"create_atoms 1 single {p[0]!r} {p[1]!r} {p[2]!r}\n" for p in x.tolist())
            + f"set type 1 diameter {2 * RADIUS!r}\nset type 1 density 1000\n"
            + "".join(f"set atom {k + 1} vx {u[0]!r} vy {u[1]!r} vz {u[2]!r}\n" for k, u in enumerate(v.tolist()))
            + f"plugin load {plugin}\npair_style dc/hertz\npair_coeff * * law.dclaw\ntimestep {dt!r}\n"
            "fix 1 all nve\nfix 2 all dc/damping 0.7\nrun 1\n"
            "write_dump all custom out.dump id vx vy vz modify format float %.17g\n")
    dcl.run_lammps(text, tmp_path)
    dump = np.loadtxt(tmp_path / "out.dump", skiprows=9)
    np.testing.assert_allclose(dump[np.argsort(dump[:, 0]), 1:], v1, rtol=1e-12, atol=1e-15)
    assert np.all(np.abs(v1 - v) > 0)  # every component felt a force
