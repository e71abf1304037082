"""The state of a periodic DEM run and its stepping: particles, cell, contacts, law, settings.

A :class:`Simulation` owns the arrays the numba kernels work on (particles in cell-list order,
re-sorted at every neighbour-list rebuild; ``ids`` maps back to the input order), steps them with
:meth:`Simulation.advance` at the cell strain rates in :attr:`Simulation.rates`, and measures the
packing with :meth:`Simulation.measure`. Protocols and output live in :mod:`dem_mini.run`.
"""

import math

import numba
import numpy as np

from dem_contact import engine
from dem_contact._cell_kernels import MAX_PLANES
from dem_contact._frenning_layout import FLOOR_VOLUME_RATIO
from densecontact import DivergenceError, checks

from . import _measure_kernels, _neighbour_kernels, _state_kernels, _step_kernels
from .neighbours import bin_order, fitted_skin, neighbour_list
from .packing import Packing

_PARTICLE_ARRAYS = ("s", "u", "acc", "omega", "angular_acc", "radius", "req", "mass", "inertia", "ids", "free",
                    "slope", "cell_volume", "cell_open")
_CONTACT_STATE = ("history", "tangential")
_REFERENCE_OVERLAP = 0.01
_REFERENCE_CONTACTS = 12
MAX_BLOCKS = 4
"""The force pass splits the rows into one block per numba thread (at most this many), each with
its own force buffer; results are bit-identical for the same number of threads."""
INITIAL_INFLATION = 1.05
"""Particle-state law: the neighbour list starts with radii 1.05 R_p0 (a free radius exceeds R_p0
as the particle densifies) and widens by :data:`INFLATION_GROWTH` when a free radius nears it."""
INFLATION_GROWTH = 1.08
SLOPE_INTERVAL = 10
"""Particle-state law: steps between the finite-difference refreshes of dS/dR_eq (M-36)."""
CELL_INTERVAL = 10
"""Particle-state law: steps between rebuilds of the particles' cells (carried to first order between)."""
STATE_INTERVAL = 1
"""Particle-state law: default steps between full per-particle passes (``state_interval``)."""
_COINCIDENT = 1e-6
"""Centres closer than this fraction of R_i + R_j are refused: the contact normal is undefined."""
_LAW_ATTRIBUTES = ("law_id", "params", "table", "has_history", "uses_equivalent_radius", "radius",
                   "stiffness")
_VOLUMETRIC_LAWS = (engine.FRENNING_HYDROSTATIC, engine.FRENNING_PARTICLE, engine.FRENNING_TABULATED,
                    engine.FRENNING_PARTICLE_TABULATED, engine.PARTICLE_STATE)


def max_relative_density(law):
    """The largest mass-based relative density ``sum V_p0 / V_cell`` the law can represent.

    The Frenning laws carry the particles' elastic volume loss: their bulk branch is exact down to
    J = V / V_0 = 1/2 (``dem_contact._frenning_layout.FLOOR_VOLUME_RATIO``), hence 2. The
    independent-contact laws (Hertz, Thornton-Ning, Storakers, truncated geometry) keep every
    particle's volume: past 1 the spheres would hold more solid than the cell, hence 1.
    """
    return 1.0 / FLOOR_VOLUME_RATIO if law.law_id in _VOLUMETRIC_LAWS else 1.0


def check_law(law):
    """Refuse an object that is not a :mod:`dem_contact` law the engine can dispatch.

    The engine's dispatchers (:func:`dem_contact.engine.pair_force`) do not check the law id in
    the hot loop; an id they do not know would silently take another law's branch. It is checked
    here, once, where a simulation is built.
    """
    missing = [name for name in _LAW_ATTRIBUTES if not hasattr(law, name)]
    if missing:
        raise ValueError(f"law must be a dem_contact contact law, got a {type(law).__name__} "
                         f"without {', '.join(missing)}")
    if isinstance(law.law_id, (bool, np.bool_)) or law.law_id not in engine.LAW_NAMES:
        known = ", ".join(f"{k} ({name})" for k, name in engine.LAW_NAMES.items())
        raise ValueError(f"law.law_id must be one of {known}, got {law.law_id!r}")


class Simulation:
    """A periodic packing under a contact law, ready to be stepped.

    Parameters
    ----------
    packing : Packing
        Initial positions, radii (the initial radii R_p0) and cell.
    law : dem_contact.ContactLaw
        Normal contact law (``law_id``, ``params``, ``table``, ``has_history``,
        ``uses_equivalent_radius``); its ``law_id`` is checked (:func:`check_law`).
    particle_density : float
        Solid density [kg/m^3], > 0.
    local_damping : float
        Cundall's local non-viscous damping coefficient, in [0, 1).
    viscous_damping : float
        Damping ratio zeta of a normal contact dashpot ``2 zeta sqrt(m_eff k_n)``, >= 0.
    friction : float
        Coulomb friction coefficient, >= 0; 0 means frictionless (no rotations, no tangential
        history are allocated or computed).
    tangential_ratio : float
        Tangential over normal tangent stiffness, > 0 (used with friction only).
    dt : float, optional
        Fixed time step [s]; refused if above the stability bound of the initial contacts (without
        contacts: of one contact at 1 % overlap of the lightest particle), and the run stops if
        the contacts stiffen past it. Default: adaptive.
    dt_safety : float
        Adaptive dt as a fraction of the Gershgorin stability bound ``sqrt(2 m_i / K_i)``, in (0, 1].
    skin_fraction : float
        Verlet skin as a fraction of the mean diameter, in (0, 1].
    state_interval : int
        Particle-state law only: steps between full per-particle passes, >= 1 (default
        :data:`STATE_INTERVAL`); between them each contact side is carried to first order
        (:mod:`dem_mini._state_kernels`, docs/dem.md §3.7). 1 is the exact per-step scheme.
    """

    def __init__(self, packing, law, *, particle_density=1000.0, local_damping=0.7,
                 viscous_damping=0.0, friction=0.0, tangential_ratio=0.8, dt=None,
                 dt_safety=0.5, skin_fraction=0.1, state_interval=STATE_INTERVAL):
        if not isinstance(packing, Packing):
            raise ValueError(f"packing must be a dem_mini.Packing, got {type(packing).__name__}")
        check_law(law)
        self.law = law
        self.particle_state = law.law_id == engine.PARTICLE_STATE
        if self.particle_state and (friction or viscous_damping):
            raise ValueError("friction and viscous_damping must be 0 with the particle-state law "
                             f"(frictionless, Cundall damping only), got {friction!r} and {viscous_damping!r}")
        self.inflation = INITIAL_INFLATION if self.particle_state else 1.0
        self.largest_free_ratio = 0.0
        self.settings = {
            "particle_density": checks.positive("particle_density", particle_density),
            "local_damping": checks.in_range("local_damping", local_damping, 0.0, 1.0, low_open=False),
            "viscous_damping": checks.non_negative("viscous_damping", viscous_damping),
            "friction": checks.non_negative("friction", friction),
            "tangential_ratio": checks.positive("tangential_ratio", tangential_ratio),
            "dt": None if dt is None else checks.positive("dt", dt),
            "dt_safety": checks.in_range("dt_safety", dt_safety, 0.0, 1.0, high_open=False),
            "skin_fraction": checks.in_range("skin_fraction", skin_fraction, 0.0, 1.0, high_open=False),
            "state_interval": checks.integer("state_interval", state_interval, low=1),
        }
        if self.settings["state_interval"] > 1 and not self.particle_state:
            raise ValueError(f"state_interval must be 1 for the law {law.name!r}: it applies to the "
                             f"particle-state law only, got {state_interval!r}")
        self.initial_lengths = packing.lengths.copy()
        self.lengths = packing.lengths.copy()
        self.rates = np.zeros(3)
        self.time = 0.0
        self.step = 0
        self.rebuilds = 0
        radius = packing.radii.copy()
        self._fit_skin(radius)
        self._init_particles(packing, radius)
        self._init_time_step()

    # -- set-up ------------------------------------------------------------------------------

    def _fit_skin(self, radius):
        """Verlet skin (``skin_fraction`` of the mean diameter, less in a small cell:
        :func:`dem_mini.neighbours.fitted_skin`) and list reach for the current cell and inflation."""
        diameter = 2.0 * float(np.mean(radius))
        self.skin = fitted_skin(self.lengths, 2.0 * self.inflation * float(np.max(radius)),
                                self.settings["skin_fraction"] * diameter, diameter)
        self.list_reach = 2.0 * self.inflation * float(np.max(radius)) + self.skin  # below min(l)/2 by construction

    def _init_particles(self, packing, radius):
        n = packing.n
        rho = self.settings["particle_density"]
        frictional = self.frictional
        self.s = packing.fractional()
        self.u = np.zeros((n, 3))
        self.acc = np.zeros((n, 3))
        self.radius = radius
        self.mass = rho * 4.0 / 3.0 * np.pi * radius**3
        self.req = radius.copy() if self.law.uses_equivalent_radius else np.zeros(0)
        self.free = radius.copy() if self.particle_state else np.zeros(0)
        self.slope = np.zeros(n if self.particle_state else 0)
        self.cell_volume = np.zeros(n if self.particle_state else 0)
        self.cell_open = np.ones(n if self.particle_state else 0, dtype=np.bool_)
        self.ids = np.arange(n, dtype=np.int64)
        rotational = n if frictional else 0
        self.omega = np.zeros((rotational, 3))
        self.angular_acc = np.zeros((rotational, 3))
        self.inertia = 0.4 * self.mass[:rotational] * radius[:rotational] ** 2
        self.force = np.zeros((n, 3))
        self.torque = np.zeros((rotational, 3))
        self.start = np.zeros(n + 1, dtype=np.int64)
        self.neighbours = np.zeros(0, dtype=np.int64)
        self.history = np.zeros(0)
        self.tangential = np.zeros((0, 3))
        self.rebuild()
        self._check_coincident()

    def _check_coincident(self):
        """Refuse pairs whose centres (nearly) coincide: no contact normal, NaN forces."""
        rows = np.repeat(np.arange(self.n), np.diff(self.start))
        cols = self.neighbours
        ds = self.s[cols] - self.s[rows]
        ds -= np.round(ds)
        distance = np.linalg.norm(ds * self.lengths, axis=1)
        close = distance < _COINCIDENT * (self.radius[rows] + self.radius[cols])
        if np.any(close):
            k = int(np.argmax(close))
            i, j = sorted((int(self.ids[rows[k]]), int(self.ids[cols[k]])))
            raise ValueError(
                f"particles {i} and {j} have coincident centres (distance {distance[k]:.3g} m, less than "
                f"{_COINCIDENT:g} (R_i + R_j)): the contact normal is undefined; move them apart")

    def _init_time_step(self):
        law = self.law
        r_min = float(np.min(self.radius))
        # pair tangent stiffness at 1 % overlap of the law's radius, scaled to the smallest particle
        k_ref = float(law.stiffness(np.array([2.0 * _REFERENCE_OVERLAP * law.radius]))[0]) * r_min / law.radius
        m_min = float(np.min(self.mass))
        if not (math.isfinite(k_ref) and k_ref > 0.0):
            raise ValueError(f"law {law.name!r} gives a non-positive stiffness {k_ref!r} at 1 % overlap")
        self.dt_max = self.settings["dt_safety"] * math.sqrt(2.0 * m_min / (_REFERENCE_CONTACTS * k_ref))
        self.dt = 0.0
        self._call_advance(0, True)  # forces of the initial state, no kick (dt = 0)
        fixed = self.settings["dt"]
        bound = math.sqrt(2.0 / self.max_stiffness_over_mass) if self.max_stiffness_over_mass > 0 else math.inf
        if fixed is None:
            self.dt = min(self.dt_max, self.settings["dt_safety"] * bound)
        elif fixed > bound:
            raise ValueError(f"dt must be <= the stability bound sqrt(2 m_i/K_i) = {bound:.6g} s of "
                             f"the initial packing, got {fixed!r}")
        elif bound == math.inf and fixed > math.sqrt(2.0 * m_min / k_ref):
            raise ValueError(
                f"dt must be <= {math.sqrt(2.0 * m_min / k_ref):.6g} s, the stability bound sqrt(2 m/k) of "
                f"one contact at 1 % overlap of the lightest particle (the packing has no contacts yet "
                f"to bound it), got {fixed!r}")
        else:
            self.dt = fixed

    # -- properties --------------------------------------------------------------------------

    @property
    def n(self):
        """Number of particles."""
        return self.radius.shape[0]

    @property
    def force_blocks(self):
        """Row blocks of the force pass, one per numba thread (at most :data:`MAX_BLOCKS`); a run
        continues bit-identically only with the same number."""
        return max(1, min(numba.get_num_threads(), MAX_BLOCKS))

    @property
    def frictional(self):
        """Whether friction (and so rotation and tangential history) is on."""
        return self.settings["friction"] > 0.0

    @property
    def volume(self):
        """Current cell volume [m^3]."""
        return float(np.prod(self.lengths))

    @property
    def solid_volume(self):
        """Total initial particle volume sum V_p0 [m^3]."""
        return float(np.sum(4.0 / 3.0 * np.pi * self.radius**3))

    @property
    def relative_density(self):
        """Mass-based relative density ``sum V_p0 / V_cell``."""
        return self.solid_volume / self.volume

    # -- neighbour list ----------------------------------------------------------------------

    def rebuild(self):
        """Sort particles by cell-list bin, rebuild the neighbour list, carry contact state over."""
        try:
            self._fit_skin(self.radius)
        except ValueError as error:
            raise DivergenceError(f"the cell shrank too far: {error}", self.step, self.time) from None
        order = bin_order(self.s, self.lengths, self.list_reach)
        for name in _PARTICLE_ARRAYS:
            array = getattr(self, name)
            if array.shape[0]:
                setattr(self, name, np.ascontiguousarray(array[order]))
        old_start, old_neighbours = self.start, self.neighbours
        self.start, self.neighbours = neighbour_list(self.s, self.inflation * self.radius, self.lengths, self.skin)
        m = self.neighbours.shape[0]
        if self.law.has_history:
            self.history = self._carry(old_start, old_neighbours, self.history.reshape(-1, 1), order,
                                       False)[:, 0].copy()
        if self.frictional:
            self.tangential = self._carry(old_start, old_neighbours, self.tangential, order, True)
        self.contact_force = np.zeros(m)
        self._split_rows()
        if self.particle_state:
            self._build_adjacency()
        self.s_build = self.s.copy()
        self.lengths_build = self.lengths.copy()
        self.rebuilds += 1

    def _split_rows(self):
        """Row blocks of equal pair counts, one per thread, and their force buffers."""
        n_blocks = self.force_blocks
        bounds = np.searchsorted(self.start, np.arange(1, n_blocks) * self.neighbours.shape[0] / n_blocks)
        self.blocks = np.concatenate([[0], bounds, [self.n]]).astype(np.int64)
        if getattr(self, "force_parts", np.zeros((0, 0, 3))).shape[0] != n_blocks:
            n, rotational, n_req = self.n, self.omega.shape[0], self.req.shape[0]
            self.force_parts = np.zeros((n_blocks, n, 3))
            self.stiffness_parts = np.zeros((n_blocks, n))
            self.torque_parts = np.zeros((n_blocks, rotational, 3))
            self.virial_parts = np.zeros((n_blocks, n_req, 2))

    def _build_adjacency(self):
        """Particle-state law: both directions of the list, particle blocks and side arrays."""
        self.adj_start, self.adj_other, _, self.pair_slots = _state_kernels.adjacency(self.start, self.neighbours,
                                                                                     self.n)
        self.max_planes = int(max(1, np.max(np.diff(self.adj_start))))
        if self.max_planes > MAX_PLANES:
            raise DivergenceError(f"a particle has {self.max_planes} listed neighbours, more than the "
                                  f"particle-state law's {MAX_PLANES} planes", self.step, self.time)
        n_blocks = self.blocks.shape[0] - 1
        self.particle_blocks = np.linspace(0, self.n, n_blocks + 1).round().astype(np.int64)
        self.side_force = np.zeros(self.adj_other.shape[0])
        self.side_area = np.zeros(self.adj_other.shape[0])
        self.pass_distance = np.zeros(self.adj_other.shape[0])
        self.side_stiffness = np.zeros(self.adj_other.shape[0])
        self.facet_slot = np.zeros(self.adj_other.shape[0])
        self.reference_slot = np.zeros(self.adj_other.shape[0])
        self.cell_fresh = False

    def _carry(self, old_start, old_neighbours, values, order, odd):
        return _neighbour_kernels.carry_history(old_start, old_neighbours, np.ascontiguousarray(values),
                                                self.start, self.neighbours, order, odd)

    # -- stepping ----------------------------------------------------------------------------

    def advance(self, n_steps):
        """Run ``n_steps`` steps at the current :attr:`rates`; raise ``DivergenceError`` on divergence."""
        remaining = checks.integer("n_steps", n_steps, low=0)
        pending = False
        while True:
            steps, status = self._call_advance(remaining, pending)
            remaining -= steps
            if status == _step_kernels.OK:
                return
            if status == _step_kernels.REBUILD:
                self.rebuild()
                pending = True
                continue
            if status == _state_kernels.WIDER_LIST:
                self.inflation *= INFLATION_GROWTH
                self.rebuild()
                pending = True
                continue
            raise DivergenceError(self._describe(status), self.step, self.time)

    def _call_advance(self, n_steps, pending):
        if self.particle_state:
            return self._call_state_advance(n_steps, pending)
        law, cfg = self.law, self.settings
        steps, status, dt, elapsed, max_km = _step_kernels.advance(
            n_steps, pending, law.law_id, law.params, law.table, self.s, self.u, self.acc,
            self.omega, self.angular_acc, self.radius, self.req, self.mass, self.inertia,
            self.lengths, self.rates, self.start, self.neighbours, self.blocks, self.history,
            self.tangential, self.contact_force, cfg["friction"], cfg["tangential_ratio"],
            cfg["viscous_damping"], cfg["local_damping"], self.force, self.torque, self.force_parts,
            self.stiffness_parts, self.torque_parts, self.virial_parts, self.s_build,
            self.lengths_build, self.skin, self.list_reach, self.dt, self.dt_max, cfg["dt_safety"],
            cfg["dt"] is None)
        self.step += steps
        self.time += elapsed
        self.dt = dt
        self.max_stiffness_over_mass = max_km
        return steps, status

    def _call_state_advance(self, n_steps, pending):
        law, cfg = self.law, self.settings
        steps, status, dt, elapsed, max_km, largest = _state_kernels.advance(
            n_steps, pending, law.params, law.table, self.s, self.u, self.acc, self.radius, self.req, self.free,
            self.slope, self.cell_volume, self.cell_open, self.mass, self.lengths, self.rates, self.start,
            self.neighbours, self.blocks, self.adj_start, self.adj_other, self.pair_slots, self.facet_slot,
            self.reference_slot, self.particle_blocks, self.max_planes, self.side_force, self.side_area,
            self.pass_distance, self.side_stiffness, self.contact_force, 2.0 * law.E / (1.0 - law.nu**2),
            law.bulk_modulus, cfg["local_damping"], self.force, self.force_parts, self.stiffness_parts, self.s_build,
            self.lengths_build, self.skin, self.list_reach, self.inflation, cfg["state_interval"], SLOPE_INTERVAL,
            CELL_INTERVAL, self.step, self.cell_fresh, self.largest_free_ratio, self.dt, self.dt_max,
            cfg["dt_safety"], cfg["dt"] is None)
        self.cell_fresh = True
        self.step += steps
        self.time += elapsed
        self.dt = dt
        self.max_stiffness_over_mass = max_km
        self.largest_free_ratio = largest
        return steps, status

    def _describe(self, status):
        if status == _step_kernels.NON_FINITE:
            return "non-finite velocities: the contact forces diverged (time step too large for the law?)"
        if status == _step_kernels.DT_TOO_LARGE:
            bound = math.sqrt(2.0 / self.max_stiffness_over_mass)
            return (f"the fixed time step {self.dt:.6g} s exceeds the stability bound "
                    f"sqrt(2 m_i/K_i) = {bound:.6g} s as the contacts stiffened (use an adaptive dt)")
        return (f"a particle moved more than half the Verlet skin ({self.skin:.3g} m) in one step: "
                "velocities blew up")

    # -- state for checkpoints ---------------------------------------------------------------

    def state(self):
        """Every array and scalar needed to continue the run bit-identically (a dict of arrays)."""
        names = _PARTICLE_ARRAYS + _CONTACT_STATE + (
            "start", "neighbours", "blocks", "contact_force", "force", "torque", "s_build",
            "lengths_build", "lengths", "rates", "initial_lengths")
        if self.particle_state:
            names += ("free", "slope", "cell_volume", "cell_open")
        state = {name: getattr(self, name) for name in names}
        for name in ("time", "step", "dt", "rebuilds", "max_stiffness_over_mass", "dt_max", "inflation"):
            state[name] = np.array(getattr(self, name))
        return state

    def restore(self, state):
        """Load a :meth:`state` dict (a checkpoint of a run of this packing, law and settings).

        Everything is checked before anything is set: the names, dtypes and shapes (particle
        arrays against this simulation, contact arrays against the stored neighbour list), the
        indices (``ids`` a permutation, the list within range) and the radii and masses per
        particle; a state of another run raises ``ValueError`` instead of reaching the kernels.
        """
        values = self._checked_state(state)
        for name, value in values.items():
            if value.ndim == 0:
                setattr(self, name, value.item())
            else:
                setattr(self, name, np.ascontiguousarray(value))
        self._split_rows()
        if self.particle_state:
            self._build_adjacency()

    def _checked_state(self, state):
        expected = self.state()
        if not isinstance(state, dict):
            raise ValueError(f"state must be a dict of arrays from Simulation.state(), got {type(state).__name__}")
        missing, unknown = sorted(set(expected) - set(state)), sorted(set(state) - set(expected))
        if missing or unknown:
            raise ValueError(f"state is not one of this simulation: missing {missing}, unknown {unknown}")
        values = {name: np.asarray(state[name]) for name in expected}
        pairs = values["neighbours"].shape[0] if values["neighbours"].ndim == 1 else -1
        for name, current in expected.items():
            value, want = values[name], current.shape
            if name in ("neighbours", "contact_force"):
                want = (pairs,)
            elif name == "history":
                want = (pairs,) if self.law.has_history else (0,)
            elif name == "tangential":
                want = (pairs, 3) if self.frictional else (0, 3)
            elif name == "blocks":  # recomputed for this process's threads
                want = value.shape if value.ndim == 1 else (-1,)
            if value.dtype != current.dtype or value.shape != want:
                raise ValueError(
                    f"state[{name!r}] must be {current.dtype} of shape {want} for this simulation "
                    f"({self.n} particles, {'with' if self.frictional else 'no'} friction, law "
                    f"{self.law.name}), got {value.dtype} of shape {value.shape}")
        start, neighbours, ids = values["start"], values["neighbours"], values["ids"]
        if start[0] != 0 or start[-1] != pairs or np.any(np.diff(start) < 0) or (
                pairs and (neighbours.min() < 0 or neighbours.max() >= self.n)):
            raise ValueError("state['start'] and state['neighbours'] are not a neighbour list of this packing")
        if not np.array_equal(np.sort(ids), np.arange(self.n)):
            raise ValueError("state['ids'] must be a permutation of the particle indices")
        mine, theirs = np.argsort(self.ids), np.argsort(ids)
        for name in ("radius", "mass"):
            if not np.array_equal(values[name][theirs], getattr(self, name)[mine]):
                raise ValueError(f"state[{name!r}] differs from this simulation's: a state of another "
                                 "packing or particle density")
        return values

    def velocities(self):
        """Fluctuation velocities [m/s] in the input particle order (a copy)."""
        return self.u[np.argsort(self.ids)]

    def set_velocities(self, velocities):
        """Set the fluctuation velocities [m/s], given in the input particle order."""
        values = checks.finite_array("velocities", velocities, shape=(self.n, 3))
        self.u[:] = values[self.ids]

    def contact_forces(self):
        """The force-carrying contacts of the last force pass: ``(first, second, force)``, the two
        particles (input order, first < second) and the normal force [N] of each."""
        rows = np.repeat(np.arange(self.n), np.diff(self.start))
        carrying = self.contact_force > 0.0
        pair = np.sort(np.stack([self.ids[rows[carrying]], self.ids[self.neighbours[carrying]]]), axis=0)
        return pair[0], pair[1], self.contact_force[carrying].copy()

    def packing(self):
        """The current configuration as a :class:`Packing` in the input particle order."""
        order = np.argsort(self.ids)
        return Packing(self.s[order] * self.lengths, self.radius[order], self.lengths)

    # -- measurements ------------------------------------------------------------------------

    def measure(self):
        """Measurements of the current state (see :data:`dem_mini.run.HISTORY_COLUMNS`).

        Also sets :attr:`contact_energy_scale` = sum_c F_c delta_c [J], used to detect a
        kinetic-energy blow-up.
        """
        fabric, lens, force_sum, max_overlap_ratio, energy, contacts = _measure_kernels.contact_sums(
            self.s, self.radius, self.lengths, self.start, self.neighbours, self.contact_force,
            self.tangential)
        self.contact_energy_scale = energy
        volume = self.volume
        u = self.u
        kinetic_tensor = np.einsum("i,ia,ib->ab", self.mass, u, u)
        stress = (0.5 * (fabric + fabric.T) + kinetic_tensor) / volume
        pressure = float(np.trace(stress)) / 3.0
        n_contacts = int(contacts.sum()) // 2
        rattler = _measure_kernels.rattlers(self.s, self.radius, self.lengths, self.start,
                                            self.neighbours, contacts.copy(), 4)
        kept = ~rattler
        n_kept = int(kept.sum())
        kinetic = 0.5 * float(np.sum(self.mass * np.sum(u * u, axis=1)))
        if self.frictional:
            kinetic += 0.5 * float(np.sum(self.inertia * np.sum(self.omega**2, axis=1)))
        mean_contact_force = force_sum / n_contacts if n_contacts else 0.0
        net_force = float(np.mean(np.linalg.norm(self.force, axis=1)))
        strain = -np.log(self.lengths / self.initial_lengths)
        row = {
            "time": self.time,
            "step": self.step,
            "dt": self.dt,
            "relative_density": self.relative_density,
            "solid_fraction_pair_lens": (self.solid_volume - lens) / volume,
            "volumetric_strain": float(strain.sum()),
            "pressure": pressure,
            "coordination": 2.0 * n_contacts / self.n,
            "mechanical_coordination": float(contacts[kept].sum()) / n_kept if n_kept else 0.0,
            "rattler_fraction": 1.0 - n_kept / self.n,
            "kinetic_energy": kinetic,
            "unbalanced_force_ratio": net_force / mean_contact_force if mean_contact_force > 0.0 else math.inf,
            "inertial_number": self.inertial_number(pressure),
            "max_overlap_ratio": max_overlap_ratio,
            "rebuilds": self.rebuilds,
        }
        for a, axis in enumerate("xyz"):
            row[f"strain_{axis}{axis}"] = float(strain[a])
            row[f"strain_rate_{axis}{axis}"] = float(self.rates[a])
        for a, b in ((0, 0), (1, 1), (2, 2), (0, 1), (1, 2), (0, 2)):
            row["stress_" + "xyz"[a] + "xyz"[b]] = float(stress[a, b])
        if self.req.shape[0]:
            ratio = self.req / self.radius
            row["mean_req_ratio"] = float(np.mean(ratio))
            row["min_req_ratio"] = float(np.min(ratio))
        return row

    def inertial_number(self, pressure):
        """``I = max|rate| d_mean sqrt(rho_s / P)`` (0 at rest, inf without pressure)."""
        rate = float(np.max(np.abs(self.rates)))
        if rate == 0.0:
            return 0.0
        if pressure <= 0.0:
            return math.inf
        diameter = 2.0 * float(np.mean(self.radius))
        return rate * diameter * math.sqrt(self.settings["particle_density"] / pressure)
