"""Shared infrastructure: parameter checks, atomic files, histories that survive a kill, run
directories, the command lines' error path and Ctrl-C as a checkpoint request."""

import math
import os
import signal

import numpy as np
import pytest

from densecontact import DivergenceError, RunInterrupted, RunLimitError, checks, io
from densecontact.cli import ArgumentParser, run_command
from densecontact.interrupt import deferred_interrupt


def test_range_check_names_parameter_and_interval():
    with pytest.raises(ValueError, match=r"nu must be in \(-1, 0.5\), got 0.7"):
        checks.in_range("nu", 0.7, -1.0, 0.5)
    assert checks.in_range("nu", 0.3, -1.0, 0.5) == 0.3


@pytest.mark.parametrize("bad", [math.nan, math.inf, "1", None, True, np.array([1.0, 2.0])])
def test_scalar_check_rejects_non_finite_and_non_numbers(bad):
    with pytest.raises(ValueError, match="E must be"):
        checks.positive("E", bad)


def test_positive_and_integer_checks():
    with pytest.raises(ValueError, match=r"radius must be in \(0, inf\)"):
        checks.positive("radius", 0.0)
    assert checks.non_negative("beta", 0.0) == 0.0
    with pytest.raises(ValueError, match=r"n must be an integer in \[1, inf\]"):
        checks.integer("n", 0, low=1)
    with pytest.raises(ValueError, match="law must be one of"):
        checks.choice("law", "foo", ("hertz", "frenning"))


def test_finite_array_shape_and_dtype():
    array = checks.finite_array("points", [[0, 1, 2]], shape=(-1, 3))
    assert array.dtype == np.float64 and array.flags.c_contiguous
    with pytest.raises(ValueError, match=r"points must have shape \(n, 3\)"):
        checks.finite_array("points", np.zeros((2, 2)), shape=(-1, 3))
    with pytest.raises(ValueError, match="only finite"):
        checks.finite_array("points", [[0.0, np.nan, 1.0]])


def test_atomic_write_leaves_no_temporary_and_replaces(tmp_path):
    path = tmp_path / "sub" / "checkpoint.npz"
    io.atomic_savez(path, x=np.arange(3.0))
    io.atomic_savez(path, x=np.arange(4.0))
    assert io.load_npz(path)["x"].tolist() == [0.0, 1.0, 2.0, 3.0]
    assert sorted(os.listdir(path.parent)) == ["checkpoint.npz"]


def test_atomic_write_keeps_old_file_when_writer_fails(tmp_path):
    path = tmp_path / "state.json"
    io.atomic_write_json(path, {"a": 1})
    with pytest.raises(TypeError):
        io.atomic_write_json(path, {"a": object()})
    assert io.read_run_json.__name__  # module intact
    assert path.read_text().strip().startswith("{")
    assert sorted(os.listdir(tmp_path)) == ["state.json"]


def test_history_roundtrip_truncate_and_resume(tmp_path):
    history = io.History(tmp_path, ["time", "force"])
    for k in range(5):
        history.append({"time": 0.1 * k, "force": k**2 + 1 / 3})
    history.save()
    data = io.read_history(tmp_path)
    assert np.array_equal(data["force"], np.array([k**2 + 1 / 3 for k in range(5)]))
    assert np.array_equal(io.load_npz(tmp_path / "history.npz")["time"], data["time"])
    resumed = io.History(tmp_path, ["time", "force"], resume=True)
    assert len(resumed) == 5
    resumed.truncate(3)
    assert len(io.read_history(tmp_path)["time"]) == 3
    with pytest.raises(ValueError, match="cannot resume"):
        io.History(tmp_path, ["time", "other"], resume=True)


def test_history_ignores_a_line_cut_short_by_a_kill(tmp_path):
    history = io.History(tmp_path, ["a", "b"])
    history.append({"a": 1.0, "b": 2.0})
    with open(tmp_path / "history.csv", "a") as handle:
        handle.write("3.0,")  # a partial line, as a SIGKILL mid-write would leave
    assert io.read_history(tmp_path)["a"].tolist() == [1.0]
    with pytest.raises(ValueError, match="missing columns"):
        history.append({"a": 1.0})


def test_run_json_and_pvd(tmp_path):
    io.write_run_json(tmp_path, "test.kind", {"nu": np.float64(0.3), "shape": np.arange(2)})
    record = io.read_run_json(tmp_path)
    assert record["kind"] == "test.kind" and record["parameters"]["nu"] == 0.3
    assert "numba" in record["environment"]
    io.write_pvd(tmp_path / "frames.pvd", [(0.0, "frames/f0.vtu"), (1e-3, "frames/f1.vtu")])
    assert 'file="frames/f1.vtu"' in (tmp_path / "frames.pvd").read_text()


def test_divergence_error_message():
    error = DivergenceError("inverted element 7", step=12, time=1.5e-6)
    assert str(error) == "run stopped at step 12 (t = 1.5e-06 s): inverted element 7"
    assert error.step == 12


def test_numba_cache_is_keyed_by_the_sources_of_all_packages():
    import numba

    from densecontact import numba_options

    fingerprint = numba_options.source_fingerprint()
    assert len(fingerprint) == 16
    assert numba.config.CACHE_DIR.endswith(f"densecontact-{fingerprint}")


def test_run_directories_are_checked_and_their_records_compared(tmp_path):
    with pytest.raises(ValueError, match="non-empty path"):
        io.run_directory("")
    with pytest.raises(ValueError, match="must be a path"):
        io.run_directory(3)
    (tmp_path / "file").write_text("x")
    with pytest.raises(ValueError, match="not a directory"):
        io.run_directory(tmp_path / "file")
    assert io.existing_run(tmp_path, "fem_reference") is None
    io.write_run_json(tmp_path, "fem_reference.hydrostatic", {"a": 1})
    assert io.existing_run(tmp_path, "fem_reference")["parameters"] == {"a": 1}
    with pytest.raises(ValueError, match="holds a fem_reference.hydrostatic run, not a dem_mini.run one"):
        io.existing_run(tmp_path, "dem_mini.run")
    (tmp_path / "run.json").write_text("{")
    with pytest.raises(ValueError, match="not valid JSON"):
        io.read_run_json(tmp_path)
    saved = {"n": 3, "law": {"E": 1.0, "nu": 0.3}, "stages": [{"to": 0.7}], "every": 10, "old": 1}
    new = {"n": 3, "law": {"E": 2.0, "nu": 0.3}, "stages": [{"to": 0.8}], "every": 20, "more": 1}
    assert io.differences(saved, new, skip=("every",)) == [
        "law.E (1.0 -> 2.0)", "stages[0].to (0.7 -> 0.8)", "old (1 -> absent)"]
    assert io.differences(saved, saved) == []


def test_unreadable_npz_files_raise_a_value_error_naming_them(tmp_path):
    path = tmp_path / "checkpoint.npz"
    io.atomic_savez(path, x=np.arange(100.0))
    data = path.read_bytes()
    for damaged in (b"", data[: len(data) // 2], b"not a zip"):
        path.write_bytes(damaged)
        with pytest.raises(ValueError, match="checkpoint.npz is not a readable .npz file"):
            io.load_npz(path)
    with pytest.raises(FileNotFoundError):
        io.load_npz(tmp_path / "missing.npz")


@pytest.mark.parametrize("error, status, kind", [
    (ValueError("x must be in (0, 1), got 2"), 2, "error"),
    (PermissionError(13, "Permission denied", "runs/locked/x"), 1, "error"),
    (DivergenceError("non-finite force", step=3), 3, "diverged"),
    (RunLimitError("stage 1 did not reach its target"), 4, "stopped"),
    (RunInterrupted("runs/a", signal.SIGINT, step=7), 130, "interrupted"),
    (RunInterrupted("runs/a", signal.SIGTERM), 143, "interrupted"),
    (KeyboardInterrupt(), 130, "interrupted"),
])
def test_the_cli_error_path_prints_one_line_and_an_exit_status(capsys, error, status, kind):
    def fail():
        raise error

    assert run_command("prog", fail, resume_hint="prog --resume runs/a") == status
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"prog: {kind}: ")
    if isinstance(error, RunInterrupted):
        assert "checkpoint written to runs/a; continue with: prog --resume runs/a" in lines[0]
    assert run_command("prog", lambda: None) == 0


def test_the_cli_error_path_keeps_the_traceback_of_a_bug():
    def bug():
        raise TypeError("a bug")

    with pytest.raises(TypeError):
        run_command("prog", bug)


def test_argparse_errors_are_one_line(capsys):
    parser = ArgumentParser(prog="prog")
    parser.add_argument("--n", type=int)
    with pytest.raises(SystemExit) as stop:
        parser.parse_args(["--n", "x"])
    assert stop.value.code == 2
    assert capsys.readouterr().err == "prog: error: argument --n: invalid int value: 'x' (see prog --help)\n"


def test_deferred_interrupt_records_a_signal_and_restores_the_handlers():
    before = signal.getsignal(signal.SIGTERM)
    with deferred_interrupt() as interrupt:
        os.kill(os.getpid(), signal.SIGTERM)
        assert interrupt.received == signal.SIGTERM
        written = []
        with pytest.raises(RunInterrupted, match="interrupted by SIGTERM at step 5; checkpoint written to d"):
            interrupt.stop_if_requested(lambda: written.append(1), "d", 5)
        assert written == [1]
    assert signal.getsignal(signal.SIGTERM) is before
    with deferred_interrupt(enabled=False) as interrupt:
        assert signal.getsignal(signal.SIGTERM) is before
        interrupt.stop_if_requested(lambda: pytest.fail("no signal came"), "d")
