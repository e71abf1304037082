"""The layout the tree promises: the validation library never imports a study or a benchmark, and
the engine packages never import the validation at all.

Every ``import`` and ``from … import`` statement is read from the source (module level and inside
functions alike, so a lazy import counts), relative imports resolved against the module's package.
"""

import ast
import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
ENGINES = ("densecontact", "fem_reference", "dem_contact", "dem_mini")
SCRIPTS = ("validation.studies", "validation.benchmarks")


def module_name(path):
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imported_modules(path):
    """Absolute names of every module ``path`` imports (``from a import b`` yields ``a`` and ``a.b``)."""
    name = module_name(path)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        if isinstance(node, ast.Import):
            yield from (alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module
            yield module
            yield from (f"{module}.{alias.name}" for alias in node.names)
        elif isinstance(node, ast.Call) and getattr(node.func, "attr", getattr(node.func, "id", "")) in (
                "import_module", "__import__"):
            yield "<dynamic import>"


def library_modules():
    scripts = [ROOT / Path(*name.split(".")) for name in SCRIPTS]
    return sorted(p for p in (ROOT / "validation").rglob("*.py")
                  if not any(p.is_relative_to(s) for s in scripts))


def test_the_walk_sees_relative_lazy_and_aliased_imports(tmp_path, monkeypatch):
    """The checker itself, on a module that hides its imports in every way it knows."""
    package = tmp_path / "validation"
    package.mkdir()
    source = package / "probe.py"
    source.write_text("from .studies import study_x\n"
                      "def f():\n    from . import benchmarks\n    import validation.studies.y as z\n")
    monkeypatch.setitem(globals(), "ROOT", tmp_path)
    found = set(imported_modules(source))
    assert {"validation.studies.study_x", "validation.benchmarks", "validation.studies.y"} <= found


@pytest.mark.parametrize("path", library_modules(), ids=lambda p: str(p.relative_to(ROOT)))
def test_the_validation_library_imports_no_study_and_no_benchmark(path):
    offending = [m for m in imported_modules(path)
                 if m == "<dynamic import>" or any(m == s or m.startswith(s + ".") for s in SCRIPTS)]
    assert not offending, f"{path.relative_to(ROOT)} imports {offending}"


def test_the_library_is_what_the_main_job_runs_on():
    """Sanity of the split: the pipeline's stages are library modules, and every study and
    benchmark sits in its folder (a new top-level ``study_*``/``bench_*`` file is misplaced)."""
    library = {module_name(p) for p in library_modules()}
    assert {"validation.pipeline", "validation.fem_data", "validation.hydrostatic_comparison",
            "validation.error_vs_cost", "validation.stability_matrix", "validation.report"} <= library
    misplaced = [p.name for p in (ROOT / "validation").glob("*.py") if p.name.startswith(("study_", "bench_"))]
    assert not misplaced


@pytest.mark.parametrize("package", ENGINES)
def test_the_engine_packages_never_import_the_validation(package):
    offending = {str(p.relative_to(ROOT)): m for p in (ROOT / package).rglob("*.py")
                 for m in imported_modules(p) if m == "validation" or m.startswith("validation.")}
    assert not offending


MACHINE_ROOTS = ("work", "tmp", "root", "home", "Users", "opt", "mnt", "scratch", "srv", "/".join(("var", "tmp")), "/".join(("usr", "local")))
"""First directories of absolute paths that only exist on one machine (joined so that this file names none)."""
MACHINE_PATH = re.compile(
    r"(?<![\w:/.~$-])/(?:" + "|".join(MACHINE_ROOTS) + r")/"  # absolute paths of one machine
    r"|(?<![\w.])/[\w./-]*\bvenv/bin\b"  # an absolute virtual environment
    r"|\bflock\b"  # a lock file of one machine's benchmark queue
    r"|\b[A-Z]:\\[\w\\]")  # a Windows drive
"""What only exists on one machine. Home-relative caches (``~/.cache``, ``$XDG_CACHE_HOME``), the
OS temporary directory asked for at run time (``tempfile``) and an ``env`` shebang are portable."""


def tracked_text_files():
    """(name, text) of every file git tracks or would track (not ignored), binaries skipped."""
    try:
        listed = subprocess.run(["git", "-C", str(ROOT), "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
                                capture_output=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout: the tracked files are unknown")
    for name in listed.decode().split("\0"):
        path = ROOT / name
        if name and path.is_file() and path != Path(__file__).resolve():
            data = path.read_bytes()
            if b"\0" not in data:  # not a binary (PNG)
                yield name, data.decode("utf-8", errors="replace")


def test_the_machine_path_pattern_catches_what_it_should():
    caught = ["--out /" + "work/runs/fem480/a", "default=\"/" + "tmp/fem_bench\"", "/" + "home/user/x",
              "/" + "opt/venv/bin/python", "fl" + "ock x.lock python", "C:\\" + "Users"]
    portable = ["#!/" + "usr/bin/env bash", "~/.cache/densecontact", "$HOME/.cache", ".venv/bin/python -m pytest",
                "runs/fem480/a", "https://example.org/" + "home/page", "tempfile.gettempdir()"]
    assert all(MACHINE_PATH.search(text) for text in caught)
    assert not any(MACHINE_PATH.search(text) for text in portable)


def test_no_tracked_file_names_a_machine_path():
    """Code, data (index.csv commands), docs and README: run directories are repo-relative."""
    found = [f"{name}:{text.count(chr(10), 0, m.start()) + 1}: {m.group(0)}"
             for name, text in tracked_text_files() for m in MACHINE_PATH.finditer(text)]
    assert not found, "\n".join(found)


def test_no_merge_conflict_markers_are_committed():
    marked = [f"{name}:{number}" for name, text in tracked_text_files()
              for number, line in enumerate(text.splitlines(), start=1) if line.startswith(("<<<<<<< ", ">>>>>>> "))]
    assert not marked, marked
