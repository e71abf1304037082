"""Input normalisation of the numpy API: float64 arrays of the caller's shape, finite or rejected."""

import numpy as np


def finite(name, values):
    """``values`` as a float64 array of its own shape (scalars stay 0-d); ``ValueError`` if not finite."""
    try:
        array = np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a real number or array: {exc}") from None
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name} must contain only finite values")
    return array
