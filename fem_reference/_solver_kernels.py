"""Kernels of the explicit solver: central differences, rollers, rigid walls, energies.

One step n (docs/fem.md §3), given u^n, v^(n−½) and the element forces at u^n:

    v_free = [(1 − c Δt̄/2) v^(n−½) − Δt̄ f_int/m] / (1 + c Δt̄/2),   Δt̄ = ½(Δt^(n−½) + Δt^(n+½))
    roller dof (X_k = 0):   v = 0
    wall k (x = w_k):       if X_k + u_k + Δt v_free > w_k(t^(n+1)):  v = (w_k − X_k − u_k)/Δt  (contact)
    u^(n+1) = u^n + Δt v^(n+½)

The wall's constraint force on a contact dof is f_c = m (v − v_free)(1/Δt̄ + c/2), and every energy
increment uses the mean velocity v̄ = ½(v^(n−½) + v^(n+½)): ΔW_ext = Δt̄ f_c v̄,
ΔW_int = Δt̄ f_int v̄, ΔD = Δt̄ c m v̄², so that ½ m v² at the half steps closes exactly.
"""

import math

import numba
import numpy as np

from densecontact.numba_options import PARALLEL_OPTIONS

from ._element_kernels import element_pass, node_force
from .walls import segment_damping, wall_positions

OK, INVERTED, NON_FINITE = 0, 1, 2

# Layout of the ``totals`` array filled by every node pass (values of the last step).
WALL_FORCE, REACTION, CONTACTS = 0, 3, 6
KINETIC_CROSS, KINETIC_HALF = 9, 10
LAST_WORK = 11  # the last step's increments of the three running sums below
N_TOTALS = 14
# Layout of the running ``work`` sums.
EXTERNAL_WORK, INTERNAL_WORK, DAMPING_WORK = 0, 1, 2


@numba.njit(**PARALLEL_OPTIONS)
def node_pass(
    element_forces, node_offsets, node_slots, masses, fixed, reference, displacement, velocity,
    contact, walls, damping, dt, dt_mean, totals, work,
):
    """Advance all nodes by one step (module docstring); returns the number of non-finite dofs.

    ``totals`` receives the wall forces −Σ f_int over contact dofs (3), the symmetry-plane
    reactions Σ f_int over roller dofs (3) (both compressive > 0), the contact dof counts (3), ½ Σ m v^(n−½)·v^(n+½),
    ½ Σ m (v^(n+½))² and this step's work increments; ``work`` accumulates W_ext, W_int and the
    damping dissipation. An increment covers t^(n−½) … t^(n+½).
    """
    wx = wy = wz = 0.0
    rx = ry = rz = 0.0
    nx = ny = nz = 0.0
    kinetic_cross = kinetic_half = 0.0
    external = internal = dissipated = 0.0
    bad = 0
    shrink = 1.0 - 0.5 * damping * dt_mean
    grow = 1.0 / (1.0 + 0.5 * damping * dt_mean)
    impulse = 1.0 / dt_mean + 0.5 * damping
    for node in numba.prange(masses.shape[0]):
        m = masses[node]
        fx, fy, fz = node_force(element_forces, node_offsets, node_slots, node)
        for axis in range(3):
            f = fx if axis == 0 else (fy if axis == 1 else fz)
            old = velocity[node, axis]
            if fixed[node, axis]:
                new = 0.0
                if axis == 0:
                    rx += f
                elif axis == 1:
                    ry += f
                else:
                    rz += f
            else:
                free = (shrink * old - dt_mean * f / m) * grow
                new = free
                u = displacement[node, axis]
                if reference[node, axis] + u + dt * free > walls[axis]:
                    new = (walls[axis] - reference[node, axis] - u) / dt
                    contact[node, axis] = 1
                    external += dt_mean * m * (new - free) * impulse * 0.5 * (old + new)
                    if axis == 0:
                        wx -= f
                        nx += 1.0
                    elif axis == 1:
                        wy -= f
                        ny += 1.0
                    else:
                        wz -= f
                        nz += 1.0
                else:
                    contact[node, axis] = 0
            mean = 0.5 * (old + new)
            internal += dt_mean * f * mean
            dissipated += dt_mean * damping * m * mean * mean
            kinetic_cross += 0.5 * m * old * new
            kinetic_half += 0.5 * m * new * new
            velocity[node, axis] = new
            displacement[node, axis] += dt * new
            if not abs(displacement[node, axis]) < math.inf or not abs(new) < math.inf:
                bad += 1
    totals[WALL_FORCE], totals[WALL_FORCE + 1], totals[WALL_FORCE + 2] = wx, wy, wz
    totals[REACTION], totals[REACTION + 1], totals[REACTION + 2] = rx, ry, rz
    totals[CONTACTS], totals[CONTACTS + 1], totals[CONTACTS + 2] = nx, ny, nz
    totals[KINETIC_CROSS], totals[KINETIC_HALF] = kinetic_cross, kinetic_half
    totals[LAST_WORK + EXTERNAL_WORK] = external
    totals[LAST_WORK + INTERNAL_WORK] = internal
    totals[LAST_WORK + DAMPING_WORK] = dissipated
    work[EXTERNAL_WORK] += external
    work[INTERNAL_WORK] += internal
    work[DAMPING_WORK] += dissipated
    return bad


def advance(
    n_steps, clock, fundamental_frequency,
    displacement, velocity, contact, masses, fixed, node_offsets, node_slots,
    reference, connectivity, gradients, stabilisation_vectors, frames, offsets, geometry,
    plastic_metric, plastic_strain, material, hourglass_moduli, volumetric,
    element_forces, element_energies,
    schedule_times, schedule_positions, schedule_profiles, schedule_damping,
    totals, work,
):
    """Run ``n_steps`` steps: element forces at u^n, then the node pass to u^(n+1).

    A Python loop over the two parallel kernels (one jitted loop around them took a minute to
    compile; the dispatch costs ~20 µs a step, against ~15 ms a step on the paper mesh).
    ``clock`` = [t^n, Δt, Δt of the previous step] is updated in place. The last step's element
    pass also fills ``element_energies``. Returns (status, steps done); on a status other than OK
    the state is that of the failing step.
    """
    flat_forces = element_forces.reshape(-1, 3)
    walls = np.empty(3)
    dt = clock[1]
    for step in range(n_steps):
        time = clock[0]
        bad = element_pass(
            reference, displacement, connectivity, gradients, stabilisation_vectors, frames, offsets,
            geometry, plastic_metric, plastic_strain, material, hourglass_moduli, volumetric,
            True, element_forces, element_energies, step == n_steps - 1,
        )
        if bad:
            return INVERTED, step
        wall_positions(time + dt, schedule_times, schedule_positions, schedule_profiles, walls)
        ratio = segment_damping(time + 0.5 * dt, schedule_times, schedule_damping)
        dt_mean = 0.5 * (clock[2] + dt)
        bad = node_pass(
            flat_forces, node_offsets, node_slots, masses, fixed, reference, displacement,
            velocity, contact, walls, 2.0 * ratio * fundamental_frequency, dt, dt_mean,
            totals, work,
        )
        clock[0] = time + dt
        clock[2] = dt
        if bad:
            return NON_FINITE, step
    return OK, n_steps
