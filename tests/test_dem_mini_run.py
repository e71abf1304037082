"""Runs: protocols, exact restart, output files, bad input and divergence detection."""

import json
import re

import meshio
import numpy as np
import pytest

from dem_contact import HertzLaw
from dem_mini import (HISTORY_COLUMNS, Compression, Hold, Packing, PressureControl, Simulation, compress,
                      random_packing, run, simple_cubic_packing)
from dem_mini import simulation as simulation_module
from densecontact import DivergenceError
from densecontact.io import load_npz, read_history

RADIUS = 1e-3
LAW = HertzLaw(E=1e8, nu=0.3, radius=RADIUS)


@pytest.fixture(scope="module")
def loose():
    return random_packing(250, RADIUS, 0.6, seed=4, polydispersity=0.15)


@pytest.fixture(scope="module")
def squeezed(loose):
    return Packing(loose.positions * 0.97, loose.radii, loose.lengths * 0.97)


def test_compress_reaches_the_target_and_records_documented_columns(loose, tmp_path):
    history = compress(loose, LAW, to_density=0.68, out=tmp_path, hold_unbalanced_force_ratio=0.05,
                       history_interval=200, frames=2, friction=0.3)
    assert history["relative_density"][-1] >= 0.68 * (1 - 1e-9)
    assert history["unbalanced_force_ratio"][-1] <= 0.05
    assert history["pressure"][-1] > 0 and history["coordination"][-1] > 4
    assert np.all(np.diff(history["time"]) > 0)
    for name in history:  # every column is documented (axis variants share the _xx entry)
        assert re.sub(r"_(yy|zz|xy|yz|xz)$", "_xx", name) in HISTORY_COLUMNS, name
    compressing = (history["strain_rate_xx"] > 0) & (history["pressure"] > 0)
    assert np.median(history["inertial_number"][compressing]) == pytest.approx(1e-3, rel=0.1)
    on_disk = read_history(tmp_path)
    np.testing.assert_array_equal(on_disk["pressure"], history["pressure"])
    record = json.loads((tmp_path / "run.json").read_text())
    assert record["parameters"]["law"] == "hertz" and record["parameters"]["settings"]["friction"] == 0.3
    final = Packing.load(tmp_path / "final_packing.npz")
    assert final.relative_density == pytest.approx(history["relative_density"][-1])
    frames = sorted((tmp_path / "frames").glob("*.vtu"))
    assert len(frames) >= 2 and (tmp_path / "frames.pvd").exists()
    mesh = meshio.read(frames[-1])
    np.testing.assert_allclose(mesh.point_data["radius"], loose.radii)
    assert mesh.point_data["force"].shape == (loose.n, 3)


def test_restart_is_bit_identical(loose, tmp_path, monkeypatch):
    stages = [Compression(to_density=0.66, inertial_number=2e-3), PressureControl(pressure=3e4, max_steps=600),
              Hold(unbalanced_force_ratio=1e-9, max_steps=200)]
    options = {"history_interval": 100, "checkpoint_every": 2, "settings": {"friction": 0.4}}
    reference = run(loose, LAW, stages, tmp_path / "ref", **options)
    calls = {"n": 0}
    original = simulation_module.Simulation.advance

    def interrupted(self, n_steps):
        calls["n"] += 1
        if calls["n"] == 37:
            raise KeyboardInterrupt
        return original(self, n_steps)

    monkeypatch.setattr(simulation_module.Simulation, "advance", interrupted)
    with pytest.raises(KeyboardInterrupt):
        run(loose, LAW, stages, tmp_path / "cut", **options)
    monkeypatch.setattr(simulation_module.Simulation, "advance", original)
    assert 0 < len(read_history(tmp_path / "cut")["step"]) < len(reference["step"])
    resumed = run(loose, LAW, stages, tmp_path / "cut", resume=True, **options)
    assert resumed.keys() == reference.keys()
    for name in reference:
        np.testing.assert_array_equal(resumed[name], reference[name], err_msg=name)
    a, b = load_npz(tmp_path / "ref" / "final_packing.npz"), load_npz(tmp_path / "cut" / "final_packing.npz")
    np.testing.assert_array_equal(a["positions"], b["positions"])


def test_pressure_servo_reaches_its_target(loose):
    target = 2e4
    history = run(loose, LAW, [PressureControl(pressure=target, tolerance=5e-3, unbalanced_force_ratio=0.05,
                                               max_steps=40000)], history_interval=500)
    assert history["pressure"][-1] == pytest.approx(target, rel=5e-3)
    assert history["unbalanced_force_ratio"][-1] <= 0.05


def test_triaxial_rates_drive_each_axis(loose):
    history = run(loose, LAW, [Compression(rates=(4.0, 0.0, -2.0), max_time=4e-3)], history_interval=100)
    assert history["strain_xx"][-1] > 0 and history["strain_zz"][-1] < 0
    assert history["strain_yy"][-1] == 0.0
    assert history["strain_xx"][-1] == pytest.approx(-2 * history["strain_zz"][-1], rel=1e-12)


@pytest.mark.parametrize("call, match", [
    (lambda p: random_packing(10, RADIUS, 0.7), "density must be in"),
    (lambda p: random_packing(10, -1.0, 0.5), "radius must be in"),
    (lambda p: random_packing(10, RADIUS, 0.5, polydispersity=0.9), "polydispersity"),
    (lambda p: Simulation(p, LAW, local_damping=1.0), "local_damping must be in"),
    (lambda p: Simulation(Packing(p.positions * 0.97, p.radii, p.lengths * 0.97), LAW, dt=1e-3),
     "dt must be <= the stability bound"),
    (lambda p: Simulation(simple_cubic_packing(3, RADIUS, 1.3 * RADIUS), LAW), "cell length"),
    (lambda p: compress(p, LAW, to_density=0.5), "to_density must be >"),
    (lambda p: Compression(to_density=0.7), "exactly one of rate"),
    (lambda p: Compression(rate=-1.0, to_density=0.7), "rate must be in"),
    (lambda p: PressureControl(), "exactly one of pressure"),
    (lambda p: run(p, LAW, [Hold(max_steps=10)], control_interval=30, history_interval=100), "multiple"),
    (lambda p: Packing(np.zeros((2, 3)), [1.0, np.nan], [1, 1, 1]), "finite"),
])
def test_bad_input_is_refused_with_a_clear_message(loose, call, match):
    with pytest.raises(ValueError, match=match):
        call(loose)


def test_a_fixed_time_step_that_becomes_unstable_stops_the_run():
    packing = simple_cubic_packing(4, RADIUS, 1.999 * RADIUS)
    bound = np.sqrt(2.0 / Simulation(packing, LAW).max_stiffness_over_mass)
    sim = Simulation(packing, LAW, dt=0.9 * bound)  # accepted now, too large once contacts stiffen
    sim.rates[:] = 0.02 / (2000 * sim.dt)
    with pytest.raises(DivergenceError, match="exceeds the stability bound") as error:
        sim.advance(2000)
    assert 0 < error.value.step < 2000


def test_non_finite_state_stops_the_run(loose):
    sim = Simulation(loose, LAW)
    sim.u[0, 1] = np.nan
    with pytest.raises(DivergenceError, match="non-finite"):
        sim.advance(10)


def test_a_particle_jumping_more_than_the_skin_stops_the_run(loose):
    sim = Simulation(loose, LAW)
    sim.u[5, 0] = sim.skin / sim.dt
    with pytest.raises(DivergenceError, match="skin"):
        sim.advance(10)


def test_kinetic_energy_blow_up_stops_a_run(loose, tmp_path, monkeypatch):
    """A loose packing at rest gains kinetic energy with no work done and no contacts: refused."""
    original = simulation_module.Simulation.advance

    def heating(self, n_steps):
        original(self, n_steps)
        self.u[:, 0] += 1e-3  # energy from nowhere, far below the step-level checks

    monkeypatch.setattr(simulation_module.Simulation, "advance", heating)
    with pytest.raises(DivergenceError, match="kinetic energy"):
        run(loose, LAW, [Hold(max_steps=20000)], tmp_path)


def test_command_line_compresses_and_reports(tmp_path, capsys):
    from dem_mini.__main__ import main

    status = main(["compress", "--n", "200", "--radius", "1e-3", "--E", "1e8", "--to-density", "0.63",
                   "--history-interval", "500", "--out", str(tmp_path)])
    assert status == 0
    assert "relative density 0.63" in capsys.readouterr().out
    assert read_history(tmp_path)["relative_density"][-1] >= 0.63 * (1 - 1e-9)
    assert main(["compress", "--n", "200", "--to-density", "0.5", "--out", str(tmp_path / "bad")]) == 2
    assert "to_density must be >" in capsys.readouterr().err


def test_every_stage_end_writes_its_contact_forces_and_they_give_the_stress_by_the_virial(tmp_path):
    packing = simple_cubic_packing(3, RADIUS, 2.0 * RADIUS)  # 27 touching spheres, 81 contacts
    stages = [Compression(to_density=0.53, rate=2.0), Compression(to_density=0.56, rate=2.0)]
    history = run(packing, LAW, stages, out=tmp_path, control_interval=50, history_interval=50)
    for k, target in enumerate((0.53, 0.56), start=1):
        contacts = load_npz(tmp_path / f"stage{k}_contacts.npz")
        density = float(contacts["relative_density"])
        assert density == pytest.approx(target, rel=1e-4)  # within a step
        first, second, force = contacts["first"], contacts["second"], contacts["force"]
        assert len(force) == 81 and np.all(first < second) and np.all(force > 0)
        # a simple-cubic lattice compressed isotropically: one Hertz force on every contact
        row = int(np.argmin(np.abs(history["relative_density"] - density)))
        spacing = (4.0 / 3.0 * np.pi * RADIUS**3 / density) ** (1.0 / 3.0)
        np.testing.assert_allclose(force, LAW.force(2.0 * RADIUS - spacing), rtol=1e-6)
        virial = force.sum() * spacing / 3.0  # Σ f d over three axes, per axis
        assert history["stress_xx"][row] == pytest.approx(virial / packing.volume / (spacing / (2 * RADIUS))**3,
                                                          rel=1e-3)
