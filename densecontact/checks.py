"""Parameter checks that fail loudly, with the parameter's name and its valid range.

Every public constructor and function of the distribution validates its inputs with these, so bad
input raises ``ValueError("nu must be in (-1, 0.5), got 0.7")`` instead of producing a silent NaN or
a hang deep inside a kernel.
"""

import math
import numbers

import numpy as np


def _describe(low, high, low_open, high_open):
    left = "(" if low_open else "["
    right = ")" if high_open else "]"
    lo = "-inf" if low is None else f"{low:g}"
    hi = "inf" if high is None else f"{high:g}"
    return f"{left}{lo}, {hi}{right}"


def scalar(name, value):
    """Return ``value`` as a finite Python float, or raise ``ValueError`` naming ``name``."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (numbers.Real, np.ndarray)):
        raise ValueError(f"{name} must be a finite real number, got {value!r}")
    if isinstance(value, np.ndarray):
        if value.ndim != 0:
            raise ValueError(f"{name} must be a scalar, got an array of shape {value.shape}")
        value = value.item()
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{name} must be a finite real number, got {value!r}")
    return value


def in_range(name, value, low=None, high=None, low_open=True, high_open=True):
    """Return ``value`` as a float if it lies in the interval, else raise ``ValueError``.

    Parameters
    ----------
    name : str
        Parameter name used in the message.
    value : real
        The value to check; must be finite.
    low, high : float or None
        Interval bounds; ``None`` means unbounded on that side.
    low_open, high_open : bool
        Whether the bound itself is excluded.
    """
    value = scalar(name, value)
    bad_low = low is not None and (value <= low if low_open else value < low)
    bad_high = high is not None and (value >= high if high_open else value > high)
    if bad_low or bad_high:
        interval = _describe(low, high, low_open, high_open)
        raise ValueError(f"{name} must be in {interval}, got {value!r}")
    return value


def positive(name, value):
    """Return ``value`` as a float if it is finite and > 0, else raise ``ValueError``."""
    return in_range(name, value, low=0.0)


def non_negative(name, value):
    """Return ``value`` as a float if it is finite and >= 0, else raise ``ValueError``."""
    return in_range(name, value, low=0.0, low_open=False)


def integer(name, value, low=None, high=None):
    """Return ``value`` as an int in ``[low, high]`` (bounds inclusive), else raise ``ValueError``."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral):
        raise ValueError(f"{name} must be an integer, got {value!r}")
    value = int(value)
    if (low is not None and value < low) or (high is not None and value > high):
        lo = "-inf" if low is None else str(low)
        hi = "inf" if high is None else str(high)
        raise ValueError(f"{name} must be an integer in [{lo}, {hi}], got {value!r}")
    return value


def choice(name, value, options):
    """Return ``value`` if it is one of ``options``, else raise ``ValueError`` listing them."""
    if value not in options:
        listed = ", ".join(repr(o) for o in options)
        raise ValueError(f"{name} must be one of {listed}, got {value!r}")
    return value


def finite_array(name, value, shape=None, dtype=np.float64):
    """Return ``value`` as a C-contiguous array of ``dtype`` with only finite entries.

    Parameters
    ----------
    name : str
        Parameter name used in the message.
    value : array_like
        The data.
    shape : tuple, optional
        Required shape; ``-1`` entries match any length.
    dtype : numpy dtype
        Target dtype (float64 unless stated), so numba kernels compile one signature only.
    """
    try:
        array = np.ascontiguousarray(value, dtype=dtype)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a numeric array: {exc}") from None
    if shape is not None:
        ok = array.ndim == len(shape) and all(
            want == -1 or want == got for want, got in zip(shape, array.shape)
        )
        if not ok:
            want = "(" + ", ".join("n" if s == -1 else str(s) for s in shape) + ")"
            raise ValueError(f"{name} must have shape {want}, got {array.shape}")
    if np.issubdtype(array.dtype, np.floating) and not np.all(np.isfinite(array)):
        raise ValueError(f"{name} must contain only finite values")
    return array
