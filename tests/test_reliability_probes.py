"""Probes of bad input, hangs and interrupted runs (issue 22), through the API and both CLIs.

Every case either succeeds correctly or stops with a clear error: through the API a ``ValueError``
(or the documented run error) naming the problem, through a CLI a non-zero exit status and one line
on standard error, never a traceback, a signal or a hang (each case has a deadline). Most CLI cases
call ``main(argv)`` in this process, where the kernels are already loaded; those that crashed the
interpreter before (a mismatched resume freed memory twice) and every kill and resume run in
subprocesses that share the numba cache (one thread each, as a resume must match its run's).

The kill/resume checks compare with an uninterrupted run of each CLI: after Ctrl-C (SIGINT), which
writes a checkpoint and prints the command that resumes, and after SIGKILL, which leaves the last
periodic checkpoint, the resumed ``history.csv`` is byte-identical; a resume with other arguments
is refused, naming them.
"""

import contextlib
import io as text_io
import os
import re
import shlex
import signal
import subprocess
import sys
import time
import warnings

import numba
import numpy as np
import pytest

import fem_reference
from dem_contact import FrenningLaw, HertzLaw, StorakersLaw
from dem_mini import Compression, Hold, Packing, Simulation, compress, protocols, random_packing, run
from dem_mini.__main__ import main as dem_main
from densecontact import RunInterrupted, RunLimitError, io
from densecontact.interrupt import deferred_interrupt
from fem_reference.__main__ import main as fem_main

RADIUS = 1e-3
LAW = HertzLaw(E=1e8, nu=0.3, radius=RADIUS)
DEM = "python -m dem_mini"
FEM = "python -m fem_reference"
DEADLINE = 60.0  # seconds per case: a hang fails the case instead of the suite
ENV = {**os.environ, "NUMBA_NUM_THREADS": "1", "DENSECONTACT_PROGRESS": "0", "PYTHONWARNINGS": "ignore"}


# -- fixtures --------------------------------------------------------------------------------------

@pytest.fixture(scope="module", autouse=True)
def one_thread():
    """Tiny packings run fastest on one thread, most of all on a loaded machine."""
    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    yield
    numba.set_num_threads(threads)


@pytest.fixture(scope="module")
def c(tmp_path_factory):
    """Shared inputs: packings, a finished DEM run and a finished FEM run (kernels warmed here)."""
    class Context:
        pass

    ctx = Context()
    ctx.tmp = tmp_path_factory.mktemp("probes")
    ctx.loose = random_packing(30, RADIUS, 0.5, seed=1)
    ctx.dense = random_packing(30, RADIUS, 0.6, seed=3)
    ctx.stages = [Compression(rate=200.0, to_density=0.64)]
    ctx.frenning = FrenningLaw(1e8, 0.3, 1e6, RADIUS)  # its kernels compiled here, outside the deadlines
    ctx.dem_run = ctx.tmp / "dem_run"
    run(ctx.dense, LAW, ctx.stages, ctx.dem_run, history_interval=50)
    compress(ctx.loose, LAW, 0.51, history_interval=500)  # the constant-inertial-number path too
    material = fem_reference.Material(E=10e9, nu=0.3, yield_stress=100e6)
    ctx.scene = fem_reference.hydrostatic(material, fem_reference.octant_mesh(n=2, m=1), to=0.95,
                                          outputs=6, loading_periods=6)
    ctx.fem_run = ctx.tmp / "fem_run"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", fem_reference.quality.QualityWarning)  # a 20-element mesh
        ctx.scene.run(out=ctx.fem_run)
    return ctx


@pytest.fixture
def deadline():
    """Fail a case that runs longer than DEADLINE (SIGALRM raises between kernel calls)."""
    def expire(signum, frame):
        raise TimeoutError(f"the probe ran longer than {DEADLINE:g} s: a hang")

    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, DEADLINE)
    yield
    signal.setitimer(signal.ITIMER_REAL, 0)
    signal.signal(signal.SIGALRM, previous)


def _copy_run(source, target):
    target.mkdir(parents=True)
    for path in source.iterdir():
        if path.is_file():
            (target / path.name).write_bytes(path.read_bytes())
    return target


def _truncated_checkpoint(source, target, keep):
    """A copy of the finished run in ``source`` whose checkpoint.npz keeps ``keep(len)`` bytes."""
    target = _copy_run(source, target)
    data = (target / "checkpoint.npz").read_bytes()
    (target / "checkpoint.npz").write_bytes(data[:keep(len(data))])
    return target


def _lammps_run(c):
    target = c.tmp / "lammps_run"
    io.write_run_json(target, "dem_mini.lammps", {"n": 30})
    return target


def _without_record(c):
    target = _copy_run(c.dem_run, c.tmp / "no_record")
    (target / "run.json").unlink()
    return target


def _foreign_state(c, change):
    sim = Simulation(c.dense, LAW)
    state = sim.state()
    change(state)
    return sim, state


class _Unknown:
    """A law-shaped object with an id the engine does not know."""
    law_id, params, table, radius = 99, np.zeros(1), np.zeros(0), RADIUS
    has_history = uses_equivalent_radius = False

    def stiffness(self, overlap):
        return np.ones_like(overlap)


# -- API probes: each raises a clear error ---------------------------------------------------------

def _coincident(c):
    positions = c.loose.positions.copy()
    positions[7] = positions[3]
    return Simulation(Packing(positions, c.loose.radii, c.loose.lengths), LAW)


def _default_bound(c, monkeypatch, out):
    monkeypatch.setattr(protocols, "DEFAULT_MAX_STEPS", 300)
    stages = [Compression(rate=100.0, to_density=0.66), Hold(unbalanced_force_ratio=1e-12)]
    return run(c.dense, LAW, stages, out, history_interval=50)


API_PROBES = {
    # issue 22's list
    "Simulation.load_state({}) (FEM)": (lambda c: c.scene.simulation().load_state({}), ValueError, "missing"),
    "random_packing(max_sweeps=0)": (lambda c: random_packing(30, RADIUS, 0.5, max_sweeps=0), ValueError,
                                     "max_sweeps must be"),
    "Compression(rates=(0, 0, 0), to_density)": (lambda c: Compression(rates=(0, 0, 0), to_density=0.7),
                                                 ValueError, "sum > 0"),
    "negative volumetric rate with to_density": (lambda c: Compression(rates=(-1, -1, 1), to_density=0.7),
                                                 ValueError, "sum > 0"),
    "no compressing axis with to_pressure": (lambda c: Compression(rates=(-1, 0, 0), to_pressure=1e4),
                                             ValueError, "at least one axis"),
    "Hold() on a loose packing": (lambda c: run(c.loose, LAW, [Hold()], history_interval=50), ValueError,
                                  "no contact of the packing carries force"),
    "to_density=3.0 (Hertz)": (lambda c: compress(c.dense, LAW, 3.0, rate=2000.0), ValueError, "must be <= 1"),
    "to_density=2.5 (Frenning)": (lambda c: compress(c.dense, c.frenning, 2.5, rate=2000.0),
                                  ValueError, "must be <= 2"),
    "fixed dt, no contacts": (lambda c: compress(c.loose, LAW, 0.6, dt=1.0), ValueError,
                              "no contacts yet"),
    "unknown law id": (lambda c: Simulation(c.dense, _Unknown()), ValueError, "law.law_id must be one of"),
    "coincident centres": (_coincident, ValueError, "particles 3 and 7 have coincident centres"),
    "octant_mesh(n=400)": (lambda c: fem_reference.octant_mesh(n=400), ValueError, "at most 2,000,000"),
    # found on the way
    "a compression without target or bound": (lambda c: Compression(rate=1.0), ValueError, "needs to_density"),
    "a strain rate that jumps the cell": (lambda c: run(c.dense, LAW, [Compression(rate=1e12, to_density=0.7)]),
                                          ValueError, "per step"),
    "Simulation.advance(-1)": (lambda c: Simulation(c.dense, LAW).advance(-1), ValueError, "n_steps must be"),
    "not a law": (lambda c: Simulation(c.dense, "hertz"), ValueError, "must be a dem_contact contact law"),
    "not a stage": (lambda c: run(c.dense, LAW, ["hold"]), ValueError, "must be a protocol stage"),
    "settings not a dict": (lambda c: run(c.dense, LAW, c.stages, settings=[1]), ValueError, "settings must be"),
    "random_packing(seed='x')": (lambda c: random_packing(30, RADIUS, 0.5, seed="x"), ValueError, "seed must be"),
    "restore({}) (DEM)": (lambda c: Simulation(c.dense, LAW).restore({}), ValueError, "missing"),
    "restore of another size": (lambda c: Simulation(random_packing(40, RADIUS, 0.6, seed=3), LAW).restore(
        Simulation(c.dense, LAW).state()), ValueError, "of shape"),
    "restore of out-of-range neighbours": (
        lambda c: (lambda s: s[0].restore(s[1]))(_foreign_state(c, lambda st: st.update(neighbours=st["neighbours"] + 99))),
        ValueError, "not a neighbour list"),
    "restore of another packing's radii": (
        lambda c: (lambda s: s[0].restore(s[1]))(_foreign_state(c, lambda st: st.update(radius=st["radius"] * 1.01))),
        ValueError, "another packing"),
    "out=''": (lambda c: compress(c.dense, LAW, 0.65, out=""), ValueError, "non-empty path"),
    "out a file": (lambda c: compress(c.dense, LAW, 0.65, out=c.dem_run / "run.json"), ValueError,
                   "not a directory"),
    "resume=True without out": (lambda c: run(c.dense, LAW, c.stages, resume=True), ValueError, "needs the run"),
    "FEM out=''": (lambda c: c.scene.run(out=""), ValueError, "non-empty path"),
    "FEM resume of nothing": (lambda c: c.scene.run(out=c.tmp / "nothing", resume=True), ValueError,
                              "no run to resume"),
    "FEM resume of a DEM run": (lambda c: c.scene.run(out=c.dem_run, resume=True), ValueError,
                                "holds a dem_mini.run run"),
    "FEM run into a DEM run": (lambda c: c.scene.run(out=c.dem_run), ValueError, "holds a dem_mini.run run"),
    "DEM resume of a FEM run": (lambda c: run(c.dense, LAW, c.stages, c.fem_run, resume=True), ValueError,
                                "holds a fem_reference.hydrostatic run"),
    "DEM run into a FEM run": (lambda c: run(c.dense, LAW, c.stages, c.fem_run), ValueError,
                               "not a dem_mini.run one"),
    "DEM run into a LAMMPS run": (lambda c: run(c.dense, LAW, c.stages, _lammps_run(c)), ValueError,
                                  "holds a dem_mini.lammps run"),
    "DEM checkpoint without run.json": (lambda c: run(c.dense, LAW, c.stages, _without_record(c), resume=True),
                                        ValueError, "no run.json"),
    "FEM resume with another scene": (
        lambda c: fem_reference.hydrostatic(c.scene.material, c.scene.mesh, to=0.9, outputs=6, loading_periods=6)
        .run(out=c.fem_run, resume=True), ValueError, r"scene.to \(0.95 -> 0.9\)"),
    "FEM checkpoint_interval=-1": (lambda c: c.scene.run(checkpoint_interval=-1), ValueError,
                                   "checkpoint_interval must be"),
    "DEM overwrite without resume": (lambda c: run(c.dense, LAW, c.stages, c.dem_run, history_interval=50),
                                     ValueError, "already holds a run"),
    "DEM resume asked for more": (lambda c: run(c.dense, LAW, [Compression(rate=200.0, to_density=0.66)],
                                                c.dem_run, history_interval=50, resume=True), ValueError,
                                  r"stages\[0\].to_density \(0.64 -> 0.66\) \(a finished run"),
    "DEM resume with another law": (lambda c: run(c.dense, StorakersLaw(1e6, RADIUS), c.stages, c.dem_run,
                                                  history_interval=50, resume=True), ValueError,
                                    r"law \('hertz' -> 'storakers'\)"),
    "DEM resume with friction": (lambda c: run(c.dense, LAW, c.stages, c.dem_run, history_interval=50,
                                               resume=True, settings={"friction": 0.5}), ValueError,
                                 r"settings.friction \(0.0 -> 0.5\)"),
    "DEM resume with another seed": (lambda c: run(random_packing(30, RADIUS, 0.6, seed=4), LAW, c.stages,
                                                   c.dem_run, history_interval=50, resume=True), ValueError,
                                     "the initial packing"),
    "DEM resume with another history interval": (lambda c: run(c.dense, LAW, c.stages, c.dem_run,
                                                               history_interval=100, resume=True),
                                                 ValueError, r"history_interval \(50 -> 100\)"),
    "DEM empty checkpoint": (lambda c: run(c.dense, LAW, c.stages, _truncated_checkpoint(c.dem_run, c.tmp / "dem_empty", lambda n: 0),
                                           history_interval=50, resume=True), ValueError, "not a readable .npz"),
    "DEM truncated checkpoint": (lambda c: run(c.dense, LAW, c.stages,
                                               _truncated_checkpoint(c.dem_run, c.tmp / "dem_cut", lambda n: n // 2),
                                               history_interval=50, resume=True), ValueError, "not a readable .npz"),
    "FEM truncated checkpoint": (lambda c: c.scene.run(out=_truncated_checkpoint(c.fem_run, c.tmp / "fem_cut", lambda n: n // 2),
                                                       resume=True), ValueError, "not a readable .npz"),
}


@pytest.mark.parametrize("name", list(API_PROBES))
def test_api_probe_is_refused_with_a_clear_error(c, deadline, name):
    call, error, match = API_PROBES[name]
    with pytest.raises(error, match=match):
        call(c)


def test_a_stage_that_never_reaches_its_target_stops_at_the_default_bound(c, deadline, monkeypatch):
    out = c.tmp / "bounded"
    with pytest.raises(RunLimitError, match="did not reach its target in 300 steps, the default bound"):
        _default_bound(c, monkeypatch, out)
    history = io.read_history(out)
    assert history["step"][-1] >= 300 and (out / "checkpoint.npz").exists()
    with pytest.raises(RunLimitError):  # resumed, it refuses again instead of returning a stale answer
        run(c.dense, LAW, [Compression(rate=100.0, to_density=0.66), Hold(unbalanced_force_ratio=1e-12)], out,
            history_interval=50, resume=True)


def test_a_given_bound_ends_a_stage_without_error(c, deadline):
    history = run(c.dense, LAW, [Hold(unbalanced_force_ratio=1e-12, max_steps=120)], history_interval=50)
    assert history["step"][-1] == 120


def test_contacts_without_force_give_an_infinite_ratio_not_a_zero_division(c, deadline):
    """A loose packing compressed with viscous damping: contacts that carry no force (it crashed)."""
    history = compress(c.loose, LAW, 0.55, viscous_damping=0.1, history_interval=50)
    assert history["relative_density"][-1] >= 0.55 * (1 - 1e-9)
    ratio = history["unbalanced_force_ratio"]
    assert np.all((ratio >= 0) | np.isinf(ratio)) and not np.any(np.isnan(ratio))


def test_a_loose_packing_compresses_at_constant_inertial_number_without_stalling(c, deadline):
    """Collisions of a loose packing leave only kinetic pressure: the rate from it stalled the run."""
    history = compress(c.loose, LAW, 0.55, history_interval=500)
    assert history["relative_density"][-1] >= 0.55 * (1 - 1e-9) and history["step"][-1] < 20000


def test_a_resume_with_the_same_call_returns_the_finished_run(c, deadline):
    before = io.read_history(c.dem_run)
    again = run(c.dense, LAW, c.stages, c.dem_run, history_interval=50, resume=True, checkpoint_every=3)
    for name in before:
        np.testing.assert_array_equal(again[name], before[name])


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs two numba threads")
def test_a_resume_on_another_number_of_threads_is_refused(c, deadline):
    """Force blocks follow the threads, and bit-identity needs the same blocks."""
    threads = numba.get_num_threads()
    numba.set_num_threads(2)
    try:
        out = c.tmp / "two_threads"
        run(c.dense, LAW, c.stages, out, history_interval=50)
        numba.set_num_threads(1)
        with pytest.raises(ValueError, match=r"force_blocks \(2 -> 1\)"):
            run(c.dense, LAW, c.stages, out, history_interval=50, resume=True)
    finally:
        numba.set_num_threads(threads)


def test_overwrite_replaces_a_run(c, deadline):
    target = _copy_run(c.dem_run, c.tmp / "replaced")
    history = run(c.dense, LAW, c.stages, target, history_interval=100, overwrite=True)
    assert len(io.read_history(target)["step"]) == len(history["step"])
    assert io.read_run_json(target)["parameters"]["history_interval"] == 100


def test_a_signal_inside_a_run_writes_a_checkpoint_and_raises_run_interrupted(c, deadline, monkeypatch):
    """SIGINT raised from inside the loop: the run stops at the next chunk with a checkpoint."""
    out = c.tmp / "interrupted"
    original = Simulation.advance
    calls = {"n": 0}

    def advance(self, n_steps):
        calls["n"] += 1
        if calls["n"] == 5:
            os.kill(os.getpid(), signal.SIGINT)
        return original(self, n_steps)

    monkeypatch.setattr(Simulation, "advance", advance)
    handler = signal.getsignal(signal.SIGINT)
    with pytest.raises(RunInterrupted, match="interrupted by SIGINT") as stop:
        run(c.dense, LAW, [Compression(rate=20.0, to_density=0.65)], out, history_interval=50)
    assert stop.value.exit_status == 130
    assert int(io.load_npz(out / "checkpoint.npz")["book_rows"]) == len(io.read_history(out)["step"])
    assert signal.getsignal(signal.SIGINT) is handler  # restored
    monkeypatch.setattr(Simulation, "advance", original)
    resumed = run(c.dense, LAW, [Compression(rate=20.0, to_density=0.65)], out, history_interval=50, resume=True)
    straight = run(c.dense, LAW, [Compression(rate=20.0, to_density=0.65)], history_interval=50)
    for name in straight:
        np.testing.assert_array_equal(resumed[name], straight[name], err_msg=name)


def test_a_second_ctrl_c_stops_at_once():
    with deferred_interrupt() as interrupt:
        os.kill(os.getpid(), signal.SIGINT)
        assert interrupt.received == signal.SIGINT
        with pytest.raises(KeyboardInterrupt):
            os.kill(os.getpid(), signal.SIGINT)


# -- CLI probes in this process: one line on stderr, a non-zero status -------------------------------

DEM_BASE = ["compress", "--n", "30", "--radius", "1e-3", "--E", "1e8", "--to-density", "0.64",
            "--initial-density", "0.6", "--seed", "3", "--history-interval", "50"]
FEM_BASE = ["hydrostatic", "--nu", "0.3", "--yield-stress", "1e8", "--n", "2", "--m", "1", "--to", "0.95",
            "--loading-periods", "6", "--outputs", "6"]

CLI_PROBES = {
    # name: (cli, argv with {dem}, {fem}, {tmp} placeholders, exit status, pattern of the line)
    "frenning without yield_stress": ("dem", DEM_BASE + ["--law", "frenning", "--out", "{tmp}/a"], 2,
                                      "needs --law-param yield_stress=VALUE"),
    "storakers without yield_stress": ("dem", DEM_BASE + ["--law", "storakers", "--out", "{tmp}/a"], 2,
                                       "needs --law-param yield_stress=VALUE"),
    "unknown law parameter": ("dem", DEM_BASE + ["--law-param", "foo=1", "--out", "{tmp}/a"], 2,
                              "has no parameter foo"),
    "malformed law parameter": ("dem", DEM_BASE + ["--law-param", "yield_stress", "--out", "{tmp}/a"], 2,
                                "expected NAME=VALUE"),
    "law parameter not a number": ("dem", DEM_BASE + ["--law", "frenning", "--law-param", "yield_stress=abc",
                                                      "--out", "{tmp}/a"], 2, "yield_stress must be a finite"),
    "law parameter word out of range": ("dem", DEM_BASE + ["--law", "frenning", "--law-param", "yield_stress=1e6",
                                                           "--law-param", "variant=foo", "--out", "{tmp}/a"], 2,
                                        "variant must be one of"),
    "not an integer": ("dem", ["compress", "--n", "x", "--to-density", "0.7", "--out", "{tmp}/a"], 2,
                       "invalid int value"),
    "no command": ("dem", [], 2, "required: command"),
    "to-density 3": ("dem", DEM_BASE[:8] + ["3", "--out", "{tmp}/a"], 2, "must be <= 1"),
    "out empty (DEM)": ("dem", DEM_BASE + ["--out", ""], 2, "--out must be a non-empty path"),
    "out a file": ("dem", DEM_BASE + ["--out", "{dem}/run.json"], 2, "exists and is not a directory"),
    "out under a file": ("dem", DEM_BASE + ["--out", "{dem}/run.json/x"], 1, "Not a directory"),
    "out unwritable": ("dem", DEM_BASE + ["--out", "/proc/densecontact/x"], 1, "No such file or directory"),
    "overwrite without --resume": ("dem", DEM_BASE + ["--out", "{dem}"], 2, "already holds a run"),
    "--resume and --overwrite": ("dem", DEM_BASE + ["--out", "{dem}", "--resume", "--overwrite"], 2,
                                 "not allowed with"),
    "--resume of a missing directory": ("dem", DEM_BASE + ["--out", "{tmp}/missing", "--resume"], 2,
                                        "no run to resume"),
    "finished run asked for more": ("dem", DEM_BASE[:8] + ["0.66"] + DEM_BASE[9:] + ["--out", "{dem}", "--resume"], 2,
                                    r"stages\[0\].to_density \(0.64 -> 0.66\) \(a finished run"),
    "resume with another law": ("dem", DEM_BASE + ["--law", "storakers", "--law-param", "yield_stress=1e6",
                                                            "--out", "{dem}", "--resume"], 2, "law_class"),
    "resume with another seed": ("dem", DEM_BASE[:-3] + ["4"] + DEM_BASE[-2:] + ["--out", "{dem}", "--resume"], 2,
                                 "the initial packing"),
    "resume a FEM run (DEM)": ("dem", DEM_BASE + ["--out", "{fem}", "--resume"], 2, "not a dem_mini.run one"),
    "truncated checkpoint (DEM)": ("dem", DEM_BASE + ["--out", "{dem_cut}", "--resume"], 2, "not a readable .npz"),
    "empty checkpoint (DEM)": ("dem", DEM_BASE + ["--out", "{dem_empty}", "--resume"], 2, "not a readable .npz"),
    "out empty (FEM)": ("fem", FEM_BASE + ["--out", ""], 2, "--out must be a non-empty path"),
    "--resume of a missing directory (FEM)": ("fem", ["--resume", "{tmp}/missing"], 2, "no fem_reference run"),
    "resume a DEM run (FEM)": ("fem", ["--resume", "{dem}"], 2, "holds a dem_mini.run run"),
    "run into a DEM run (FEM)": ("fem", FEM_BASE + ["--out", "{dem}"], 2, "holds a dem_mini.run run"),
    "overwrite a run (FEM)": ("fem", FEM_BASE + ["--out", "{fem}"], 2, "already holds a run"),
    "truncated checkpoint (FEM)": ("fem", ["--resume", "{fem_cut}"], 2, "not a readable .npz"),
    "damaged run.json (FEM)": ("fem", ["--resume", "{fem_json}"], 2, "not valid JSON"),
    "--n 400 (FEM)": ("fem", ["hydrostatic", "--nu", "0.3", "--n", "400", "--out", "{tmp}/b"], 2, "at most 2,000,000"),
    "--checkpoint-every -1 (FEM)": ("fem", FEM_BASE + ["--checkpoint-every", "-1", "--out", "{tmp}/b"], 2,
                                    "checkpoint_interval must be"),
    "rates of two numbers (FEM)": ("fem", ["triaxial", "--rates", "1,2", "--nu", "0.3", "--out", "{tmp}/b"], 2,
                                   "three numbers"),
    "neither scene nor --resume (FEM)": ("fem", [], 2, "give a scene"),
}


@pytest.fixture(scope="module")
def places(c):
    """The placeholders of CLI_PROBES: runs, damaged copies and a scratch directory."""
    dem = c.tmp / "cli_dem"
    assert _main_in_process("dem", DEM_BASE + ["--out", str(dem)])[0] == 0  # the run the cases resume
    damaged = _copy_run(c.fem_run, c.tmp / "cli_fem_json")
    (damaged / "run.json").write_text("{not json")
    return {"tmp": str(c.tmp / "cli"), "dem": str(dem), "fem": str(c.fem_run),
            "dem_cut": str(_truncated_checkpoint(dem, c.tmp / "cli_dem_cut", lambda n: n // 2)),
            "dem_empty": str(_truncated_checkpoint(dem, c.tmp / "cli_dem_empty", lambda n: 0)),
            "fem_cut": str(_truncated_checkpoint(c.fem_run, c.tmp / "cli_fem_cut", lambda n: n // 3)),
            "fem_json": str(damaged)}


def _main_in_process(cli, argv):
    """(status, stderr) of ``main(argv)`` here; an exception escaping main fails the case."""
    main = dem_main if cli == "dem" else fem_main
    err = text_io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(text_io.StringIO()):
        try:
            status = main(argv)
        except SystemExit as stop:  # argparse's own errors
            status = stop.code
    return status, err.getvalue()


def _the_error_line(stderr, prog):
    """The one error line of a CLI's stderr (the FEM prints a banner line first; nothing else)."""
    assert "Traceback" not in stderr, stderr
    lines = [line for line in stderr.splitlines() if line.strip()]
    errors = [line for line in lines if line.startswith(prog)]
    others = [line for line in lines if not line.startswith(prog) and not line.startswith("fem_reference ")]
    assert len(errors) == 1 and not others, stderr
    return errors[0]


@pytest.mark.parametrize("name", list(CLI_PROBES))
def test_cli_probe_prints_one_line_and_exits_non_zero(places, deadline, name):
    cli, argv, status, pattern = CLI_PROBES[name]
    got, stderr = _main_in_process(cli, [word.format(**places) for word in argv])
    assert got == status, stderr
    line = _the_error_line(stderr, DEM if cli == "dem" else FEM)
    assert ": error: " in line
    assert re.search(pattern, line), line


# -- CLI subprocesses: no traceback, no signal, no hang; kill and resume -------------------------------

def _cli(package, args, timeout=120):
    """Run ``python -m package args`` to completion: (status, stdout, stderr)."""
    done = subprocess.run([sys.executable, "-m", package, *args], env=ENV, capture_output=True, text=True,
                          timeout=timeout)
    return done.returncode, done.stdout, done.stderr


def _start(package, args):
    return subprocess.Popen([sys.executable, "-m", package, *args], env=ENV, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def _rows(directory):
    try:
        return len(io.read_history(directory)["time"])
    except (FileNotFoundError, ValueError):
        return 0


def _signal_when(process, ready, number, timeout=90):
    """Send ``number`` to ``process`` as soon as ``ready()``; fail if it finished first."""
    deadline = time.monotonic() + timeout
    while not ready():
        if process.poll() is not None:
            pytest.fail(f"the run finished (status {process.returncode}) before it could be signalled: "
                        f"lengthen it\n{process.stderr.read()}")
        if time.monotonic() > deadline:
            process.kill()
            pytest.fail("the run made no progress")
        time.sleep(0.01)
    process.send_signal(number)
    _, stderr = process.communicate(timeout=timeout)
    return process.returncode, stderr


SUBPROCESS_PROBES = {
    "dem_mini: --law frenning without yield_stress": ("dem_mini", DEM_BASE + ["--law", "frenning", "--out", "{tmp}/s1"],
                                                      2, "needs --law-param yield_stress"),
    "dem_mini: --resume of a missing directory": ("dem_mini", DEM_BASE + ["--out", "{tmp}/s2", "--resume"], 2,
                                                  "no run to resume"),
    "dem_mini: --out ''": ("dem_mini", DEM_BASE + ["--out", ""], 2, "non-empty path"),
    "fem_reference: --resume of a DEM run": ("fem_reference", ["--resume", "{dem}"], 2, "holds a dem_mini.run run"),
    "fem_reference: --out ''": ("fem_reference", FEM_BASE + ["--out", ""], 2, "non-empty path"),
}


@pytest.mark.parametrize("name", list(SUBPROCESS_PROBES))
def test_cli_subprocess_probe_prints_one_line(places, name):
    package, argv, status, pattern = SUBPROCESS_PROBES[name]
    got, _, stderr = _cli(package, [word.format(**places) for word in argv], timeout=DEADLINE)
    assert got == status, stderr
    assert pattern in _the_error_line(stderr, f"python -m {package}")


DEM_RUN = ["compress", "--n", "40", "--radius", "1e-3", "--E", "1e8", "--to-density", "0.75",
           "--inertial-number", "2e-4", "--history-interval", "100"]
FEM_RUN = ["hydrostatic", "--nu", "0.3", "--yield-stress", "1e8", "--n", "3", "--m", "2", "--to", "0.9",
           "--loading-periods", "100", "--outputs", "120"]


@pytest.fixture(scope="module")
def references(tmp_path_factory, c):
    """Uninterrupted CLI runs to compare with (after ``c`` has warmed the numba cache)."""
    root = tmp_path_factory.mktemp("references")
    dem = _start("dem_mini", DEM_RUN + ["--out", str(root / "dem")])
    fem = _start("fem_reference", FEM_RUN + ["--out", str(root / "fem")])
    for process in (dem, fem):
        _, stderr = process.communicate(timeout=180)
        assert process.returncode == 0, stderr
    return {"dem": root / "dem", "fem": root / "fem"}


def _same_history(directory, reference):
    assert (directory / "history.csv").read_bytes() == (reference / "history.csv").read_bytes()


def test_dem_ctrl_c_writes_a_checkpoint_and_the_printed_command_resumes_it(references, tmp_path):
    out = tmp_path / "dem"
    process = _start("dem_mini", DEM_RUN + ["--checkpoint-every", "1000", "--out", str(out)])
    status, stderr = _signal_when(process, lambda: _rows(out) >= 5, signal.SIGINT)
    assert status == 130, stderr
    line = _the_error_line(stderr, DEM)
    assert "interrupted by SIGINT" in line and "continue with: python -m dem_mini" in line
    checkpoint = io.load_npz(out / "checkpoint.npz")  # the only one: written by Ctrl-C, nothing lost
    assert int(checkpoint["book_rows"]) == _rows(out) >= 5
    command = shlex.split(line.split("continue with: ")[1])
    assert command[:3] == ["python", "-m", "dem_mini"] and command[-1] == "--resume"
    status, _, stderr = _cli("dem_mini", command[3:])
    assert status == 0, stderr
    _same_history(out, references["dem"])


def test_dem_sigkill_resumes_from_the_last_checkpoint_and_refuses_other_arguments(references, tmp_path):
    out = tmp_path / "dem"
    process = _start("dem_mini", DEM_RUN + ["--checkpoint-every", "2", "--out", str(out)])
    status, _ = _signal_when(process, lambda: (out / "checkpoint.npz").exists() and _rows(out) >= 7,
                             signal.SIGKILL)
    assert status == -signal.SIGKILL
    refused = {named: _start("dem_mini", DEM_RUN + change + ["--out", str(out), "--resume"])
               for change, named in ((["--n", "150"], "n (40 -> 150)"), (["--friction", "0.5"], "settings.friction"))}
    for named, process in refused.items():  # both at once: was SIGABRT ("double free") / munmap_chunk()
        _, stderr = process.communicate(timeout=DEADLINE)
        assert process.returncode == 2, stderr
        assert named in _the_error_line(stderr, DEM)
    status, _, stderr = _cli("dem_mini", DEM_RUN + ["--checkpoint-every", "2", "--out", str(out), "--resume"])
    assert status == 0, stderr
    _same_history(out, references["dem"])


def test_fem_ctrl_c_writes_a_checkpoint_and_the_printed_command_resumes_it(references, tmp_path):
    out = tmp_path / "fem"
    process = _start("fem_reference", FEM_RUN + ["--out", str(out)])  # periodic checkpoints every 120 s
    status, stderr = _signal_when(process, lambda: _rows(out) >= 10, signal.SIGINT)
    assert status == 130, stderr
    line = _the_error_line(stderr, FEM)
    assert "interrupted by SIGINT" in line and f"continue with: python -m fem_reference --resume {out}" in line
    assert int(io.load_npz(out / "checkpoint.npz")["rows"]) == _rows(out) >= 10
    assert io.read_run_json(out)["kind"] == "fem_reference.hydrostatic"
    status, _, stderr = _cli("fem_reference", ["--resume", str(out)])
    assert status == 0, stderr
    _same_history(out, references["fem"])


def test_fem_sigkill_resumes_from_the_last_checkpoint(references, tmp_path):
    out = tmp_path / "fem"
    process = _start("fem_reference", FEM_RUN + ["--checkpoint-every", "0", "--out", str(out)])
    status, _ = _signal_when(process, lambda: (out / "checkpoint.npz").exists() and _rows(out) >= 10,
                             signal.SIGKILL)
    assert status == -signal.SIGKILL
    cut = int(io.load_npz(out / "checkpoint.npz")["rows"])
    assert 1 < cut < 121  # a checkpoint of the run under way, not of its start
    status, _, stderr = _cli("fem_reference", ["--resume", str(out), "--checkpoint-every", "0"])
    assert status == 0, stderr
    _same_history(out, references["fem"])
