"""The LAMMPS runner of dem_mini: the input it writes, what it refuses, and agreement with dem_mini.

The agreement test compresses one small packing with both engines (LAMMPS on 2 MPI ranks, the
plug-in built into a temporary directory) and compares the pressure at the same steps, where both
cells, hence both relative densities, are the same.
"""

import json
import tempfile
from pathlib import Path

import numpy as np
import pytest

from dem_contact import FrenningLaw, ThorntonNingLaw, tabulate
from dem_mini import Compression, Hold, PressureControl, compress, lammps, random_packing
from dem_mini.lammps_io import read_lammps_packing

RADIUS = 50e-6
MATERIAL = {"E": 10e9, "nu": 0.3, "yield_stress": 200e6, "radius": RADIUS}
SETTINGS = {"particle_density": 1500.0, "dt": 1e-8}


@pytest.fixture(scope="module")
def packing():
    return random_packing(300, RADIUS, 0.6, seed=4, polydispersity=0.1)


@pytest.fixture(scope="module")
def larger_packing():
    return random_packing(1000, RADIUS, 0.6, seed=4, polydispersity=0.1)


@pytest.fixture(scope="module")
def plugin():
    """The plug-in, built once into the temporary directory that test_lammps_plugin.py uses too."""
    pytest.importorskip("lammps")
    from dem_contact.lammps import build_plugin

    return build_plugin(Path(tempfile.gettempdir()) / "densecontact-lammps-tests")


def test_input_mirrors_the_dem_mini_experiment(packing):
    law = FrenningLaw(**MATERIAL, variant="particle")
    stages = [Compression(to_density=0.8, rate=2000.0), Hold(max_steps=300, unbalanced_force_ratio=1e-3)]
    text = lammps.lammps_input(packing, law, stages, "/x/densecontactplugin.so", dt=1e-8, local_damping=0.7,
                               history_interval=500, control_interval=50)
    skin = 0.1 * 2 * np.mean(packing.radii)
    for line in ["boundary p p p", "read_data data.packing", "plugin load /x/densecontactplugin.so",
                 "fix dc_req all property/atom d_req ghost yes", "set group all d_req v_dc_radius",
                 "pair_style dc/frenning/particle", "pair_coeff * * law.dclaw", f"neighbor {skin:.17g} bin",
                 "timestep 1e-08", "fix dc_damping all dc/damping 0.69999999999999996",
                 "fix dc_deform all deform 1 x trate -2000 y trate -2000 z trate -2000 remap x",
                 "fix dc_halt all halt 50 v_dc_unbalanced <= 0.001 error continue message no",
                 "thermo 500", "unfix dc_deform", "write_data final.data"]:
        assert line in text.splitlines(), line
    run_lines = [line for line in text.splitlines() if line.startswith("run ")]
    assert len(run_lines) == 2 and "ln(0.80000000000000004*vol/" in run_lines[0] and "300" in run_lines[1]
    assert text.index("fix dc_contact_force") < text.index("fix dc_damping")  # undamped net force


def test_runner_refuses_what_lammps_cannot_mirror(packing):
    law = tabulate(FrenningLaw(**MATERIAL))
    with pytest.raises(ValueError, match="inertial-number"):
        lammps.run(packing, law, [Compression(to_density=0.8, inertial_number=1e-3)], settings=SETTINGS)
    with pytest.raises(ValueError, match="Compression and Hold"):
        lammps.run(packing, law, [PressureControl(pressure=1e6)], settings=SETTINGS)
    with pytest.raises(ValueError, match="friction and viscous_damping"):
        lammps.compress(packing, law, 0.8, rate=1e3, friction=0.3, **SETTINGS)
    with pytest.raises(ValueError, match="plug-in provides"):
        lammps.compress(packing, ThorntonNingLaw(E=10e9, nu=0.3, yield_stress=1e8, radius=RADIUS), 0.8,
                        rate=1e3, **SETTINGS)
    with pytest.raises(ValueError, match="to_density must be >"):
        lammps.compress(packing, law, 0.5, rate=1e3, **SETTINGS)


def test_small_packing_compresses_alike_in_dem_mini_and_lammps_on_two_ranks(larger_packing, plugin, tmp_path):
    packing = larger_packing
    law = tabulate(FrenningLaw(**MATERIAL))
    common = {"rate": 2000.0, "history_interval": 100, **SETTINGS, "dt": 2e-8}
    ours = compress(packing, law, 0.85, tmp_path / "dem_mini", progress=False, **common)
    theirs = lammps.compress(packing, law, 0.85, tmp_path / "lammps", ranks=2, plugin=plugin, **common)
    np.testing.assert_array_equal(ours["step"], theirs["step"])
    np.testing.assert_allclose(theirs["relative_density"], ours["relative_density"], rtol=1e-12)
    assert theirs["relative_density"][-1] >= 0.85 > theirs["relative_density"][-2]
    window = (ours["relative_density"] >= 0.7) & (ours["pressure"] > 0)
    ratio = np.abs(theirs["pressure"] - ours["pressure"])[window] / ours["pressure"][window]
    assert window.sum() >= 15 and ratio.max() < 0.02 and ratio.mean() < 0.01
    assert np.max(np.abs(theirs["coordination"] - ours["coordination"])[window]) < 0.3
    np.testing.assert_allclose(theirs["strain_xx"], ours["strain_xx"], rtol=1e-9)
    final = read_lammps_packing(tmp_path / "lammps" / "final.data")
    np.testing.assert_allclose(final.lengths, packing.lengths * np.exp(-theirs["strain_xx"][-1]), rtol=1e-9)

    again = lammps.compress(packing, law, 0.85, tmp_path / "lammps", ranks=2, plugin=plugin, resume=True, **common)
    np.testing.assert_array_equal(again["pressure"], theirs["pressure"])  # a finished run is reused
    log = (tmp_path / "lammps" / "log.lammps").read_text()
    cut = tmp_path / "cut.log"
    cut.write_text(log[: len(log) // 2])  # a run killed half-way still gives its history so far
    partial = lammps.history_from_log(cut, packing, [Compression(to_density=0.85, rate=2000.0)], 1500.0)
    assert 0 < partial["step"].size < theirs["step"].size
    np.testing.assert_array_equal(partial["pressure"], theirs["pressure"][: partial["step"].size])


def test_per_particle_state_follows_atoms_across_ranks(packing, plugin, tmp_path):
    law = FrenningLaw(**MATERIAL, variant="particle")
    stages = [Compression(to_density=0.75, rate=4000.0), Hold(max_steps=400)]
    runs = {ranks: lammps.run(packing, law, stages, tmp_path / f"np{ranks}", ranks=ranks, plugin=plugin,
                              settings=SETTINGS, history_interval=100)
            for ranks in (1, 2)}
    ours = compress(packing, law, 0.75, tmp_path / "dem_mini", rate=4000.0, history_interval=100,
                    progress=False, **SETTINGS)
    one, two = runs[1], runs[2]
    assert one["min_req_ratio"][-1] < 0.999 and one["pressure"][-1] > 1e7
    np.testing.assert_array_equal(one["step"][:ours["step"].size], ours["step"])
    n = ours["step"].size
    # 1 and 2 ranks: the same run to round-off until chaos amplifies it (R_eq migrates and reaches
    # ghost atoms; a stale ghost R_eq would show at the 1e-3 level at once)
    early = (ours["relative_density"] <= 0.7) & (ours["pressure"] > 0)
    np.testing.assert_allclose(two["pressure"][:n][early], one["pressure"][:n][early], rtol=1e-6)
    np.testing.assert_allclose(two["mean_req_ratio"][:n][early], one["mean_req_ratio"][:n][early], rtol=1e-9)
    # dem_mini: the same R_eq mechanics; the pressure differs by LAMMPS's one-step lag of the cell
    # (fix deform acts after the force pass), 3 rate dt = 1.2e-4 in volume per step
    early &= ours["relative_density"] >= 0.62
    np.testing.assert_allclose(one["pressure"][:n][early], ours["pressure"][early], rtol=5e-3)
    np.testing.assert_allclose(one["mean_req_ratio"][:n][early], ours["mean_req_ratio"][early], rtol=1e-5)


def test_interrupted_run_resumes_from_its_latest_readable_checkpoint(packing, plugin, tmp_path):
    law = FrenningLaw(**MATERIAL, variant="particle")  # R_eq must come back from the checkpoint too
    stages = [Compression(to_density=0.7, rate=2000.0), Hold(max_steps=1600)]
    options = {"settings": SETTINGS, "history_interval": 200, "checkpoint_interval": 1000, "plugin": plugin}
    full = lammps.run(packing, law, stages, tmp_path, **options)
    steps = full["step"].astype(int)
    compressed = int(steps[np.argmax(full["relative_density"] >= 0.7)])
    kept = 1000 * ((steps[-1] - 1) // 1000) - 1000  # the older checkpoint: in the hold, not at its start
    assert steps[-1] == compressed + 1600 and compressed < kept
    # as if killed just after the checkpoint of step `kept` and while writing the next one
    newest, older = sorted(lammps.CHECKPOINTS, key=lambda name: (tmp_path / name).stat().st_mtime)[::-1]
    data = (tmp_path / newest).read_bytes()
    (tmp_path / newest).write_bytes(data[: len(data) // 3])
    log = (tmp_path / "log.lammps").read_text().splitlines()
    cut = next(k for k, line in enumerate(log) if line.split()[:1] == [str(kept + 400)])
    (tmp_path / "log.lammps").write_text("\n".join(log[:cut + 1]) + "\n")
    record = json.loads((tmp_path / "run.json").read_text())
    record["parameters"]["complete"] = False
    (tmp_path / "run.json").write_text(json.dumps(record))
    for name in ("final.data", "final_packing.npz", "history.csv", "history.npz"):
        (tmp_path / name).unlink()

    again = lammps.run(packing, law, stages, tmp_path, resume=True, **options)
    np.testing.assert_array_equal(again["step"], full["step"])
    before = again["step"] <= kept
    for name in ("pressure", "mean_req_ratio", "time", "relative_density"):
        np.testing.assert_array_equal(again[name][before], full[name][before])
    np.testing.assert_allclose(again["time"], full["time"], rtol=1e-12)
    np.testing.assert_allclose(again["relative_density"], full["relative_density"], rtol=1e-12)
    # 200 steps after the checkpoint: the same run, but for the set-up of the continued one, which
    # damps its recomputed forces with the full-step velocity (5e-7 of the pressure); then the
    # relaxing packing amplifies that like any perturbation (1.1e-5 after 200 steps with the default
    # law, 2e-4 after 400 steps)
    after = np.flatnonzero(~before)[0]
    np.testing.assert_allclose(again["pressure"][after], full["pressure"][after], rtol=3e-5)
    np.testing.assert_allclose(again["mean_req_ratio"][after], full["mean_req_ratio"][after], rtol=1e-7)
    np.testing.assert_allclose(again["pressure"][~before], full["pressure"][~before], rtol=0.02)
    segments = json.loads((tmp_path / "run.json").read_text())["parameters"]["segments"]
    assert [g["up_to"] for g in segments] == [kept, None] and segments[1]["first_stage"] == 1
