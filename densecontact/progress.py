"""An optional progress bar that stays silent where nobody watches.

Shown when standard error is a terminal, unless ``DENSECONTACT_PROGRESS=0`` or ``CI`` is set;
``DENSECONTACT_PROGRESS=1`` forces it on.
"""

import os
import sys


def progress_enabled():
    """Whether progress bars should be drawn in this process."""
    forced = os.environ.get("DENSECONTACT_PROGRESS")
    if forced is not None:
        return forced not in ("0", "", "false", "no")
    return sys.stderr.isatty() and "CI" not in os.environ


def progress_bar(total, description, unit="step", enabled=None):
    """Return a ``tqdm`` bar (or a silent stand-in) with ``update(n)``, ``set_postfix`` and ``close``.

    Parameters
    ----------
    total : float
        Amount of work (steps, or a physical quantity such as strain).
    description : str
        Label shown before the bar.
    unit : str
        Unit of ``total``.
    enabled : bool, optional
        Override :func:`progress_enabled`.
    """
    if enabled is None:
        enabled = progress_enabled()
    if not enabled:
        return _Silent()
    from tqdm import tqdm

    return tqdm(total=total, desc=description, unit=unit, dynamic_ncols=True, leave=True)


class _Silent:
    def update(self, n=1):
        pass

    def set_postfix(self, *args, **kwargs):
        pass

    def close(self):
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False
