"""Input normalisation of the numpy API: float64 arrays of the caller's shape, finite or rejected."""

import numpy as np

from densecontact import checks


def finite(name, values):
    """``values`` as a float64 array of its own shape (scalars stay 0-d); ``ValueError`` if not finite."""
    try:
        array = np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a real number or array: {exc}") from None
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name} must contain only finite values")
    return array


def side_arguments(plane_distance, equivalent_radius, radius):
    """Checked inputs of a one-side query: ([r, R_p0, R_eq] as flat C-contiguous float64 arrays, shape).

    ``plane_distance`` r and ``equivalent_radius`` R_eq broadcast together (R_eq > 0); ``radius``
    R_p0 > 0 is one scalar, repeated to their shape.
    """
    r, req = np.broadcast_arrays(
        finite("plane_distance", plane_distance), finite("equivalent_radius", equivalent_radius)
    )
    radius = checks.positive("radius", radius)
    if np.any(req <= 0.0):
        raise ValueError("equivalent_radius must be in (0, inf)")
    flat = [np.ascontiguousarray(a.ravel(), dtype=np.float64) for a in (r, np.full(r.shape, radius), req)]
    return flat, r.shape
