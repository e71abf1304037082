"""Loading protocols of a periodic cell: strain control, stress control (servo) and holds.

A run is a list of stages. At every control point (every ``control_interval`` steps) the current
stage sets the three cell strain rates [1/s] (compression positive, the cell length obeys
``dl_k/dt = -rate_k l_k``) from the latest measurements, and says whether it is finished. Every
stage also stops on ``max_time`` [s] or ``max_steps``; a stage given neither is bounded by
:data:`DEFAULT_MAX_STEPS`, and reaching that bound before the target raises
:class:`densecontact.RunLimitError` (a bound the user gives ends the stage without error).
Stages refuse targets they cannot reach: a density target without net compression, a pressure
target without any compressing axis, an unbounded hold of a packing whose contacts carry no force.
"""

import math
from dataclasses import asdict, dataclass

import numpy as np

from densecontact import checks


DEFAULT_MAX_STEPS = 10_000_000
"""Steps a stage without ``max_steps`` and ``max_time`` may take before it is stopped with an error
(about a thousand times a compaction from D = 0.6 to 0.95 at I = 1e-3)."""


def _optional(check, name, value, *args):
    return None if value is None else check(name, value, *args)


@dataclass(frozen=True)
class _Stage:
    max_time: float = None
    max_steps: int = None

    def __post_init__(self):
        _optional(checks.positive, "max_time", self.max_time)
        _optional(checks.integer, "max_steps", self.max_steps, 1)

    def limit_reason(self, elapsed_time, elapsed_steps):
        """Why the stage stops on its time or step limit, or ``None``."""
        if self.max_time is not None and elapsed_time >= self.max_time:
            return f"max_time {self.max_time:g} s reached"
        if self.max_steps is not None and elapsed_steps >= self.max_steps:
            return f"max_steps {self.max_steps} reached"
        return None

    @property
    def bounded(self):
        """Whether the user gave the stage a bound (``max_time`` or ``max_steps``)."""
        return self.max_time is not None or self.max_steps is not None

    def check_state(self, sim, measured):
        """Raise ``ValueError`` if the stage cannot reach its target from this state (default: no check)."""

    def steps_allowed(self, sim, n_steps):
        """Shorten a chunk of ``n_steps`` so as not to overshoot a target (default: unchanged)."""
        return n_steps

    def describe(self):
        """The stage as a JSON-ready dict (for ``run.json``)."""
        return {"stage": type(self).__name__, **asdict(self)}


@dataclass(frozen=True)
class Compression(_Stage):
    """Strain-controlled compression: constant rates, or a constant inertial number.

    Give exactly one of ``rate`` (isotropic, [1/s]), ``rates`` (per axis, a triaxial path; negative
    entries extend the cell) or ``inertial_number`` (isotropic, with the rate re-evaluated at every
    control point as ``I d_mean^-1 sqrt(P / rho_s)``, capped by ``max_rate``; docs/dem.md §3.2; the
    cap itself while no contact carries force, where P is only kinetic and would stall a loose packing).
    The stage ends at ``to_density`` (mass-based relative density; the last chunk is shortened
    to land on it within one step) or ``to_pressure`` [Pa].

    ``max_rate`` [1/s] defaults to ``1e-4 / dt_max`` (dt_max: the reference time step of the law at
    1 % overlap), so that neighbours approach affinely by at most 1e-4 of their distance per step.
    """

    to_density: float = None
    to_pressure: float = None
    rate: float = None
    rates: tuple = None
    inertial_number: float = None
    max_rate: float = None

    def __post_init__(self):
        super().__post_init__()
        given = [x is not None for x in (self.rate, self.rates, self.inertial_number)]
        if sum(given) != 1:
            raise ValueError("give exactly one of rate, rates or inertial_number")
        _optional(checks.positive, "rate", self.rate)
        _optional(checks.positive, "inertial_number", self.inertial_number)
        _optional(checks.positive, "max_rate", self.max_rate)
        _optional(checks.positive, "to_density", self.to_density)
        _optional(checks.positive, "to_pressure", self.to_pressure)
        if self.rates is not None:
            object.__setattr__(self, "rates", tuple(checks.finite_array("rates", self.rates, shape=(3,)).tolist()))
            if self.to_density is not None and not sum(self.rates) > 0.0:
                raise ValueError(f"rates must compress the cell (sum > 0) to reach to_density, got {self.rates}")
            if self.to_pressure is not None and not max(self.rates) > 0.0:
                raise ValueError(f"rates must compress along at least one axis to reach to_pressure, "
                                 f"got {self.rates}")
        if self.to_density is None and self.to_pressure is None and not self.bounded:
            raise ValueError("a compression needs to_density, to_pressure, max_time or max_steps")

    def strain_rates(self, sim, measured):
        """Rates for the next chunk [1/s]."""
        if self.rates is not None:
            return np.array(self.rates)
        if self.rate is not None:
            return np.full(3, self.rate)
        cap = self.max_rate if self.max_rate is not None else 1e-4 / sim.dt_max
        pressure = measured["pressure"]
        if pressure <= 0.0 or not math.isfinite(measured["unbalanced_force_ratio"]):
            # unloaded, or a gas whose pressure is only kinetic (no contact carries force): a rate
            # from it would stall the compression of a loose packing
            return np.full(3, cap)
        diameter = 2.0 * float(np.mean(sim.radius))
        rate = self.inertial_number / diameter * math.sqrt(pressure / sim.settings["particle_density"])
        return np.full(3, min(rate, cap))

    def target_reason(self, sim, measured):
        """Why the stage is finished, or ``None``."""
        if self.to_density is not None and measured["relative_density"] >= self.to_density * (1 - 1e-12):
            return f"relative density {measured['relative_density']:.6g} reached"
        if self.to_pressure is not None and measured["pressure"] >= self.to_pressure:
            return f"pressure {measured['pressure']:.6g} Pa reached"
        return None

    def steps_allowed(self, sim, n_steps):
        if self.to_density is None:
            return n_steps
        volumetric_rate = float(np.sum(sim.rates))
        if volumetric_rate <= 0.0:
            return n_steps
        remaining = math.log(self.to_density / sim.relative_density) / volumetric_rate
        return max(1, min(n_steps, math.ceil(remaining / sim.dt)))


@dataclass(frozen=True)
class PressureControl(_Stage):
    """Stress-controlled servo to a target pressure (or to three normal stresses).

    Per axis ``rate_k = gain (sigma*_k - sigma_kk) / sigma*_k`` capped at ``|rate_k| <= max_rate``
    (a normalised proportional servo, docs/dem.md §3.3). ``max_rate`` defaults to the rate that keeps
    the inertial number ``inertial_number`` at the target pressure, ``gain`` to
    ``20 max_rate`` (full speed while more than 5 % off target). The stage ends when every
    normal stress is within ``tolerance`` (relative) and the unbalanced-force ratio is below
    ``unbalanced_force_ratio``.
    """

    pressure: float = None
    stresses: tuple = None
    gain: float = None
    max_rate: float = None
    inertial_number: float = 1e-3
    tolerance: float = 1e-3
    unbalanced_force_ratio: float = 1e-3

    def __post_init__(self):
        super().__post_init__()
        if (self.pressure is None) == (self.stresses is None):
            raise ValueError("give exactly one of pressure or stresses")
        _optional(checks.positive, "pressure", self.pressure)
        if self.stresses is not None:
            values = checks.finite_array("stresses", self.stresses, shape=(3,))
            if np.any(values <= 0):
                raise ValueError(f"stresses must be > 0 (compression positive), got {values}")
            object.__setattr__(self, "stresses", tuple(values.tolist()))
        _optional(checks.positive, "gain", self.gain)
        _optional(checks.positive, "max_rate", self.max_rate)
        checks.positive("inertial_number", self.inertial_number)
        checks.positive("tolerance", self.tolerance)
        checks.positive("unbalanced_force_ratio", self.unbalanced_force_ratio)

    def _targets(self):
        if self.pressure is not None:
            return np.full(3, self.pressure)
        return np.array(self.stresses)

    def _cap(self, sim):
        if self.max_rate is not None:
            return self.max_rate
        diameter = 2.0 * float(np.mean(sim.radius))
        target = float(np.mean(self._targets()))
        return self.inertial_number / diameter * math.sqrt(target / sim.settings["particle_density"])

    def strain_rates(self, sim, measured):
        targets = self._targets()
        cap = self._cap(sim)
        gain = self.gain if self.gain is not None else 20.0 * cap
        if self.pressure is not None:
            error = np.full(3, (self.pressure - measured["pressure"]) / self.pressure)
        else:
            normal = np.array([measured["stress_xx"], measured["stress_yy"], measured["stress_zz"]])
            error = (targets - normal) / targets
        return np.clip(gain * error, -cap, cap)

    def target_reason(self, sim, measured):
        if self.pressure is not None:
            error = abs(measured["pressure"] - self.pressure) / self.pressure
        else:
            normal = np.array([measured["stress_xx"], measured["stress_yy"], measured["stress_zz"]])
            error = float(np.max(np.abs(normal - self._targets()) / self._targets()))
        if error <= self.tolerance and measured["unbalanced_force_ratio"] <= self.unbalanced_force_ratio:
            return f"stress within {error:.2g} of target, unbalanced-force ratio {measured['unbalanced_force_ratio']:.2g}"
        return None


@dataclass(frozen=True)
class Hold(_Stage):
    """Fixed cell: relax until the unbalanced-force ratio is below ``unbalanced_force_ratio``.

    Without ``max_steps`` or ``max_time`` the hold refuses (``ValueError``) a packing in which no
    contact carries force: its ratio is undefined (inf) and would stay so.
    """

    unbalanced_force_ratio: float = 1e-3

    def __post_init__(self):
        super().__post_init__()
        checks.positive("unbalanced_force_ratio", self.unbalanced_force_ratio)

    def strain_rates(self, sim, measured):
        return np.zeros(3)

    def check_state(self, sim, measured):
        if not self.bounded and not math.isfinite(measured["unbalanced_force_ratio"]):
            raise ValueError(
                "a Hold cannot reach an unbalanced-force ratio: no contact of the packing carries force "
                f"(relative density {measured['relative_density']:.4g}, loose or come apart); compress it "
                "further first, or give the hold max_steps or max_time")

    def target_reason(self, sim, measured):
        if measured["unbalanced_force_ratio"] <= self.unbalanced_force_ratio:
            return f"unbalanced-force ratio {measured['unbalanced_force_ratio']:.3g} reached"
        return None
