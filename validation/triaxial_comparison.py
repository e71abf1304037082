"""Triaxial comparison: does the hydrostatic law carry over to walls moving at different rates?

The FEM paths (ν = 0.3, σy = 100 MPa; walls at rates 1:0:0 closed die, 1:0.5:0.5 and 1:1:0.5)
are compared with two ways a DEM engine would use the calibrated law:

- **local** (``variant="hydrostatic"``, what a tabulated engine does): each contact is the
  hydrostatic cell at its own plane distance, F_k = F_law(w_k);
- **particle** (``variant="particle"``, Option L with one R_eq per particle): each face carries
  R_eq² σy f(w_k/R_eq) with the particle's R_eq solved from its virial,
  4π R_p0³ J p(J) = Σ_faces F_k w_k, J = (R_eq/R_p0)³ (docs/model.md (M-35), (M-36)), by bisection (the left side
  grows and the right side falls as R_eq decreases).

Both see only each contact's own distance: a wall that has not reached the particle's initial
radius carries no force, whatever the other walls do. The FEM particle, squeezed along x, bulges
against walls held at ρ = 1 (closed die). ``triaxial_errors.csv`` lists per path and wall the
median and maximum of |F_law/F_FEM − 1| over the rows where the fastest wall is in
ρ ∈ [0.78, 0.98] (closed die: [0.6, 0.98]) and the FEM wall force exceeds 1 % of its largest value.
"""

from pathlib import Path

import numpy as np

from dem_contact import bulk, hydrostatic

from .candidates import DEFAULT_LAW
from .cases import (NEW_TRIAXIAL_PATHS, TRIAXIAL_CASE, TRIAXIAL_PATHS, Case, triaxial_case_name,
                    triaxial_final_position)
from .fem_data import DATA_DIR, dataset_curve, dataset_histories, discrete_radius_scale, quick_triaxial
from .state_law import TRAINING_PATH
from .hydrostatic_comparison import write_csv
from .plotting import pyplot, save

AXES = "xyz"


def window(path):
    """ρ window of the fastest wall on ``path``: [its final ρ, 0.98]."""
    return (triaxial_final_position(path), 0.98)


def master_curve_of(name, parameters, case=TRIAXIAL_CASE):
    """f(r̄) = F̄/σy of the Frenning candidate ``name`` with ``parameters``, vectorised in r̄."""
    from .candidates import candidate

    options = candidate(name).law(case, parameters).pressure_options

    def curve(r_bar):
        return hydrostatic.scaled_force(np.maximum(r_bar, hydrostatic.R_BAR_FULL_DENSITY), **options)

    return curve


def particle_forces(master_curve, walls, case=TRIAXIAL_CASE, iterations=80):
    """Face forces [N] (rows, 3) of one particle with its own R_eq between walls ``walls`` (rows, 3) [m].

    Bisection on R_eq/R_p0 ∈ [J_min^(1/3), 1] of 4π R_p0³ J p(J) = Σ_k 2 F_k w_k (two faces per axis).
    """
    walls = np.atleast_2d(np.asarray(walls, dtype=np.float64))
    radius, sigma = case.radius, case.yield_stress
    kappa = case.bulk_modulus

    def faces(ratio):
        req = ratio[:, None] * radius
        r_bar = walls / req
        force = np.where(r_bar < 1.0, sigma * req**2 * master_curve(np.minimum(r_bar, 1.0)), 0.0)
        return force

    def excess(ratio):  # grows as the ratio falls
        J = ratio**3
        virial = 2.0 * np.sum(faces(ratio) * walls, axis=1)
        return 4.0 * np.pi * radius**3 * bulk.kirchhoff_pressure(J, kappa) - virial

    low = np.full(walls.shape[0], np.cbrt(0.5))
    high = np.ones(walls.shape[0])
    for _ in range(iterations):
        mid = 0.5 * (low + high)
        positive = excess(mid) >= 0.0
        low = np.where(positive, mid, low)
        high = np.where(positive, high, mid)
    return faces(0.5 * (low + high))


def local_forces(law, walls):
    """Face forces [N] (rows, 3) of the stateless law: each wall on its own."""
    walls = np.atleast_2d(walls)
    return np.stack([law.wall_force(walls[:, k]) for k in range(3)], axis=1)


def path_histories(data_dir, quick_dir=None, n=6):
    """The FEM history of each triaxial path, ``{path: (history, source, s)}``: the dataset's, else a
    quick run at level n (if ``quick_dir``); then the committed dataset's :data:`NEW_TRIAXIAL_PATHS`
    (no mode reruns those, no quick run stands in for them); s = R_h0/R_p0 is the discrete particle's radius scale."""
    histories = {}
    for name, rates in TRIAXIAL_PATHS.items():
        stem = triaxial_case_name(name)
        curve = dataset_curve(stem, data_dir)
        if curve is not None:
            histories[name] = (curve.history, curve.source, curve.radius_scale)
        elif quick_dir is not None:
            history = quick_triaxial(TRIAXIAL_CASE, rates, n, Path(quick_dir) / f"{stem}_n{n}",
                                     triaxial_final_position(name))
            loaded = history["time"] > 0.0
            histories[name] = ({k: v[loaded] for k, v in history.items()}, f"quick run n={n}",
                               discrete_radius_scale(n))
    for name, (history, source, scale) in dataset_histories(DATA_DIR, "triaxial").items():
        if name in NEW_TRIAXIAL_PATHS:
            loaded = history["time"] > 0.0
            histories[name] = ({k: v[loaded] for k, v in history.items()}, source, scale)
    return histories


STATE_LAW = "Particle-state law"
"""Row label of ``dem_contact.ParticleStateLaw`` with its shipped calibration."""


def predictions(history, calibrations, scale=1.0):
    """Dict of law label -> face forces (rows, 3) along the FEM path, for a particle of radius s R_p0."""
    from dem_contact import ParticleStateLaw

    from .candidates import candidate
    from .state_law import box_forces

    case = Case(TRIAXIAL_CASE.nu, TRIAXIAL_CASE.yield_stress, radius=scale * TRIAXIAL_CASE.radius)
    walls = np.stack([history[f"wall_position_{a}"] for a in AXES], axis=1)
    out = {}
    for name in ("Model A+G", DEFAULT_LAW):
        parameters = calibrations[name].parameters
        law = candidate(name).law(case, parameters)
        out[f"{name}, local"] = local_forces(law, walls)
        out[f"{name}, particle R_eq"] = particle_forces(master_curve_of(name, parameters, case), walls, case)
    state = ParticleStateLaw(case.E, case.nu, case.yield_stress, case.radius)
    out[STATE_LAW] = box_forces(state, history, np.arange(walls.shape[0]), case.radius)
    return out


def error_rows(histories, calibrations):
    rows = []
    for path, (history, source, scale) in histories.items():
        low, high = window(path)
        fastest = np.min(np.stack([history[f"relative_position_{a}"] for a in AXES], axis=1), axis=1)
        inside = (fastest >= low - 1e-12) & (fastest <= high + 1e-12)
        for label, forces in predictions(history, calibrations, scale).items():
            for k, axis in enumerate(AXES):
                fem = history[f"force_{axis}"]
                use = inside & (fem > 0.01 * fem.max())
                if not np.any(use):
                    continue
                errors = np.abs(forces[use, k] / fem[use] - 1.0)
                rows.append({"path": path, "law": label, "wall": axis, "fem_source": source,
                             "split": "training" if path == TRAINING_PATH and label == STATE_LAW else "held-out",
                             "rows": int(use.sum()), "median": float(np.median(errors)),
                             "max": float(np.max(errors)),
                             "fem_force_end": float(fem[inside][-1]) if np.any(inside) else float("nan"),
                             "law_force_end": float(forces[inside, k][-1]) if np.any(inside) else float("nan")})
    return rows


LAW_LINES = {"Model A+G, local": "--", "Model A+G, particle R_eq": ":",
             f"{DEFAULT_LAW}, local": "-.", f"{DEFAULT_LAW}, particle R_eq": (0, (5, 1, 1, 1, 1, 1)),
             STATE_LAW: "-"}
"""Line style of each law variant in :func:`plot` (colour = wall)."""


def plot(histories, calibrations, path, mdr_forces=None):
    """Per path: the three wall forces of the FEM, of the law variants and of MDR (``mdr_forces``:
    {label: {path: (rows, 3)}}, dotted) against the nominal density D0 = V_p0/V_cell."""
    from .hydrostatic_comparison import MDR_STYLES

    plt = pyplot()
    count = max(1, len(histories))
    columns = min(3, count)
    lines = (count + columns - 1) // columns
    figure, axes = plt.subplots(lines, columns, figsize=(5.2 * columns, 4.3 * lines), squeeze=False)
    colours = {"x": "k", "y": "#1f77b4", "z": "#d62728"}
    for axis, (name, (history, source, scale)) in zip(axes.flat, histories.items()):
        density = history["nominal_relative_density"]
        for k, a in enumerate(AXES):
            axis.plot(density, history[f"force_{a}"], color=colours[a], lw=(3.4, 2.4, 1.6)[k], alpha=0.45,
                      label=f"FEM F_{a}")
        for label, forces in predictions(history, calibrations, scale).items():
            style = {"ls": LAW_LINES[label], "lw": 1.8 if label == STATE_LAW else 1.1}
            for k, a in enumerate(AXES):
                axis.plot(density, forces[:, k], color=colours[a], **style, label=label if a == "x" else None)
        for style, (label, paths) in zip(MDR_STYLES, (mdr_forces or {}).items()):
            if name in paths:
                for k, a in enumerate(AXES):
                    axis.plot(density, paths[name][:, k], color=colours[a], ls=style["linestyle"], lw=1.0,
                              label=label if a == "x" else None)
        rates = f" (rates {':'.join(f'{r:g}' for r in TRIAXIAL_PATHS[name])})" if name in TRIAXIAL_PATHS else ""
        axis.set(yscale="log", ylim=(1.0, None), xlabel="nominal density D0 = V_p0 / V_cell", ylabel="F [N]",
                 title=f"{name.replace('_', ' ')}{rates}, {source}")
        axis.set_xlim(density.min(), density.max())
    for axis in list(axes.flat)[count:]:
        axis.set_visible(False)
    axes.flat[0].legend(fontsize=6.0, loc="upper left", handlelength=3.5)
    return save(figure, path)


def compare(calibrations, histories, out_dir, mdr_forces=None):
    """Run the triaxial comparison on ``histories`` (:func:`path_histories`); write
    ``triaxial_errors.csv`` and ``triaxial_forces.png`` (``mdr_forces``: MDR's wall forces for the figure)."""
    rows = error_rows(histories, calibrations)
    write_csv(Path(out_dir) / "triaxial_errors.csv", rows)
    figure = plot(histories, calibrations, Path(out_dir) / "triaxial_forces.png", mdr_forces) if histories else None
    return rows, figure, {name: entry[1] for name, entry in histories.items()}
