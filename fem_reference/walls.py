"""Motion of the three rigid frictionless walls x = w_x(t), y = w_y(t), z = w_z(t), as data.

A :class:`WallSchedule` is a chain of segments. Each segment moves every wall from its position at
the start of the segment to its own end position over the segment's duration, either at a
constant rate (``profile="linear"``) or along the smooth S-ramp w(s) = w0 + Δw [s − sin(2πs)/(2π)],
s = (t − t0)/duration, which starts and stops at zero velocity (``profile="smooth"``, docs/fem.md §3),
or the ramp-up w(s) = w0 + Δw [s − sin(πs)/π], which starts at rest and ends at twice the mean
rate, 2Δw/duration, to join a constant-rate segment without a jump in velocity (``profile="ramp"``).
A hold is a segment with Δw = 0. Each segment carries a mass-proportional damping ratio ξ
(fraction of critical damping of the fundamental mode): light while loading, heavy in holds.
After its last segment a schedule holds its final positions.

Schedules are immutable; :meth:`WallSchedule.move` and :meth:`WallSchedule.hold` return longer
ones, so a loading path reads as one chain::

    walls = WallSchedule(start=R).move(duration=T, rates=(-v, -v, -v)).hold(duration=T / 4)
"""

import math

import numba
import numpy as np

from densecontact import checks
from densecontact.numba_options import NUMBA_OPTIONS

LINEAR, SMOOTH, RAMP = 0, 1, 2
PROFILES = {"linear": LINEAR, "smooth": SMOOTH, "ramp": RAMP}


class WallSchedule:
    """Piecewise wall motion (module docstring).

    Parameters
    ----------
    start : float or sequence of 3 floats
        Initial wall positions (w_x, w_y, w_z) [m], > 0. For an octant of radius R, ``start=R``
        has every wall touching its pole; a wall beyond R starts free.
    """

    def __init__(self, start):
        start = _triple("start", start)
        if np.any(start <= 0.0):
            raise ValueError(f"start must be > 0 for every wall, got {start.tolist()}")
        self.times = np.zeros(1)
        self.positions = start[None, :].copy()
        self.damping = np.zeros(0)
        self.profiles = np.zeros(0, dtype=np.int64)

    @property
    def duration(self):
        """Total time of all segments [s]."""
        return float(self.times[-1])

    @property
    def start(self):
        return self.positions[0].copy()

    @property
    def end(self):
        return self.positions[-1].copy()

    def move(self, duration, rates=None, to=None, damping=0.05, profile="linear"):
        """Append a segment that moves the walls at ``rates`` [m/s] or to positions ``to`` [m].

        Parameters
        ----------
        duration : float
            Segment time [s], > 0.
        rates : float or sequence of 3 floats, optional
            Mean wall velocities (negative moves a wall toward the centre).
        to : float or sequence of 3 floats, optional
            End positions instead of rates (give exactly one of the two).
        damping : float
            Damping ratio ξ ≥ 0 during the segment.
        profile : {"linear", "smooth", "ramp"}
            Constant rate, the zero-start/zero-stop S-ramp, or the ramp-up from rest (module
            docstring), each with the same end positions.
        """
        duration = checks.positive("duration", duration)
        if (rates is None) == (to is None):
            raise ValueError("give exactly one of rates and to")
        end = self.end + duration * _triple("rates", rates) if to is None else _triple("to", to)
        if np.any(end <= 0.0):
            raise ValueError(
                f"the walls would pass the symmetry planes: end positions {end.tolist()} must be > 0"
            )
        return self._extended(duration, end, damping, profile)

    def hold(self, duration, damping=1.0):
        """Append a segment that keeps the walls still for ``duration`` [s] with damping ratio ξ."""
        return self._extended(checks.positive("duration", duration), self.end, damping, "linear")

    def position(self, time):
        """Wall positions (w_x, w_y, w_z) [m] at ``time`` [s]."""
        out = np.empty(3)
        wall_positions(checks.scalar("time", time), self.times, self.positions, self.profiles, out)
        return out

    def damping_ratio(self, time):
        """Damping ratio ξ of the segment active at ``time``."""
        return float(segment_damping(checks.scalar("time", time), self.times, self.damping))

    def max_speed(self):
        """Largest wall speed over the schedule [m/s] (S-ramps and ramp-ups peak at twice their mean rate)."""
        if len(self.damping) == 0:
            return 0.0
        mean = np.abs(np.diff(self.positions, axis=0)).max(axis=1) / np.diff(self.times)
        return float(np.max(mean * np.where(self.profiles == LINEAR, 1.0, 2.0)))

    def kernel_arrays(self):
        """(times, positions, profiles, damping) as the kernels take them."""
        return self.times, self.positions, self.profiles, self.damping

    def _extended(self, duration, end, damping, profile):
        damping = checks.in_range("damping", damping, 0.0, 100.0, low_open=False)
        code = PROFILES[checks.choice("profile", profile, tuple(PROFILES))]
        new = WallSchedule(self.start)
        new.times = np.append(self.times, self.times[-1] + duration)
        new.positions = np.vstack([self.positions, end])
        new.damping = np.append(self.damping, damping)
        new.profiles = np.append(self.profiles, code).astype(np.int64)
        return new

    def __repr__(self):
        return (
            f"WallSchedule({len(self.damping)} segments over {self.duration:.4g} s, "
            f"from {self.start.tolist()} to {self.end.tolist()})"
        )


def _triple(name, value):
    values = np.broadcast_to(np.asarray(value, dtype=np.float64), (3,)).copy()
    for k, component in enumerate(values):
        checks.scalar(f"{name}[{k}]", component)
    return values


@numba.njit(**NUMBA_OPTIONS)
def _segment(time, times):
    """Index of the segment containing ``time`` (−1 before the start, n_segments after the end)."""
    if time < times[0]:
        return -1
    for k in range(times.shape[0] - 1):
        if time < times[k + 1]:
            return k
    return times.shape[0] - 1


@numba.njit(**NUMBA_OPTIONS)
def wall_positions(time, times, positions, profiles, out):
    """Write the three wall positions at ``time`` into ``out`` (held constant outside the schedule)."""
    k = _segment(time, times)
    if k < 0 or k >= times.shape[0] - 1:
        last = 0 if k < 0 else times.shape[0] - 1
        for axis in range(3):
            out[axis] = positions[last, axis]
        return
    s = (time - times[k]) / (times[k + 1] - times[k])
    if profiles[k] == SMOOTH:
        s = s - math.sin(2.0 * math.pi * s) / (2.0 * math.pi)
    elif profiles[k] == RAMP:
        s = s - math.sin(math.pi * s) / math.pi
    for axis in range(3):
        out[axis] = positions[k, axis] + s * (positions[k + 1, axis] - positions[k, axis])


@numba.njit(**NUMBA_OPTIONS)
def segment_damping(time, times, damping):
    """Damping ratio of the segment containing ``time`` (the last one after the end, 0 if none)."""
    if damping.shape[0] == 0:
        return 0.0
    k = _segment(time, times)
    return damping[min(max(k, 0), damping.shape[0] - 1)]
