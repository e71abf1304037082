"""Quality of a finished scene: is its wall force a trustworthy quasi-static reference curve?

A run that ends without a :class:`densecontact.DivergenceError` can still be a poor reference: too
coarse a mesh makes the force step as nodes enter contact, too fast a loading leaves kinetic
energy, a weak stabilisation lets hourglass energy grow. :func:`quality_warnings` checks a history
for each of these against ``LIMITS`` (the acceptance limits of docs/fem.md §6); a scene writes the result into
``outcome.json`` (``"warnings"``) and warns (:class:`QualityWarning`) when the list is not empty.
"""

import numpy as np

LIMITS = {
    "hourglass_to_internal": 0.05,
    "kinetic_to_internal": 0.01,
    "force_drop": 0.01,
    "force_roughness": 0.02,
}
"""Largest accepted value of each measure (fractions): hourglass/internal energy at the end,
kinetic/internal energy over the loading, force drop and roughness (:func:`force_smoothness`)."""

RHO_RANGE = (0.78, 0.98)
"""Range of ρ = w/R_p0 of the judged wall (x by default) over which the force curve is judged
(the dataset's range)."""


class QualityWarning(UserWarning):
    """A finished scene whose history fails a check of :func:`quality_warnings`."""


def force_smoothness(history, window=9, below_density=0.99, wall="x"):
    """(drop, roughness) of ``force_<wall>`` over ρ ∈ :data:`RHO_RANGE`.

    *drop* = max (F_max,running − F) / F_max,running: a compressed particle's force never falls.
    *roughness* = max |F_i − q_i(ρ_i)| / F_i, q_i the least-squares quadratic through the
    ``window`` rows centred on i. Rows with relative density ≥ ``below_density`` are removed
    first, so that no quadratic straddles the genuine kink where the bulk branch begins; a window
    in which ρ repeats (the lead wall standing still in a later stage of a multi-stage path: the
    force is no function of ρ there) is not judged.

    Parameters
    ----------
    history : mapping of arrays
        Columns ``relative_position_<wall>``, ``force_<wall>``, ``relative_density`` (one row per output).
    window : int
        Odd number of rows of the moving quadratic.
    below_density : float
        Rows at or above this relative density are not judged.
    wall : str
        The wall whose force is judged (a scene's lead wall).

    Returns
    -------
    drop, roughness : float
        Fractions (0 for a smooth, non-decreasing force).
    """
    keep = np.asarray(history["relative_density"]) < below_density
    rho = np.asarray(history[f"relative_position_{wall}"])[keep]
    force = np.asarray(history[f"force_{wall}"])[keep]
    inside = (rho >= RHO_RANGE[0]) & (rho <= RHO_RANGE[1]) & (force > 0.0)
    if not inside.any():
        return 0.0, 0.0
    running = np.maximum.accumulate(force)
    drop = float(((running - force)[inside] / running[inside]).max())
    half, roughness = window // 2, 0.0
    for i in np.flatnonzero(inside):
        if i < half or i + half >= rho.size:
            continue
        x, y = rho[i - half:i + half + 1] - rho[i], force[i - half:i + half + 1]
        if np.unique(x).size < x.size:
            continue
        roughness = max(roughness, abs(force[i] - np.polyval(np.polyfit(x, y, 2), 0.0)) / force[i])
    return drop, roughness


def quality_measures(history, wall="x"):
    """The measures :data:`LIMITS` bounds, from a scene's history (dict name → float), the force
    and ρ those of ``wall``."""
    rho = np.asarray(history[f"relative_position_{wall}"])
    loading = (rho >= RHO_RANGE[0]) & (rho <= RHO_RANGE[1])
    kinetic = np.asarray(history["kinetic_to_internal"])[loading]
    drop, roughness = force_smoothness(history, wall=wall)
    return {
        "hourglass_to_internal": float(history["hourglass_to_internal"][-1]),
        "kinetic_to_internal": float(kinetic.max()) if kinetic.size else 0.0,
        "force_drop": drop,
        "force_roughness": roughness,
    }


def quality_warnings(history, wall="x"):
    """Messages for every measure of :func:`quality_measures` above its limit (empty: all good)."""
    measures = quality_measures(history, wall)
    return [
        f"{name} = {value:.3g} exceeds {LIMITS[name]:g}"
        + (" (refine the mesh: nodes entering contact step the force)" if name.startswith("force") else "")
        for name, value in measures.items()
        if not value <= LIMITS[name]
    ]
