"""Explicit quasi-static simulation of a meshed particle between rigid plane walls.

``Simulation(mesh, material, walls)`` builds the solid (one-point hexahedra, lumped masses), puts
rollers on the symmetry planes x = 0, y = 0, z = 0 (every node whose coordinate there is exactly
zero) and drives rigid frictionless plane walls n_k·x = d_k(t) — the three walls x = w_x(t),
y = w_y(t), z = w_z(t) of a :class:`~fem_reference.walls.WallSchedule`, or any
:class:`~fem_reference.walls.PlaneWall` each on its own schedule — by a kinematic node-to-plane
constraint with automatic release (docs/fem.md §3; ``_solver_kernels``). :meth:`Simulation.run`
integrates to the end of the schedule and returns a :class:`RunResult`; :meth:`Simulation.advance`
runs a given number of steps, so a caller can write histories and checkpoints between chunks
(:meth:`Simulation.save`, :meth:`Simulation.load`).

Time step: Δt = safety · min_e(V_e / A_max,e) / c_d, recomputed from the geometry at the end of
every chunk. The critical step of the octant mesh is 1.27–1.37 L_e/c_d for n = 3…6 by power
iteration (validation/studies/study_fem_mesh.py), 1.21 at n = 12 (docs/fem.md §3), so safety ≤ 1 is stable.
Damping: mass-proportional, c = 2 ξ ω₁, with ξ from the schedule and ω₁ = 2π/T₁ the planning
estimate of the fundamental frequency (:meth:`Material.fundamental_period`).

Every value a :class:`RunResult` holds is for the meshed body as is (an octant: forces and areas
are a quarter, volumes an eighth of the full particle's), in SI units.
"""

import dataclasses
import math

import numba
import numpy as np

from densecontact import DivergenceError, checks, io
from densecontact.progress import progress_bar

from . import _geometry_kernels as geometry
from . import _solver_kernels as kernels
from .element import Solid
from .walls import WallSet

# A run whose energies exceed the energy put in by this factor is unstable.
_ENERGY_GROWTH_LIMIT = 1.5
# Below this many elements a step is cheaper on one thread than the two parallel regions cost.
_PARALLEL_MIN_ELEMENTS = 2000


@dataclasses.dataclass(frozen=True)
class Output:
    """The state at one force evaluation (all values for the meshed body, SI units).

    Attributes
    ----------
    step, time, time_step : int, float, float
        Index of the force evaluation, its time [s] and the step size used after it [s].
    wall_position, wall_force : ndarray (n_walls,)
        Wall distances d_k [m]; the share of the internal force of the nodes each wall holds
        (−Σ f_int·n over its nodes where a node touches one wall) [N], compressive > 0.
    symmetry_reaction : ndarray (3,)
        Reaction of the symmetry planes x = 0, y = 0, z = 0 [N] (compressive > 0).
    contact_nodes : ndarray (n_walls,)
        Number of nodes in contact with each wall.
    volume : float
        Exact volume of the deformed mesh [m³].
    kinetic_energy : float
        ½ Σ m v^(n−½)·v^(n+½) [J].
    elastic_energy, hourglass_energy : float
        Stored energies Σ V0 W(F, b̄e) and Σ W_hg [J].
    plastic_dissipation, damping_dissipation : float
        Σ V0 σy ε̄p and ∫ c m v² dt [J].
    external_work, internal_work : float
        Work of the walls on the body, and of the internal forces, accumulated step by step [J].
    initial_kinetic_energy : float
        Kinetic energy of the initial velocity field [J].
    """

    step: int
    time: float
    time_step: float
    wall_position: np.ndarray
    wall_force: np.ndarray
    symmetry_reaction: np.ndarray
    contact_nodes: np.ndarray
    volume: float
    kinetic_energy: float
    elastic_energy: float
    hourglass_energy: float
    plastic_dissipation: float
    damping_dissipation: float
    external_work: float
    internal_work: float
    initial_kinetic_energy: float

    @property
    def energy_balance_error(self):
        """[W_ext + E_kin,0 − (E_kin + E_el + E_hg + D_p + D_damp)] / (W_ext + E_kin,0)."""
        supplied = self.external_work + self.initial_kinetic_energy
        held = (
            self.kinetic_energy + self.elastic_energy + self.hourglass_energy
            + self.plastic_dissipation + self.damping_dissipation
        )
        return (supplied - held) / supplied if supplied > 0.0 else 0.0


class RunResult:
    """Outputs of a run stacked into arrays: ``result.wall_force`` is (n_outputs, 3), and so on.

    Every :class:`Output` field is an attribute, plus ``energy_balance_error``.
    """

    def __init__(self, outputs):
        if not outputs:
            raise ValueError("a RunResult needs at least one output")
        self.outputs = list(outputs)
        for field in dataclasses.fields(Output):
            setattr(self, field.name, np.array([getattr(o, field.name) for o in self.outputs]))
        self.energy_balance_error = np.array([o.energy_balance_error for o in self.outputs])

    def __len__(self):
        return len(self.outputs)

    @property
    def final(self):
        """The last output."""
        return self.outputs[-1]


class ExplicitIntegration:
    """What the octant and the packing simulations share: the clock, the stable step from one pass
    over the elements, and checkpoints of ``state()``.

    A subclass holds ``mesh``, ``displacement``, ``clock`` = [t, Δt, previous Δt], ``material``,
    ``time_step_safety``, ``step`` and ``_length`` (the last inspection's min V/A_max, ``None``
    when stale), and may scale the step by ``_step_factor`` (1: no contact penalty).
    """

    _step_factor = 1.0

    @property
    def time(self):
        return float(self.clock[0])

    @property
    def time_step(self):
        """The step size in use [s] (0 before the first step)."""
        return float(self.clock[1])

    def stable_time_step(self):
        """safety · factor · min_e(V_e / A_max,e) / c_d in the current configuration [s]."""
        return self._time_step(self._inspect()[1])

    def planned_time_step(self):
        """The step size the next ``advance`` will use [s] (from the last inspection)."""
        if self._length is None:
            self._length = self._inspect()[1]
        return self._time_step(self._length)

    def _time_step(self, length):
        if not length > 0.0:
            raise DivergenceError("an element has lost its volume", self.step, self.time)
        return self.time_step_safety * self._step_factor * length / self.material.dilatational_wave_speed

    def _inspect(self):
        """(scaled Jacobians, min V/A_max) of the elements at the current displacement, one pass."""
        quality = np.empty(self.mesh.n_elements)
        length = geometry.inspect_elements(self.mesh.points, self.displacement, self.mesh.cells, quality)
        return quality, length

    def _start_chunk(self):
        """Fix the chunk's step (the planned one) in the clock and take one thread for a mesh below
        ``_PARALLEL_MIN_ELEMENTS`` elements; returns (Δt [s], the thread count to restore)."""
        dt = self.planned_time_step()
        self.clock[1] = dt
        if self.step == 0:
            self.clock[2] = dt
        threads = numba.get_num_threads()
        if self.mesh.n_elements < _PARALLEL_MIN_ELEMENTS:
            numba.set_num_threads(1)
        return dt, threads

    def _restore(self, state, targets):
        """Copy a saved ``state``: every entry of ``state()`` must be in it, each ``(name, array)``
        of ``targets`` gets ``state[name]`` (same shape), then the step."""
        missing = [name for name in self.state() if name not in state]
        if missing:
            raise ValueError(f"state must hold every entry of {type(self).__name__}.state(); missing {missing}")
        for name, target in targets:
            value = np.asarray(state[name])
            if value.shape != target.shape:
                raise ValueError(f"state[{name!r}] must have shape {target.shape}, got {value.shape}")
            target[:] = value
        self.step = int(state["step"])
        self._length = None

    def save(self, path):
        """Write ``state()`` to the ``.npz`` file ``path`` atomically."""
        return io.atomic_savez(path, **self.state())

    def load(self, path):
        """Continue from a file written by :meth:`save`."""
        self.load_state(io.load_npz(path))


class Simulation(ExplicitIntegration):
    """A particle mesh, its material and the wall schedule, integrated explicitly.

    Parameters
    ----------
    mesh : HexMesh
        The body; nodes with a coordinate exactly 0 get a roller on that symmetry plane.
    material : Material
        Its material.
    walls : WallSchedule, WallSet or sequence of PlaneWall
        The walls and their motion (a WallSchedule: the axis walls x, y, z). Every wall must start
        at or beyond the body (no initial penetration).
    stabilisation : {"gamma", "h"}
        Hourglass stabilisation vectors: Flanagan–Belytschko γ (default; passes the patch test) or
        Reese's h (the paper's variant).
    time_step_safety : float
        Δt as a fraction of min(V_e/A_max,e)/c_d, in (0, 1].
    hourglass_scale : float
        Factor on the hourglass moduli (see :class:`Solid`; 1 by default).
    initial_velocity : array_like (n_nodes, 3), optional
        Initial nodal velocities [m/s] (zero on roller dofs); default at rest.

    Attributes
    ----------
    displacement, velocity : ndarray (n_nodes, 3)
        u^n and v^(n−½) [m, m/s], in place; a caller may read them between chunks.
    contact : ndarray (n_nodes, n_walls) of int8
        1 where wall k holds a node in the last step (for contact areas).
    solid : Solid
        Mesh, material, element data and the plastic state (``solid.state``).
    walls : WallSet
        May be replaced between chunks (e.g. to stop a wall at first contact) by anything the
        ``walls`` parameter takes, with as many walls; the time runs on.
    """

    def __init__(
        self, mesh, material, walls, stabilisation="gamma", time_step_safety=0.85,
        initial_velocity=None, hourglass_scale=1.0,
    ):
        walls = WallSet.of(walls)
        self.time_step_safety = checks.in_range(
            "time_step_safety", time_step_safety, 0.0, 1.0, high_open=False
        )
        self.solid = Solid(mesh, material, stabilisation, hourglass_scale)
        self.mesh, self.material = mesh, material
        reach = walls.reach(mesh.points)
        if np.any(walls.start < reach * (1.0 - 1e-12)):
            raise ValueError(
                f"walls.start must be ≥ the body's extent {reach.tolist()} along each wall normal "
                f"(no initial penetration), got {walls.start.tolist()}"
            )
        speed_limit = 0.1 * material.shear_wave_speed
        if walls.max_speed() > speed_limit:
            raise ValueError(
                f"walls move at up to {walls.max_speed():.4g} m/s; must be ≤ 0.1 c_s = "
                f"{speed_limit:.4g} m/s for a quasi-static run (lengthen the schedule)"
            )
        self.masses = self.solid.lumped_masses()
        self.fixed = (mesh.points == 0.0).astype(np.int8)
        self.displacement = np.zeros_like(mesh.points)
        self.velocity = np.zeros_like(mesh.points)
        if initial_velocity is not None:
            velocity = checks.finite_array("initial_velocity", initial_velocity, shape=mesh.points.shape)
            if np.any(velocity[self.fixed == 1] != 0.0):
                raise ValueError("initial_velocity must be zero on the roller dofs of the symmetry planes")
            self.velocity[:] = velocity
        self.initial_kinetic_energy = 0.5 * float(self.masses @ (self.velocity**2).sum(axis=1))
        self.contact = np.zeros((mesh.n_nodes, len(walls)), dtype=np.int8)
        self.walls = walls
        self.step = 0
        self.clock = np.zeros(3)  # [time, Δt, Δt of the previous step]
        self.work = np.zeros(3)  # [W_ext, W_int, damping dissipation]
        self.totals = np.zeros(kernels.N_TOTALS)
        self._length = None  # min V/A_max of the last inspection: sets the next chunk's Δt
        self.min_scaled_jacobian = 1.0  # of the last inspection (end of the last chunk)
        self._energy_floor = 1e-12 * material.shear_modulus * mesh.volume()
        extent = float(np.ptp(mesh.points, axis=0).max())  # the radius, for an octant
        self.fundamental_frequency = 2.0 * math.pi / material.fundamental_period(extent)

    @property
    def walls(self):
        return self._walls

    @walls.setter
    def walls(self, walls):
        walls = WallSet.of(walls)
        if len(walls) != self.contact.shape[1]:
            raise ValueError(f"walls must keep the simulation's {self.contact.shape[1]} walls, got {len(walls)}")
        self._walls = walls
        self._wall_arrays = (
            walls.normals, walls.axes, walls.axis_walls, int(np.count_nonzero(walls.axes < 0)),
            *walls.kernel_arrays(),
        )

    def advance(self, n_steps):
        """Run ``n_steps`` steps (at least 1) and return the :class:`Output` of the last force evaluation.

        Raises
        ------
        DivergenceError
            On an inverted element (det F ≤ 0 in any step, or a corner Jacobian ≤ 0 at the end of
            the chunk), a non-finite value, or energies growing beyond the work put in.
        """
        n_steps = checks.integer("n_steps", n_steps, low=1)
        dt, threads = self._start_chunk()
        try:
            status, done = self._advance_kernels(n_steps)
        finally:
            numba.set_num_threads(threads)
        self.step += done
        if status == kernels.INVERTED:
            J = np.linalg.det(self.solid.deformation_gradients(self.displacement))
            worst = int(np.argmin(np.where(np.isfinite(J), J, -np.inf)))
            raise DivergenceError(
                f"inverted element {worst} (det F = {J[worst]:.3g})", self.step, self.time
            )
        if status == kernels.NON_FINITE:
            raise DivergenceError("non-finite nodal displacement or velocity", self.step, self.time)
        quality, self._length = self._inspect()
        worst = int(np.argmin(quality))
        self.min_scaled_jacobian = float(quality[worst])
        if not quality[worst] > 0.0:
            raise DivergenceError(
                f"inverted element {worst} (a corner's scaled Jacobian is {quality[worst]:.3g})",
                self.step, self.time,
            )
        output = self._output(dt)
        self._check_energy(output)
        return output

    def _advance_kernels(self, n_steps):
        return kernels.advance(
            n_steps, self.clock, self.fundamental_frequency,
            self.displacement, self.velocity, self.contact, self.masses, self.fixed,
            self.solid.node_offsets, self.solid.node_slots, *self.solid.kernel_arguments(),
            self.solid.element_forces, self.solid.element_energies,
            *self._wall_arrays,
            self.totals, self.work,
        )

    def run(self, output_every=None, callback=None, progress=None):
        """Integrate to the end of the wall schedule and return the outputs as a :class:`RunResult`.

        Parameters
        ----------
        output_every : int, optional
            Steps between outputs (default: about 100 outputs over the schedule).
        callback : callable, optional
            ``callback(output, simulation)`` after every output (histories, checkpoints).
        progress : bool, optional
            Show a progress bar (default: :func:`densecontact.progress.progress_enabled`).
        """
        end = self.walls.duration
        if output_every is None:
            output_every = max(1, int(end / self.stable_time_step() / 100))
        output_every = checks.integer("output_every", output_every, low=1)
        outputs = []
        bar = progress_bar(end, "fem_reference", unit="s", enabled=progress)
        with bar:
            while self.time < end * (1.0 - 1e-12):
                remaining = math.ceil((end - self.time) / self.planned_time_step())
                before = self.time
                output = self.advance(max(1, min(output_every, remaining)))
                outputs.append(output)
                bar.update(self.time - before)
                if callback is not None:
                    callback(output, self)
        return RunResult(outputs)

    def state(self):
        """Every array needed to continue the run bit for bit, as a dict (see :meth:`load_state`)."""
        return {
            "displacement": self.displacement.copy(),
            "velocity": self.velocity.copy(),
            "contact": self.contact.copy(),
            "plastic_metric": self.solid.state.plastic_metric.copy(),
            "plastic_strain": self.solid.state.plastic_strain.copy(),
            "clock": self.clock.copy(),
            "work": self.work.copy(),
            "step": np.array(self.step),
        }

    def load_state(self, state):
        """Continue from a :meth:`state` of a simulation of the same mesh, material and walls."""
        self._restore(state, (
            ("displacement", self.displacement), ("velocity", self.velocity),
            ("contact", self.contact), ("plastic_metric", self.solid.state.plastic_metric),
            ("plastic_strain", self.solid.state.plastic_strain), ("clock", self.clock),
            ("work", self.work),
        ))

    def _output(self, dt):
        """The Output of the last force evaluation (one step before the current displacement)."""
        time = self.time - self.clock[2]
        energies = self.solid.element_energies.sum(axis=0)
        t = self.totals
        force, count, reaction = np.empty(len(self.walls)), np.empty(len(self.walls)), np.empty(3)
        kernels.wall_totals(
            self.solid.element_forces.reshape(-1, 3), self.solid.node_offsets, self.solid.node_slots,
            self.fixed, self.contact, self.walls.normals, self.walls.axes, force, reaction, count,
        )
        return Output(
            step=self.step - 1,
            time=time,
            time_step=dt,
            wall_position=self.walls.position(time),
            wall_force=force,
            symmetry_reaction=reaction,
            contact_nodes=count,
            volume=float(energies[2]),
            kinetic_energy=float(t[kernels.KINETIC_CROSS]),
            elastic_energy=float(energies[0]),
            hourglass_energy=float(energies[1]),
            plastic_dissipation=self.solid.plastic_dissipation(),
            damping_dissipation=self._work_at_last_step(kernels.DAMPING_WORK),
            external_work=self._work_at_last_step(kernels.EXTERNAL_WORK),
            internal_work=self._work_at_last_step(kernels.INTERNAL_WORK),
            initial_kinetic_energy=self.initial_kinetic_energy,
        )

    def _work_at_last_step(self, which):
        """A running work sum at t^(N−1): the sums reach t^(N−½), so take off half the last increment."""
        return float(self.work[which] - 0.5 * self.totals[kernels.LAST_WORK + which])

    def _check_energy(self, output):
        # kinetic energy and work sums at t^(N−½), the stored energies at t^(N−1)
        supplied = float(self.work[kernels.EXTERNAL_WORK]) + output.initial_kinetic_energy
        held = (
            float(self.totals[kernels.KINETIC_HALF]) + output.elastic_energy
            + output.hourglass_energy + output.plastic_dissipation
            + float(self.work[kernels.DAMPING_WORK])
        )
        if held > _ENERGY_GROWTH_LIMIT * supplied + self._energy_floor:
            raise DivergenceError(
                f"energy blow-up: the body holds {held:.4g} J but only {supplied:.4g} J was put in "
                f"(time step {self.time_step:.3g} s too large for the mesh?)",
                self.step, self.time,
            )
