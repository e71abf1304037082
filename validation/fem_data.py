"""FEM curves for the validation: the committed reference dataset, and octant runs made on the spot.

The dataset (``validation/data/fem/``, written by ``validation/studies/study_fem_dataset.py``)
holds one history CSV per case at its finest mesh level, ``convergence_<case>.csv`` with the
Richardson estimate at every ρ, and ``index.csv`` (case, mesh level n, wall time, command). This
module reads it and holds what defines it: its mesh levels and loading times (``LEVELS``,
``LOADING_PERIODS``, ``RATE_PERIODS``, ``CLOSED_DIE_FACTOR``), the Richardson estimator
(:func:`richardson`), the loading-rate band (:func:`rate_error`, :func:`rate_columns`) and the
CSV format (:func:`read_csv_columns`, :func:`write_csv`). Quick runs are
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
from scipy.ndimage import maximum_filter1d
from scipy.optimize import brentq

from densecontact import checks, io

from .cases import mesh_shell_divisions

DATA_DIR = Path(__file__).resolve().parent / "data" / "fem"
"""The committed FEM reference dataset."""

LEVELS = (12, 16, 24)
"""Mesh levels n of the dataset's hydrostatic runs (m = round(2n/3))."""
RIGID_PLASTIC = "rigid_plastic_hydrostatic_nu0.30_sy10"
"""The E/σy = 1000 hydrostatic case, run at every level of ``LEVELS`` like the eight cases: its
hourglass energy is a larger share (8–15 % of the internal energy at n = 24), so its mesh error
must be measured too."""
LOADING_PERIODS = 480
"""Loading time [T₁] of every run of the dataset but the closed die (``CLOSED_DIE_FACTOR``): from
480 T₁ on, doubling it changes the wall force by less than 0.5 % for every hydrostatic case at
n = 12 (``validation/studies/study_fem_rate.py``, table in the data README)."""
RATE_PERIODS = 2 * LOADING_PERIODS
"""Loading time [T₁] of the slow n = 12 run of each hydrostatic case, which measures the rate error."""
CLOSED_DIE_FACTOR = 2
"""The closed die is loaded over ``CLOSED_DIE_FACTOR`` × ``LOADING_PERIODS`` (its wall travels
0.40 R_p0, the hydrostatic walls 0.22 R_p0): from 480 to 960 T₁ its wall force still changes by
0.55 % at one row, from 960 to 1920 T₁ by at most 0.20 % (median 0.03 %; ``python -m
validation.studies.study_fem_rate --n 16 --cases 0.3:100e6 --rates 1,0,0 --to 0.6 --periods
480,960,1920``)."""

RATE_LEVEL = 12
RATE_BAND_ROWS = 5
"""Rows (Δρ ≈ 0.001 apart) of the running maximum that widens the loading-rate error to a band:
the pore-closure knee and the first contacts sit within one row of each other at n = 12, 16, 24."""
RATE_SAFETY = 2.0
"""Factor on the n = 12 band for the finer mesh levels, whose loading-rate change is larger in places.
At n = 16 (``python validation/studies/study_fem_rate.py --n 16 --cases NU:SY --periods 30,480
--correct-from 12``, all eight cases; table in the data README) the change from 30 to 480 T₁
leaves the undoubled n = 12 band at 12–24 % of the rows, by up to 0.75 %, and twice the band at
one row in two cases (at most 0.44 %) and at 6 % of the rows of ν = 0.49, σy = 200 MPa (at most
0.12 %); at n = 24 (``--n 24``) twice the band covers every row but 2 % of the rows of ν = 0.45,
σy = 100 MPa (at most 0.27 %) and 6 % of those of both ν = 0.49 cases (at most 0.40 %). The
dataset's band (:func:`rate_columns`) also carries :func:`rate_extrapolation`."""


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


def dataset_histories(data_dir=None, kind="lattice"):
    """The dataset's FEM histories of one kind, as the row builders take them:
    ``{name: (history, "dataset n=N", s)}`` for every file ``index.csv`` lists (s = R_h0/R_p0 of
    level N). ``kind="lattice"``: the lattice dies, named by their stems
    (``lattice_bcc_nu0.30_sy100``) for :mod:`validation.lattice_comparison` and
    ``validation.mdr.lattice_rows``; ``kind="triaxial"``: the simple-cubic cell's triaxial paths,
    named by their paths (``closed_die``, ``plates_1-1-0`` …) for ``validation.mdr.path_rows``.
    Unlike :func:`dataset_curve` this reads any walls (an fcc history has no x wall). Empty if
    there are none."""
    kind = checks.choice("kind", kind, ("lattice", "triaxial"))
    data_dir = Path(DATA_DIR if data_dir is None else data_dir)
    out = {}
    for row in read_index(data_dir):
        stem = row["case"]
        if not row.get("file") or not stem.startswith(f"{kind}_") or not (data_dir / row["file"]).exists():
            continue
        name = stem if kind == "lattice" else stem[len("triaxial_"):].rsplit("_nu", 1)[0]
        out[name] = (read_csv_columns(data_dir / row["file"]), f"dataset n={row['n']}", discrete_radius_scale(row["n"]))
    return out


def convergence(name, data_dir=DATA_DIR):
    """The Richardson table ``convergence_<name>.csv`` as a dict of arrays, or None."""
    path = Path(data_dir) / f"convergence_{name}.csv"
    return read_csv_columns(path) if path.exists() else None


def finished(directory):
    """Whether ``directory`` holds a run that finished (its ``outcome.json`` says so)."""
    outcome = Path(directory) / "outcome.json"
    return outcome.exists() and json.loads(outcome.read_text())["status"] == "finished"


def run_scene(scene, directory, frames=0):
    """Run ``scene`` into ``directory`` (read back if finished, resumed if interrupted).

    Returns ``(history, wall_time)``: the history dict and the run's wall time [s] from its
    ``outcome.json`` (the time spent computing, summed over resumptions). A finished run of
    another scene (say, another loading time) in ``directory`` is a ``ValueError``, not a result.
    """
    directory = Path(directory)
    if finished(directory):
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


def slow_case(case, periods=RATE_PERIODS):
    """Name of the slow run (over ``periods`` T₁) of a hydrostatic case."""
    return f"{case}_P{periods:g}"


def observed_order(f1, f2, f3, h=(1 / 12, 1 / 16, 1 / 24)):
    """Order p ∈ [0.5, 6] of f(h) = f* + C h^p through three levels, else NaN (not monotone, or
    not in the asymptotic range)."""
    e21, e32 = f2 - f1, f3 - f2
    if e32 == 0.0 or e21 / e32 <= 0.0:
        return math.nan
    ratio = e21 / e32

    def residual(p):
        return (h[0] ** p - h[1] ** p) / (h[1] ** p - h[2] ** p) - ratio

    try:  # orders outside [0.5, 6] say the levels are not in the asymptotic range
        return brentq(residual, 0.5, 6.0)
    except ValueError:
        return math.nan


def richardson(f1, f2, f3, h=(1 / 12, 1 / 16, 1 / 24)):
    """(f*, p, |f3 − f*|/|f*|); where p is undefined, f* = f3 and the error is 2|f3 − f2|/|f3| (p = 1)."""
    p = observed_order(f1, f2, f3, h)
    if math.isnan(p):
        return f3, p, 2.0 * abs(f3 - f2) / abs(f3) if f3 else math.nan
    extrapolated = f3 + (f3 - f2) * h[2] ** p / (h[1] ** p - h[2] ** p)
    return extrapolated, p, abs(f3 - extrapolated) / abs(extrapolated)


def at_positions(rho, positions, values):
    """``values`` of a run whose walls sit at ``positions`` (ρ, falling with time), linearly
    interpolated at ``rho``."""
    return np.interp(rho, positions[::-1], values[::-1])


def relative_change(force, reference):
    """|F − F_ref|/F_ref; 0 where both are 0, inf where only F_ref is."""
    return change_over(np.abs(force - reference), reference)


def change_over(change, scale):
    """change / scale for a scale >= 0: 0 where both are 0, inf where only the scale is."""
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(scale > 0.0, change / scale, np.where(change == 0.0, 0.0, np.inf))


def rate_extrapolation(periods, slow_periods):
    """Factor from the change between loading times P < Q to the rate error of the faster run.

    For a change first order in the loading rate, F(P) = F_∞ + C/P, the error of the faster run is
    F(P) − F_∞ = Q/(Q − P) · (F(P) − F(Q)): 2 for a doubling, 16/15 for 30 against 480 T₁.
    """
    if not slow_periods > periods > 0:
        raise ValueError(f"slow_periods must exceed periods > 0, got periods={periods!r}, slow_periods={slow_periods!r}")
    return slow_periods / (slow_periods - periods)


RATE_BAND_FACTOR = RATE_SAFETY * rate_extrapolation(LOADING_PERIODS, RATE_PERIODS)
"""Factor of the dataset's loading-rate band on the widened n = 12 change (:func:`rate_columns`)."""


def rate_error(rho, force, slow_rho, slow_force, window=RATE_BAND_ROWS, safety=RATE_SAFETY):
    """Loading-rate change of a force curve: ``safety`` × |F − F_slow|/F_slow, widened to a band.

    The slow run's force is interpolated linearly at the rows ``rho`` (its rows sit at other
    ρ, because the 2 T₁ ramp-up is a different share of its loading), and the relative
    difference at each row is replaced by its largest value within ``window`` rows around it,
    so that the band also covers a mesh level whose steep parts (the first contacts, the
    pore-closure knee) sit a row or two away; ``safety`` covers the larger rate error of the
    finer levels (``RATE_SAFETY``); :func:`rate_columns` also extrapolates it to infinitely slow
    loading. 0 where both forces are 0.

    Parameters
    ----------
    rho, force : ndarray
        ρ = w/R_p0 (decreasing) and the face force [N] of the faster run.
    slow_rho, slow_force : ndarray
        The same of the slow run (``RATE_PERIODS``).
    window : int
        Rows of the running maximum (odd).
    safety : float
        Factor on the band, >= 1.
    """
    change = relative_change(force, at_positions(rho, slow_rho, slow_force))
    return safety * maximum_filter1d(change, size=window, mode="nearest")


def rate_columns(rho, force, slow_rho, slow_force, periods=LOADING_PERIODS, slow_periods=RATE_PERIODS):
    """The loading-rate columns of ``convergence_<case>.csv`` at the rows ``rho``: the slow run's
    force ``force_x_n12_P960`` and ``force_x_rate_error``, the loading-rate error of ``force``
    (loaded over ``periods`` T₁): :func:`rate_error` against the run over ``slow_periods`` T₁
    with the safety factor ``RATE_SAFETY`` × :func:`rate_extrapolation`."""
    safety = RATE_SAFETY * rate_extrapolation(periods, slow_periods)
    return {f"force_x_n{RATE_LEVEL}_P{slow_periods:g}": at_positions(rho, slow_rho, slow_force),
            "force_x_rate_error": rate_error(rho, force, slow_rho, slow_force, safety=safety)}


def write_csv(path, columns):
    """A dict of equal-length columns as a CSV with nine significant digits, the dataset's format
    (:func:`read_csv_columns` reads it back)."""
    names = list(columns)
    with open(path, "w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        writer.writerow(names)
        for row in zip(*(columns[name] for name in names)):
            writer.writerow([f"{v:.9g}" for v in row])


def triaxial_loading_periods(name, periods=LOADING_PERIODS):
    """Loading time [T₁] of the triaxial path ``name`` (a key of ``validation.cases.TRIAXIAL_PATHS``) in a dataset loaded
    over ``periods`` T₁: ``CLOSED_DIE_FACTOR`` × ``periods`` for the closed die."""
    return CLOSED_DIE_FACTOR * periods if name == "closed_die" else periods
