"""Build the LAMMPS plug-in against the installed LAMMPS, and run LAMMPS inputs.

The PyPI wheel ``lammps[mpi]`` installs the ``lmp`` executable, ``liblammps.so`` and the C++
headers in the ``lammps`` Python package (``lammps/include/lammps``), MPICH's ``mpi.h`` with the
``mpich`` wheel; it lacks ``lammpsplugin.h`` and ``version.h``. :func:`build_plugin` therefore
declares the plug-in ABI itself (``src/lammpsplugin_abi.h``) and reads the numeric LAMMPS version
from ``lmp -h``; the plug-in compares it with the running LAMMPS when it is loaded.

Built plug-ins are cached under ``$XDG_CACHE_HOME/densecontact/lammps`` (``~/.cache`` by default),
one directory per LAMMPS version and hash of sources and compiler flags, written atomically.
"""

import datetime
import hashlib
import importlib.metadata
import importlib.util
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

from densecontact import __version__
from densecontact.io import atomic_write_json

SOURCES = Path(__file__).resolve().parent / "src"
PLUGIN_NAME = "densecontactplugin.so"
"""File name of the plug-in (ends in ``plugin.so``: LAMMPS_PLUGIN_PATH auto-loads it too)."""
DEFAULT_FLAGS = ("-O3", "-march=native", "-ffp-contract=off")
"""Optimisation flags; ``-ffp-contract=off`` keeps the arithmetic of dem_contact's kernels
(no fused multiply-adds), so both codes round alike."""


class LammpsError(RuntimeError):
    """LAMMPS stopped with an error (the ``ERROR`` lines of its output are the message)."""


@dataclass(frozen=True)
class Installation:
    """Where the installed LAMMPS and MPI live, and the LAMMPS version (YYYYMMDD)."""

    lmp: Path
    mpirun: Path
    include: Path
    mpi_include: Path
    mpi_library: Path
    version: int
    version_text: str


def _mpich_file(suffix):
    try:
        files = importlib.metadata.files("mpich") or []
    except importlib.metadata.PackageNotFoundError:
        files = []
    for entry in files:
        if str(entry).endswith(suffix):
            return Path(entry.locate()).resolve()
    return None


def _date_number(text):
    return int(datetime.datetime.strptime(text, "%d %b %Y").strftime("%Y%m%d"))


def installation():
    """Locate the installed LAMMPS (``pip install "lammps[mpi]"``); ``RuntimeError`` if absent."""
    spec = importlib.util.find_spec("lammps")
    if spec is None or not spec.submodule_search_locations:
        raise RuntimeError('LAMMPS is not installed: pip install "lammps[mpi]" (or the lammps extra: '
                           'pip install -e ".[lammps]")')
    package = Path(list(spec.submodule_search_locations)[0])
    include = package / "include" / "lammps"
    binaries = Path(sys.executable).parent
    lmp = binaries / "lmp" if (binaries / "lmp").exists() else shutil.which("lmp")
    mpirun = binaries / "mpirun" if (binaries / "mpirun").exists() else shutil.which("mpirun")
    mpi_header = _mpich_file("include/mpi.h") or Path(sys.prefix) / "include" / "mpi.h"
    mpi_library = _mpich_file("libmpi.so")
    missing = [name for name, path in (("lmp", lmp), ("mpirun", mpirun), ("LAMMPS headers", include / "pair.h"),
                                       ("mpi.h", mpi_header), ("libmpi.so", mpi_library))
               if path is None or not Path(path).exists()]
    if missing:
        raise RuntimeError(f"incomplete LAMMPS/MPI installation, missing {', '.join(missing)}: "
                           'pip install "lammps[mpi]"')
    banner = subprocess.run([str(lmp), "-h"], capture_output=True, text=True, check=False).stdout
    found = re.search(r"Simulator - (\d{1,2} \w{3} \d{4})", banner)
    if found is None:
        raise RuntimeError(f"could not read the LAMMPS version from '{lmp} -h'")
    return Installation(Path(lmp), Path(mpirun), include, Path(mpi_header).parent, Path(mpi_library).parent,
                        _date_number(found.group(1)), found.group(1))


def _sources():
    return sorted(SOURCES.glob("*.cpp")) + sorted(SOURCES.glob("*.h"))


def _compiler():
    compiler = os.environ.get("CXX") or shutil.which("g++") or shutil.which("c++")
    if compiler is None:
        raise RuntimeError("no C++ compiler found (set CXX or install g++)")
    return compiler


def _fingerprint(compiler, flags, version):
    digest = hashlib.sha1()
    for path in _sources():
        digest.update(path.name.encode())
        digest.update(path.read_bytes())
    digest.update(" ".join([compiler, *flags, str(version), __version__]).encode())
    return digest.hexdigest()[:12]


def default_directory():
    """The cache directory for built plug-ins."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache")
    return Path(base) / "densecontact" / "lammps"


def build_plugin(directory=None, *, flags=DEFAULT_FLAGS, lammps_version=None, force=False, verbose=False):
    """Compile the plug-in and return the path of ``densecontactplugin.so``.

    Parameters
    ----------
    directory : path, optional
        Where to put it; by default a cache directory keyed by the LAMMPS version and a hash of
        the sources and flags (reused when it exists).
    flags : sequence of str
        Compiler optimisation flags.
    lammps_version : int, optional
        Numeric LAMMPS version (YYYYMMDD) to build for; default the installed one. A plug-in built
        for another version is refused by the installed LAMMPS when loaded (the tests use this).
    force : bool
        Rebuild even if the plug-in exists.
    verbose : bool
        Print the compiler command.
    """
    lammps = installation()
    version = lammps.version if lammps_version is None else int(lammps_version)
    compiler = _compiler()
    fingerprint = _fingerprint(compiler, flags, version)
    directory = default_directory() / f"{version}-{fingerprint}" if directory is None else Path(directory)
    target = directory / PLUGIN_NAME
    record_path = directory / "build.json"
    if target.exists() and record_path.exists() and not force:
        if json.loads(record_path.read_text()).get("fingerprint") == fingerprint:
            return target
    directory.mkdir(parents=True, exist_ok=True)
    fd, partial = tempfile.mkstemp(dir=directory, prefix=".densecontact-", suffix=".so")
    os.close(fd)
    command = [compiler, *flags, "-std=c++17", "-fPIC", "-shared", "-DLAMMPS_SMALLBIG",
               f"-DDC_LAMMPS_VERSION={version}", f'-DDC_PLUGIN_VERSION="{__version__}"',
               f"-I{SOURCES}", f"-I{lammps.include}", f"-I{lammps.mpi_include}",
               *[str(path) for path in _sources() if path.suffix == ".cpp"],
               "-o", partial, f"-L{lammps.mpi_library}", "-lmpi", f"-Wl,-rpath,{lammps.mpi_library}"]
    if verbose:
        print(" ".join(command))
    result = subprocess.run(command, capture_output=True, text=True, check=False)
    if result.returncode != 0:
        os.unlink(partial)
        raise RuntimeError(f"building the LAMMPS plug-in failed:\n{' '.join(command)}\n{result.stderr}")
    os.replace(partial, target)
    atomic_write_json(record_path, {"fingerprint": fingerprint, "lammps_version": version,
                                    "installed_lammps": lammps.version_text, "compiler": compiler,
                                    "flags": list(flags), "dem_contact": __version__,
                                    "command": command})
    return target


def run_lammps(input_text, directory, ranks=1, timeout=None, name="in.lammps", log="log.lammps"):
    """Run the LAMMPS input ``input_text`` in ``directory`` on ``ranks`` MPI ranks.

    Writes the input ``directory/name`` and the log ``directory/log``; returns LAMMPS's screen
    output. Raises :class:`LammpsError` with LAMMPS's ``ERROR`` lines if it fails, and stops the
    whole process group (``mpirun``, ``lmp`` and its ranks) after ``timeout`` seconds.
    """
    lammps = installation()
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    (directory / name).write_text(input_text)
    command = [str(lammps.lmp), "-in", name, "-log", log, "-nocite"]
    if ranks > 1:
        command = [str(lammps.mpirun), "-np", str(int(ranks)), *command]
    process = subprocess.Popen(command, cwd=directory, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True, start_new_session=True)
    try:
        stdout, stderr = process.communicate(timeout=timeout)
    except BaseException:  # timeout or interrupt: no rank may outlive its caller
        os.killpg(process.pid, signal.SIGKILL)
        process.communicate()
        raise
    output = stdout + stderr
    errors = [line.strip() for line in output.splitlines() if "ERROR" in line]
    if process.returncode != 0 or errors:
        detail = "\n".join(errors) or output[-2000:]
        raise LammpsError(f"LAMMPS failed in {directory} (exit status {process.returncode}):\n{detail}")
    failed_load = [line.strip() for line in output.splitlines() if line.startswith("Open of file")]
    if failed_load:
        raise LammpsError("\n".join(failed_load))
    return output
