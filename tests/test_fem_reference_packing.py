"""Multi-particle FEM (docs/fem.md §7): the sphere mesh, the contact kernel against its numpy twin,
and the checks of the periodic packing (Hertz, momentum and energy, the octant's simple-cubic
scene, checkpoints)."""

import math

import numpy as np
import pytest
import scipy.optimize

from dem_mini.jamming import jammed_packing
from fem_reference import Material, Simulation, WallSchedule, octant_mesh
from fem_reference import _contact_kernels as kernels
from fem_reference.element import ElementReference
from fem_reference.mesh import boundary_faces, sphere_mesh
from fem_reference.__main__ import main
from fem_reference.packing import Packing, PackingSimulation, time_step_factor
from fem_reference.packing_run import COLUMNS, PackingScene, cell_schedule

R = 0.5e-3
ELASTIC = Material(E=10e9, nu=0.3)
PLASTIC = Material(E=10e9, nu=0.3, yield_stress=100e6)


# ------------------------------------------------------------------------------------- sphere mesh
@pytest.mark.parametrize("n, m", [(2, 1), (4, 3)])
def test_sphere_mesh_is_the_octant_mirrored_with_merged_nodes(n, m):
    sphere, octant = sphere_mesh(radius=R, n=n, m=m), octant_mesh(radius=R, n=n, m=m)
    assert sphere.n_elements == 8 * octant.n_elements
    assert sphere.volume() == pytest.approx(8 * octant.volume(), rel=1e-13)
    assert sphere.volume_error() == pytest.approx(octant.volume_error(), abs=1e-13)
    assert len(np.unique(sphere.points, axis=0)) == sphere.n_nodes  # merged: no two nodes coincide
    assert np.array_equal(np.unique(sphere.cells), np.arange(sphere.n_nodes))  # every node used
    # nodes: 8 per octant node, one for each mirror image that differs from it
    zeros = (octant.points == 0.0).sum(axis=1)
    assert sphere.n_nodes == int((8 // 2**zeros).sum())
    np.testing.assert_allclose(np.sort(sphere.scaled_jacobians()), np.sort(np.tile(octant.scaled_jacobians(), 8)),
                               rtol=0, atol=1e-12)
    ElementReference(sphere.points, sphere.cells)  # raises on a Gauss-point Jacobian ≤ 0


def test_sphere_surface_is_closed_outward_and_on_the_sphere():
    sphere = sphere_mesh(radius=R, n=4, m=3)
    faces = sphere.faces
    assert len(faces) == 6 * (2 * sphere.n) ** 2
    assert np.abs(np.linalg.norm(sphere.points[sphere.surface_nodes], axis=1) / R - 1).max() < 1e-14
    edges = np.sort(np.stack([faces, np.roll(faces, -1, axis=1)], axis=-1).reshape(-1, 2), axis=1)
    _, counts = np.unique(edges, axis=0, return_counts=True)
    assert np.all(counts == 2)  # every edge shared by exactly two faces: closed
    assert len(sphere.surface_nodes) - len(counts) + len(faces) == 2  # Euler characteristic of a sphere
    x = sphere.points[faces]
    area_vectors = 0.5 * np.cross(x[:, 2] - x[:, 0], x[:, 3] - x[:, 1])
    assert np.all(np.einsum("fa,fa->f", area_vectors, x.mean(axis=1)) > 0.0)  # outward
    np.testing.assert_allclose(area_vectors.sum(axis=0), 0.0, atol=1e-12 * R**2)
    # divergence theorem with the flat-quad areas: V ≈ ⅓ Σ c·A, to the faces' curvature
    assert np.einsum("fa,fa->", area_vectors, x.mean(axis=1)) / 3 == pytest.approx(sphere.volume(), rel=5e-3)
    n, m = 2, 1  # the octant: 3n² on the sphere, n² + 2nm on each symmetry plane
    assert len(boundary_faces(octant_mesh(radius=R, n=n, m=m).cells)) == 3 * n**2 + 3 * (n**2 + 2 * n * m)


# ------------------------------------------------------------------------------ contact and twin
def _patch(corners):
    """c, e1, e2, e3 of bilinear faces (…, 4, 3)."""
    x0, x1, x2, x3 = (corners[..., a, :] for a in range(4))
    return ((x0 + x1 + x2 + x3) / 4, (-x0 + x1 + x2 - x3) / 4, (-x0 - x1 + x2 + x3) / 4, (x0 - x1 + x2 - x3) / 4)


def _twin_nearest(c, e1, e2, e3, z):
    """Nearest point of the clipped bilinear face to z, independently of the kernel: the interior
    stationary point by scipy's root finder (hybr), each edge by a bounded scalar minimiser.
    Returns (gap, xi, eta, normal) with gap = ±|r| by the side of the face's normal, normal = r/gap."""
    def point(t):
        return c + t[0] * e1 + t[1] * e2 + t[0] * t[1] * e3

    def stationarity(t):  # ∂/∂(ξ, η) of ½|x(ξ, η) − z|²
        r = point(t) - z
        return [r @ (e1 + t[1] * e3), r @ (e2 + t[0] * e3)]
    candidates = []
    xi, eta = scipy.optimize.root(stationarity, [0.0, 0.0], method="hybr", tol=1e-14).x
    if max(abs(xi), abs(eta)) <= 1.0:
        candidates.append((np.linalg.norm(point([xi, eta]) - z), xi, eta))
    for edge in ((None, -1.0), (None, 1.0), (-1.0, None), (1.0, None)):
        def along(t, edge=edge):
            return np.linalg.norm(point([t if edge[0] is None else edge[0], t if edge[1] is None else edge[1]]) - z)
        t = scipy.optimize.minimize_scalar(along, bounds=(-1.0, 1.0), method="bounded", options={"xatol": 1e-13}).x
        xi, eta = (t if edge[0] is None else edge[0]), (t if edge[1] is None else edge[1])
        candidates.append((along(t), xi, eta))
    distance, xi, eta = min(candidates)
    r = z - point([xi, eta])
    normal = np.cross(e1 + eta * e3, e2 + xi * e3)
    gap = -distance if r @ normal < 0 else distance
    return gap, xi, eta, r / gap


def twin_contacts(x, faces, face_particle, slaves, slave_particle, stiffness, surface_row, lengths, depth):
    """Numpy twin of find_contacts + contact_forces: every face tried (no bins), the nearest point
    of each by :func:`_twin_nearest`, per slave and master particle image the nearest faces (ties
    share), a hit where all of them are behind and the nearest by less than the depth.
    Returns ({(slave, face, image): (gap, xi, eta, normal, weight)}, rows, energy)."""
    c, e1, e2, e3 = _patch(x[faces])
    radii = np.linalg.norm(x[faces] - c[:, None], axis=2).max(axis=1)
    candidates = {}
    for s, node in enumerate(slaves):
        y = x[node]
        images = np.rint((y - c) / lengths).astype(int)
        z = y - images * lengths
        near = np.linalg.norm(z - c, axis=1) <= radii + 2 * depth
        near &= ~((face_particle == slave_particle[s]) & np.all(images == 0, axis=1))
        for f in np.flatnonzero(near):
            gap, xi, eta, normal = _twin_nearest(c[f], e1[f], e2[f], e3[f], z[f])
            key = (s, face_particle[f], tuple(images[f]))
            candidates.setdefault(key, []).append((abs(gap), f, gap, xi, eta, normal))
    hits, rows, energy = {}, np.zeros((len(slaves), 3)), 0.0
    for (s, _, image), found in candidates.items():
        closest = min(item[0] for item in found)
        ties = [item for item in found if item[0] <= closest * (1 + kernels.TIE_TOLERANCE)]
        if closest >= depth or any(item[2] >= 0 for item in ties):
            continue
        for _, f, gap, xi, eta, normal in ties:
            weight = 1.0 / len(ties)
            hits[(s, f, image)] = (gap, xi, eta, normal, weight)
            gradient = weight * stiffness[s] * gap * normal
            energy += 0.5 * weight * stiffness[s] * gap**2
            rows[s] += gradient
            shape = 0.25 * np.array([(1 - xi) * (1 - eta), (1 + xi) * (1 - eta),
                                     (1 + xi) * (1 + eta), (1 - xi) * (1 + eta)])
            for a in range(4):
                rows[surface_row[faces[f, a]]] -= shape[a] * gradient
    return hits, rows, energy


def overlapping_state(seed=0):
    """Three particles (n = 3) with contacts inside the cell, across its faces and with their own
    images: built without overlaps in a cell 1.2× larger, then moved by the displacement into the
    cell of ``lengths``, every node jiggled by 2e-3 R (no ties); (simulation, displacement, lengths)."""
    centres = np.array([[0.95, 0.9, 0.5], [2.9, 1.0, 0.7], [1.75, 2.7, 0.56]]) * R
    lengths = np.array([3.9, 3.6, 1.94]) * R
    packing = Packing(1.2 * centres, R, 1.2 * lengths, n=3, m=2)
    sim = PackingSimulation(packing, ELASTIC, WallSchedule(start=packing.lengths).hold(1e-6))
    displacement = (centres - packing.centres)[packing.node_particle]
    displacement += np.random.default_rng(seed).uniform(-2e-3 * R, 2e-3 * R, displacement.shape)
    return sim, displacement, lengths


def kernel_contacts(sim, displacement, lengths):
    p = sim.packing
    patches, radii = np.empty((len(p.faces), 12)), np.empty(len(p.faces))
    reach = kernels.face_geometry(p.mesh.points, displacement, p.faces, patches, radii) + 2 * sim.depth
    counts = np.maximum(1, (lengths // reach).astype(np.int64))
    status = np.zeros(2, dtype=np.int64)
    kernels.find_contacts(p.mesh.points, displacement, p.faces, p.face_particle, p.slaves, p.slave_particle,
                          lengths, sim.depth, patches, radii, counts, sim.hit_face, sim.hit_image,
                          sim.hit_coordinates, sim.hit_gap, sim.hit_normal, sim.hit_weight, status)
    rows = np.empty((len(p.slaves), 3))
    energy = kernels.contact_forces(p.faces, p.slaves, sim.stiffness, p.surface_row, sim.hit_face,
                                    sim.hit_coordinates, sim.hit_gap, sim.hit_normal, sim.hit_weight, rows)
    s, h = np.nonzero(sim.hit_face >= 0)
    hits = {(a, sim.hit_face[a, b], tuple(sim.hit_image[a, b])):
            (sim.hit_gap[a, b], *sim.hit_coordinates[a, b], sim.hit_normal[a, b], sim.hit_weight[a, b])
            for a, b in zip(s, h)}
    return hits, rows, energy, status


def test_contact_kernel_equals_its_numpy_twin_across_the_periodic_cell():
    sim, displacement, lengths = overlapping_state()
    p = sim.packing
    hits, rows, energy, status = kernel_contacts(sim, displacement, lengths)
    twin_hits, twin_rows, twin_energy = twin_contacts(
        p.mesh.points + displacement, p.faces, p.face_particle, p.slaves, p.slave_particle, sim.stiffness,
        p.surface_row, lengths, sim.depth)
    assert status.tolist() == [0, 0]
    assert set(hits) == set(twin_hits)
    pairs = {(p.slave_particle[s], p.face_particle[f], image) for s, f, image in hits}
    pairs |= {(b, a, tuple(-np.array(image))) for a, b, image in pairs}  # either pass
    assert (0, 1, (0, 0, 0)) in pairs and (1, 0, (1, 0, 0)) in pairs  # inside the cell and across x
    assert (2, 0, (0, 1, 0)) in pairs and (2, 0, (0, 0, 0)) in pairs  # across y
    assert {(a, image[2]) for a, b, image in pairs if a == b} == {(0, -1), (0, 1), (1, -1), (1, 1), (2, -1), (2, 1)}
    for key, (gap, xi, eta, normal, weight) in hits.items():
        t_gap, t_xi, t_eta, t_normal, t_weight = twin_hits[key]
        assert gap == pytest.approx(t_gap, rel=1e-9, abs=1e-12 * R)
        assert [xi, eta] == pytest.approx([t_xi, t_eta], abs=1e-9)
        np.testing.assert_allclose(normal, t_normal, atol=1e-9)
        assert weight == t_weight == 1.0
    np.testing.assert_allclose(rows, twin_rows, rtol=0, atol=1e-9 * np.abs(twin_rows).max())
    assert energy == pytest.approx(twin_energy, rel=1e-9)
    np.testing.assert_allclose(rows.sum(axis=0), 0.0, atol=1e-12 * np.abs(rows).max())  # action = reaction


def _patch_row(corners):
    return np.concatenate(_patch(np.asarray(corners, dtype=float)))[None]


def _grid_closest(patch, y, span=1.0, count=201):
    """Nearest point of the bilinear patch over [−span, span]²: the best of a grid, polished by a
    bounded minimiser (L-BFGS-B); (ξ, η, distance)."""
    c, e1, e2, e3 = patch[0, :3], patch[0, 3:6], patch[0, 6:9], patch[0, 9:]

    def squared(t):
        r = c + t[0] * e1 + t[1] * e2 + t[0] * t[1] * e3 - y
        jacobian = np.array([r @ (e1 + t[1] * e3), r @ (e2 + t[0] * e3)])
        return 0.5 * r @ r, jacobian
    g = np.linspace(-span, span, count)
    xi, eta = np.meshgrid(g, g, indexing="ij")
    x = c + xi[..., None] * e1 + eta[..., None] * e2 + (xi * eta)[..., None] * e3
    i = np.unravel_index(np.linalg.norm(x - y, axis=-1).argmin(), xi.shape)
    best = scipy.optimize.minimize(squared, [xi[i], eta[i]], jac=True, method="L-BFGS-B",
                                   bounds=[(-span, span)] * 2, options={"ftol": 1e-15, "gtol": 1e-12})
    return best.x[0], best.x[1], math.sqrt(2.0 * best.fun)


def test_a_slave_whose_nearest_point_is_an_edge_gets_no_contact_from_a_twisted_face():
    # a deformed surface face and a slave two circumradii from its centroid (seed 6's closed die at
    # D = 0.924): at the centre the distance's Hessian is indefinite; a Newton solve that stopped
    # there reported the slave 3.9e-5 m (2.3 search depths) behind the face, which stopped the run
    corners = np.array([[0.33975, 0.67899, 1.72995], [0.32340, 0.70562, 1.72210],
                        [0.32064, 0.68322, 1.77490], [0.34572, 0.65993, 1.79235]]) * 1e-3
    y = np.array([0.32421, 0.66332, 1.66256]) * 1e-3
    patch = _patch_row(corners)
    xi, eta, gap = kernels.closest_point(patch, 0, *y)[:3]
    grid_xi, grid_eta, distance = _grid_closest(patch, y)
    assert abs(grid_eta) == pytest.approx(1.0)  # the nearest point of the face is on its edge
    assert math.isnan(gap) or max(abs(xi), abs(eta)) > 1.0


def test_a_slave_behind_a_concave_edge_touches_it_at_the_edge():
    # two faces meeting in a valley z = 0.3|x| (the material below: the edge is concave); a slave
    # just below the valley floor projects onto neither face, and its nearest point is the edge
    valley = [[[-1, -1, 0.3], [0, -1, 0], [0, 1, 0], [-1, 1, 0.3]], [[0, -1, 0], [1, -1, 0.3], [1, 1, 0.3], [0, 1, 0]]]
    patches = np.concatenate([_patch_row(face) for face in valley])
    depth = 0.01
    xi_a = kernels.closest_point(patches, 0, 0.0, 0.2, -depth)[0]
    xi_b = kernels.closest_point(patches, 1, 0.0, 0.2, -depth)[0]
    assert xi_a > 1.0 and xi_b < -1.0  # the projections fall on neither face
    offsets = np.linspace(-0.02, 0.02, 81)
    gaps = []
    for dx in offsets:
        xi, eta, gap, n0, n1, n2 = min((kernels.nearest_point(patches, f, dx, 0.2, -depth) for f in (0, 1)),
                                       key=lambda hit: abs(hit[2]))
        gaps.append(gap)
        if abs(dx) < 0.29 * depth:  # the dead zone |dx| < 0.3 depth: the nearest point is the edge point (0, 0.2, 0)
            assert abs(xi) == 1.0 and eta == pytest.approx(0.2)
            assert gap == pytest.approx(-math.hypot(dx, depth), rel=1e-12)
            np.testing.assert_allclose([n0, n1, n2], np.array([-dx, 0.0, depth]) / math.hypot(dx, depth), atol=1e-12)
    gaps = np.array(gaps)
    assert np.all(gaps < 0.0)  # behind the valley all the way across
    assert np.all(np.abs(np.diff(np.abs(gaps))) <= np.diff(offsets) * (1 + 1e-9))  # a distance: 1-Lipschitz


def test_closest_point_finds_the_nearest_point_of_distorted_patches():
    rng = np.random.default_rng(3)
    square = np.array([[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [1.0, 1.0, 0.0], [-1.0, 1.0, 0.0]])
    found = 0
    for i in range(400):  # slaves near the face and, every other one, up to two face sizes away
        corners = square + rng.uniform(-0.5, 0.5, (4, 3))
        patch = _patch_row(corners)
        y = rng.uniform(-1.0, 1.0, 3) * ([1.4, 1.4, 0.6] if i % 2 else [2.5, 2.5, 1.0])
        xi, eta, gap, n0, n1, n2 = kernels.closest_point(patch, 0, *y)
        grid_xi, grid_eta, distance = _grid_closest(patch, y, span=2.0)
        inside = max(abs(xi), abs(eta)) <= 1.0
        if max(abs(grid_xi), abs(grid_eta)) < 0.9 and distance < 0.3:  # a clear interior minimum
            assert inside and abs(gap) == pytest.approx(distance, abs=1e-8)
            found += 1
        if inside and not math.isnan(gap):  # every projection the kernel reports is a nearest point
            c, e1, e2, e3 = patch[0, :3], patch[0, 3:6], patch[0, 6:9], patch[0, 9:]
            r = y - (c + xi * e1 + eta * e2 + xi * eta * e3)
            np.testing.assert_allclose(r, gap * np.array([n0, n1, n2]), atol=1e-9)
            assert abs(gap) <= _grid_closest(patch, y)[2] + 1e-8
    assert found > 30


def test_contact_force_is_the_gradient_of_the_contact_energy():
    sim, displacement, lengths = overlapping_state(seed=1)
    _, rows, _, _ = kernel_contacts(sim, displacement, lengths)
    node = sim.packing.slaves[np.argmax(np.linalg.norm(rows, axis=1))]
    row = sim.packing.surface_row[node]
    step = 1e-7 * R
    for axis in range(3):
        shifted = [displacement.copy(), displacement.copy()]
        shifted[0][node, axis] += step
        shifted[1][node, axis] -= step
        energies = [kernel_contacts(sim, u, lengths)[2] for u in shifted]
        assert (energies[0] - energies[1]) / (2 * step) == pytest.approx(rows[row, axis], rel=1e-5)


def test_pole_on_pole_ties_share_the_contact_and_keep_the_symmetry():
    """Two pole nodes pressed into each other lie equally close to four faces of the other sphere:
    all four act with weight ¼, so the force stays along the line of centres and has no moment."""
    packing = Packing([[R, 1.5 * R, 1.5 * R], [3 * R, 1.5 * R, 1.5 * R]], R, [6 * R, 3 * R, 3 * R], n=4, m=3)
    sim = PackingSimulation(packing, ELASTIC, WallSchedule(start=packing.lengths).hold(1e-6))
    displacement = np.zeros_like(sim.displacement)
    displacement[packing.node_particle == 1, 0] = -0.05 * R
    hits, rows, _, _ = kernel_contacts(sim, displacement, packing.lengths)
    assert sorted(h[-1] for h in hits.values()) == [0.25] * 8
    x = packing.mesh.points[packing.slaves] + displacement[packing.slaves]
    for particle in range(2):
        mine = packing.slave_particle == particle
        force = rows[mine].sum(axis=0)
        assert abs(force[0]) > 0 and np.abs(force[1:]).max() < 1e-12 * abs(force[0])
        moment = np.cross(x[mine] - packing.centres[particle], rows[mine]).sum(axis=0)
        assert np.abs(moment).max() < 1e-12 * abs(force[0]) * R


# --------------------------------------------------------------------------------- the simulation
def chain(n, m):
    """Two particles touching along x in a periodic cell 4R × 3R × 3R: each has two contacts."""
    return Packing([[R, 1.5 * R, 1.5 * R], [3 * R, 1.5 * R, 1.5 * R]], R, [4 * R, 3 * R, 3 * R], n=n, m=m)


def hertz_force(overlap):
    """(4/3) E* √R* δ^(3/2), two equal spheres: E* = E/(2(1 − ν²)), R* = R/2."""
    return 4 / 3 * ELASTIC.E / (2 * (1 - ELASTIC.nu**2)) * math.sqrt(R / 2) * overlap**1.5


def test_two_elastic_particles_in_a_line_follow_hertz_and_balance_energy_and_stress():
    """docs/fem.md §7.5 checks 2–4 at n = 4, δ = 0.1 R per contact: F/F_Hertz (the contact radius is
    about one face here, so the mesh error is large: 0.82; validation/studies/study_fem_packing.py gives
    0.49, 0.83, 0.97 for n = 4, 6, 8 at δ = 0.05 R), the energy balance, the contact virial against
    the elements' mean stress, momentum, and the penetration the penalty allows."""
    packing = chain(4, 3)
    T1 = ELASTIC.fundamental_period(R)
    overlap = 0.1 * R
    cell = (WallSchedule(start=packing.lengths)
            .move(duration=5 * T1, to=packing.lengths - [2 * overlap, 0, 0], damping=0.2, profile="smooth")
            .hold(duration=3 * T1, damping=1.0))
    outputs = PackingSimulation(packing, ELASTIC, cell).run(output_every=400)
    out = outputs[-1]
    assert out.pairs.tolist() == [[0, 1], [0, 1]] and sorted(out.pair_image[:, 0].tolist()) == [-1, 0]
    force = np.abs(out.pair_force[:, 0])
    assert force[0] == pytest.approx(force[1], rel=1e-5)
    assert 0.75 < force.mean() / hertz_force(overlap) < 1.0  # measured 0.818
    assert np.abs(out.pair_force[:, 1:]).max() < 0.03 * force.mean()
    assert abs(out.energy_balance_error) < 1e-2
    assert out.kinetic_energy < 1e-3 * out.external_work
    assert out.contact_stress[0, 0] == pytest.approx(out.element_stress[0, 0], rel=1e-2)
    # σ_xx V = Σ F_x (i L + g n)_x: the contact across the cell's face carries F L, both gaps g a little more
    assert out.contact_stress[0, 0] == pytest.approx(-force.mean() * out.lengths[0] / np.prod(out.lengths), rel=5e-3)
    assert np.abs(out.momentum).max() < 1e-12 * force.mean() * cell.duration
    assert out.max_penetration < 0.05 * overlap
    assert out.hourglass_to_internal < 0.2
    assert out.pair_area.min() > 0 and out.relative_density > packing.relative_density



def test_an_undamped_collision_conserves_momentum_and_energy():
    packing = chain(3, 2)
    v = 0.01 * ELASTIC.shear_wave_speed
    velocity = np.where(packing.node_particle[:, None] == 0, [-v, 0.3 * v, 0.0], [v, 0.0, 0.0])
    T1 = ELASTIC.fundamental_period(R)
    cell = WallSchedule(start=packing.lengths).hold(duration=3 * T1, damping=0.0)
    sim = PackingSimulation(packing, ELASTIC, cell, initial_velocity=velocity)
    momentum = sim.masses @ velocity
    outputs = sim.run(output_every=50)
    images = {tuple(image) for o in outputs for image in o.pair_image.tolist()}
    assert images == {(-1, 0, 0)}  # the particles met across the cell's face x = 0
    assert max(o.contact_energy for o in outputs) > 0.03 * sim.initial_kinetic_energy  # measured 0.06
    for out in outputs:
        np.testing.assert_allclose(out.momentum, momentum, rtol=0, atol=1e-12 * np.abs(momentum).max())
        assert abs(out.energy_balance_error) < 5e-3
        assert out.max_penetration < 0.02 * R


def test_one_particle_in_a_cubic_cell_equals_the_octant_between_walls():
    """docs/fem.md §7.5 check 1: the six images press the particle as the walls of the simple-cubic
    scene do (the contact planes stay the cell's symmetry planes); n = 4, plastic."""
    T1 = PLASTIC.fundamental_period(R)
    walls = (WallSchedule(start=R).move(duration=6 * T1, to=0.95 * R, profile="smooth")
             .hold(duration=2 * T1, damping=1.0))
    octant = Simulation(octant_mesh(radius=R, n=4, m=3), PLASTIC, walls).run(output_every=10_000).final
    packing = Packing([[R, R, R]], R, [2 * R] * 3, n=4, m=3)
    cell = (WallSchedule(start=packing.lengths).move(duration=6 * T1, to=1.9 * R, profile="smooth")
            .hold(duration=2 * T1, damping=1.0))
    out = PackingSimulation(packing, PLASTIC, cell).run(output_every=10_000)[-1]
    assert out.pairs.tolist() == [[0, 0]] * 3
    assert sorted(map(tuple, out.pair_image.tolist())) == [(0, 0, 1), (0, 1, 0), (1, 0, 0)]
    axes = np.argmax(np.abs(out.pair_image), axis=1)
    force = np.abs(out.pair_force[np.argsort(axes), np.sort(axes)])  # per axis x, y, z
    np.testing.assert_allclose(force, 4 * octant.wall_force, rtol=0.01)  # measured 0.5–0.6 %
    assert out.elastic_energy == pytest.approx(8 * octant.elastic_energy, rel=0.02)  # 1.0 %
    assert out.plastic_dissipation == pytest.approx(8 * octant.plastic_dissipation, rel=0.07)  # 5 %
    assert -out.contact_stress.diagonal() == pytest.approx(force / (2 * R * 0.95) ** 2, rel=1e-3)



def test_checkpoint_and_resume_reproduce_the_run_bit_for_bit(tmp_path):
    packing = chain(3, 2)
    T1 = ELASTIC.fundamental_period(R)
    cell = WallSchedule(start=packing.lengths).move(duration=3 * T1, to=packing.lengths - [0.1 * R, 0, 0])
    straight = PackingSimulation(packing, ELASTIC, cell)
    straight.advance(150)
    straight.save(tmp_path / "state.npz")
    expected = straight.advance(100)
    resumed = PackingSimulation(packing, ELASTIC, cell)
    resumed.load(tmp_path / "state.npz")
    out = resumed.advance(100)
    assert np.array_equal(resumed.displacement, straight.displacement)
    assert np.array_equal(out.pair_force, expected.pair_force) and out.external_work == expected.external_work


def test_bad_input_raises_value_errors_naming_the_parameter():
    with pytest.raises(ValueError, match="radii"):
        Packing([[0, 0, 0]], -R, [3 * R] * 3, n=2, m=1)
    with pytest.raises(ValueError, match="lengths"):
        Packing([[0, 0, 0]], R, [3 * R, 0, 3 * R], n=2, m=1)
    packing = Packing([[R, R, R], [2.5 * R, R, R]], R, [4 * R] * 3, n=2, m=1)
    with pytest.raises(ValueError, match="overlap"):
        PackingSimulation(packing, ELASTIC, WallSchedule(start=packing.lengths).hold(1e-6))
    packing = chain(2, 1)
    with pytest.raises(ValueError, match="cell"):
        PackingSimulation(packing, ELASTIC, WallSchedule(start=[3 * R] * 3).hold(1e-6))
    with pytest.raises(ValueError, match="penalty"):
        PackingSimulation(packing, ELASTIC, WallSchedule(start=packing.lengths).hold(1e-6), penalty=0.0)
    assert time_step_factor(1.0) == pytest.approx(1 / math.sqrt(2))


def test_a_dem_random_packing_becomes_a_periodic_mesh_packing():
    from dem_mini.packing import random_packing

    dem = random_packing(8, R, 0.2, seed=1)
    packing = Packing.from_dem(dem, n=2, m=1)
    assert packing.n_particles == 8 and np.all((packing.centres >= 0) & (packing.centres < packing.lengths))
    volume_ratio = 1 + sphere_mesh(1.0, 2, 1).volume_error()  # the discrete spheres are a little smaller
    assert packing.relative_density == pytest.approx(dem.relative_density * volume_ratio, rel=1e-9)
    assert len(packing.faces) == 8 * 6 * 16 and len(packing.slaves) == 8 * len(packing.template.surface_nodes)


# ------------------------------------------------------------------------------ scenes and the CLI
def small_scene(path="closed_die"):
    packing = Packing([[R, 1.5 * R, 1.5 * R], [3 * R, 1.5 * R, 1.5 * R]], R, [4 * R, 3 * R, 3 * R], n=2, m=1)
    return PackingScene(PLASTIC, packing, path, to_density=1.03 * packing.relative_density, loading_periods=4.0,
                        ramp_periods=1.0, hold_periods=1.0, outputs=6)


@pytest.mark.parametrize("path, moving", [("closed_die", [True, False, False]), ("hydrostatic", [True] * 3)])
def test_cell_schedules_reach_the_density_at_constant_rate(path, moving):
    lengths, T1 = np.array([4 * R, 3 * R, 3 * R]), 1e-6
    cell = cell_schedule(lengths, path, 0.7, 0.5, T1, loading_periods=10.0, ramp_periods=2.0, hold_periods=1.0)
    assert 0.5 * np.prod(lengths) / np.prod(cell.position(10 * T1)) == pytest.approx(0.7, rel=1e-12)
    np.testing.assert_array_equal(cell.position(11 * T1), cell.position(10 * T1))  # the hold
    assert (cell.position(5 * T1) != lengths).tolist() == moving
    rates = [(cell.position(t + T1) - cell.position(t)) / T1 for t in (3 * T1, 6 * T1)]
    np.testing.assert_allclose(rates[0], rates[1], rtol=1e-12, atol=0)  # constant after the ramp
    with pytest.raises(ValueError, match="to_density"):
        cell_schedule(lengths, path, 0.4, 0.5, T1)


def test_a_packing_run_resumes_to_the_history_of_an_uninterrupted_one(tmp_path, monkeypatch):
    straight = small_scene().run(tmp_path / "straight")
    assert len(straight["time"]) == 6 and straight["contacts"][-1] == 2
    assert straight["relative_density"][-1] == pytest.approx(1.03 * small_scene().packing.relative_density, rel=1e-9)
    advance, calls = PackingSimulation.advance, []

    def failing(self, n_steps):
        calls.append(n_steps)
        if len(calls) == 4:
            raise RuntimeError("killed")
        return advance(self, n_steps)

    monkeypatch.setattr(PackingSimulation, "advance", failing)
    with pytest.raises(RuntimeError, match="killed"):
        small_scene().run(tmp_path / "resumed", checkpoint_every=0.0)
    monkeypatch.setattr(PackingSimulation, "advance", advance)
    resumed = PackingScene.from_directory(tmp_path / "resumed").run(tmp_path / "resumed", resume=True)
    for column in COLUMNS:
        np.testing.assert_array_equal(resumed[column], straight[column], err_msg=column)
    contacts = [np.load(tmp_path / name / "contacts.npz") for name in ("straight", "resumed")]
    for key in ("offsets", "pairs", "pair_image", "pair_force", "pair_area", "pair_nodes"):
        np.testing.assert_array_equal(contacts[0][key], contacts[1][key], err_msg=key)


def test_the_cli_compresses_a_jammed_random_packing_into_a_run_directory(tmp_path):
    out = tmp_path / "run"
    status = main(["packing", "--n-particles", "16", "--seed", "2", "--to-density", "0.61",
                   "--path", "hydrostatic", "--nu", "0.3", "--yield-stress", "100e6", "--n", "2",
                   "--loading-periods", "2", "--ramp-periods", "0.5", "--outputs", "2", "--out", str(out)])
    assert status == 0
    history = np.load(out / "history.npz")
    # the density of the discrete spheres, at the last output (one step before the end)
    assert history["relative_density"][-1] == pytest.approx(0.61, rel=1e-3)
    start = jammed_packing(16, 0.5e-3, seed=2, polydispersity=0.1).packing  # the CLI's defaults
    expected = start.relative_density * (1 + sphere_mesh(1.0, 2, 1).volume_error())
    assert expected < history["relative_density"][0] < 0.61  # the first row: half-way in time
    assert (out / "contacts.npz").exists() and (out / "checkpoint.npz").exists()
