"""FEM curves for the validation: the committed reference dataset, and octant runs made on the spot.

The dataset (``validation/data/fem/``, written by ``validation/study_fem_dataset.py``) holds one
history CSV per case at its finest mesh level, ``convergence_<case>.csv`` with the Richardson
estimate at every ρ, and ``index.csv`` (case, mesh level n, wall time, command). Quick runs are
:mod:`fem_reference` scenes run into a directory of their own; a finished run is read back, an
unfinished one resumed (``Scene.run(resume=True)``), so an interrupted validation loses nothing.

A :class:`FemCurve` is what the comparisons need of one hydrostatic run: ρ = w/R_p0, the face
force F, the contact area A, R_eq, r̄ = w/R_eq and the current relative density D, all for the
x wall (the three walls agree to five digits in hydrostatic runs).

**The discrete particle.** The faceted octant mesh holds less volume than the sphere it
approximates, V_h0 = V_p0 (1 + ε_h) with ε_h = −8.4·10⁻³ (n = 6), −2.1·10⁻³ (n = 12),
−5.3·10⁻⁴ (n = 24). The FEM normalises volumes by V_h0, so its R_eq and r̄ are those of a
particle of initial radius R_h0 = R_p0 (1 + ε_h)^(1/3), and that particle fills the cell at a
wall position smaller by the same factor. Near full density this shifts the bulk branch
F ≈ 4r²κ(1 − 8r³/V_0) by 4r²κ|ε_h|, several percent of the force even at n = 24. A
:class:`FemCurve` therefore carries s = R_h0/R_p0, its ``r_bar`` and ``equivalent_radius`` are
those of the discrete particle (r̄ = w/(s R_eq,FEM), so that D = π/(6r̄³) holds), and a law
is compared with it as the law of a particle of radius R_h0: F = s² F_law(ρ/s)
(every law here scales as F = σy R² Φ(w/R)).
"""

import csv
import functools
import json
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from densecontact import io

from .cases import mesh_shell_divisions

DATA_DIR = Path(__file__).resolve().parent / "data" / "fem"
"""The committed FEM reference dataset."""


@dataclass(frozen=True)
class FemCurve:
    """One FEM hydrostatic loading curve (arrays over the history rows, t > 0 only).

    Attributes
    ----------
    rho, force, area, equivalent_radius, r_bar, density : ndarray
        ρ = w/R_p0, face force [N], contact area [m²], R_eq [m], r̄ = w/R_eq, D = V/(2w)³.
    radius_scale : float
        s = R_h0/R_p0 of the discrete particle (module docstring).
    source : str
        Where the curve comes from (``"dataset n=24"``, ``"quick run n=6"`` …).
    n : int
        Mesh level (inner-cube divisions).
    wall_time : float
        Wall time of the run [s] (NaN if unknown).
    history : dict
        The full history (every column of ``fem_reference.COLUMNS``).
    """

    rho: np.ndarray
    force: np.ndarray
    area: np.ndarray
    equivalent_radius: np.ndarray
    r_bar: np.ndarray
    density: np.ndarray
    radius_scale: float
    source: str
    n: int
    wall_time: float
    history: dict

    @classmethod
    def from_history(cls, history, source, n, wall_time=math.nan, radius_scale=None):
        """The curve of a history at mesh level ``n`` (``radius_scale`` default: that of the mesh)."""
        loaded = history["time"] > 0.0
        h = {k: np.asarray(v, dtype=np.float64)[loaded] for k, v in history.items()}
        s = discrete_radius_scale(n) if radius_scale is None else float(radius_scale)
        return cls(h["relative_position_x"], h["force_x"], h["area_x"], s * h["equivalent_radius"],
                   h["scaled_position_x"] / s, h["relative_density"], s, source, int(n),
                   float(wall_time), h)

    def window(self, low, high):
        """Boolean mask of the rows with low <= ρ <= high."""
        return (self.rho >= low - 1e-12) & (self.rho <= high + 1e-12)


@functools.lru_cache(maxsize=None)
def discrete_radius_scale(n):
    """s = R_h0/R_p0 = (V_h0/V_p0)^(1/3) of the octant mesh at level n (1 for n <= 0: unknown)."""
    if n <= 0:
        return 1.0
    from fem_reference import octant_mesh

    mesh = octant_mesh(radius=1.0, n=n, m=mesh_shell_divisions(n))
    return float(np.cbrt(8.0 * mesh.volume() / (4.0 * math.pi / 3.0)))


def read_csv_columns(path):
    """A CSV with a header row as a dict of float arrays (non-numeric cells become NaN)."""
    with open(path, newline="", encoding="utf-8") as handle:
        rows = list(csv.reader(handle))
    header, body = rows[0], rows[1:]

    def number(text):
        try:
            return float(text)
        except ValueError:
            return math.nan

    table = np.array([[number(v) for v in row] for row in body], dtype=np.float64).reshape(len(body), len(header))
    return {name: table[:, k].copy() for k, name in enumerate(header)}


def read_index(data_dir=DATA_DIR):
    """Rows of ``index.csv`` as dicts (case, n, file, wall_time_seconds, steps, command); [] if absent."""
    path = Path(data_dir) / "index.csv"
    if not path.exists():
        return []
    with open(path, newline="", encoding="utf-8") as handle:
        rows = list(csv.DictReader(handle))
    for row in rows:
        row["n"] = int(row["n"])
        row["wall_time_seconds"] = float(row["wall_time_seconds"])
    return rows


def dataset_curve(name, data_dir=DATA_DIR):
    """The dataset's curve for ``name`` (a case or triaxial file stem), or None if it has not landed."""
    path = Path(data_dir) / f"{name}.csv"
    if not path.exists():
        return None
    level = [row for row in read_index(data_dir) if row["case"] == name and row.get("file")]
    n = level[0]["n"] if level else -1
    wall = level[0]["wall_time_seconds"] if level else math.nan
    return FemCurve.from_history(read_csv_columns(path), f"dataset n={n}", n, wall)


def convergence(name, data_dir=DATA_DIR):
    """The Richardson table ``convergence_<name>.csv`` as a dict of arrays, or None."""
    path = Path(data_dir) / f"convergence_{name}.csv"
    return read_csv_columns(path) if path.exists() else None


def _finished(directory):
    outcome = Path(directory) / "outcome.json"
    return outcome.exists() and json.loads(outcome.read_text())["status"] == "finished"


def run_scene(scene, directory, frames=0):
    """Run ``scene`` into ``directory`` (read back if finished, resumed if interrupted).

    Returns ``(history, wall_time)``: the history dict and the run's wall time [s] from its
    ``outcome.json`` (the time spent computing, summed over resumptions). A finished run of
    another scene (say, another loading time) in ``directory`` is a ``ValueError``, not a result.
    """
    directory = Path(directory)
    if _finished(directory):
        if io.read_run_json(directory)["parameters"] != scene.record(frames):
            raise ValueError(f"directory={str(directory)!r} holds a finished run of another scene or options; "
                             "remove it or choose another work directory")
        history = io.read_history(directory)
    else:
        resume = (directory / "history.csv").exists()
        history = scene.run(out=directory, frames=frames, resume=resume, progress=False)
    outcome = json.loads((directory / "outcome.json").read_text())
    return history, float(outcome["wall_time_seconds"])


def quick_hydrostatic(case, n, directory, frames=0, outputs=220, to=0.78, loading_periods=None):
    """Run (or read back) the hydrostatic octant of ``case`` at mesh level ``n`` into ``directory``
    (over ``loading_periods`` T₁; default: the scene's 30)."""
    from fem_reference import Material, hydrostatic, octant_mesh

    material = Material(E=case.E, nu=case.nu, yield_stress=case.yield_stress)
    mesh = octant_mesh(radius=case.radius, n=n, m=mesh_shell_divisions(n))
    options = {} if loading_periods is None else {"loading_periods": loading_periods}
    scene = hydrostatic(material, mesh, to=to, outputs=outputs, **options)
    started = time.perf_counter()
    history, wall = run_scene(scene, directory, frames=frames)
    elapsed = time.perf_counter() - started
    return FemCurve.from_history(history, f"quick run n={n}", n, wall if wall > 0 else elapsed)


def quick_triaxial(case, rates, n, directory, to, outputs=220, loading_periods=None):
    """Run (or read back) a triaxial octant (wall ``rates``) of ``case`` at level ``n``; the history
    (over ``loading_periods`` T₁; default: the scene's 30)."""
    from fem_reference import Material, octant_mesh, triaxial

    material = Material(E=case.E, nu=case.nu, yield_stress=case.yield_stress)
    mesh = octant_mesh(radius=case.radius, n=n, m=mesh_shell_divisions(n))
    options = {} if loading_periods is None else {"loading_periods": loading_periods}
    return run_scene(triaxial(material, mesh, rates, to=to, outputs=outputs, **options), directory)[0]
