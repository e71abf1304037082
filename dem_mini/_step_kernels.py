"""One explicit DEM step in a deforming orthorhombic periodic cell: velocity Verlet on fluctuation velocities.

State (SI units): fractional positions ``s`` in [0, 1), fluctuation velocities ``u = dx/dt - L x``
[m/s] with the diagonal velocity gradient ``L = -diag(rates)`` (``rates`` [1/s], compression
positive), cell lengths ``lengths`` [m] integrated as ``l <- l exp(-rate dt)``, and, with friction
only, angular velocities ``omega`` [rad/s]. A step is (docs/dem.md §3.1)

1. half kick ``u += dt/2 a``; new lengths; drift ``s += u dt / l`` (the affine remap is implicit in
   fractional coordinates); wrap into [0, 1);
2. contact forces at the new positions from the half neighbour list, with relative velocities
   ``(u_j - u_i) + L dx`` that include the mean field;
3. damping and second half kick ``u += dt/2 a``.

Forces come from :mod:`dem_contact.engine` dispatched on the integer law id, so every law is
compiled into these kernels once and loads from numba's cache. Arrays a scene does not need have
length 0 (``history`` without an unloading law, ``req``/``virial_parts`` without R_eq, ``omega``,
``torque``, ``tangential`` without friction), and the common case (a stateless law, no friction,
no dashpot) runs a force loop of its own.
"""

import math

import numba
import numpy as np

from dem_contact import engine
from densecontact.numba_options import INLINE_OPTIONS, NUMBA_OPTIONS, PARALLEL_OPTIONS

OK, REBUILD, NON_FINITE, DT_TOO_LARGE, STEP_TOO_LARGE = 0, 1, 2, 3, 4
"""Status codes returned by :func:`advance`."""


@numba.njit(**INLINE_OPTIONS)
def _nearest_image(ds):
    """Fractional separation folded into [-1/2, 1/2] (s in [0, 1), so |ds| < 1)."""
    if ds > 0.5:
        return ds - 1.0
    if ds < -0.5:
        return ds + 1.0
    return ds


@numba.njit(**INLINE_OPTIONS)
def move(s, s_build, lengths, i, k, ds):
    """``s[i, k] += ds`` wrapped into [0, 1); returns the squared displacement along k since the
    list build, ``(l_k (s - s_build))^2`` [m^2] (minimum image)."""
    value = s[i, k] + ds
    value -= np.floor(value)
    if value >= 1.0:
        value -= 1.0
    s[i, k] = value
    return (_nearest_image(value - s_build[i, k]) * lengths[k]) ** 2


@numba.njit(**PARALLEL_OPTIONS)
def kick_drift(s, u, acc, omega, angular_acc, lengths, s_build, dt):
    """Half kick and drift; returns (max squared displacement since the list build, max squared step)."""
    n = s.shape[0]
    half = 0.5 * dt
    max_disp2 = 0.0
    max_step2 = 0.0
    for i in numba.prange(n):
        disp2 = 0.0
        step2 = 0.0
        for k in range(3):
            u[i, k] += half * acc[i, k]
            step = u[i, k] * dt
            disp2 += move(s, s_build, lengths, i, k, step / lengths[k])
            step2 += step * step
        max_disp2 = max(max_disp2, disp2)
        max_step2 = max(max_step2, step2)
    if omega.shape[0] > 0:
        for i in numba.prange(omega.shape[0]):
            for k in range(3):
                omega[i, k] += half * angular_acc[i, k]
    return max_disp2, max_step2


@numba.njit(**INLINE_OPTIONS)
def _separation(s, lengths, i, j):
    """Minimum-image separation x_j - x_i [m] of particles i and j."""
    dx = _nearest_image(s[j, 0] - s[i, 0]) * lengths[0]
    dy = _nearest_image(s[j, 1] - s[i, 1]) * lengths[1]
    dz = _nearest_image(s[j, 2] - s[i, 2]) * lengths[2]
    return dx, dy, dz


@numba.njit(**INLINE_OPTIONS)
def _separation_from(s, j, sx, sy, sz, lx, ly, lz):
    """:func:`_separation` with particle i's coordinates and the cell lengths held in registers by
    the caller: the pair loops store forces into arrays numba cannot prove distinct from ``s`` and
    ``lengths``, so otherwise it reloads all six values for every pair (12 % of a Hertz pass)."""
    return (_nearest_image(s[j, 0] - sx) * lx, _nearest_image(s[j, 1] - sy) * ly,
            _nearest_image(s[j, 2] - sz) * lz)


@numba.njit(**INLINE_OPTIONS)
def pair_geometry(s, radius, lengths, i, j):
    """``(dx, dy, dz, d, R_i + R_j)`` of a pair: minimum-image separation [m], distance, reach."""
    dx, dy, dz = _separation(s, lengths, i, j)
    return dx, dy, dz, math.sqrt(dx * dx + dy * dy + dz * dz), radius[i] + radius[j]


@numba.njit(**NUMBA_OPTIONS)  # out of line: a loop inside a prange body compiles ~2x slower
def _normal_forces_only(law_id, params, table, s, radius, lengths, start, neighbours, lo, hi,
                        stiffness_factor, forces, stiffness):
    """The rows lo:hi of :func:`contact_forces` for the plain case: normal forces of a law without
    per-contact or per-particle state, no damping dashpot, no friction, nothing recorded. The
    tabulated Frenning law takes ``engine.tabulated_pair_force_per_distance`` (F/d with three
    divisions per pair instead of seven, the table's header read once), every other law
    ``engine.pair_force``."""
    tabulated = law_id == engine.FRENNING_TABULATED
    header = engine.tabulated_header(table) if tabulated else engine.no_table_header()
    lx, ly, lz = lengths[0], lengths[1], lengths[2]
    for i in range(lo, hi):
        fx = 0.0
        fy = 0.0
        fz = 0.0
        k_sum = 0.0
        r_i = radius[i]
        sx, sy, sz = s[i, 0], s[i, 1], s[i, 2]
        for p in range(start[i], start[i + 1]):
            j = neighbours[p]
            dx, dy, dz = _separation_from(s, j, sx, sy, sz, lx, ly, lz)
            d2 = dx * dx + dy * dy + dz * dz
            r_j = radius[j]
            reach = r_i + r_j
            if d2 >= reach * reach:
                continue
            d = math.sqrt(d2)
            if tabulated:
                scale, k_n = engine.tabulated_pair_force_per_distance(table, header, d, 1.0 / d, r_i, r_j)
            else:
                f_n, k_n, _, _, _ = engine.pair_force(law_id, params, table, d, r_i, r_j, r_i, r_j, 0.0)
                scale = f_n / d
            gx = scale * dx
            gy = scale * dy
            gz = scale * dz
            fx -= gx
            fy -= gy
            fz -= gz
            forces[j, 0] += gx
            forces[j, 1] += gy
            forces[j, 2] += gz
            k_c = stiffness_factor * k_n
            k_sum += k_c
            stiffness[j] += k_c
        forces[i, 0] += fx
        forces[i, 1] += fy
        forces[i, 2] += fz
        stiffness[i] += k_sum


@numba.njit(**NUMBA_OPTIONS)  # out of line, as _normal_forces_only
def _block_forces(law_id, params, table, s, u, omega, radius, req, mass, lengths, rates, start,
                  neighbours, lo, hi, history, tangential, contact_force, record, friction,
                  tangential_ratio, viscous_ratio, dt, forces, stiffness, torques, virials):
    """The rows lo:hi of :func:`contact_forces` in the general case (any law, state, damping, friction)."""
    with_history = history.shape[0] > 0
    with_req = req.shape[0] > 0
    with_friction = friction > 0.0
    with_viscous = viscous_ratio > 0.0
    stiffness_factor = 1.0 + 3.5 * tangential_ratio if with_friction else 1.0
    lx, ly, lz = lengths[0], lengths[1], lengths[2]
    for i in range(lo, hi):
        fx = 0.0
        fy = 0.0
        fz = 0.0
        tx = 0.0
        ty = 0.0
        tz = 0.0
        k_sum = 0.0
        vir = 0.0
        dvir = 0.0
        r_i = radius[i]
        req_i = req[i] if with_req else r_i
        sx, sy, sz = s[i, 0], s[i, 1], s[i, 2]
        for p in range(start[i], start[i + 1]):
            j = neighbours[p]
            dx, dy, dz = _separation_from(s, j, sx, sy, sz, lx, ly, lz)
            d2 = dx * dx + dy * dy + dz * dz
            r_j = radius[j]
            reach = r_i + r_j
            if d2 >= reach * reach:
                if record:
                    contact_force[p] = 0.0
                if with_friction:
                    tangential[p, 0] = 0.0
                    tangential[p, 1] = 0.0
                    tangential[p, 2] = 0.0
                continue
            d = math.sqrt(d2)
            req_j = req[j] if with_req else r_j
            state = history[p] if with_history else 0.0
            f_n, k_n, df_dreq_i, df_dreq_j, state = engine.pair_force(
                law_id, params, table, d, r_i, r_j, req_i, req_j, state)
            if with_history:
                history[p] = state
            inv_d = 1.0 / d
            nx = dx * inv_d
            ny = dy * inv_d
            nz = dz * inv_d
            arm_i = 0.0
            if with_req or with_friction:  # contact on the radical plane of the radii (M-38)
                arm_i = engine.radical_plane_distance(d, r_i, r_j)
            if with_req:
                vir += f_n * arm_i
                dvir += df_dreq_i * arm_i
                virials[j, 0] += f_n * (d - arm_i)
                virials[j, 1] += df_dreq_j * (d - arm_i)
            k_c = stiffness_factor * k_n
            k_sum += k_c
            stiffness[j] += k_c
            vx = vy = vz = v_n = 0.0
            if with_viscous or with_friction:
                vx = u[j, 0] - u[i, 0] - rates[0] * dx
                vy = u[j, 1] - u[i, 1] - rates[1] * dy
                vz = u[j, 2] - u[i, 2] - rates[2] * dz
                if with_friction:
                    arm_j = d - arm_i
                    wx = arm_i * omega[i, 0] + arm_j * omega[j, 0]
                    wy = arm_i * omega[i, 1] + arm_j * omega[j, 1]
                    wz = arm_i * omega[i, 2] + arm_j * omega[j, 2]
                    vx -= wy * nz - wz * ny
                    vy -= wz * nx - wx * nz
                    vz -= wx * ny - wy * nx
                v_n = vx * nx + vy * ny + vz * nz
                if with_viscous:
                    m_eff = mass[i] * mass[j] / (mass[i] + mass[j])
                    f_n = max(f_n - 2.0 * viscous_ratio * math.sqrt(m_eff * k_n) * v_n, 0.0)
            if record:
                contact_force[p] = f_n
            gx = -f_n * nx
            gy = -f_n * ny
            gz = -f_n * nz
            if with_friction:
                ftx = tangential[p, 0]
                fty = tangential[p, 1]
                ftz = tangential[p, 2]
                ft_n = ftx * nx + fty * ny + ftz * nz
                k_t_dt = tangential_ratio * k_n * dt
                ftx += k_t_dt * (vx - v_n * nx) - ft_n * nx
                fty += k_t_dt * (vy - v_n * ny) - ft_n * ny
                ftz += k_t_dt * (vz - v_n * nz) - ft_n * nz
                limit = friction * f_n
                f_t = math.sqrt(ftx * ftx + fty * fty + ftz * ftz)
                if f_t > limit:
                    scale = limit / f_t
                    ftx *= scale
                    fty *= scale
                    ftz *= scale
                tangential[p, 0] = ftx
                tangential[p, 1] = fty
                tangential[p, 2] = ftz
                gx += ftx
                gy += fty
                gz += ftz
                # torques: (a_i n) x F_t on i, (-a_j n) x (-F_t) on j
                cx = ny * ftz - nz * fty
                cy = nz * ftx - nx * ftz
                cz = nx * fty - ny * ftx
                tx += arm_i * cx
                ty += arm_i * cy
                tz += arm_i * cz
                torques[j, 0] += arm_j * cx
                torques[j, 1] += arm_j * cy
                torques[j, 2] += arm_j * cz
            fx += gx
            fy += gy
            fz += gz
            forces[j, 0] -= gx
            forces[j, 1] -= gy
            forces[j, 2] -= gz
        forces[i, 0] += fx
        forces[i, 1] += fy
        forces[i, 2] += fz
        stiffness[i] += k_sum
        if with_friction:
            torques[i, 0] += tx
            torques[i, 1] += ty
            torques[i, 2] += tz
        if with_req:
            virials[i, 0] += vir
            virials[i, 1] += dvir



@numba.njit(**PARALLEL_OPTIONS)
def contact_forces(law_id, params, table, s, u, omega, radius, req, mass, lengths, rates,
                   start, neighbours, blocks, history, tangential, contact_force, record,
                   friction, tangential_ratio, viscous_ratio, dt,
                   force_parts, stiffness_parts, torque_parts, virial_parts):
    """Contact forces from the half neighbour list, accumulated per block of rows.

    Per listed pair (i, j) with centre distance d < R_i + R_j: the normal force of the law
    (repulsive, tangent stiffness k); optionally a normal dashpot ``-2 zeta sqrt(m_eff k) v_n``
    (viscous damping, the total normal force kept >= 0); optionally an incremental tangential
    force (Cundall & Strack 1979) stored per contact in ``tangential`` (the force on the row
    particle i), rotated into the current tangent plane, incremented by ``k_t v_t dt`` with
    ``k_t = tangential_ratio k`` and capped by Coulomb's ``|F_t| <= friction F_n``. The relative
    velocity ``v = u_j - u_i + L dx - (a_i omega_i + a_j omega_j) x n`` includes the mean field
    ``L dx`` (docs/dem.md §3.1); the arms a_i, a_j are the distances to the radical plane (docs/model.md (M-38)).

    Rows ``blocks[b]:blocks[b+1]`` are block b; each block adds its pairs' contributions (Newton's
    third law: +-) to its own slice of the ``*_parts`` arrays, so blocks run in parallel without
    write conflicts. The parts must be zero on entry (:func:`kick` and
    :func:`update_equivalent_radii` reset them as they read them). Per particle:
    ``force_parts`` [N]; ``stiffness_parts`` = sum of k_c (1 + 3.5 tangential_ratio with friction)
    [N/m], for the Gershgorin time-step bound; ``torque_parts`` [N m] with friction;
    ``virial_parts[..., 0] = sum_c F_c r_c`` [N m] and ``[..., 1] = sum_c dF_c/dR_eq r_c`` [N]
    for laws with an equivalent radius (M-35). With ``record`` the normal force of every listed
    pair is stored in ``contact_force`` (zero where there is no contact).
    """
    plain = not (history.shape[0] > 0 or req.shape[0] > 0 or friction > 0.0 or viscous_ratio > 0.0
                 or record)
    for b in numba.prange(blocks.shape[0] - 1):
        # the parts are all zero on entry: their readers reset them after use
        if plain:
            _normal_forces_only(law_id, params, table, s, radius, lengths, start, neighbours,
                                blocks[b], blocks[b + 1], 1.0, force_parts[b], stiffness_parts[b])
        else:
            _block_forces(law_id, params, table, s, u, omega, radius, req, mass, lengths, rates, start,
                          neighbours, blocks[b], blocks[b + 1], history, tangential, contact_force,
                          record, friction, tangential_ratio, viscous_ratio, dt, force_parts[b],
                          stiffness_parts[b], torque_parts[b], virial_parts[b])


@numba.njit(**PARALLEL_OPTIONS)
def update_equivalent_radii(law_id, params, radius, req, virial_parts):
    """R_eq,i <- the law's safeguarded update from the contact virial of particle i (M-35, M-36);
    the virial parts are reset to zero for the next force pass."""
    for i in numba.prange(req.shape[0]):
        virial = 0.0
        dvirial = 0.0
        for b in range(virial_parts.shape[0]):
            virial += virial_parts[b, i, 0]
            dvirial += virial_parts[b, i, 1]
            virial_parts[b, i, 0] = 0.0
            virial_parts[b, i, 1] = 0.0
        req[i] = engine.equivalent_radius_update(law_id, params, radius[i], req[i], virial, dvirial)


@numba.njit(**INLINE_OPTIONS)
def _cundall(f, v_pred, damping):
    """Cundall (1987) local non-viscous damping of one force component: F (1 - gamma sign(F v))."""
    if f * v_pred > 0.0:
        return f * (1.0 - damping)
    if f * v_pred < 0.0:
        return f * (1.0 + damping)
    return f


@numba.njit(**INLINE_OPTIONS)
def _damped_half_kick(parts, i, velocity, acceleration, net, inverse_inertia, damping, half, record):
    """Sum particle i's force (or torque) over the blocks, zero the parts, damp, half-kick."""
    for k in range(3):
        f = 0.0
        for b in range(parts.shape[0]):
            f += parts[b, i, k]
            parts[b, i, k] = 0.0
        if record:
            net[i, k] = f
        a = _cundall(f, velocity[i, k] + half * f * inverse_inertia, damping) * inverse_inertia
        acceleration[i, k] = a
        velocity[i, k] += half * a


@numba.njit(**PARALLEL_OPTIONS)
def kick(u, acc, force, force_parts, stiffness_parts, mass, omega, angular_acc, torque,
         torque_parts, inertia, local_damping, dt, record):
    """Sum the block parts (and reset them to zero for the next force pass), damp, half-kick.

    Cundall's local damping acts per component on the fluctuation velocity predicted at the full
    step, ``u + dt/2 F/m`` (YADE ``cundallDamp2nd``). With ``record``, ``force`` and ``torque``
    receive the net contact force and torque. Returns ``(max_i K_i/m_i [1/s^2], number of non-finite velocities)``.
    """
    n = u.shape[0]
    n_blocks = force_parts.shape[0]
    half = 0.5 * dt
    max_km = 0.0
    bad = 0
    for i in numba.prange(n):
        inv_m = 1.0 / mass[i]
        k_sum = 0.0
        for b in range(n_blocks):
            k_sum += stiffness_parts[b, i]
            stiffness_parts[b, i] = 0.0
        _damped_half_kick(force_parts, i, u, acc, force, inv_m, local_damping, half, record)
        if not (math.isfinite(u[i, 0]) and math.isfinite(u[i, 1]) and math.isfinite(u[i, 2])):
            bad += 1
        max_km = max(max_km, k_sum * inv_m)
    if omega.shape[0] == 0:
        return max_km, bad
    for i in numba.prange(omega.shape[0]):
        _damped_half_kick(torque_parts, i, omega, angular_acc, torque, 1.0 / inertia[i], local_damping,
                          half, record)
    return max_km, bad


@numba.njit(**NUMBA_OPTIONS)
def finish_step(law_id, params, table, s, u, acc, omega, angular_acc, radius, req, mass, inertia,
                lengths, rates, start, neighbours, blocks, history, tangential, contact_force, record,
                friction, tangential_ratio, viscous_ratio, local_damping, dt,
                force, torque, force_parts, stiffness_parts, torque_parts, virial_parts):
    """Forces at the drifted positions, R_eq update, damping and second half kick.

    Returns ``(max_i K_i/m_i, number of particles with a non-finite velocity)``.
    """
    contact_forces(law_id, params, table, s, u, omega, radius, req, mass, lengths, rates,
                   start, neighbours, blocks, history, tangential, contact_force, record,
                   friction, tangential_ratio, viscous_ratio, dt,
                   force_parts, stiffness_parts, torque_parts, virial_parts)
    if req.shape[0] > 0:
        update_equivalent_radii(law_id, params, radius, req, virial_parts)
    return kick(u, acc, force, force_parts, stiffness_parts, mass, omega, angular_acc, torque,
                torque_parts, inertia, local_damping, dt, record)


@numba.njit(**NUMBA_OPTIONS)
def advance(n_steps, forces_pending, law_id, params, table, s, u, acc, omega, angular_acc,
            radius, req, mass, inertia, lengths, rates, start, neighbours, blocks, history,
            tangential, contact_force, friction, tangential_ratio, viscous_ratio, local_damping,
            force, torque, force_parts, stiffness_parts, torque_parts, virial_parts,
            s_build, lengths_build, skin, list_reach, dt, dt_max, dt_safety, adaptive):
    """Run up to ``n_steps`` steps; stop early when the list must be rebuilt or on divergence.

    ``forces_pending`` means the last step drifted but has no forces yet (after a rebuild). The
    neighbour list stays valid while ``2 max|d_i| + max(0, 1 - lambda_min) list_reach <= skin``
    (d_i: fluctuation displacement since the build; lambda_min = min_k l_k / l_k,build: the
    affine shrinkage that brings listed-out pairs closer; docs/dem.md §3.1). After every force pass the
    time step is checked against the Gershgorin bound ``sqrt(2 / max_i(K_i/m_i))``; with
    ``adaptive`` it is set to ``min(dt_max, dt_safety * bound)``, otherwise exceeding the bound
    stops the run.

    Returns
    -------
    steps, status, dt, elapsed, max_stiffness_over_mass
        Steps drifted in this call, a status code (``OK``, ``REBUILD`` with forces pending,
        ``NON_FINITE``, ``DT_TOO_LARGE``, ``STEP_TOO_LARGE``), the time step for the next step,
        the simulated time elapsed [s] and the last max_i K_i/m_i [1/s^2].
    """
    steps = 0
    elapsed = 0.0
    max_km = 0.0
    pending = forces_pending
    max_step2 = (0.5 * skin) ** 2
    while True:
        if pending:
            max_km, bad = finish_step(
                law_id, params, table, s, u, acc, omega, angular_acc, radius, req, mass, inertia,
                lengths, rates, start, neighbours, blocks, history, tangential, contact_force,
                steps == n_steps, friction, tangential_ratio, viscous_ratio, local_damping, dt,
                force, torque, force_parts, stiffness_parts, torque_parts, virial_parts)
            pending = False
            if bad > 0:
                return steps, NON_FINITE, dt, elapsed, max_km
            bound = math.sqrt(2.0 / max_km) if max_km > 0.0 else math.inf
            if adaptive:
                dt = min(dt_max, dt_safety * bound)
            elif dt > bound:
                return steps, DT_TOO_LARGE, dt, elapsed, max_km
        if steps == n_steps:
            return steps, OK, dt, elapsed, max_km
        shrink = 1.0
        for k in range(3):
            lengths[k] *= math.exp(-rates[k] * dt)
            shrink = min(shrink, lengths[k] / lengths_build[k])
        max_disp2, step2 = kick_drift(s, u, acc, omega, angular_acc, lengths, s_build, dt)
        steps += 1
        elapsed += dt
        pending = True
        if step2 > max_step2:
            return steps, STEP_TOO_LARGE, dt, elapsed, max_km
        if 2.0 * math.sqrt(max_disp2) + max(0.0, 1.0 - shrink) * list_reach > skin:
            return steps, REBUILD, dt, elapsed, max_km

