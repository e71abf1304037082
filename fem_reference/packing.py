"""Multi-particle FEM (MPFEM): meshed spheres in a periodic orthorhombic cell (docs/fem.md §7).

Every particle is a :func:`~fem_reference.mesh.sphere_mesh` scaled to its radius and placed at its
centre; all share one material, the element of the octant scenes and its central-difference node
pass (:func:`~fem_reference._solver_kernels.node_pass`, run with no walls and no rollers). The
particles touch each other and the periodic images of each other (and of themselves) through the
penalty node-to-surface contact of :mod:`fem_reference._contact_kernels`.

**The cell.** Its lengths L_a(t) follow a :class:`~fem_reference.walls.WallSchedule` of three
"walls" whose positions are the lengths. Nodes keep unwrapped coordinates (a particle's mesh is
never cut by the cell); after every step each particle is translated by ε c_p, with c_p its mass
centre and ε_a = L_a^(n+1)/L_a^n − 1: the affine remap of the particle centres that dem_mini applies
to its spheres, done rigidly so that the cell's deformation reaches the particles only through
their contacts. The remap's work on the contact energy is the external work (docs/fem.md §7.2).

**Contact stiffness.** k_s = α m_s (c_d/L₀)² on slave node s of mass m_s, with L₀ = min_e V_e/A_max,e
of the reference mesh and α = ``penalty``; the time step is the octant's, safety · L/c_d, times
:func:`time_step_factor` (docs/fem.md §7.3).
"""

import dataclasses
import math

import numba
import numpy as np

from densecontact import DivergenceError, checks

from . import _contact_kernels as contacts
from . import _geometry_kernels as geometry
from . import _solver_kernels as solver_kernels
from ._element_kernels import element_pass
from .element import Solid
from .mesh import HexMesh, sphere_mesh
from .solver import ExplicitIntegration
from .walls import WallSchedule, WallSet, body_damping, wall_distances

_ENERGY_GROWTH_LIMIT = 1.5
DEPTH_FRACTION = 0.5
"""Search depth d over the shortest edge of the surface faces (reference)."""


def time_step_factor(penalty):
    """1/√(1 + α): the factor on the element time step with contact stiffness α (docs/fem.md §7.3).

    A slave spring k_s = α m_s (c_d/L₀)² adds α(c_d/L₀)²(1 + Σ_a N_a² m_s/m_a) ≤ 2α(c_d/L₀)² to
    the largest squared frequency where neighbouring surface nodes have similar masses, and the
    element mesh alone has ω_max² = (2/r)² (c_d/L₀)² with r = 1.21–1.37 (docs/fem.md §3): the sum
    stays below (2/(safety · factor))² (c_d/L₀)² for any α and safety ≤ 1.
    """
    return 1.0 / math.sqrt(1.0 + checks.positive("penalty", penalty))


class Packing:
    """Spheres in a periodic orthorhombic cell, each meshed by :func:`sphere_mesh`.

    Parameters
    ----------
    centres : array_like (n_particles, 3)
        Particle centres [m].
    radii : array_like (n_particles,) or float
        Radii [m], > 0.
    lengths : array_like (3,)
        Cell lengths [m], > 0; the cell is [0, L₁) × [0, L₂) × [0, L₃), periodic.
    n, m : int
        Mesh parameters of every particle (:func:`octant_mesh`).

    Attributes
    ----------
    mesh : HexMesh
        All particles' elements; particle p owns nodes ``node_offsets[p]:node_offsets[p + 1]``.
    faces, face_particle : ndarray
        Surface quadrilaterals (outward-ordered) and their particle.
    slaves, slave_particle : ndarray
        Surface nodes (every one is a slave) and their particle; ``surface_row[node]`` is a
        node's index in ``slaves`` (−1 inside).
    """

    def __init__(self, centres, radii, lengths, n=6, m=4):
        self.centres = checks.finite_array("centres", centres, shape=(-1, 3))
        count = len(self.centres)
        if count == 0:
            raise ValueError("centres must hold at least one particle")
        self.radii = np.broadcast_to(np.asarray(radii, dtype=np.float64), (count,)).copy()
        if not np.all(self.radii > 0.0):
            raise ValueError(f"radii must be > 0, got min {self.radii.min():g}")
        self.lengths = checks.finite_array("lengths", lengths, shape=(3,))
        if not np.all(self.lengths > 0.0):
            raise ValueError(f"lengths must be > 0, got {self.lengths.tolist()}")
        self.template = sphere_mesh(radius=1.0, n=n, m=m)
        t = self.template
        self.mesh = HexMesh(
            np.concatenate([t.points * r + c for c, r in zip(self.centres, self.radii)]),
            np.concatenate([t.cells + p * t.n_nodes for p in range(count)]),
        )
        self.node_offsets = np.arange(count + 1, dtype=np.int64) * t.n_nodes
        self.node_particle = np.repeat(np.arange(count, dtype=np.int64), t.n_nodes)
        self.faces = np.ascontiguousarray(np.concatenate([t.faces + p * t.n_nodes for p in range(count)]))
        self.face_particle = np.repeat(np.arange(count, dtype=np.int64), len(t.faces))
        self.slaves = np.concatenate([t.surface_nodes + p * t.n_nodes for p in range(count)])
        self.slave_particle = np.repeat(np.arange(count, dtype=np.int64), len(t.surface_nodes))
        self.surface_row = np.full(self.mesh.n_nodes, -1, dtype=np.int64)
        self.surface_row[self.slaves] = np.arange(len(self.slaves))
        self.volumes = t.volume() * self.radii**3  # discrete reference volumes [m³]

    @property
    def n_particles(self):
        return len(self.centres)

    @property
    def relative_density(self):
        """Σ V_p / V_cell with the discrete particle volumes."""
        return float(self.volumes.sum() / np.prod(self.lengths))

    @classmethod
    def from_dem(cls, packing, n=6, m=4):
        """The particles and cell of a ``dem_mini.Packing`` (positions wrapped into the cell)."""
        lengths = np.asarray(packing.lengths, dtype=np.float64)
        return cls(np.asarray(packing.positions) % lengths, packing.radii, lengths, n, m)

    def __repr__(self):
        return (f"Packing({self.n_particles} particles, cell {self.lengths.tolist()}, "
                f"{self.mesh.n_elements} elements)")


@dataclasses.dataclass(frozen=True)
class PackingOutput:
    """The state at one force evaluation (SI units; stresses Cauchy, tension > 0).

    Attributes
    ----------
    step, time, time_step : int, float, float
    lengths : ndarray (3,)
        Cell lengths L_a [m].
    relative_density, solid_fraction : float
        Σ V0_p / V_cell (the particles' reference volumes) and Σ V_e / V_cell (deformed).
    contact_stress : ndarray (3, 3)
        sym(Σ_contacts F ⊗ (i L + g n)) / V_cell: the virial of the contact forces [Pa].
    element_stress : ndarray (3, 3)
        Σ_e V0_e τ_e / V_cell: the elements' volume-averaged stress [Pa]; equal to the contact
        stress at equilibrium, to the hourglass forces' share.
    kinetic_energy, elastic_energy, hourglass_energy, contact_energy : float
        [J] (kinetic: ½ Σ m v^(n−½)·v^(n+½)).
    plastic_dissipation, damping_dissipation, external_work, initial_kinetic_energy : float
        [J]; the external work is that of the remap on the contacts.
    momentum : ndarray (3,)
        Σ m v^(n+½) [kg m/s].
    max_penetration : float
        Largest −g over the contacts [m].
    pairs : ndarray (n_pairs, 2) of int
        The two particles of each contact (first ≤ second).
    pair_image : ndarray (n_pairs, 3) of int
        Periodic image of the second particle (cell units).
    pair_force : ndarray (n_pairs, 3)
        Contact force on the first particle [N], both passes summed.
    pair_area : ndarray (n_pairs,)
        Contact area [m²]: half the tributary area of the slave nodes of both passes.
    pair_nodes : ndarray (n_pairs,) of int
        Slave nodes in contact, both passes.
    """

    step: int
    time: float
    time_step: float
    lengths: np.ndarray
    relative_density: float
    solid_fraction: float
    contact_stress: np.ndarray
    element_stress: np.ndarray
    kinetic_energy: float
    elastic_energy: float
    hourglass_energy: float
    contact_energy: float
    plastic_dissipation: float
    damping_dissipation: float
    external_work: float
    initial_kinetic_energy: float
    momentum: np.ndarray
    max_penetration: float
    pairs: np.ndarray
    pair_image: np.ndarray
    pair_force: np.ndarray
    pair_area: np.ndarray
    pair_nodes: np.ndarray

    @property
    def pair_normal(self):
        """Unit normals from the first particle toward the second, −F/|F| (n_pairs, 3)."""
        size = np.linalg.norm(self.pair_force, axis=1, keepdims=True)
        return -self.pair_force / np.where(size > 0.0, size, 1.0)

    @property
    def energy_balance_error(self):
        """[W_ext + E_kin,0 − (E_kin + E_el + E_hg + E_c + D_p + D_damp)] / (W_ext + E_kin,0)."""
        supplied = self.external_work + self.initial_kinetic_energy
        held = (self.kinetic_energy + self.elastic_energy + self.hourglass_energy + self.contact_energy
                + self.plastic_dissipation + self.damping_dissipation)
        return (supplied - held) / supplied if supplied > 0.0 else 0.0

    @property
    def hourglass_to_internal(self):
        """E_hg / (E_el + E_hg + D_p)."""
        internal = self.elastic_energy + self.hourglass_energy + self.plastic_dissipation
        return self.hourglass_energy / internal if internal > 0.0 else 0.0


class PackingSimulation(ExplicitIntegration):
    """A :class:`Packing`, its material and the cell's length schedule, integrated explicitly.

    Parameters
    ----------
    packing : Packing
    material : Material
    cell : WallSchedule
        Three "walls" whose positions are the cell lengths L_a(t) [m]; it must start at
        ``packing.lengths``. Its damping ratios damp the particles (mass-proportional).
    penalty : float
        α of the contact stiffness k_s = α m_s (c_d/L₀)², > 0 (module docstring).
    stabilisation, time_step_safety, hourglass_scale
        As for :class:`~fem_reference.solver.Simulation`.
    initial_velocity : array_like (n_nodes, 3), optional
        Initial nodal velocities [m/s].

    Attributes
    ----------
    displacement, velocity : ndarray (n_nodes, 3)
        u^n (unwrapped, remap included) and v^(n−½).
    centres : ndarray (n_particles, 3)
        Particle mass centres at u^n [m].
    """

    def __init__(self, packing, material, cell, penalty=1.0, stabilisation="gamma", time_step_safety=0.85,
                 hourglass_scale=1.0, initial_velocity=None):
        if not isinstance(cell, WallSchedule) or cell.n_walls != 3:
            raise ValueError("cell must be a WallSchedule of the three cell lengths")
        if not np.allclose(cell.start, packing.lengths, rtol=1e-12, atol=0.0):
            raise ValueError(f"cell must start at the packing's lengths {packing.lengths.tolist()}, "
                             f"got {cell.start.tolist()}")
        self.time_step_safety = checks.in_range("time_step_safety", time_step_safety, 0.0, 1.0, high_open=False)
        self.penalty = checks.positive("penalty", penalty)
        self.packing, self.material, self.cell = packing, material, cell
        self._cell_arrays = WallSet.from_schedule(cell).kernel_arrays()
        mesh = packing.mesh
        self.solid = Solid(mesh, material, stabilisation, hourglass_scale)
        n_slots = 8 * mesh.n_elements
        self.forces = np.zeros((n_slots + len(packing.slaves), 3))  # element slots, then contact rows
        self.solid.element_forces = self.forces[:n_slots].reshape(mesh.n_elements, 8, 3)
        self.contact_rows = self.forces[n_slots:]
        self.node_offsets, self.node_slots = _slots_with_contact_rows(
            self.solid.node_offsets, self.solid.node_slots, packing.surface_row, n_slots)
        self.masses = self.solid.lumped_masses()
        self.particle_masses = np.bincount(packing.node_particle, self.masses, minlength=packing.n_particles)
        self.reference_length = geometry.inspect_elements(
            mesh.points, np.zeros_like(mesh.points), mesh.cells, np.empty(mesh.n_elements))
        stiffness_scale = self.penalty * (material.dilatational_wave_speed / self.reference_length) ** 2
        self.stiffness = stiffness_scale * self.masses[packing.slaves]
        edges = packing.mesh.points[packing.faces] - packing.mesh.points[np.roll(packing.faces, 1, axis=1)]
        self.depth = DEPTH_FRACTION * float(np.linalg.norm(edges, axis=2).min())
        speed_limit = 0.1 * material.shear_wave_speed
        if cell.max_speed() > speed_limit:
            raise ValueError(f"the cell lengths change at up to {cell.max_speed():.4g} m/s; must be ≤ 0.1 c_s = "
                             f"{speed_limit:.4g} m/s for a quasi-static run (lengthen the schedule)")
        self.displacement = np.zeros_like(mesh.points)
        self.velocity = np.zeros_like(mesh.points)
        if initial_velocity is not None:
            self.velocity[:] = checks.finite_array("initial_velocity", initial_velocity, shape=mesh.points.shape)
        self.initial_kinetic_energy = 0.5 * float(self.masses @ (self.velocity**2).sum(axis=1))
        self.centres = np.empty((packing.n_particles, 3))
        self._update_centres()
        n_slaves, hits = len(packing.slaves), contacts.MAX_HITS
        self.hit_face = np.full((n_slaves, hits), -1, dtype=np.int64)
        self.hit_image = np.zeros((n_slaves, hits, 3), dtype=np.int64)
        self.hit_coordinates = np.zeros((n_slaves, hits, 2))
        self.hit_gap = np.zeros((n_slaves, hits))
        self.hit_normal = np.zeros((n_slaves, hits, 3))
        self.hit_weight = np.zeros((n_slaves, hits))
        self._patches = np.empty((len(packing.faces), 12))
        self._radii = np.empty(len(packing.faces))
        self._status = np.zeros(2, dtype=np.int64)
        # the node pass of the octant with no walls and no rollers
        self._no_walls = (np.zeros((mesh.n_nodes, 1), dtype=np.int8), np.full(3, -1, dtype=np.int64), np.zeros(1))
        self._fixed = np.zeros((mesh.n_nodes, 3), dtype=np.int8)
        self.step = 0
        self.clock = np.zeros(3)  # [time, Δt, Δt of the previous step]
        self.work = np.zeros(4)  # node pass: [W_ext (0: no walls), W_int, D_damp]; then the remap work
        self.totals = np.zeros(solver_kernels.N_TOTALS)
        self.contact_energy = 0.0
        self._last_remap_work = 0.0
        self._evaluated = np.zeros_like(mesh.points)  # u at the last force evaluation of a chunk
        self._length = None
        self.fundamental_frequency = 2.0 * math.pi / material.fundamental_period(float(packing.radii.mean()))
        self._energy_floor = 1e-12 * material.shear_modulus * mesh.volume()
        try:
            self._find_contacts(self.displacement, packing.lengths)
        except DivergenceError as error:
            raise ValueError(f"the initial packing must have gaps ≥ 0 and cell lengths above twice the "
                             f"contact reach (no overlap): {error.cause}") from error
        overlap = -self.hit_gap[self.hit_face >= 0].min(initial=0.0)
        if overlap > 1e-9 * packing.radii.min():
            raise ValueError(f"the particles overlap by up to {overlap:.3g} m in the initial packing; give "
                             f"centres and lengths with gaps ≥ 0 (dem_mini.Packing.separated() expands a packing until they are)")

    @property
    def mesh(self):
        """The assembled mesh of every particle."""
        return self.packing.mesh

    @property
    def _step_factor(self):
        return time_step_factor(self.penalty)

    @property
    def lengths(self):
        """Cell lengths at the current time [m]."""
        out = np.empty(3)
        wall_distances(self.time, *self._cell_arrays[:4], out)
        return out

    def _update_centres(self):
        contacts.particle_centres(self.packing.mesh.points, self.displacement, self.masses,
                                  self.packing.node_particle, self.particle_masses, self.centres)

    def _find_contacts(self, displacement, lengths):
        """Hits at ``displacement`` and cell ``lengths``."""
        p = self.packing
        largest = contacts.face_geometry(p.mesh.points, displacement, p.faces, self._patches, self._radii)
        reach = largest + 2.0 * self.depth
        if np.any(lengths <= 2.0 * reach):
            raise DivergenceError(f"cell lengths {lengths.tolist()} must exceed twice the contact reach "
                                  f"{reach:.4g} m (minimum image)", self.step, self.time)
        counts = np.maximum(1, (lengths // reach).astype(np.int64))
        contacts.find_contacts(
            p.mesh.points, displacement, p.faces, p.face_particle, p.slaves, p.slave_particle, lengths,
            self.depth, self._patches, self._radii, counts, self.hit_face, self.hit_image,
            self.hit_coordinates, self.hit_gap, self.hit_normal, self.hit_weight, self._status,
        )
        if self._status[contacts.OVERFLOW]:
            raise DivergenceError(f"{self._status[contacts.OVERFLOW]} surface nodes are near more than "
                                  f"{contacts.MAX_HITS} faces at once (nearest faces of every particle within "
                                  f"twice the search depth)", self.step, self.time)
        if self._status[contacts.DEEP]:
            raise DivergenceError(f"{self._status[contacts.DEEP]} surface nodes penetrated beyond the search "
                                  f"depth {self.depth:.3g} m (raise the penalty)", self.step, self.time)

    def advance(self, n_steps):
        """Run ``n_steps`` steps (≥ 1); returns the :class:`PackingOutput` of the last force evaluation.

        Raises
        ------
        DivergenceError
            On an inverted element, a non-finite value, a penetration beyond the search depth, or
            energies growing beyond the work put in.
        """
        n_steps = checks.integer("n_steps", n_steps, low=1)
        dt, threads = self._start_chunk()
        try:
            for i in range(n_steps):
                self._one_step(i == n_steps - 1)
        finally:
            numba.set_num_threads(threads)
        quality, self._length = self._inspect()
        if not quality.min() > 0.0:
            raise DivergenceError(f"inverted element {int(np.argmin(quality))}", self.step, self.time)
        output = self._output(dt)
        self._check_energy(output)
        return output

    def _one_step(self, last):
        """Forces at u^n, the node pass to u^(n+1), the remap to the lengths at t^(n+1)."""
        dt, time = self.clock[1], self.clock[0]
        lengths, following = np.empty(3), np.empty(3)
        wall_distances(time, *self._cell_arrays[:4], lengths)
        wall_distances(time + dt, *self._cell_arrays[:4], following)
        bad = element_pass(*self.solid.element_pass_arguments(self.displacement), True,
                           self.solid.element_forces, self.solid.element_energies, last)
        if last:
            self._evaluated[:] = self.displacement
        if bad:
            raise DivergenceError(f"{bad} inverted elements (det F ≤ 0)", self.step, self.time)
        self._find_contacts(self.displacement, lengths)
        p = self.packing
        self.contact_energy = contacts.contact_forces(
            p.faces, p.slaves, self.stiffness, p.surface_row, self.hit_face, self.hit_coordinates,
            self.hit_gap, self.hit_normal, self.hit_weight, self.contact_rows)
        strain = following / lengths - 1.0
        remap_work = contacts.remap_work(self.stiffness, p.slave_particle, p.face_particle, lengths, self.centres,
                                         strain, self.hit_face, self.hit_image, self.hit_gap, self.hit_normal,
                                         self.hit_weight)
        ratio = body_damping(time + 0.5 * dt, self._cell_arrays[0], self._cell_arrays[1], self._cell_arrays[4])
        contact_flags, axis_walls, distances = self._no_walls
        bad = solver_kernels.node_pass(
            self.forces, self.node_offsets, self.node_slots, self.masses, self._fixed, p.mesh.points,
            self.displacement, self.velocity, contact_flags, axis_walls, distances,
            2.0 * ratio * self.fundamental_frequency, dt, 0.5 * (self.clock[2] + dt), self.totals, self.work,
        )
        if bad:
            raise DivergenceError("non-finite nodal displacement or velocity", self.step, self.time)
        self._update_centres()
        contacts.remap(self.displacement, p.node_particle, self.centres, strain)
        self.work[3] += remap_work
        self._last_remap_work = remap_work
        self.clock[0] = time + dt
        self.clock[2] = dt
        self.step += 1

    def run(self, output_every=None, callback=None):
        """Integrate to the end of the cell schedule; returns the list of :class:`PackingOutput`."""
        end = self.cell.duration
        if output_every is None:
            output_every = max(1, int(end / self.stable_time_step() / 100))
        output_every = checks.integer("output_every", output_every, low=1)
        outputs = []
        while self.time < end * (1.0 - 1e-12):
            remaining = math.ceil((end - self.time) / self.planned_time_step())
            outputs.append(self.advance(max(1, min(output_every, remaining))))
            if callback is not None:
                callback(outputs[-1], self)
        return outputs

    def state(self):
        """Every array needed to continue the run bit for bit (see :meth:`load_state`)."""
        return {
            "displacement": self.displacement.copy(), "velocity": self.velocity.copy(),
            "centres": self.centres.copy(),
            "plastic_metric": self.solid.state.plastic_metric.copy(),
            "plastic_strain": self.solid.state.plastic_strain.copy(),
            "clock": self.clock.copy(), "work": self.work.copy(), "step": np.array(self.step),
        }

    def load_state(self, state):
        """Continue from a :meth:`state` of a simulation of the same packing, material and cell."""
        self._restore(state, (
            ("displacement", self.displacement), ("velocity", self.velocity), ("centres", self.centres),
            ("plastic_metric", self.solid.state.plastic_metric),
            ("plastic_strain", self.solid.state.plastic_strain), ("clock", self.clock), ("work", self.work),
        ))

    def nodal_forces(self, displacement, lengths=None):
        """f_int + ∂E_c/∂x [N] (n_nodes, 3) at ``displacement`` and cell ``lengths`` (default: the
        current ones), the plastic state left as it is: what the node pass takes, for tests and
        studies (the stiffness by differences). Overwrites the last step's hits and element forces
        and energies (the next step computes them anew)."""
        u = checks.finite_array("displacement", displacement, shape=self.displacement.shape)
        lengths = self.lengths if lengths is None else checks.finite_array("lengths", lengths, shape=(3,))
        forces = self.solid.internal_forces(u)
        self._find_contacts(u, lengths)
        p = self.packing
        rows = np.empty_like(self.contact_rows)
        contacts.contact_forces(p.faces, p.slaves, self.stiffness, p.surface_row, self.hit_face,
                                self.hit_coordinates, self.hit_gap, self.hit_normal, self.hit_weight, rows)
        forces[p.slaves] += rows
        return forces

    def _output(self, dt):
        """The output of the last force evaluation, t^(N−1): elements, hits and centres of that step.

        The element energies and hits are those of the last force evaluation; the element stress
        is evaluated there too (the displacement one step on differs by Δt v)."""
        time = self.time - self.clock[2]
        lengths = np.empty(3)
        wall_distances(time, *self._cell_arrays[:4], lengths)
        volume = float(np.prod(lengths))
        energies = self.solid.element_energies.sum(axis=0)
        virial = np.empty((3, 3))
        contacts.contact_virial(self.stiffness, lengths, self.hit_face, self.hit_image, self.hit_gap,
                                self.hit_normal, self.hit_weight, virial)
        F = self.solid.deformation_gradients(self._evaluated)
        tau, _ = self.material.kirchhoff_stress(F, self.solid.state)
        pairs = self._pairs()
        return PackingOutput(
            step=self.step - 1, time=time, time_step=dt, lengths=lengths,
            relative_density=float(self.packing.volumes.sum() / volume),
            solid_fraction=float(energies[2]) / volume,
            contact_stress=0.5 * (virial + virial.T) / volume,
            element_stress=np.einsum("e,eab->ab", self.solid.reference.volumes, tau) / volume,
            kinetic_energy=float(self.totals[solver_kernels.KINETIC_CROSS]),
            elastic_energy=float(energies[0]), hourglass_energy=float(energies[1]),
            contact_energy=self.contact_energy,
            plastic_dissipation=self.solid.plastic_dissipation(),
            damping_dissipation=self._work_at_last_step(solver_kernels.DAMPING_WORK),
            external_work=float(self.work[3]) - self._last_remap_work,
            initial_kinetic_energy=self.initial_kinetic_energy,
            momentum=self.masses @ self.velocity,
            max_penetration=float(max(0.0, -self.hit_gap[self.hit_face >= 0].min(initial=0.0))),
            **pairs,
        )

    def _work_at_last_step(self, which):
        return float(self.work[which] - 0.5 * self.totals[solver_kernels.LAST_WORK + which])

    def _pairs(self):
        """Per particle pair and image: force on the first, area, slave count (both passes)."""
        p = self.packing
        s, h = np.nonzero(self.hit_face >= 0)
        first, second = p.slave_particle[s], p.face_particle[self.hit_face[s, h]]
        image = self.hit_image[s, h]  # the master's image that the slave touches
        weight = self.hit_weight[s, h]
        force = -(weight * self.stiffness[s] * self.hit_gap[s, h])[:, None] * self.hit_normal[s, h]
        swap = (first > second) | ((first == second) & _negative_first(image))
        first, second = np.where(swap, second, first), np.where(swap, first, second)
        image = np.where(swap[:, None], -image, image)
        force = np.where(swap[:, None], -force, force)
        area = 0.5 * weight * self._tributary_areas()[s]
        keys = np.column_stack([first, second, image])
        unique, inverse = np.unique(keys, axis=0, return_inverse=True)
        inverse = inverse.reshape(-1)
        count = len(unique)
        summed = np.zeros((count, 3))
        np.add.at(summed, inverse, force)
        return {
            "pairs": unique[:, :2].astype(np.int64), "pair_image": unique[:, 2:].astype(np.int64),
            "pair_force": summed, "pair_area": np.bincount(inverse, area, minlength=count),
            "pair_nodes": np.rint(np.bincount(inverse, weight, minlength=count)).astype(np.int64),
        }

    def _tributary_areas(self):
        """A quarter of the current area of every surface face around each slave node [m²]."""
        x = self.packing.mesh.points + self._evaluated
        corners = x[self.packing.faces]
        area = 0.5 * np.linalg.norm(np.cross(corners[:, 2] - corners[:, 0], corners[:, 3] - corners[:, 1]), axis=1)
        out = np.zeros(self.packing.mesh.n_nodes)
        np.add.at(out, self.packing.faces.ravel(), np.repeat(area / 4.0, 4))
        return out[self.packing.slaves]

    def _check_energy(self, output):
        supplied = float(self.work[3]) + self.initial_kinetic_energy
        held = (float(self.totals[solver_kernels.KINETIC_HALF]) + output.elastic_energy + output.hourglass_energy
                + self.contact_energy + output.plastic_dissipation + float(self.work[solver_kernels.DAMPING_WORK]))
        if held > _ENERGY_GROWTH_LIMIT * supplied + self._energy_floor:
            raise DivergenceError(f"energy blow-up: the particles hold {held:.4g} J but only {supplied:.4g} J "
                                  f"was put in (time step or penalty too large?)", self.step, self.time)


def _negative_first(images):
    """True where the first nonzero component of an integer image vector is negative."""
    nonzero = images != 0
    first = np.argmax(nonzero, axis=1)
    value = images[np.arange(len(images)), first]
    return value < 0


def _slots_with_contact_rows(node_offsets, node_slots, surface_row, first_row):
    """The node → force-slot CSR of the elements with one more slot per surface node: its contact
    row ``first_row + surface_row[node]``, so that the node pass gathers the contact force with the
    element forces."""
    extra = (surface_row >= 0).astype(np.int64)
    counts = np.diff(node_offsets) + extra
    offsets = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    slots = np.empty(offsets[-1], dtype=np.int64)
    for node in range(len(surface_row)):  # once per simulation
        own = node_slots[node_offsets[node]:node_offsets[node + 1]]
        slots[offsets[node]:offsets[node] + len(own)] = own
        if extra[node]:
            slots[offsets[node + 1] - 1] = first_row + surface_row[node]
    return offsets, slots
