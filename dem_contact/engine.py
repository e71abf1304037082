"""The interface for numba DEM engines: integer law ids and inlinable scalar kernels.

An engine never receives a jitted function as an argument (that defeats numba's ``cache=True``).
It receives a law's integer identity ``law.law_id``, its parameter array ``law.params`` and its
table ``law.table`` (empty for exact laws), and calls the dispatchers below inside its own
``@njit(cache=True)`` loops. The dispatchers are ``inline="always"``: every law is compiled into
the engine once, the choice costs one well-predicted branch, and the compiled engine loads from
the cache in the next process.

Conventions (SI units): ``distance`` is the centre-to-centre distance of a pair (or the distance
from the particle centre to a wall plane); ``radius`` is the particle's initial radius R_p0;
``req`` its equivalent radius R_eq (laws that do not use it ignore it: pass ``radius``);
``history`` is the one per-contact state scalar (the largest overlap so far for laws with
unloading; pass 0.0 when ``law.has_history`` is false). The force returned is the repulsive
normal force magnitude (>= 0) and ``stiffness`` is dF/d(overlap) at fixed equivalent radii.
No overlap (distance >= sum of radii, or >= radius for a wall) always gives zero force.

**Contract on the law id.** ``law_id`` must be one of :data:`LAW_NAMES`. The dispatchers do not
check it, so that the pair loop pays nothing for it: an unknown id falls through to the last
branch (the exact Frenning kernels) and returns that law's value. An engine checks the id once,
where it binds a law (``dem_mini.Simulation`` does, with ``dem_mini.simulation.check_law``).

Engines allocate per-contact history only if ``law.has_history`` and keep per-particle R_eq only
if ``law.uses_equivalent_radius``; for those, after each force pass, they call
:func:`equivalent_radius_update` per particle with ``virial`` = sum over the particle's contacts of
F_c r_c (r_c from :func:`radical_plane_distance`, or the wall distance) and ``dvirial_dreq`` = the
sum of (dF_c/dR_eq) r_c from the kernels' ``dforce_dreq`` outputs (Eqs. M-35, M-36 of docs/model.md).

Laws that see a contact from both sides (the truncated-geometry and Frenning laws) place the
contact on the radical plane of the initial radii (M-38) and, for the Frenning laws, average the
two sides' forces; the stiffness then carries the factors d r_ij / d d = r_ji / d.

Performance notes (numba 0.68; ``validation/benchmarks/bench_dem_contact.py`` prints the figures). Every
array a kernel binds costs an atomic reference-count increment and decrement unless numba's
reference-count pruning pass removes the pair, and that pass gives up on control flow it cannot
classify. An engine's pair loop therefore pays about 4 atomic operations (~10 ns) per pair if the
inlined dispatcher below is written carelessly. :func:`pair_force` and :func:`wall_force` are
written so that the pruner removes all of them, for any law id: the closed-form laws read their
two scalars from ``params`` once, before any branch; the tabulated laws use ``table`` in one
inlined branch each; and the exact Frenning kernels, which are large, are called out of line with
the parameters as a tuple of floats (a value: no reference counting), never with an array.
``tests/test_dem_contact_engine.py`` checks that an engine-shaped loop over :func:`pair_force`
compiles without any per-pair reference counting.

The out-of-line exact kernels are compiled with FMA contraction (``CONTRACT_OPTIONS``, the one
fast-math flag that keeps NaN and inf semantics), whatever the options of the engine that calls
them: their cost is the two Horner chains per contact side of the stage-1 area, which FMA halves.
Indices into constant and table arrays are clamped at 0 wherever they are computed, which lets
numba drop its negative-index wrap-around code from the hot path. Section 1b of
``validation/benchmarks/bench_dem_contact.py`` prints where an exact per-particle pair's time goes: the two
sides' stage-1 areas alone cost more than three Hertz pairs, which bounds how close this law
can come to Hertz; the out-of-line call costs about a fifth of the pair.
"""

import numba

from densecontact.numba_options import CONTRACT_OPTIONS, INLINE_OPTIONS

from . import _frenning_kernels
from . import _particle_state_kernels
from ._baseline_kernels import contact_circle_force, hertz, thornton_ning
from ._frenning_kernels import parameter_tuple, side_from_master_curve
from ._frenning_layout import YIELD_STRESS
from ._table_kernels import (
    empty_header,
    particle_parameters,
    scaled_force_parts,
    table_header,
    tabulated_particle_side,
    tabulated_scaled_force,
    tabulated_side,
)

HERTZ = 0
"""Law id of :class:`dem_contact.HertzLaw`; ``params = [E / (1 - nu**2)]``."""
THORNTON_NING = 1
"""Law id of :class:`dem_contact.ThorntonNingLaw`; ``params = [E / (1 - nu**2), p_y]``; has history."""
STORAKERS = 2
"""Law id of :class:`dem_contact.StorakersLaw`; ``params = [2 pi alpha c^2 sigma_y]`` (F/(R* delta))."""
TRUNCATED_GEOMETRY = 3
"""Law id of :class:`dem_contact.TruncatedGeometryLaw`; ``params = [alpha sigma_y]``."""
FRENNING_HYDROSTATIC = 4
"""Law id of :class:`dem_contact.FrenningLaw` (``variant="hydrostatic"``, stateless); ``params`` as in
:mod:`dem_contact._frenning_layout`."""
FRENNING_PARTICLE = 5
"""Law id of :class:`dem_contact.FrenningLaw` (``variant="particle"``, per-particle R_eq);
``params`` as in :mod:`dem_contact._frenning_layout`."""
FRENNING_TABULATED = 6
"""Law id of :class:`dem_contact.TabulatedLaw`; ``params`` of the tabulated Frenning law (not read)
and ``table`` as in :mod:`dem_contact._table_kernels` (it holds sigma_y); see also
:func:`tabulated_pair_force`."""
FRENNING_PARTICLE_TABULATED = 7
"""Law id of :class:`dem_contact.TabulatedParticleLaw` (per-particle R_eq from a tabulated master
curve); ``params`` of the Frenning law (for the R_eq update) and ``table`` the master-curve table
of :mod:`dem_contact._table_kernels` with the Frenning ``params`` appended (for the bulk branch)."""

PARTICLE_STATE = 8
"""Law id of :class:`dem_contact.ParticleStateLaw`: not a pair law. An engine runs a per-particle
pass (:func:`particle_state_forces` on each particle's contact planes, then the pair force as the
mean of the two sides) instead of :func:`pair_force`; ``params`` and ``table`` as in
:mod:`dem_contact._particle_state_layout`."""

LAW_NAMES = {
    HERTZ: "hertz",
    THORNTON_NING: "thornton_ning",
    STORAKERS: "storakers",
    TRUNCATED_GEOMETRY: "truncated_geometry",
    FRENNING_HYDROSTATIC: "frenning",
    FRENNING_PARTICLE: "frenning_particle",
    FRENNING_TABULATED: "frenning_tabulated",
    FRENNING_PARTICLE_TABULATED: "frenning_particle_tabulated",
    PARTICLE_STATE: "particle_state",
}

_SMALLEST_DISTANCE = 1e-12
"""Pair distances are floored at this fraction of R_i + R_j (coincident centres stay finite)."""


@numba.njit(**INLINE_OPTIONS)
def radical_plane_distance(distance, radius_i, radius_j):
    """Distance from the centre of particle i to the radical (power) plane of the pair.

    .. math:: r_{ij} = \\frac{d^2 + R_i^2 - R_j^2}{2 d}

    Eq. (M-38); the contact circle then has the same radius seen from both particles (M-39).
    Equal radii give the mid-plane d/2, the formula's exact value, without its rounding and division.
    """
    if radius_i == radius_j:
        return 0.5 * distance
    return (distance * distance + radius_i * radius_i - radius_j * radius_j) / (2.0 * distance)


@numba.njit(**INLINE_OPTIONS)
def _exact_side(law_id, params, plane_distance, radius, req):
    """(F, dF/dr, dF/dR_eq) of one side under an exact Frenning law (``params`` as a tuple)."""
    if law_id == FRENNING_PARTICLE:
        return _frenning_kernels.particle_side(params, plane_distance, radius, req)
    _, scaled, slope = _frenning_kernels.hydrostatic_state(params, plane_distance / radius)
    sigma = params[YIELD_STRESS]
    return sigma * radius * radius * scaled, sigma * radius * slope, 0.0


@numba.njit(**INLINE_OPTIONS)
def _two_sided(law_id, params, d, radius_i, radius_j, req_i, req_j):
    """(F, dF/d(overlap), dF/dR_eq,i, dF/dR_eq,j) of a pair seen from both sides (M-38)."""
    if radius_i == radius_j and (law_id != FRENNING_PARTICLE or req_i == req_j):
        # both sides are the same contact (equal particles): evaluate it once, at the mid-plane
        force, slope, dreq = _exact_side(law_id, params, 0.5 * d, radius_i, req_i)
        return force, -0.5 * slope, 0.5 * dreq, 0.5 * dreq
    r_i = radical_plane_distance(d, radius_i, radius_j)
    r_j = d - r_i
    force_i, slope_i, dreq_i = _exact_side(law_id, params, r_i, radius_i, req_i)
    force_j, slope_j, dreq_j = _exact_side(law_id, params, r_j, radius_j, req_j)
    stiffness = -0.5 * (slope_i * r_j + slope_j * r_i) / d
    return 0.5 * (force_i + force_j), stiffness, 0.5 * dreq_i, 0.5 * dreq_j


@numba.njit(**CONTRACT_OPTIONS)
def _exact_pair(law_id, params, d, radius_i, radius_j, req_i, req_j):
    """:func:`_two_sided` for the exact Frenning laws, out of line (``params`` as a tuple)."""
    return _two_sided(law_id, params, d, radius_i, radius_j, req_i, req_j)


@numba.njit(**CONTRACT_OPTIONS)
def _exact_wall(law_id, params, distance, radius, req):
    """(F, dF/d(overlap), dF/dR_eq) of an exact Frenning wall contact, out of line (tuple ``params``)."""
    force, slope, dreq = _exact_side(law_id, params, distance, radius, req)
    return force, -slope, dreq


@numba.njit(**INLINE_OPTIONS)
def tabulated_pair_force(table, distance, radius_i, radius_j):
    """Pair force and stiffness ``(F, dF/d(overlap))`` of a :class:`dem_contact.TabulatedLaw`.

    What :func:`pair_force` computes for ``FRENNING_TABULATED``, from the table alone (it holds
    sigma_y); an engine that knows its law is tabulated may call it directly.
    """
    overlap = radius_i + radius_j - distance
    if overlap <= 0.0:
        return 0.0, 0.0
    d = max(distance, _SMALLEST_DISTANCE * (radius_i + radius_j))
    if radius_i == radius_j:
        force, slope = tabulated_side(table, 0.5 * d, radius_i)
        return force, -0.5 * slope
    r_i = radical_plane_distance(d, radius_i, radius_j)
    r_j = d - r_i
    force_i, slope_i = tabulated_side(table, r_i, radius_i)
    force_j, slope_j = tabulated_side(table, r_j, radius_j)
    return 0.5 * (force_i + force_j), -0.5 * (slope_i * r_j + slope_j * r_i) / d


tabulated_header = table_header
"""``tabulated_header(table)``: the scalars of a :class:`dem_contact.TabulatedLaw` table's header,
for :func:`tabulated_pair_force_per_distance` (read once per pair loop, jitted, inlined)."""
no_table_header = empty_header
"""``no_table_header()``: a value of the type of :func:`tabulated_header` for a law without a table."""


@numba.njit(**INLINE_OPTIONS)
def tabulated_pair_force_per_distance(table, header, distance, inverse_distance, radius_i, radius_j):
    """``(F / d, dF/d(overlap))`` of a :class:`dem_contact.TabulatedLaw` pair in contact, d > 0.

    :func:`tabulated_pair_force` rearranged for an engine's pair loop, which needs F/d for the
    force vector and has ``inverse_distance`` = 1/d already: the radical-plane distance (M-38)
    r_i = (d^2 + R_i^2 - R_j^2) / (2 d), both sides' r/R from one reciprocal 1/(R_i R_j), and the
    stiffness -(1/2)(F_i' r_j + F_j' r_i)/d over one common denominator: three divisions per pair
    instead of seven. ``header`` is :func:`tabulated_header` of ``table``, read once by the caller.
    The values equal :func:`tabulated_pair_force`'s to round-off. The caller ensures
    0 < d < R_i + R_j.
    """
    sigma = header[7]
    if radius_i == radius_j:
        value, numerator, denominator = scaled_force_parts(table, header, 0.5 * distance / radius_i)
        return (sigma * radius_i * radius_i * value * inverse_distance,
                -0.5 * sigma * radius_i * numerator / denominator)
    r_i = (distance * distance + radius_i * radius_i - radius_j * radius_j) * (0.5 * inverse_distance)
    r_j = distance - r_i
    inverse = 1.0 / (radius_i * radius_j)
    value_i, numerator_i, denominator_i = scaled_force_parts(table, header, r_i * radius_j * inverse)
    value_j, numerator_j, denominator_j = scaled_force_parts(table, header, r_j * radius_i * inverse)
    force = 0.5 * sigma * (radius_i * radius_i * value_i + radius_j * radius_j * value_j)
    stiffness = (-0.5 * sigma * (radius_i * numerator_i * denominator_j * r_j + radius_j * numerator_j * denominator_i * r_i)
                 * inverse_distance / (denominator_i * denominator_j))
    return force * inverse_distance, stiffness


@numba.njit(**INLINE_OPTIONS)
def tabulated_wall_force(table, distance, radius):
    """Wall force and stiffness ``(F, dF/d(overlap))`` of a :class:`dem_contact.TabulatedLaw`."""
    if distance >= radius:
        return 0.0, 0.0
    force, slope = tabulated_side(table, distance, radius)
    return force, -slope


@numba.njit(**INLINE_OPTIONS)
def tabulated_particle_pair_force(table, distance, radius_i, radius_j, req_i, req_j):
    """``(F, dF/d(overlap), dF/dR_eq,i, dF/dR_eq,j)`` of a :class:`dem_contact.TabulatedParticleLaw`.

    What :func:`pair_force` computes for ``FRENNING_PARTICLE_TABULATED``, from the table alone.
    Both table look-ups come first and the rest works on scalars (the form in which numba's
    reference-count pruning succeeds, see the module's performance notes).
    """
    overlap = radius_i + radius_j - distance
    if overlap <= 0.0:
        return 0.0, 0.0, 0.0, 0.0
    d = max(distance, _SMALLEST_DISTANCE * (radius_i + radius_j))
    params = particle_parameters(table)
    if radius_i == radius_j and req_i == req_j:
        f, df = tabulated_scaled_force(table, 0.5 * d / req_i)
        force, slope, dreq = side_from_master_curve(params, f, df, 0.5 * d, radius_i, req_i)
        return force, -0.5 * slope, 0.5 * dreq, 0.5 * dreq
    r_i = radical_plane_distance(d, radius_i, radius_j)
    r_j = d - r_i
    f_i, df_i = tabulated_scaled_force(table, r_i / req_i)
    f_j, df_j = tabulated_scaled_force(table, r_j / req_j)
    force_i, slope_i, dreq_i = side_from_master_curve(params, f_i, df_i, r_i, radius_i, req_i)
    force_j, slope_j, dreq_j = side_from_master_curve(params, f_j, df_j, r_j, radius_j, req_j)
    stiffness = -0.5 * (slope_i * r_j + slope_j * r_i) / d
    return 0.5 * (force_i + force_j), stiffness, 0.5 * dreq_i, 0.5 * dreq_j


@numba.njit(**INLINE_OPTIONS)
def pair_force(law_id, params, table, distance, radius_i, radius_j, req_i, req_j, history):
    """Normal force of the pair contact (i, j) under the law ``law_id``.

    Returns
    -------
    force : float
        Repulsive normal force [N], >= 0.
    stiffness : float
        dF/d(overlap) [N/m] at fixed equivalent radii (for the critical time step).
    dforce_dreq_i, dforce_dreq_j : float
        dF/dR_eq,i and dF/dR_eq,j [N/m] (zero for laws without R_eq).
    history : float
        The updated per-contact state.
    """
    overlap = radius_i + radius_j - distance
    if overlap <= 0.0:
        return 0.0, 0.0, 0.0, 0.0, history
    # the closed-form laws' parameters, read before any branch (see the module's performance notes)
    first = params[0]
    second = params[min(1, params.size - 1)]
    if law_id <= STORAKERS:
        effective_radius = radius_i * radius_j / (radius_i + radius_j)
        if law_id == HERTZ:
            force, stiffness = hertz(0.5 * first, effective_radius, overlap)
        elif law_id == THORNTON_NING:
            force, stiffness, history = thornton_ning(0.5 * first, effective_radius, second, overlap, history)
        else:
            force, stiffness = first * effective_radius * overlap, first * effective_radius
        return force, stiffness, 0.0, 0.0, history
    d = max(distance, _SMALLEST_DISTANCE * (radius_i + radius_j))
    if law_id == TRUNCATED_GEOMETRY:
        r_i = radical_plane_distance(d, radius_i, radius_j)
        force, stiffness = contact_circle_force(first, r_i, d - r_i, radius_i, d)
        return force, stiffness, 0.0, 0.0, history
    if law_id == FRENNING_TABULATED:
        force, stiffness = tabulated_pair_force(table, d, radius_i, radius_j)
        return force, stiffness, 0.0, 0.0, history
    if law_id == FRENNING_PARTICLE_TABULATED:
        force, stiffness, dreq_i, dreq_j = tabulated_particle_pair_force(table, d, radius_i, radius_j, req_i, req_j)
        return force, stiffness, dreq_i, dreq_j, history
    force, stiffness, dreq_i, dreq_j = _exact_pair(
        law_id, parameter_tuple(params, 0), d, radius_i, radius_j, req_i, req_j
    )
    return force, stiffness, dreq_i, dreq_j, history


@numba.njit(**INLINE_OPTIONS)
def wall_force(law_id, params, table, distance, radius, req, history):
    """Normal force between a particle and a rigid frictionless wall at ``distance`` from its centre.

    Returns ``(force, stiffness, dforce_dreq, history)`` with the meaning of :func:`pair_force`.
    """
    overlap = radius - distance
    if overlap <= 0.0:
        return 0.0, 0.0, 0.0, history
    first = params[0]
    second = params[min(1, params.size - 1)]
    if law_id == HERTZ:
        force, stiffness = hertz(first, radius, overlap)
    elif law_id == THORNTON_NING:
        force, stiffness, history = thornton_ning(first, radius, second, overlap, history)
    elif law_id == STORAKERS:
        force, stiffness = first * radius * overlap, first * radius
    elif law_id == TRUNCATED_GEOMETRY:
        force, stiffness = contact_circle_force(first, distance, 1.0, radius, 1.0)
    elif law_id == FRENNING_TABULATED:
        force, stiffness = tabulated_wall_force(table, distance, radius)
    elif law_id == FRENNING_PARTICLE_TABULATED:
        force, slope, dforce_dreq = tabulated_particle_side(table, distance, radius, req)
        return force, -slope, dforce_dreq, history
    else:
        force, stiffness, dforce_dreq = _exact_wall(law_id, parameter_tuple(params, 0), distance, radius, req)
        return force, stiffness, dforce_dreq, history
    return force, stiffness, 0.0, history


@numba.njit(**INLINE_OPTIONS)
def equivalent_radius_update(law_id, params, radius, req, virial, dvirial_dreq):
    """New equivalent radius R_eq of one particle from its contact virial (M-35, M-36).

    For the per-particle Frenning law: the safeguarded root x of
    4 pi R_p0^3 J p(J) = S + S' (x - R_eq) with J = (x / R_p0)^3, S = ``virial`` and
    S' = ``dvirial_dreq`` (see ``_frenning_kernels.equivalent_radius_update``); it stays in
    [R_p0 / 2^(1/3), R_p0] (the same update for ``FRENNING_PARTICLE_TABULATED``). Laws that do
    not use R_eq return ``radius`` unchanged.
    """
    if law_id == FRENNING_PARTICLE or law_id == FRENNING_PARTICLE_TABULATED:
        return _frenning_kernels.equivalent_radius_update(
            parameter_tuple(params, 0), radius, req, virial, dvirial_dreq
        )
    return radius


particle_state_work = _particle_state_kernels.work_arrays
"""``particle_state_work(planes)``: work arrays of :func:`particle_state_forces` for up to
``planes`` contact planes (jitted: one set per thread, reused for every particle it handles)."""


@numba.njit(**INLINE_OPTIONS)
def particle_state_cell(normals, distances, count, polygons, counts, scratch, bases, inner, facet_areas):
    """The cell of one particle's ``count`` planes: (volume [m^3], open flag); fills ``facet_areas``.

    The cell changes little from step to step: an engine may refresh it every few steps and carry
    its volume forward as V_cell + sum_j |facet_j| (r_j - r_j,refresh) (its exact first derivative).
    """
    return _particle_state_kernels.cell_measures(normals, distances, count, polygons, counts, scratch, bases, inner,
                                                 facet_areas)


@numba.njit(**INLINE_OPTIONS)
def particle_state_forces(params, table, normals, distances, count, radius, req, guess, cell_volume, open_cell,
                          facet_areas, polygons, counts, scratch, bases, inner, areas, omegas, strain, forces):
    """One particle under the particle-state law: the force [N] on each of its ``count`` planes.

    ``normals`` (k, 3) unit vectors from the particle centre, ``distances`` (k,) [m] (radical-plane
    distances (M-38) for pairs), ``radius`` R_p0, ``req`` its current R_eq, ``guess`` its previous
    free radius, the cell from :func:`particle_state_cell`. Fills ``forces`` and ``areas``
    (contact areas). Returns (free radius R [m], porosity, fully dense flag). The pair force is
    the mean of the two sides.
    """
    return _particle_state_kernels.state_forces(params, table, normals, distances, count, radius, req, guess,
                                                cell_volume, open_cell, facet_areas, polygons, counts, scratch,
                                                bases, inner, areas, omegas, strain, forces)


@numba.njit(**INLINE_OPTIONS)
def particle_state_radius_update(params, radius, req, virial, dvirial_dreq):
    """New R_eq of one particle of the particle-state law from its virial S and dS/dR_eq (M-36)."""
    return _frenning_kernels.volume_balance_radius(int(params[2]), params[1], params[0], radius, req, virial,
                                                   dvirial_dreq)
