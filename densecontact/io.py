"""Run directories: atomic files, append-as-you-go histories, checkpoints and ``run.json``.

A run directory holds ``history.csv`` and ``history.npz`` (one row per output step, named columns
in SI units), ``checkpoint.npz`` (written atomically: temporary file, then rename), optional
``frames/*.vtu`` with a ``frames.pvd`` index, and ``run.json`` with every parameter and the package
versions. A run that is killed leaves a valid ``history.csv`` prefix and the last complete
checkpoint; nothing already written is lost.
"""

import datetime
import json
import os
import platform
import sys
import tempfile
import zipfile
from pathlib import Path

import numpy as np


def _atomic(path, write):
    """Write ``path`` via a temporary file in the same directory, fsync, then rename over it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as handle:
            write(handle)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def atomic_write_text(path, text):
    """Write ``text`` to ``path`` atomically (UTF-8)."""
    return _atomic(path, lambda handle: handle.write(text.encode("utf-8")))


def atomic_write_json(path, data):
    """Write ``data`` as indented JSON to ``path`` atomically."""
    return atomic_write_text(path, json.dumps(data, indent=2, sort_keys=True, default=_jsonable) + "\n")


def atomic_savez(path, **arrays):
    """Write ``arrays`` to the ``.npz`` file ``path`` atomically (uncompressed)."""
    return _atomic(path, lambda handle: np.savez(handle, **arrays))


def load_npz(path):
    """Read an ``.npz`` file fully into a dict of arrays (the file is closed on return).

    A missing file raises ``FileNotFoundError``; an empty, truncated or foreign one a
    ``ValueError`` that names it.
    """
    try:
        with np.load(path, allow_pickle=False) as data:
            return {key: data[key] for key in data.files}
    except FileNotFoundError:
        raise
    except (OSError, EOFError, ValueError, KeyError, zipfile.BadZipFile) as error:
        raise ValueError(f"{path} is not a readable .npz file ({type(error).__name__}: {error})") from None


def jsonable(data):
    """``data`` as it reads back from JSON (tuples become lists, numpy values Python ones)."""
    return json.loads(json.dumps(data, default=_jsonable))


def _jsonable(value):
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def environment():
    """Versions of Python and of the numerical stack, for ``run.json`` and benchmark output."""
    import numba
    import scipy

    from . import __version__

    return {
        "densecontact": __version__,
        "python": sys.version.split()[0],
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "numba": numba.__version__,
        "machine": platform.machine(),
        "cpu_count": os.cpu_count(),
    }


def write_run_json(directory, kind, parameters):
    """Write ``run.json`` with the run kind, every parameter and the package versions.

    Parameters
    ----------
    directory : path
        The run directory (created if needed).
    kind : str
        What ran, e.g. ``"fem_reference.hydrostatic"``.
    parameters : dict
        Every parameter needed to reproduce the run (JSON-serialisable, numpy allowed).
    """
    record = {
        "kind": kind,
        "parameters": parameters,
        "environment": environment(),
        "written": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
    }
    return atomic_write_json(Path(directory) / "run.json", record)


def read_run_json(directory):
    """Return the ``run.json`` record of a run directory as a dict.

    A missing file raises ``FileNotFoundError``; one that is not a JSON object a ``ValueError``.
    """
    path = Path(directory) / "run.json"
    try:
        record = json.loads(path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as error:
        raise ValueError(f"{path} is not valid JSON ({error}): the run directory is damaged") from None
    if not isinstance(record, dict):
        raise ValueError(f"{path} is not a run record (a JSON object with 'kind' and 'parameters')")
    return record


def run_directory(out, name="out"):
    """``out`` as a ``Path`` a run can use as its directory, or a ``ValueError`` naming ``name``.

    Refused: anything but a non-empty ``str`` or path (``""`` would silently mean the current
    directory), and an existing path that is not a directory. The directory is not created here.
    """
    if not isinstance(out, (str, os.PathLike)):
        raise ValueError(f"{name} must be a path (str or os.PathLike), got {type(out).__name__}")
    text = os.fspath(out)
    if not isinstance(text, str) or not text.strip():
        raise ValueError(f"{name} must be a non-empty path, got {out!r}")
    path = Path(text)
    if path.exists() and not path.is_dir():
        raise ValueError(f"{name}={text!r} exists and is not a directory")
    return path


def differences(saved, new, skip=(), prefix=""):
    """What differs between two parameter records (as read from JSON), as short phrases.

    Nested dicts and lists of dicts are compared entry by entry (``stages[0].to_density (0.7 ->
    0.75)``); keys of ``saved`` in ``skip`` (top level), and keys ``saved`` lacks (an earlier
    version did not record them), are not compared.
    """
    found = []
    for key in saved:
        name = f"{prefix}{key}"
        if key in skip and not prefix:
            continue
        if key not in new:
            found.append(f"{name} ({_short(saved[key])} -> absent)")
            continue
        old, now = saved[key], new[key]
        if isinstance(old, dict) and isinstance(now, dict):
            found += differences(old, now, prefix=name + ".")
        elif (isinstance(old, list) and isinstance(now, list) and len(old) == len(now)
              and all(isinstance(x, dict) for x in old + now)):
            for k, (a, b) in enumerate(zip(old, now)):
                found += differences(a, b, prefix=f"{name}[{k}].")
        elif old != now:
            found.append(f"{name} ({_short(old)} -> {_short(now)})")
    return found


def _short(value):
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def existing_run(directory, kind):
    """The ``run.json`` record of ``directory`` if it holds a run of ``kind``; ``None`` if none.

    ``kind`` is a record kind or its prefix: ``"fem_reference"`` matches
    ``"fem_reference.hydrostatic"``, ``"dem_mini.run"`` only itself (not ``"dem_mini.lammps"``).
    A run of another kind raises a ``ValueError`` that names it.
    """
    if not (Path(directory) / "run.json").exists():
        return None
    record = read_run_json(directory)
    if not isinstance(record.get("kind"), str) or not isinstance(record.get("parameters"), dict):
        raise ValueError(f"{Path(directory) / 'run.json'} is not a run record (it needs 'kind' and 'parameters')")
    if record["kind"] != kind and not record["kind"].startswith(kind + "."):
        raise ValueError(f"{directory} holds a {record['kind']} run, not a {kind} one: "
                         "pick another directory")
    return record


class History:
    """A table of named float columns, one row per output step, written as the run goes.

    Each :meth:`append` writes one line to ``history.csv`` and flushes it, so a killed run leaves
    a valid prefix. :meth:`save` rewrites ``history.npz`` atomically (call it at checkpoints and at
    the end). On resume, :meth:`truncate` drops rows written after the last checkpoint, so the
    resumed run reproduces them and the final history equals an uninterrupted one.

    Parameters
    ----------
    directory : path
        Run directory.
    columns : sequence of str
        Column names, in order. The package that writes a history documents its columns.
    resume : bool
        Keep the rows already in ``history.csv`` (its header must match ``columns``) instead of
        starting a new file.
    """

    def __init__(self, directory, columns, resume=False):
        self.directory = Path(directory)
        self.directory.mkdir(parents=True, exist_ok=True)
        self.columns = tuple(columns)
        if len(set(self.columns)) != len(self.columns):
            raise ValueError("columns must be unique")
        self.csv_path = self.directory / "history.csv"
        self.npz_path = self.directory / "history.npz"
        self._rows = []
        if resume and self.csv_path.exists():
            existing = read_history_csv(self.csv_path)
            if tuple(existing) != self.columns:
                raise ValueError(
                    f"cannot resume: {self.csv_path} has columns {tuple(existing)}, "
                    f"expected {self.columns}"
                )
            self._rows = [list(row) for row in zip(*existing.values())]
        self._rewrite_csv()

    def __len__(self):
        return len(self._rows)

    def append(self, row):
        """Append one row given as a mapping ``{column: value}`` with every column present."""
        missing = [name for name in self.columns if name not in row]
        if missing:
            raise ValueError(f"history row is missing columns {missing}")
        values = [float(row[name]) for name in self.columns]
        self._rows.append(values)
        with open(self.csv_path, "a", encoding="utf-8") as handle:
            handle.write(",".join(f"{v:.17g}" for v in values) + "\n")

    def truncate(self, n_rows):
        """Keep only the first ``n_rows`` rows (used when resuming from a checkpoint)."""
        if n_rows > len(self._rows):
            raise ValueError(
                f"cannot truncate history to {n_rows} rows: only {len(self._rows)} were written"
            )
        del self._rows[n_rows:]
        self._rewrite_csv()

    def as_arrays(self):
        """Return the history as a dict of float64 arrays, one per column."""
        table = np.array(self._rows, dtype=np.float64).reshape(len(self._rows), len(self.columns))
        return {name: table[:, k].copy() for k, name in enumerate(self.columns)}

    def save(self):
        """Write ``history.npz`` atomically with the rows so far."""
        atomic_savez(self.npz_path, **self.as_arrays())

    def _rewrite_csv(self):
        lines = [",".join(self.columns)]
        lines += [",".join(f"{v:.17g}" for v in row) for row in self._rows]
        atomic_write_text(self.csv_path, "\n".join(lines) + "\n")


def read_history_csv(path):
    """Read a ``history.csv`` into a dict of float64 arrays.

    A last line cut short by a kill (fewer fields than the header) is ignored.
    """
    with open(path, encoding="utf-8") as handle:
        header = handle.readline().strip().split(",")
        rows = []
        for number, line in enumerate(handle, start=2):
            fields = line.strip().split(",")
            if len(fields) != len(header) or "" in fields:
                continue
            try:
                rows.append([float(f) for f in fields])
            except ValueError:
                raise ValueError(f"{path}: line {number} is not a row of numbers: the history is damaged") from None
    table = np.array(rows, dtype=np.float64).reshape(len(rows), len(header))
    return {name: table[:, k].copy() for k, name in enumerate(header)}


def read_history(directory):
    """Read the history of a run directory (``history.csv``, which is always the most recent)."""
    return read_history_csv(Path(directory) / "history.csv")


def write_pvd(path, frames):
    """Write a ParaView ``.pvd`` index for ``frames``, a list of ``(time, relative_vtu_path)``."""
    entries = "\n".join(
        f'    <DataSet timestep="{time:.17g}" group="" part="0" file="{name}"/>'
        for time, name in frames
    )
    text = (
        '<?xml version="1.0"?>\n'
        '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">\n'
        "  <Collection>\n"
        f"{entries}\n"
        "  </Collection>\n"
        "</VTKFile>\n"
    )
    return atomic_write_text(path, text)
