"""Rigid frictionless plane walls and their motion, as data.

A wall is the plane n·x = d with unit normal n; the body stays on the side n·x ≤ d. A
:class:`WallSchedule` moves the distances d of one or more walls along a chain of segments; a
:class:`PlaneWall` is one wall, its normal and its own single-wall schedule; a :class:`WallSet` is
the walls of a simulation. The three walls x = w_x, y = w_y, z = w_z of the simple-cubic cell are
the special case ``WallSet.from_schedule(schedule)`` of a three-wall schedule, which is what a
plain :class:`WallSchedule` given to a simulation means.

Each segment of a schedule moves every one of its walls from its position at the start of the
segment to its own end position over the segment's duration, either at a constant rate
(``profile="linear"``) or along the smooth S-ramp w(s) = w0 + Δw [s − sin(2πs)/(2π)],
s = (t − t0)/duration, which starts and stops at zero velocity (``profile="smooth"``, docs/fem.md §3),
or the ramp-up w(s) = w0 + Δw [s − sin(πs)/π], which starts at rest and ends at twice the mean
rate, 2Δw/duration, to join a constant-rate segment without a jump in velocity
(``profile="ramp"``), or its mirror image, the ramp-down w(s) = w0 + Δw [s + sin(πs)/π], which
leaves a constant-rate segment of twice its mean rate and comes to rest (``profile="stop"``).
A hold is a segment with Δw = 0. Each segment carries a mass-proportional damping ratio ξ
(fraction of critical damping of the fundamental mode): light while loading, heavy in holds.
After its last segment a schedule holds its final positions. The body's damping ratio at time t
is the smallest ξ of the walls' active segments (a :class:`WallSet` of one schedule: that
schedule's ξ), so heavy damping acts only when every wall asks for it.

Schedules are immutable; :meth:`WallSchedule.move` and :meth:`WallSchedule.hold` return longer
ones, so a loading path reads as one chain::

    walls = WallSchedule(start=R).move(duration=T, rates=(-v, -v, -v)).hold(duration=T / 4)
    body_diagonal = PlaneWall((1, 1, 1), WallSchedule(start=[R]).move(duration=T, rates=-v), "111")
"""

import math
import re

import numba
import numpy as np

from densecontact import checks
from densecontact.numba_options import NUMBA_OPTIONS

LINEAR, SMOOTH, RAMP, STOP = 0, 1, 2, 3
PROFILES = {"linear": LINEAR, "smooth": SMOOTH, "ramp": RAMP, "stop": STOP}
AXES = "xyz"


class WallSchedule:
    """Piecewise motion of one or more walls (module docstring).

    Parameters
    ----------
    start : float or sequence of floats
        Initial wall positions [m], > 0, one per wall; a scalar means three walls (w_x, w_y, w_z)
        at that position. For an octant of radius R, ``start=R`` has every wall touching its
        pole; a wall beyond R starts free.
    """

    def __init__(self, start):
        start = _per_wall("start", start, 3 if np.ndim(start) == 0 else None)
        if np.any(start <= 0.0):
            raise ValueError(f"start must be > 0 for every wall, got {start.tolist()}")
        self.times = np.zeros(1)
        self.positions = start[None, :].copy()
        self.damping = np.zeros(0)
        self.profiles = np.zeros(0, dtype=np.int64)

    @property
    def n_walls(self):
        return self.positions.shape[1]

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
        rates : float or sequence of floats (one per wall), optional
            Mean wall velocities (negative moves a wall toward the centre).
        to : float or sequence of floats (one per wall), optional
            End positions instead of rates (give exactly one of the two).
        damping : float
            Damping ratio ξ ≥ 0 during the segment.
        profile : {"linear", "smooth", "ramp", "stop"}
            Constant rate, the zero-start/zero-stop S-ramp, the ramp-up from rest or the
            ramp-down to rest (module docstring), each with the same end positions.
        """
        duration = checks.positive("duration", duration)
        if (rates is None) == (to is None):
            raise ValueError("give exactly one of rates and to")
        if to is None:
            end = self.end + duration * _per_wall("rates", rates, self.n_walls)
        else:
            end = _per_wall("to", to, self.n_walls)
        if np.any(end <= 0.0):
            raise ValueError(
                f"the walls would pass the symmetry planes: end positions {end.tolist()} must be > 0"
            )
        return self._extended(duration, end, damping, profile)

    def hold(self, duration, damping=1.0):
        """Append a segment that keeps the walls still for ``duration`` [s] with damping ratio ξ."""
        return self._extended(checks.positive("duration", duration), self.end, damping, "linear")

    def position(self, time):
        """Wall positions [m] at ``time`` [s], one per wall."""
        out = np.empty(self.n_walls)
        wall_positions(checks.scalar("time", time), self.times, self.positions, self.profiles, out)
        return out

    def damping_ratio(self, time):
        """Damping ratio ξ of the segment active at ``time``."""
        return float(segment_damping(checks.scalar("time", time), self.times, self.damping))

    def max_speed(self):
        """Largest wall speed over the schedule [m/s] (S-ramps and ramps peak at twice their mean rate)."""
        if len(self.damping) == 0:
            return 0.0
        mean = np.abs(np.diff(self.positions, axis=0)).max(axis=1) / np.diff(self.times)
        return float(np.max(mean * np.where(self.profiles == LINEAR, 1.0, 2.0)))

    def kernel_arrays(self):
        """(times, positions, profiles, damping) as the kernels take them."""
        return self.times, self.positions, self.profiles, self.damping

    def wall(self, k):
        """The single-wall schedule of wall ``k`` (same segments, its positions only)."""
        k = checks.integer("k", k, low=0, high=self.n_walls - 1)
        single = WallSchedule(self.positions[0, k:k + 1])
        single.times, single.damping, single.profiles = self.times.copy(), self.damping.copy(), self.profiles.copy()
        single.positions = self.positions[:, k:k + 1].copy()
        return single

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


def _per_wall(name, value, count):
    """``value`` as a float64 array of ``count`` entries (a scalar broadcast; None: its own length)."""
    array = np.asarray(value, dtype=np.float64)
    if array.ndim > 1 or (count is None and array.ndim == 0):
        raise ValueError(f"{name} must be a number or a sequence of numbers, got {value!r}")
    if count is not None and array.ndim == 1 and array.size != count:
        raise ValueError(f"{name} must have {count} entries (one per wall), got {array.size}")
    values = np.broadcast_to(array, (array.size if count is None else count,)).copy()
    if values.size == 0:
        raise ValueError(f"{name} must have at least one entry")
    for k, component in enumerate(values):
        checks.scalar(f"{name}[{k}]", component)
    return values


class PlaneWall:
    """A rigid frictionless plane wall n·x = d(t), the body on the side n·x ≤ d.

    Parameters
    ----------
    normal : sequence of 3 floats
        Outward normal (any nonzero length; stored normalised). A normal along a coordinate axis,
        e.g. (1, 0, 0), is an *axis wall*: the solver constrains that one velocity component.
    schedule : WallSchedule
        Motion of the distance d [m] (a single-wall schedule).
    name : str
        Letters and digits; names the history columns of the wall (``force_<name>`` …).
    """

    def __init__(self, normal, schedule, name):
        normal = checks.finite_array("normal", normal, shape=(3,))
        length = float(np.linalg.norm(normal))
        if not length > 0.0:
            raise ValueError(f"normal must be a nonzero vector, got {normal.tolist()}")
        self.normal = normal / length
        self.normal.flags.writeable = False
        if not isinstance(schedule, WallSchedule) or schedule.n_walls != 1:
            raise ValueError("schedule must be a WallSchedule of one wall, e.g. WallSchedule(start=[d])")
        self.schedule = schedule
        if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z0-9]+", name):
            raise ValueError(f"name must be letters and digits, got {name!r}")
        self.name = name

    @property
    def axis(self):
        """0, 1 or 2 if the normal is +x, +y or +z exactly, else −1."""
        for k in range(3):
            if self.normal[k] == 1.0:
                return k
        return -1

    @property
    def multiplicity(self):
        """Copies of this wall's face an octant holds per full face: 2^(zero components of n).

        A face whose normal lies in a mirror plane x_j = 0 is cut in two by it: the octant holds a
        quarter of an x face, half of a (1, 1, 0) face, all of a (1, 1, 1) face. A full-particle
        face force or area is this multiple of the octant wall's.
        """
        return float(2 ** int(np.count_nonzero(self.normal == 0.0)))

    def __repr__(self):
        return f"PlaneWall({self.name!r}, normal {np.round(self.normal, 6).tolist()}, {self.schedule!r})"


class WallSet:
    """The walls of a simulation: names, unit normals and each wall's own schedule.

    Parameters
    ----------
    walls : sequence of PlaneWall
        At least one; names and normals distinct.
    """

    def __init__(self, walls):
        walls = tuple(walls)
        if not walls or not all(isinstance(w, PlaneWall) for w in walls):
            raise ValueError("walls must be a non-empty sequence of PlaneWall")
        names = [w.name for w in walls]
        if len(set(names)) != len(names):
            raise ValueError(f"wall names must be distinct, got {names}")
        normals = np.array([w.normal for w in walls])
        for i in range(len(walls)):
            for j in range(i):
                if np.allclose(normals[i], normals[j], rtol=0.0, atol=1e-12):
                    raise ValueError(f"walls {names[j]!r} and {names[i]!r} have the same normal")
        self.walls = walls
        self.names = tuple(names)
        self.normals = np.ascontiguousarray(normals)
        self.axes = np.array([w.axis for w in walls], dtype=np.int64)
        self.multiplicities = np.array([w.multiplicity for w in walls])
        schedules = [w.schedule for w in walls]
        counts = np.array([len(s.times) for s in schedules])
        self._offsets = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        self._times = np.concatenate([s.times for s in schedules])
        self._positions = np.concatenate([s.positions[:, 0] for s in schedules])
        self._profiles = np.concatenate([s.profiles for s in schedules]).astype(np.int64)
        self._damping = np.concatenate([s.damping for s in schedules])

    @classmethod
    def from_schedule(cls, schedule, normals=None, names=None):
        """One wall per column of a schedule; default: the three axis walls x, y, z."""
        if not isinstance(schedule, WallSchedule):
            raise ValueError(f"schedule must be a WallSchedule, got {type(schedule).__name__}")
        if normals is None:
            normals, names = np.eye(3), tuple(AXES) if names is None else names
        if len(normals) != schedule.n_walls or names is None or len(names) != schedule.n_walls:
            raise ValueError(f"give one normal and one name per wall of the schedule ({schedule.n_walls})")
        return cls(PlaneWall(n, schedule.wall(k), name) for k, (n, name) in enumerate(zip(normals, names)))

    @classmethod
    def of(cls, walls):
        """``walls`` as a WallSet: a WallSet as is, a WallSchedule as the axis walls x, y, z (it must
        move three walls), a sequence of PlaneWall as their set."""
        if isinstance(walls, WallSet):
            return walls
        if isinstance(walls, WallSchedule):
            if walls.n_walls != 3:
                raise ValueError(f"a WallSchedule given as walls must move three walls (x, y, z), got {walls.n_walls}")
            return cls.from_schedule(walls)
        if isinstance(walls, (list, tuple)) and walls and all(isinstance(w, PlaneWall) for w in walls):
            return cls(walls)
        raise ValueError(
            f"walls must be a WallSchedule, a WallSet or a sequence of PlaneWall, got {type(walls).__name__}"
        )

    def __len__(self):
        return len(self.walls)

    @property
    def is_box(self):
        """True for the three axis walls x, y, z in that order (the simple-cubic cell)."""
        return self.names == tuple(AXES) and self.axes.tolist() == [0, 1, 2]

    @property
    def axis_walls(self):
        """(3,) index of the wall with normal +x, +y, +z (−1 where there is none)."""
        out = np.full(3, -1, dtype=np.int64)
        for k, axis in enumerate(self.axes):
            if axis >= 0:
                out[axis] = k
        return out

    @property
    def duration(self):
        """End of the longest schedule [s]."""
        return max(w.schedule.duration for w in self.walls)

    @property
    def start(self):
        return np.array([w.schedule.start[0] for w in self.walls])

    @property
    def end(self):
        return np.array([w.schedule.end[0] for w in self.walls])

    def position(self, time):
        """Wall distances d [m] at ``time`` [s], one per wall."""
        out = np.empty(len(self))
        wall_distances(checks.scalar("time", time), self._offsets, self._times, self._positions, self._profiles, out)
        return out

    def damping_ratio(self, time):
        """The body's damping ratio at ``time``: the smallest ξ of the walls' active segments."""
        return float(body_damping(checks.scalar("time", time), self._offsets, self._times, self._damping))

    def max_speed(self):
        """Largest wall speed over the schedules [m/s]."""
        return max(w.schedule.max_speed() for w in self.walls)

    def reach(self, points):
        """Largest n·X of ``points`` (n, 3) for every wall: the distance at which each first touches."""
        return np.array([float(np.max(points @ n)) for n in self.normals])

    def kernel_arrays(self):
        """(offsets, times, positions, profiles, damping) of the schedules, flattened, for the kernels."""
        return self._offsets, self._times, self._positions, self._profiles, self._damping

    def __repr__(self):
        return f"WallSet({', '.join(self.names)}; {self.duration:.4g} s)"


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
def _progress(time, times, profiles):
    """(segment k, shaped progress s ∈ [0, 1]) at ``time``; k < 0 before, k ≥ n_segments after."""
    k = _segment(time, times)
    if k < 0 or k >= times.shape[0] - 1:
        return k, 0.0
    s = (time - times[k]) / (times[k + 1] - times[k])
    if profiles[k] == SMOOTH:
        s = s - math.sin(2.0 * math.pi * s) / (2.0 * math.pi)
    elif profiles[k] == RAMP:
        s = s - math.sin(math.pi * s) / math.pi
    elif profiles[k] == STOP:
        s = s + math.sin(math.pi * s) / math.pi
    return k, s


@numba.njit(**NUMBA_OPTIONS)
def wall_positions(time, times, positions, profiles, out):
    """Write the positions of a schedule's walls at ``time`` into ``out`` (held outside the schedule)."""
    k, s = _progress(time, times, profiles)
    if k < 0 or k >= times.shape[0] - 1:
        last = 0 if k < 0 else times.shape[0] - 1
        for wall in range(positions.shape[1]):
            out[wall] = positions[last, wall]
        return
    for wall in range(positions.shape[1]):
        out[wall] = positions[k, wall] + s * (positions[k + 1, wall] - positions[k, wall])


@numba.njit(**NUMBA_OPTIONS)
def wall_distances(time, offsets, times, positions, profiles, out):
    """Write every wall's distance at ``time`` into ``out``: wall w's schedule is times and positions
    ``[offsets[w], offsets[w + 1])``, profiles ``[offsets[w] − w, offsets[w + 1] − w − 1)``."""
    for wall in range(out.shape[0]):
        first, last = offsets[wall], offsets[wall + 1]
        own = times[first:last]
        k, s = _progress(time, own, profiles[first - wall:last - wall - 1])
        if k < 0:
            out[wall] = positions[first]
        elif k >= own.shape[0] - 1:
            out[wall] = positions[last - 1]
        else:
            out[wall] = positions[first + k] + s * (positions[first + k + 1] - positions[first + k])


@numba.njit(**NUMBA_OPTIONS)
def segment_damping(time, times, damping):
    """Damping ratio of the segment containing ``time`` (the last one after the end, 0 if none)."""
    if damping.shape[0] == 0:
        return 0.0
    k = _segment(time, times)
    return damping[min(max(k, 0), damping.shape[0] - 1)]


@numba.njit(**NUMBA_OPTIONS)
def body_damping(time, offsets, times, damping):
    """The smallest damping ratio of the walls' segments active at ``time`` (flat layout of
    :func:`wall_distances`)."""
    ratio = math.inf
    for wall in range(offsets.shape[0] - 1):
        first, last = offsets[wall], offsets[wall + 1]
        ratio = min(ratio, segment_damping(time, times[first:last], damping[first - wall:last - wall - 1]))
    return ratio
