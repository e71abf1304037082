"""validation.mdr_packing: LAMMPS's MDR model on a periodic packing along a strain path.

Without LAMMPS: the input has what MDR requires and the deform lines of each path, the run has
the steps that reach the target density, bad input names its parameter, a missing LAMMPS is a
clear error. With LAMMPS (skipped without the wheel): a two-sphere bcc cell (every sphere a
centre of symmetry, so nothing moves and each run is short) reaches its target density, the
closed die keeps L_y and L_z, the pressure equals the virial of the dumped contact forces, the
cache returns the run, and a run that cannot finish stops at its timeout.
"""

import math
import re

import numpy as np
import pytest

from densecontact import DivergenceError
from dem_mini import Packing, simple_cubic_packing
from validation import mdr_packing
from validation.mdr import MdrModel, MdrUnavailable

MODEL = MdrModel(E=10e9, nu=0.3, yield_stress=100e6, psi_b=0.5, damping=0.5)
RADIUS = 0.5e-3


def bcc_pair(gap=1.0):
    """Two spheres (R and 0.9 R) on a bcc cell, touching along the body diagonal when gap = 1."""
    radii = np.array([RADIUS, 0.9 * RADIUS])
    length = gap * 2.0 * radii.sum() / math.sqrt(3.0)
    return Packing([[0.0, 0.0, 0.0], [0.5 * length] * 3], radii, [length] * 3)


@pytest.fixture
def lammps():
    pytest.importorskip("lammps")
    mdr_packing.lammps_version.cache_clear()


def _run(packing=None, path="hydrostatic", **options):
    packing = packing or bcc_pair()
    return mdr_packing.PackingRun(packing, MODEL, path, options.pop("to_density", 0.74),
                                  options.pop("rate", 500.0), options.pop("dt", 2e-8), **options)


def test_input_has_what_mdr_requires_and_the_deform_of_each_path():
    for path, axes in (("hydrostatic", "xyz"), ("closed_die", "x")):
        run = _run(path=path, force_densities=(0.72,))
        text = run.input()
        for line in ("atom_style sphere 1", "newton off", "comm_modify vel yes", "boundary p p p",
                     f"pair_coeff * * {MODEL.coefficients()}", "fix mdr_nve all nve/sphere", "run 0"):
            assert re.search(rf"^{re.escape(line)}$", text, re.MULTILINE), line
        assert "damping mdr 1" in MODEL.coefficients()
        deform = re.findall(r"^fix mdr_deform all deform 1 (.*) remap x$", text, re.MULTILINE)
        assert deform == [" ".join(f"{a} trate {-run.rate:.17g}" for a in axes)]
        assert all("cutoff radius" in line for line in text.splitlines() if "/local" in line)
        assert re.search(r"^fix mdr_viscous all viscous \S+$", text, re.MULTILINE)
        runs = [int(n) for n in re.findall(r"^run (\d+)$", text, re.MULTILINE)]
        assert sum(runs) == run.steps and runs.count(0) == 2  # MDR's property set-up, the dump at D = 0.72
        assert "dump mdr_pairs0 all local 1 pairs.0.txt" in text


def test_the_run_has_the_steps_that_reach_the_target():
    for path in mdr_packing.PATHS:
        run = _run(path=path)
        reached = run.packing.relative_density * math.exp(float(run.rates.sum()) * run.steps * run.dt)
        step_density = run.packing.relative_density * float(run.rates.sum()) * run.dt
        assert abs(reached - 0.74) <= step_density
    closed = _run(path="closed_die")
    assert closed.steps == pytest.approx(3 * _run().steps, abs=1)  # one axis instead of three
    np.testing.assert_array_equal(closed.rates, [500.0, 0.0, 0.0])


def test_the_background_damping_scales_with_the_contact_frequency():
    run = _run()
    omega = mdr_packing.reference_frequency(run.packing, MODEL, run.particle_density)
    kappa = MODEL.E / (3.0 * (1.0 - 2.0 * MODEL.nu))
    mass = run.particle_density * 4.0 / 3.0 * math.pi * (0.9 * RADIUS) ** 3
    assert omega == pytest.approx(math.sqrt(kappa * 0.9 * RADIUS / mass), rel=1e-14)
    assert mdr_packing.time_step(run.packing, MODEL, 1000.0) == pytest.approx(mdr_packing.DT_FACTOR / omega)
    mean_mass = run.particle_density * 4.0 / 3.0 * math.pi * np.mean(run.packing.radii**3)
    assert run.viscous_gamma == pytest.approx(2.0 * mdr_packing.BACKGROUND_DAMPING * omega * mean_mass, rel=1e-14)
    assert "fix mdr_viscous" not in _run(background_damping=0.0).input()


def test_bad_input_names_the_parameter():
    packing = bcc_pair()
    cases = [("path", dict(path="triaxial")), ("to_density", dict(to_density=0.6)),
             ("to_density", dict(to_density=1.2)), ("rate", dict(rate=-1.0)), ("dt", dict(dt=0.0)),
             ("force_densities", dict(force_densities=(0.8,))), ("background_damping", dict(background_damping=-1.0))]
    for name, options in cases:
        with pytest.raises(ValueError, match=name):
            _run(packing, **options)
    with pytest.raises(ValueError, match="exactly one of rate and steps"):
        mdr_packing.mdr_packing_run(packing, MODEL, "hydrostatic", 0.74, rate=1.0, steps=10)
    with pytest.raises(ValueError, match="model"):
        mdr_packing.mdr_packing_run(packing, "mdr", "hydrostatic", 0.74, rate=1.0)
    with pytest.raises(ValueError, match="packing"):
        mdr_packing.mdr_packing_run(packing.positions, MODEL, "hydrostatic", 0.74, rate=1.0)
    with pytest.raises(ValueError, match="steps"):
        mdr_packing.mdr_packing_run(packing, MODEL, "hydrostatic", 0.74, steps=0)


def test_missing_lammps_is_a_clear_error(monkeypatch, tmp_path, capsys):
    def missing():
        raise MdrUnavailable("the MDR rows need LAMMPS, which is not available: pip install lammps")

    monkeypatch.setattr(mdr_packing, "lammps_version", missing)
    for cache in (False, tmp_path):
        with pytest.raises(MdrUnavailable, match="need LAMMPS"):
            mdr_packing.run_packing(_run(), cache_dir=cache)
    bcc_pair().save(tmp_path / "pair.npz")
    with pytest.raises(SystemExit) as stop:
        mdr_packing.main(["--packing", str(tmp_path / "pair.npz"), "--to-density", "0.74"])
    assert stop.value.code == 1 and capsys.readouterr().err.startswith("MDR unavailable: the MDR rows need LAMMPS")


def test_bcc_pair_reaches_the_density_and_its_pressure_is_the_virial_of_its_contacts(lammps, tmp_path):
    run = _run(force_densities=(0.72,))
    history = mdr_packing.run_packing(run, cache_dir=tmp_path)
    assert history.relative_density[-1] == pytest.approx(0.74, abs=1e-4)
    assert history.step[-1] == run.steps and not history.cached
    lengths = history.lengths
    np.testing.assert_allclose(lengths[:, 1], lengths[:, 0], rtol=1e-12)
    assert history.pressure[-1] > 10e6 and np.all(np.isfinite(history.radius_ratio))
    assert history.coordination[-1] == pytest.approx(8.0)  # each sphere touches its 8 bcc neighbours
    contacts = history.contacts[0.72]
    assert len(contacts.force) == 8 and set(contacts.i) | set(contacts.j) == {0, 1}
    volume = np.interp(0.72, history.relative_density, history.volume)
    virial = np.sum(contacts.force * contacts.distance) / (3.0 * volume)
    assert virial == pytest.approx(history.at(0.72, "pressure"), rel=2e-3)
    again = mdr_packing.run_packing(run, cache_dir=tmp_path)
    assert again.cached
    np.testing.assert_array_equal(again.pressure, history.pressure)
    np.testing.assert_array_equal(again.contacts[0.72].force, contacts.force)


def test_closed_die_keeps_the_lateral_lengths(lammps):
    run = _run(path="closed_die", to_density=0.72, rate=1500.0)
    history = mdr_packing.run_packing(run, cache_dir=False)
    assert history.relative_density[-1] == pytest.approx(0.72, abs=1e-4)
    np.testing.assert_array_equal(history.lengths[:, 1:], np.full_like(history.lengths[:, 1:], run.packing.lengths[1]))
    assert history.lengths[-1, 0] < run.packing.lengths[0]
    # the 8 contacts lie along (L_x, L, L)/2: the pair virial σ_kk ∝ Σ f r_k²/r gives σ_xx/σ_yy = (L_x/L)²
    assert history.stress_yy[-1] == pytest.approx(history.stress_zz[-1], rel=1e-9) and history.stress_yy[-1] > 0.0
    ratio = (history.lengths[-1, 0] / history.lengths[-1, 1]) ** 2
    assert history.stress_xx[-1] / history.stress_yy[-1] == pytest.approx(ratio, rel=1e-3)


def test_a_run_past_its_timeout_stops_with_a_clear_error(lammps):
    run = _run(simple_cubic_packing(3, RADIUS, 2.0 * RADIUS), to_density=0.6, rate=1.0)
    with pytest.raises(DivergenceError, match="timeout"):
        mdr_packing.run_packing(run, cache_dir=False, timeout=2.0)


def test_work_is_the_stress_times_the_volume_change():
    """Constant hydrostatic stress σ: W = Σ_k ∫ σ V dε_k = σ (V_0 − V); KE/W follows; at() interpolates in D."""
    rows, sigma = 2001, 5e6
    lengths = np.repeat((1e-3 * np.exp(-np.linspace(0.0, 0.1, rows)))[:, None], 3, axis=1)
    volume = np.prod(lengths, axis=1)
    constant = np.full(rows, sigma)
    zeros = np.zeros(rows)
    history = mdr_packing.PackingHistory(
        step=np.arange(rows), time=np.arange(rows) * 1e-8, relative_density=0.5 * volume[0] / volume,
        lengths=lengths, stress_xx=constant, stress_yy=constant, stress_zz=constant, stress_xy=zeros,
        stress_xz=zeros, stress_yz=zeros, coordination=zeros, kinetic_energy=np.full(rows, 1e-9),
        radius_ratio=np.ones(rows), mean_psi=np.ones(rows), bulk_fraction=zeros)
    np.testing.assert_allclose(history.work[1:], sigma * (volume[0] - volume[1:]), rtol=1e-5)
    assert np.isnan(history.kinetic_ratio[0]) and history.kinetic_ratio[-1] == pytest.approx(1e-9 / history.work[-1])
    assert history.at(0.6, "pressure") == pytest.approx(sigma)
    assert history.at(history.relative_density[-1] * (1.0 + 1e-7), "pressure") == pytest.approx(sigma)
    with pytest.raises(ValueError, match="density"):
        history.at(history.relative_density[-1] * 1.01, "pressure")
    again = mdr_packing.PackingHistory.from_arrays(history.arrays())
    np.testing.assert_array_equal(again.work, history.work)
