"""Plane walls of any normal: the axis walls unchanged, the projection kernel, rotation invariance."""

import itertools
import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import nnls

from fem_reference import (
    COLUMNS, ContactSurface, HexMesh, Material, PlaneWall, Simulation, WallSchedule, WallSet,
    hydrostatic, octant_mesh, triaxial,
)
from fem_reference import _solver_kernels as kernels
from fem_reference.surface import plane_basis

R = 0.5e-3
PLASTIC = Material(E=10e9, nu=0.3, yield_stress=100e6)
ELASTIC = Material(E=10e9, nu=0.3)
REFERENCE = Path(__file__).parent / "data" / "axis_walls_reference.npz"


def reference_scenes():
    """The scenes of ``data/axis_walls_reference.npz``, which main's code (commit in the file) ran
    before walls had normals: to ρ = 0.78 two walls hold some nodes at once."""
    mesh = octant_mesh(radius=R, n=3, m=2)
    return {
        "hydrostatic": hydrostatic(PLASTIC, mesh, to=0.9, loading_periods=8.0, outputs=24),
        "hydrostatic_dense": hydrostatic(PLASTIC, mesh, to=0.78, loading_periods=10.0, outputs=20),
        "triaxial": triaxial(PLASTIC, mesh, (1.0, 0.5, 0.0), to=0.92, loading_periods=6.0, outputs=12),
    }


@pytest.mark.parametrize("name", ["hydrostatic", "hydrostatic_dense", "triaxial"])
def test_axis_walls_reproduce_the_histories_of_the_code_before_plane_walls(name):
    """Bit for bit on this machine (numba, one thread below 2000 elements); the tolerance, 1e-12 of
    each column's largest value, leaves room for another libm. The run.json record is unchanged too,
    so runs made before stay resumable and the dataset's scene checks still pass."""
    reference = np.load(REFERENCE)
    scene = reference_scenes()[name]
    history = scene.run(progress=False)
    assert tuple(history) == COLUMNS
    for column in COLUMNS:
        expected = reference[f"{name}/{column}"]
        scale = max(np.abs(expected).max(), 1e-300)
        assert np.abs(history[column] - expected).max() <= 1e-12 * scale, column
    assert scene.record() == json.loads(str(reference[f"{name}/record"]))


def is_projection(v, normals, distances, dt, x, w, fixed):
    """KKT certificate (necessary and sufficient for this convex problem) that v is the velocity
    closest to w with n_k·(x + Δt v) ≤ d_k and v = 0 on fixed dofs: feasible, and in the free dofs
    w − v = Σ λ_k P n_k over the walls v touches with λ ≥ 0 (scipy's non-negative least squares)."""
    free = fixed == 0
    gaps = distances - normals @ (x + dt * v)
    if gaps.min() < -1e-12 or np.any(v[~free] != 0.0):
        return False
    touching = gaps < 1e-9 * (1 + np.abs(distances))
    if not touching.any():
        return np.allclose(v[free], w[free], rtol=1e-12)
    _, residual = nnls(normals[touching][:, free].T, (w - v)[free])
    return residual <= 1e-9 * np.abs(w).max()


def test_projection_onto_walls_is_the_constrained_least_squares_velocity():
    """The kernel's active-set solution passes the KKT certificate on random edges and corners of
    the BCC and FCC octant dies (up to four walls, rollers on some dofs)."""
    rng = np.random.default_rng(21)
    normals = np.array([(1, 1, 1), (1, 0, 0), (0, 1, 0), (0, 0, 1), (1, 1, 0), (1, 0, 1)], dtype=float)
    normals /= np.linalg.norm(normals, axis=1)[:, None]
    dt, checked, multiple = 1e-3, 0, 0
    for trial in range(1000):
        walls = normals[rng.choice(len(normals), size=rng.integers(1, 5), replace=False)]
        distances = np.ones(len(walls))
        # a point just inside the walls (every other one near their intersection), moving outward
        if trial % 2:
            x = np.linalg.lstsq(walls, 0.99 * distances, rcond=None)[0]
        else:
            x = rng.uniform(0.3, 0.7, 3)
            x *= 0.98 / max(walls @ x)
        if np.any(walls @ x > distances):
            continue
        w = rng.normal(0.0, 30.0, 3) + 20.0 * walls.sum(axis=0)
        fixed = (rng.uniform(size=3) < 0.2).astype(np.int8)
        y = np.where(fixed, 0.0, w)
        violated = [k for k in range(len(walls)) if walls[k] @ (x + dt * y) > distances[k]]
        if not violated:
            continue
        mask = sum(1 << k for k in violated)
        v0, v1, v2, held = kernels.project_onto_walls(walls, distances, dt, *x, *w, *fixed, mask)
        v = np.array([v0, v1, v2])
        assert is_projection(v, walls, distances, dt, x, w, fixed), (trial, v)
        assert np.all(v[fixed == 1] == 0.0)
        held_walls = [k for k in range(len(walls)) if held >> k & 1]
        assert np.allclose(walls[held_walls] @ (x + dt * v), distances[held_walls], rtol=0, atol=1e-12)
        checked += 1
        multiple += len(held_walls) > 1
    assert checked > 500 and multiple > 80, (checked, multiple)  # edges and corners were exercised


def test_a_wall_set_holds_each_wall_on_its_own_schedule():
    T = 1.0
    diagonal = PlaneWall((2, 2, 2), WallSchedule(start=[1.0]).move(duration=T, rates=-0.1).hold(T, damping=1.0), "111")
    side = PlaneWall((1, 0, 0), WallSchedule(start=[1.2]).hold(T / 2, damping=0.3).move(duration=T, to=1.0, profile="stop"), "x")
    walls = WallSet([diagonal, side])
    assert diagonal.normal == pytest.approx(np.full(3, 1 / math.sqrt(3)), rel=1e-15)
    assert diagonal.axis == -1 and side.axis == 0
    assert walls.multiplicities.tolist() == [1.0, 4.0] and not walls.is_box
    assert walls.position(0.5) == pytest.approx([0.95, 1.2])
    assert walls.position(1.5) == pytest.approx([0.9, 1.0])
    assert walls.duration == 2.0 and walls.position(9.0) == pytest.approx([0.9, 1.0])
    # the body's damping: the smallest ratio of the active segments
    assert [walls.damping_ratio(t) for t in (0.25, 0.75, 1.2, 3.0)] == [0.05, 0.05, 0.05, 0.05]
    assert WallSet([diagonal]).damping_ratio(1.2) == 1.0
    # the ramp-down leaves at twice its mean rate and ends at rest
    h = 1e-7
    speed = lambda t: (side.schedule.position(t + h)[0] - side.schedule.position(t - h)[0]) / (2 * h)
    assert speed(0.5 + 2 * h) == pytest.approx(-0.4, rel=1e-5) and abs(speed(1.5 - 2 * h)) < 1e-5
    assert side.schedule.max_speed() == pytest.approx(0.4)
    box = WallSet.of(WallSchedule(start=R))
    assert box.is_box and box.names == ("x", "y", "z") and box.multiplicities.tolist() == [4.0, 4.0, 4.0]


def test_bad_walls_are_refused():
    one = WallSchedule(start=[1.0])
    with pytest.raises(ValueError, match="normal must be a nonzero vector"):
        PlaneWall((0, 0, 0), one, "a")
    with pytest.raises(ValueError, match="schedule must be a WallSchedule of one wall"):
        PlaneWall((1, 0, 0), WallSchedule(start=1.0), "a")
    with pytest.raises(ValueError, match="name must be letters and digits"):
        PlaneWall((1, 0, 0), one, "x_1")
    with pytest.raises(ValueError, match="same normal"):
        WallSet([PlaneWall((1, 0, 0), one, "a"), PlaneWall((2, 0, 0), one, "b")])
    with pytest.raises(ValueError, match="names must be distinct"):
        WallSet([PlaneWall((1, 0, 0), one, "a"), PlaneWall((0, 1, 0), one, "a")])
    with pytest.raises(ValueError, match="must move three walls"):
        WallSet.of(WallSchedule(start=[1.0, 1.0]))
    with pytest.raises(ValueError, match=r"rates must have 2 entries"):
        WallSchedule(start=[1.0, 1.0]).move(duration=1.0, rates=(1.0, 1.0, 1.0))
    mesh = octant_mesh(radius=R, n=2, m=1)
    with pytest.raises(ValueError, match="no initial penetration"):  # (1,1,1) at 0.9 R cuts the sphere
        Simulation(mesh, ELASTIC, [PlaneWall((1, 1, 1), WallSchedule(start=[0.9 * R]), "111")])
    sim = Simulation(mesh, ELASTIC, [PlaneWall((1, 1, 1), WallSchedule(start=[R]), "111")])
    with pytest.raises(ValueError, match="keep the simulation's 1 walls"):
        sim.walls = WallSchedule(start=R)


def truncated(mesh, normal, d):
    """Nodes beyond the plane n·x = d moved onto it along n, and their contact flags."""
    x = mesh.points.copy()
    beyond = x @ normal > d
    x[beyond] -= np.outer(x[beyond] @ normal - d, normal)
    return x - mesh.points, beyond.astype(np.int8)[:, None]


@pytest.mark.parametrize("normal, share", [((1, 1, 1), 1.0), ((1, 1, 0), 0.5)])
def test_contact_area_on_an_oblique_plane_converges_to_the_disc(normal, share):
    """A truncated sphere cut by n·x = 0.9 R: the octant holds all of the (1, 1, 1) disc and half
    of the (1, 1, 0) disc, π(R² − d²) × share. Measured at n = 6 / 12 / 24, interpolated and
    tributary: +8.4 / +3.2 / +1.1 % and +3.6 / +3.3 / +0.2 % for (1, 1, 1), +6.9 / +2.7 / +0.9 %
    and +0.2 / +0.0 / −0.4 % for (1, 1, 0), as on an axis wall (+4.9 / +1.5 / +1.0 %)."""
    normal = np.array(normal, dtype=float) / np.linalg.norm(normal)
    exact = share * math.pi * (1 - 0.9**2) * R**2
    errors = []
    for n, m in [(6, 4), (12, 8), (24, 16)]:
        mesh = octant_mesh(radius=R, n=n, m=m)
        u, contact = truncated(mesh, normal, 0.9 * R)
        area, tributary = ContactSurface(mesh.points, mesh.cells, R).areas(u, contact, [0.9 * R], [normal])
        errors.append((abs(area[0] / exact - 1), abs(tributary[0] / exact - 1)))
    interpolated, nodal = np.array(errors).T
    assert interpolated[-1] < 0.015 and nodal[-1] < 0.01
    assert interpolated[-1] < interpolated[0] and interpolated[-1] < interpolated[1]


def test_plane_basis_is_orthonormal_and_copies_axis_coordinates():
    for normal in np.eye(3):
        basis = plane_basis(normal)
        assert (basis @ normal == 0).all() and set(np.flatnonzero(basis.sum(axis=0))) == set(range(3)) - {int(np.argmax(normal))}
    n = np.array([1.0, 2.0, 3.0]) / math.sqrt(14)
    basis = plane_basis(n)
    assert np.allclose(basis @ basis.T, np.eye(2), atol=1e-15) and np.allclose(basis @ n, 0.0, atol=1e-15)


def full_sphere(n, m):
    """The octant mesh mirrored into all eight octants (mirrored cells reordered to keep det J > 0)."""
    octant = octant_mesh(radius=R, n=n, m=m)
    points, cells = [], []
    for signs in itertools.product((1.0, -1.0), repeat=3):
        block = octant.cells if np.prod(signs) > 0 else octant.cells[:, [0, 3, 2, 1, 4, 7, 6, 5]]
        cells.append(block + len(points) * len(octant.points))
        points.append(octant.points * signs)
    points, cells = np.vstack(points), np.vstack(cells)
    unique, inverse = np.unique(np.round(points / R, 12), axis=0, return_inverse=True)
    return HexMesh(unique * R, inverse.ravel()[cells])


def rotation(axis, angle):
    axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K


def test_plates_with_rotated_normals_squeeze_a_rotated_sphere_alike():
    """Rotation invariance of the wall constraint: a whole sphere (no rollers: shifted off the
    coordinate planes) between the plates z = c_z ± (R − δ) — the top an axis wall, the bottom
    one with normal −e_z — and the same sphere and plates rotated to a generic direction, both
    walls oblique: the same forces and contact counts to round-off."""
    mesh = full_sphere(3, 2)
    Q = rotation((1.0, 2.0, 3.0), 0.7)
    centre = np.array([0.013, -0.021, 0.017]) * R
    T1 = PLASTIC.fundamental_period(R)
    results = []
    for turn in (np.eye(3), Q):
        points = (mesh.points + centre) @ turn.T
        body = HexMesh(points, mesh.cells)
        up, c = turn @ np.array([0.0, 0.0, 1.0]), turn @ centre
        walls = []
        for name, normal in (("top", up), ("bottom", -up)):
            start = R + normal @ c
            # undamped: the damping's fundamental frequency comes from the mesh's extent along the axes
            schedule = WallSchedule(start=[start]).move(duration=6 * T1, to=start - 0.06 * R, damping=0.0, profile="smooth")
            walls.append(PlaneWall(normal, schedule.hold(2 * T1, damping=0.0), name))
        sim = Simulation(body, PLASTIC, walls)
        out = sim.run(output_every=10_000, progress=False).final
        results.append((out.wall_force, out.contact_nodes, sim.walls.axes.tolist()))
    (force_a, nodes_a, axes_a), (force_b, nodes_b, axes_b) = results
    assert axes_a == [2, -1] and axes_b == [-1, -1]  # the first run uses the axis path for the top
    assert nodes_a.tolist() == nodes_b.tolist() and nodes_a[0] >= 5
    assert force_b == pytest.approx(force_a, rel=1e-9)
    assert force_a[0] == pytest.approx(force_a[1], rel=1e-6)  # the mesh is symmetric
