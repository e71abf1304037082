"""The single set of numba options shared by every ``_kernels`` module of the distribution.

``cache=True`` everywhere (set ``NUMBA_CACHE_DIR`` to keep the cache outside a source tree), no
blanket ``fastmath`` (it turns ``np.isnan`` checks into no-ops, and divergence detection relies on
them), and numpy's error model so that a division by zero yields ``inf``/``nan`` that the checks
catch instead of a Python exception from inside a hot loop.

Use::

    from densecontact.numba_options import NUMBA_OPTIONS, INLINE_OPTIONS
    @numba.njit(**NUMBA_OPTIONS)
    def kernel(...): ...

``INLINE_OPTIONS`` is for small scalar functions that engines inline into their loops (contact
laws): numba inlines them at the IR level, so a law chosen by an integer id costs one branch.
``PARALLEL_OPTIONS`` adds ``parallel=True`` for kernels that use ``numba.prange``.
"""

NUMBA_OPTIONS = {"cache": True, "nogil": True, "error_model": "numpy"}
INLINE_OPTIONS = {**NUMBA_OPTIONS, "inline": "always"}
PARALLEL_OPTIONS = {**NUMBA_OPTIONS, "parallel": True}
