"""The single set of numba options shared by every ``_kernels`` module of the distribution.

``cache=True`` everywhere, no blanket ``fastmath`` (it turns ``np.isnan`` checks into no-ops, and
divergence detection relies on them), and numpy's error model so that a division by zero yields
``inf``/``nan`` that the checks catch instead of a Python exception from inside a hot loop.

Use::

    from densecontact.numba_options import NUMBA_OPTIONS, INLINE_OPTIONS
    @numba.njit(**NUMBA_OPTIONS)
    def kernel(...): ...

``INLINE_OPTIONS`` is for small scalar functions that engines inline into their loops (contact
laws): numba inlines them at the IR level, so a law chosen by an integer id costs one branch.
``PARALLEL_OPTIONS`` adds ``parallel=True`` for kernels that use ``numba.prange``.
``CONTRACT_OPTIONS`` adds the single fast-math flag ``contract``, which lets LLVM fuse a multiply
and an add into one FMA instruction (one rounding instead of two) and nothing else: NaN and inf
keep their IEEE meaning, so the divergence checks still work. It is for out-of-line kernels
dominated by polynomial evaluation (the exact Frenning sides), where it halves the floating-point
work; results change in the last bit only.

**Cache location.** numba decides whether a cached kernel is stale from the timestamp of the file
that defines it only, so an engine kernel in ``dem_mini`` that inlines a law from ``dem_contact``
would keep running the old law after ``dem_contact`` changes. Importing this module therefore points
``numba.config.CACHE_DIR`` at ``<base>/densecontact-<fingerprint>``, where the fingerprint hashes the
sources of every package of the distribution and ``<base>`` is ``NUMBA_CACHE_DIR`` if set, else
``~/.cache/densecontact/numba``. Any source change gives a fresh cache; an unchanged install reuses
its cache across processes. (Kernels of other libraries decorated after this import cache there too,
which is harmless.)
"""

import hashlib
import os
from pathlib import Path

import numba

NUMBA_OPTIONS = {"cache": True, "nogil": True, "error_model": "numpy"}
INLINE_OPTIONS = {**NUMBA_OPTIONS, "inline": "always"}
PARALLEL_OPTIONS = {**NUMBA_OPTIONS, "parallel": True}
CONTRACT_OPTIONS = {**NUMBA_OPTIONS, "fastmath": {"contract"}}

_PACKAGES = ("densecontact", "dem_contact", "dem_mini", "fem_reference")


def source_fingerprint():
    """A short hash of the Python sources of every package of the distribution that holds kernels."""
    root = Path(__file__).resolve().parent.parent
    digest = hashlib.sha1()
    for package in _PACKAGES:
        for path in sorted((root / package).rglob("*.py")):
            digest.update(path.relative_to(root).as_posix().encode())
            digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def _cache_directory():
    base = os.environ.get("NUMBA_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME", os.path.expanduser("~/.cache")), "densecontact", "numba"
    )
    return os.path.join(base, f"densecontact-{source_fingerprint()}")


numba.config.CACHE_DIR = _cache_directory()
