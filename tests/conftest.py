import os

import matplotlib
from hypothesis import HealthCheck, settings

matplotlib.use("Agg")
os.environ.setdefault("DENSECONTACT_PROGRESS", "0")

# numba compiles on first call: no per-example deadline, and a modest example count keeps the
# suite fast on two cores.
settings.register_profile(
    "densecontact", deadline=None, max_examples=60, suppress_health_check=[HealthCheck.too_slow]
)
settings.load_profile("densecontact")
