"""Lattice dies: the laws against the FEM particle in its BCC or FCC Voronoi cell (issue 21).

Under isotropic compression of a cubic lattice every contact plane is a mirror plane, so one
particle in its Voronoi cell is the exact many-contact problem (``fem_reference.lattice``). The
FEM octant holds one wall per family of planes and reports the force on one full face of each
(``force_111``, ``force_x`` … for BCC, ``force_110`` … for FCC). The laws see the whole cell:

- **local** (every law of the hydrostatic comparison, calibrated there; what a tabulated engine
  does): each face on its own, F_k = F_law(d_k); a BCC {100} face carries nothing until it
  reaches the particle's initial radius;
- the **particle-state law** (:class:`dem_contact.ParticleStateLaw`, docs/model.md §9.5): all the
  cell's planes together, 8 {111} + 6 {100} (BCC) or 12 {110} (FCC), as ``cell_forces`` takes them.

Both are evaluated for the FEM's discrete particle (radius s R_p0, :func:`validation.fem_data.discrete_radius_scale`)
and with their shipped calibration: every lattice case is held out. Errors |F_law/F_FEM − 1| per
face family over the rows where the nearest-neighbour walls are at ρ ≤ 0.98 and the FEM face force
exceeds 1 % of its largest value; the same above D = 0.9.
"""

import math
from dataclasses import dataclass
from itertools import product
from pathlib import Path

import numpy as np

from dem_contact import ParticleStateLaw

from .candidates import DEFAULT_LAW
from .cases import RADIUS, Case
from .fem_data import DATA_DIR, convergence
from .hydrostatic_comparison import write_csv
from .plotting import pyplot, save

WINDOW_HIGH = 0.98
"""Rows count once the nearest-neighbour walls are at ρ ≤ this (as the hydrostatic window's top)."""
FORCE_FLOOR = 0.01
"""... and the FEM face force exceeds this fraction of its largest value."""
DENSE = 0.9
"""The high-density subset: rows with the FEM's relative density D above this."""
LAWS = (DEFAULT_LAW, "Model A+G", "Model A+G (α=3, β=1)", "Storåkers", "Thornton–Ning", "Truncated geometry")
"""The laws evaluated face by face (with their calibration on the hydrostatic training cases)."""
STATE = "Particle-state law"
"""Row label of :class:`dem_contact.ParticleStateLaw` with its shipped calibration."""


def _unit(vectors):
    vectors = np.asarray(vectors, dtype=np.float64)
    return vectors / np.linalg.norm(vectors, axis=1)[:, None]


def _signed(base):
    """The distinct sign variants of the integer vector ``base`` (zeros keep their sign)."""
    out = []
    for signs in product((1, -1), repeat=3):
        v = tuple(s * b for s, b in zip(signs, base))
        if v not in out:
            out.append(v)
    return out


@dataclass(frozen=True)
class CellPlanes:
    """All the contact planes of one lattice's Voronoi cell, grouped by the FEM wall that stands for them.

    Attributes
    ----------
    normals : ndarray (k, 3)
        Unit outward normals of the full cell's planes.
    walls : tuple of str
        Per plane, the FEM wall (history column suffix) of its family; its distance is that wall's.
    representative : dict
        FEM wall -> index of the plane whose law force is compared with it (the one in the octant).
    """

    normals: np.ndarray
    walls: tuple
    representative: dict

    def distances(self, history, row):
        """Plane distances [m] at history ``row``: each plane at its FEM wall's position."""
        return np.array([history[f"wall_position_{w}"][row] for w in self.walls])


def cell_planes(kind):
    """The :class:`CellPlanes` of ``"bcc"`` (8 {111} + 6 {100}) or ``"fcc"`` (12 {110})."""
    if kind == "bcc":
        families = [((1, 1, 1), "111"), ((1, 0, 0), "x"), ((0, 1, 0), "y"), ((0, 0, 1), "z")]
    elif kind == "fcc":
        families = [((1, 1, 0), "110"), ((1, 0, 1), "101"), ((0, 1, 1), "011")]
    else:
        raise ValueError(f"kind must be 'bcc' or 'fcc', got {kind!r}")
    vectors, walls, representative = [], [], {}
    for base, wall in families:
        representative[wall] = len(vectors)  # the all-positive variant comes first
        for v in _signed(base):
            vectors.append(v)
            walls.append(wall)
    return CellPlanes(_unit(vectors), tuple(walls), representative)


def lattice_kind(history_or_name):
    """``"bcc"`` or ``"fcc"`` from a case name (``lattice_bcc_…``) or a history's wall columns."""
    if isinstance(history_or_name, str):
        for kind in ("bcc", "fcc"):
            if f"lattice_{kind}" in history_or_name:
                return kind
        raise ValueError(f"not a lattice case name: {history_or_name!r}")
    if "force_111" in history_or_name:
        return "bcc"
    if "force_110" in history_or_name:
        return "fcc"
    raise ValueError("the history has neither force_111 (bcc) nor force_110 (fcc)")


def state_forces(law, history, kind, radius, rows=None):
    """Per FEM wall, the particle-state law's face force [N] along the history (all cell planes at once)."""
    planes = cell_planes(kind)
    rows = np.arange(len(history["time"])) if rows is None else rows
    out = {w: np.empty(len(rows)) for w in planes.representative}
    for k, i in enumerate(rows):
        force = law.cell_forces(planes.normals, planes.distances(history, i), radius)["force"]
        for wall, index in planes.representative.items():
            out[wall][k] = force[index]
    return out


def local_forces(law, history, kind, rows=None):
    """Per FEM wall, the stateless law's face force [N]: each face at its own distance."""
    rows = np.arange(len(history["time"])) if rows is None else rows
    return {w: np.asarray(law.wall_force(history[f"wall_position_{w}"][rows]), dtype=np.float64)
            for w in cell_planes(kind).representative}


def predictions(history, case, calibrations, kind=None):
    """Dict law label -> {wall: forces (rows,)} along the FEM history.

    ``case`` is the material with the discrete particle's radius s R_p0 (a :class:`validation.cases.Case`);
    ``calibrations`` maps a candidate's name to its calibration (``.parameters``), as the hydrostatic
    comparison found them; every one of :data:`LAWS` is evaluated locally, then the particle-state law.
    """
    from .candidates import candidate

    kind = lattice_kind(history) if kind is None else kind
    out = {}
    for name in LAWS:
        parameters = calibrations[name].parameters if name in calibrations else None
        out[f"{name}, local"] = local_forces(candidate(name).law(case, parameters), history, kind)
    law = ParticleStateLaw(case.E, case.nu, case.yield_stress, case.radius)
    out[STATE] = state_forces(law, history, kind, case.radius)
    return out


def lead_wall(kind):
    """The nearest-neighbour wall of the lattice's octant (``"111"``, ``"110"``)."""
    return {"bcc": "111", "fcc": "110"}[kind]


def used_rows(history, wall, kind, dense=False):
    """Rows of ``history`` inside the window (module docstring) with face ``wall`` loaded."""
    rho = history[f"relative_position_{lead_wall(kind)}"]
    force = history[f"force_{wall}"]
    use = (history["time"] > 0.0) & (rho <= WINDOW_HIGH + 1e-12) & (force > FORCE_FLOOR * force.max())
    if dense:
        use &= history["relative_density"] > DENSE
    return use


def error_rows(case_name, history, case, calibrations, source, extra=None):
    """One row per law and face family: median and max |F_law/F_FEM − 1|, in the window and above D = 0.9.

    ``extra`` adds more law predictions ({label: {wall: forces}}, e.g. LAMMPS's MDR model).
    """
    kind = lattice_kind(case_name)
    laws = predictions(history, case, calibrations, kind)
    laws.update(extra or {})
    rows = []
    for label, forces in laws.items():
        for wall, values in forces.items():
            fem = history[f"force_{wall}"]
            row = {"case": case_name, "wall": wall, "law": label, "fem_source": source}
            for suffix, dense in (("", False), ("_dense", True)):
                use = used_rows(history, wall, kind, dense)
                errors = np.abs(values[use] / fem[use] - 1.0) if np.any(use) else np.array([math.nan])
                row[f"rows{suffix}"] = int(use.sum())
                row[f"median{suffix}"] = float(np.median(errors))
                row[f"max{suffix}"] = float(np.max(errors))
            row["fem_force_end"] = float(fem[-1])
            row["law_force_end"] = float(values[-1])
            rows.append(row)
    return rows


def case_of(case_name, radius_scale=1.0):
    """The material of a lattice case name (``lattice_bcc_nu0.30_sy100``) for a particle of radius s R_p0."""
    try:
        nu = float(case_name.split("_nu")[1].split("_")[0])
        yield_stress = float(case_name.split("_sy")[1].split("_")[0]) * 1e6
    except (IndexError, ValueError):
        raise ValueError(f"case_name must look like lattice_<kind>_nu<ν>_sy<σy in MPa>, got {case_name!r}") from None
    return Case(nu, yield_stress, radius=radius_scale * RADIUS)


def fem_uncertainty(name, history, data_dir=None):
    """({wall: per-row relative uncertainty of the FEM face force}, what it holds) of a dataset
    case: the difference between its two mesh levels plus the loading-rate error of its lead face,
    where each was run (``convergence_<name>.csv``, written by ``validation.studies.study_fem_lattice
    add``); what it holds is "levels", "rate" or "levels + rate". ({}, "") if the case has no such
    table or its rows are not the history's."""
    table = convergence(name, DATA_DIR if data_dir is None else data_dir)
    if table is None or len(table["nominal_relative_density"]) != len(history["time"]):
        return {}, ""
    rate = next((values for column, values in table.items() if column.endswith("_rate_error")), None)
    levels = {column[len("force_"):-len("_difference")]: values
              for column, values in table.items() if column.startswith("force_") and column.endswith("_difference")}
    walls = levels or {column[len("force_"):]: 0.0 for column in history if column.startswith("force_")}
    kind = " + ".join(part for part, there in (("levels", levels), ("rate", rate is not None)) if there)
    return {wall: values + (0.0 if rate is None else rate) for wall, values in walls.items()}, kind


def comparison_rows(histories, calibrations, extra=None):
    """Error rows of every law on every lattice case.

    ``histories``: {case name: (history, source, s)}, s = R_h0/R_p0 of the discrete particle (the
    dataset's lattice cases, :func:`validation.fem_data.dataset_histories`);
    ``extra``: {case name: {label: {wall: forces}}}, more laws per case (LAMMPS's MDR model).
    """
    rows = []
    for name, (history, source, scale) in histories.items():
        case = case_of(name, scale)
        uncertainty, kind = fem_uncertainty(name, history)
        for row in error_rows(name, history, case, calibrations, source, (extra or {}).get(name)):
            band = uncertainty.get(row["wall"])
            row["fem_uncertainty_kind"] = kind
            use = used_rows(history, row["wall"], lattice_kind(name))
            row["fem_uncertainty"] = float(np.nanmedian(band[use])) if band is not None and use.any() else math.nan
            row["fem_uncertainty_max"] = float(np.nanmax(band[use])) if band is not None and use.any() else math.nan
            rows.append(row)
    return rows


FAMILIES = {"bcc": ("111", "x"), "fcc": ("110",)}
"""One FEM wall per family of equivalent faces (the others are equal by symmetry)."""
LINES = {STATE: ("-", 1.8), f"{DEFAULT_LAW}, local": ("--", 1.1)}
"""Laws drawn in :func:`plot` (line style, width); the MDR rows are drawn dotted."""


def plot(histories, calibrations, path, extra=None):
    """Per case: the FEM face forces and the laws' against the nearest-neighbour walls' ρ."""
    plt = pyplot()
    count = max(1, len(histories))
    columns = min(4, count)
    figure, axes = plt.subplots((count + columns - 1) // columns, columns, figsize=(4.6 * columns, 3.9 * ((count + columns - 1) // columns)),
                                squeeze=False)
    colours = ("k", "#1f77b4", "#d62728", "#2ca02c")
    for axis, (name, (history, source, scale)) in zip(axes.flat, histories.items()):
        kind = lattice_kind(name)
        rho = history[f"relative_position_{lead_wall(kind)}"]
        laws = predictions(history, case_of(name, scale), calibrations, kind)
        laws.update((extra or {}).get(name, {}))
        walls = FAMILIES[kind]
        for colour, wall in zip(colours, walls):
            axis.plot(rho, history[f"force_{wall}"], color=colour, lw=3.0, alpha=0.4, label=f"FEM F_{wall}")
            for label, forces in laws.items():
                style = LINES.get(label, (":", 1.2) if label.startswith("MDR") else None)
                if style is not None:
                    axis.plot(rho, forces[wall], color=colour, ls=style[0], lw=style[1],
                              label=label if wall == walls[0] else None)
        axis.set(yscale="log", ylim=(0.5, None), xlabel=f"ρ_{lead_wall(kind)} = d_nn/R_p0", ylabel="F [N]",
                 title=f"{name.replace('lattice_', '').replace('_', ' ')}, {source}")
        axis.set_xlim(1.0, rho.min())
    for axis in list(axes.flat)[count:]:
        axis.set_visible(False)
    axes.flat[0].legend(fontsize=6.5, loc="upper left")
    return save(figure, path)


def compare(histories, calibrations, out_dir, extra=None):
    """Run the lattice comparison; write ``lattice_errors.csv`` and ``lattice_forces.png``.

    Returns ``(rows, figure path or None, {case: source})``.
    """
    rows = comparison_rows(histories, calibrations, extra)
    write_csv(Path(out_dir) / "lattice_errors.csv", rows)
    figure = plot(histories, calibrations, Path(out_dir) / "lattice_forces.png", extra) if histories else None
    return rows, figure, {name: entry[1] for name, entry in histories.items()}
