"""Scenes of fem_reference: contact areas, history columns, resume, CLI, frames, bad input."""

import json
import math

import numpy as np
import pytest

from densecontact import io
from fem_reference import (
    COLUMNS, ContactSurface, Material, Scene, Simulation, element_fields, hydrostatic, octant_mesh,
    triaxial,
)
from fem_reference.__main__ import main
from fem_reference.quality import quality_warnings

R = 0.5e-3
PLASTIC = Material(E=10e9, nu=0.3, yield_stress=100e6)


def truncated(mesh, w):
    """Nodes beyond the plane z = w moved onto it: a discrete truncated sphere and its contact flags."""
    x = mesh.points.copy()
    contact = np.zeros(x.shape, dtype=np.int8)
    beyond = x[:, 2] > w
    x[beyond, 2] = w
    contact[beyond, 2] = 1
    return x - mesh.points, contact


@pytest.mark.parametrize("w", [0.9, 0.8])
def test_contact_areas_of_a_truncated_sphere_converge_to_the_quarter_disc(w):
    """A = π(R² − w²)/4 for the octant; both measures converge under refinement."""
    exact = math.pi * (1 - w**2) * R**2 / 4
    errors = []
    for n, m in [(6, 4), (12, 8), (24, 16)]:
        mesh = octant_mesh(radius=R, n=n, m=m)
        u, contact = truncated(mesh, w * R)
        area, tributary = ContactSurface(mesh.points, mesh.cells, R).areas(u, contact, np.array([2 * R, 2 * R, w * R]))
        assert area[:2].tolist() == [0.0, 0.0] and tributary[:2].tolist() == [0.0, 0.0]
        errors.append((abs(area[2] / exact - 1), abs(tributary[2] / exact - 1)))
    interpolated, nodal = np.array(errors).T
    assert interpolated[-1] < 0.01 and nodal[-1] < 0.01  # measured: 0.95 % / 0.83 % (w = 0.9) at n = 24
    assert interpolated[-1] < interpolated[0] and nodal[-1] < nodal[0]


def test_a_face_fully_in_contact_counts_its_projected_area_exactly():
    """Pressed flat, every outer face of a one-element-deep cap is a planar quad: shoelace = exact."""
    mesh = octant_mesh(radius=R, n=2, m=1)
    surface = ContactSurface(mesh.points, mesh.cells, R)
    u = np.zeros_like(mesh.points)
    contact = np.zeros(mesh.points.shape, dtype=np.int8)
    on = np.unique(surface.faces)
    u[on, 2] = 0.2 * R - mesh.points[on, 2]  # flatten the whole outer surface onto z = 0.2 R
    contact[on, 2] = 1
    area, tributary = surface.areas(u, contact, np.array([2 * R, 2 * R, 0.2 * R]))
    x = (mesh.points + u)[surface.faces][..., :2]
    shoelace = 0.5 * np.abs((x[:, :, 0] * np.roll(x[:, :, 1], -1, 1) - np.roll(x[:, :, 0], -1, 1) * x[:, :, 1]).sum(1))
    assert area[2] == pytest.approx(shoelace.sum(), rel=1e-12)
    assert tributary[2] == pytest.approx(shoelace.sum(), rel=1e-12)


def small_scene(**options):
    options = {"loading_periods": 8.0, "outputs": 24, **options}
    return hydrostatic(PLASTIC, octant_mesh(radius=R, n=3, m=2), to=0.9, **options)


def test_hydrostatic_history_holds_full_particle_values(tmp_path):
    scene = small_scene()
    h = scene.run(out=tmp_path / "run")
    assert tuple(h) == COLUMNS and len(h["time"]) == 25
    assert h["force_x"][0] == 0.0 and h["volume"][0] == pytest.approx(4 * math.pi * R**3 / 3, rel=1e-14)
    assert h["relative_position_x"][-1] == pytest.approx(0.9, abs=1e-3)  # one step short
    assert np.allclose(h["force_x"], h["force_y"]) and np.allclose(h["force_x"], h["force_z"])
    # the same run with the core API: the history's force is 4 × the octant's wall force
    sim = scene.simulation()
    octant = sim.run(output_every=10_000).final
    assert h["force_x"][-1] == pytest.approx(4 * octant.wall_force[0], rel=2e-2)
    assert h["external_work"][-1] == pytest.approx(8 * octant.external_work, rel=2e-2)
    # docs/model.md (S-1), (S-3) and the volume normalisation
    assert np.allclose(h["equivalent_radius"], (3 * h["volume"] / (4 * math.pi)) ** (1 / 3), rtol=1e-13)
    assert np.allclose(h["pressure"][1:], 2 * h["wall_position_x"][1:] * h["force_x"][1:] / h["volume"][1:], rtol=1e-12)
    assert np.allclose(h["scaled_position_x"], h["wall_position_x"] / h["equivalent_radius"])
    late = h["relative_position_x"] < 0.95
    assert np.all(h["area_x"][late] > 0) and np.all(h["tributary_area_x"][late] > 0)
    assert np.all(h["area_x"] <= (2 * h["wall_position_x"]) ** 2)  # within the face of the cell
    assert np.all(h["kinetic_to_internal"][late] < 0.05)
    assert np.all(np.abs(h["energy_balance_error"][late]) < 1e-2)
    assert np.array_equal(h["time"], io.read_history(tmp_path / "run")["time"])
    assert io.read_run_json(tmp_path / "run")["parameters"]["scene"]["kind"] == "hydrostatic"
    outcome = json.loads((tmp_path / "run" / "outcome.json").read_text())
    assert outcome["status"] == "finished" and outcome["warnings"] == quality_warnings(h)


class Interrupt(Exception):
    pass


def test_an_interrupted_run_resumes_to_the_same_history_bit_for_bit(tmp_path, monkeypatch):
    straight = small_scene().run(out=tmp_path / "straight", checkpoint_interval=1e-9)
    calls = {"n": 0}
    advance = Simulation.advance

    def interrupted(self, n_steps):
        calls["n"] += 1
        if calls["n"] == 15:
            raise KeyboardInterrupt  # as Ctrl-C between two chunks
        return advance(self, n_steps)

    monkeypatch.setattr(Simulation, "advance", interrupted)
    with pytest.raises(KeyboardInterrupt):
        small_scene().run(out=tmp_path / "cut", checkpoint_interval=1e-9)
    partial = io.read_history(tmp_path / "cut")
    assert len(partial["time"]) == 15  # a valid prefix: row 0 and 14 outputs
    with open(tmp_path / "cut" / "history.csv", "a") as handle:
        handle.write("0.1,2")  # a line cut short by a kill
    monkeypatch.setattr(Simulation, "advance", advance)
    resumed = small_scene().run(out=tmp_path / "cut", resume=True)
    for name in COLUMNS:
        assert np.array_equal(resumed[name], straight[name]), name
    assert (tmp_path / "cut" / "history.csv").read_text() == (tmp_path / "straight" / "history.csv").read_text()
    with pytest.raises(ValueError, match="another scene"):
        small_scene(outputs=25).run(out=tmp_path / "cut", resume=True)
    with pytest.raises(ValueError, match="already holds a run"):
        small_scene().run(out=tmp_path / "cut")


def test_cli_runs_a_triaxial_scene_and_resumes_it(tmp_path, capsys):
    out = tmp_path / "tri"
    argv = ["triaxial", "--rates", "1,0.5,0", "--nu", "0.3", "--yield-stress", "100e6", "--n", "3",
            "--to", "0.92", "--loading-periods", "6", "--outputs", "12", "--out", str(out)]
    assert main(argv) == 0
    h = io.read_history(out)
    assert h["relative_position_x"][-1] == pytest.approx(0.92, abs=1e-3)
    assert h["relative_position_y"][-1] == pytest.approx(0.96, abs=1e-3)
    assert h["relative_position_z"][-1] == 1.0  # held at first contact: closed in z
    assert h["force_x"][-1] > h["force_y"][-1] > 0 and h["force_z"][-1] > 0
    assert main(["--resume", str(out)]) == 0  # a finished run resumes to itself
    assert io.read_history(out)["force_x"].tolist() == h["force_x"].tolist()
    assert "done: 13 rows" in capsys.readouterr().out
    assert main(["triaxial", "--rates", "1,2", "--nu", "0.3", "--out", str(tmp_path / "bad")]) == 2


def test_frames_carry_the_element_fields(tmp_path):
    import meshio

    scene = small_scene(outputs=6)
    scene.run(out=tmp_path / "frames", frames=3)
    files = sorted((tmp_path / "frames" / "frames").glob("*.vtu"))
    assert len(files) == 3 and (tmp_path / "frames" / "frames.pvd").read_text().count("<DataSet") == 3
    last = meshio.read(files[-1])
    assert set(last.cell_data) >= {"von_mises_stress", "equivalent_plastic_strain", "pressure"}
    assert last.cell_data["equivalent_plastic_strain"][0].max() > 0
    assert np.allclose(last.points, scene.mesh.points + last.point_data["displacement"])


def test_element_fields_of_a_homogeneous_uniaxial_stretch_match_the_closed_form():
    mesh = octant_mesh(radius=R, n=2, m=1)
    elastic = Material(E=10e9, nu=0.3)
    sim = Simulation(mesh, elastic, hydrostatic(elastic, mesh, to=0.9).walls)
    stretch = np.diag([0.999, 1.0, 1.0])
    u = mesh.points @ (stretch - np.eye(3)).T
    fields = element_fields(sim.solid, u)
    tau, _ = elastic.kirchhoff_stress(stretch)
    sigma = tau / np.linalg.det(stretch)
    s = sigma - np.trace(sigma) / 3 * np.eye(3)
    assert np.allclose(fields["von_mises_stress"], math.sqrt(1.5 * (s * s).sum()), rtol=1e-10)
    assert np.allclose(fields["pressure"], -np.trace(sigma) / 3, rtol=1e-10)
    assert np.allclose(fields["volume_ratio"], 0.999)


def test_bad_scene_input_is_refused():
    mesh = octant_mesh(radius=R, n=2, m=1)
    with pytest.raises(ValueError, match=r"to must be in \(0.5, 1\)"):
        hydrostatic(PLASTIC, mesh, to=1.2)
    with pytest.raises(ValueError, match="rates must have a positive entry"):
        triaxial(PLASTIC, mesh, rates=(0, 0, 0))
    with pytest.raises(ValueError, match=r"rates\[1\] must be in"):
        triaxial(PLASTIC, mesh, rates=(1, -1, 0))
    with pytest.raises(ValueError, match="mesh must be an OctantMesh"):
        hydrostatic(PLASTIC, "mesh")
    with pytest.raises(ValueError, match="loading_periods must be in"):
        hydrostatic(PLASTIC, mesh, loading_periods=0)
    with pytest.raises(ValueError, match="frames must be an integer"):
        hydrostatic(PLASTIC, mesh).run(frames=-1)
    with pytest.raises(ValueError, match="resume=True needs"):
        hydrostatic(PLASTIC, mesh).run(resume=True)
    assert isinstance(Scene.from_parameters(hydrostatic(PLASTIC, mesh).parameters()), Scene)
    with pytest.raises(ValueError, match="hourglass_scale must be in"):
        hydrostatic(PLASTIC, mesh, hourglass_scale=2.0)


def test_hourglass_scale_is_recorded_only_when_it_is_not_one():
    """Earlier runs' run.json has no hourglass_scale: the default record must stay the same."""
    mesh = octant_mesh(radius=R, n=2, m=1)
    assert "hourglass_scale" not in hydrostatic(PLASTIC, mesh).parameters()
    soft = hydrostatic(PLASTIC, mesh, hourglass_scale=0.5)
    assert soft.parameters()["hourglass_scale"] == 0.5
    assert Scene.from_parameters(soft.parameters()).simulation().solid.hourglass_scale == 0.5


def test_scene_walls_start_at_rest_and_join_the_constant_rate_smoothly():
    mesh = octant_mesh(radius=R, n=2, m=1)
    scene = triaxial(PLASTIC, mesh, rates=(2, 1, 0), to=0.8, loading_periods=10, ramp_periods=2)
    walls, T1, h = scene.walls, scene.period, 1e-6 * scene.period

    def velocity(t):
        return (walls.position(t + h) - walls.position(t - h)) / (2 * h)

    assert np.abs(velocity(h)).max() < 1e-3 * np.abs(velocity(5 * T1)).max()
    assert velocity(2 * T1 - 2 * h) == pytest.approx(velocity(2 * T1 + 2 * h), rel=1e-4)  # no kink
    assert velocity(5 * T1) == pytest.approx(velocity(9 * T1), rel=1e-9)  # constant rate after
    assert walls.position(10 * T1) / R == pytest.approx([0.8, 0.9, 1.0], rel=1e-12)
    assert walls.max_speed() == pytest.approx(np.abs(velocity(5 * T1)).max(), rel=1e-6)


def _synthetic_history(force):
    rho = np.linspace(1.0, 0.78, force.size)
    return {
        "relative_position_x": rho, "force_x": force, "relative_density": 0.5 + 0.4 * (1.0 - rho),
        "hourglass_to_internal": np.full(rho.size, 0.01), "kinetic_to_internal": np.full(rho.size, 1e-3),
    }


def test_quality_check_accepts_a_smooth_curve_and_flags_steps_and_drops():
    from fem_reference.quality import force_smoothness, quality_warnings

    rho = np.linspace(1.0, 0.78, 441)
    smooth = 100.0 * (1.0 - rho) ** 2 + 1.0
    assert force_smoothness(_synthetic_history(smooth)) == (0.0, pytest.approx(0.0, abs=1e-12))
    assert quality_warnings(_synthetic_history(smooth)) == []
    stepped = smooth * (1.0 + 0.05 * (np.arange(rho.size) % 40 == 0))  # a 5 % spike every 40 rows
    drop, roughness = force_smoothness(_synthetic_history(stepped))
    assert drop == pytest.approx(0.05 / 1.05, rel=0.05) and roughness > 0.03
    messages = quality_warnings(_synthetic_history(stepped))
    assert [m.split(" =")[0] for m in messages] == ["force_drop", "force_roughness"]
    fast = _synthetic_history(smooth) | {"kinetic_to_internal": np.full(rho.size, 0.05)}
    assert quality_warnings(fast) == ["kinetic_to_internal = 0.05 exceeds 0.01"]


def test_quality_check_skips_rows_where_the_lead_wall_stands_still():
    """A two-stage path (closed die, then the lateral walls) holds the lead wall in stage 2."""
    from fem_reference.quality import force_smoothness

    first = np.linspace(1.0, 0.78, 221)
    rho = np.concatenate([first, np.full(220, 0.78)])
    force = np.concatenate([100.0 * (1.0 - first) ** 2 + 1.0, np.linspace(5.84, 40.0, 220)])
    history = {"relative_position_x": rho, "force_x": force, "relative_density": np.linspace(0.55, 0.95, rho.size)}
    drop, roughness = force_smoothness(history)
    assert drop == 0.0 and roughness == pytest.approx(0.0, abs=1e-9)
    # a spike in stage 1 is still seen
    force[100] *= 1.05
    assert force_smoothness(history)[1] > 0.03
