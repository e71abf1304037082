"""The octant mesh: counts, exact symmetry planes and sphere, O(h²) volume error, quality, export."""

import math

import numpy as np
import pytest
import test_fem_reference_twins as twins

from fem_reference import HexMesh, hexahedron_volumes, octant_mesh, scaled_jacobians

R = 0.5e-3


@pytest.mark.parametrize("n, m", [(1, 1), (3, 2), (6, 4)])
def test_counts_symmetry_planes_and_sphere(n, m):
    mesh = octant_mesh(radius=R, n=n, m=m)
    assert mesh.n_elements == n**3 + 3 * n**2 * m
    assert mesh.n_nodes == (n + 1) ** 3 + m * (3 * (n + 1) ** 2 - 3 * (n + 1) + 1)
    assert np.unique(mesh.cells).size == mesh.n_nodes  # every node is used
    assert mesh.points.min() == 0.0
    outer = np.linalg.norm(mesh.points, axis=1)
    on_sphere = np.isclose(outer, R, rtol=1e-14)
    assert on_sphere.sum() == 3 * (n + 1) ** 2 - 3 * (n + 1) + 1  # the outer face of the shell
    # the three axes' poles lie exactly on the sphere and the symmetry planes hold exact zeros
    for axis in range(3):
        assert mesh.points[:, axis].max() == R
    assert np.all(mesh.scaled_jacobians() > 0.5)


def test_volume_error_converges_as_h_squared():
    """docs/fem.md §4: the faceted sphere loses O(h²) of its volume; the fitted rate is 2."""
    ns = np.array([4, 8, 16])
    errors = [-octant_mesh(radius=R, n=n, m=2 * n // 3).volume_error() for n in ns]
    rate = -np.polyfit(np.log(ns), np.log(errors), 1)[0]
    assert rate == pytest.approx(2.0, abs=0.1)
    assert all(e > 0 for e in errors)


def test_paper_mesh_size_and_quality():
    mesh = octant_mesh(radius=R, n=24, m=16)
    assert mesh.n_elements == 41_472
    assert mesh.scaled_jacobians().min() == pytest.approx(0.626, abs=0.002)  # docs/fem.md §4 table
    assert mesh.volume_error() == pytest.approx(-5.3e-4, rel=0.02)


def test_volumes_and_scaled_jacobians_match_numpy_twins():
    mesh = octant_mesh(radius=R, n=3, m=2)
    rng = np.random.default_rng(11)
    u = 2e-6 * rng.standard_normal(mesh.points.shape)
    corners = mesh.points[mesh.cells] + u[mesh.cells]
    twin_volumes = [sum(np.linalg.det(c.T @ twins.shape_derivatives(p)) for p in twins.gauss_points()) for c in corners]
    assert hexahedron_volumes(mesh.points, mesh.cells, u) == pytest.approx(twin_volumes, rel=1e-12)
    cube = HexMesh(0.5 * (twins.NODES + 1), np.arange(8)[None])
    assert cube.scaled_jacobians() == pytest.approx([1.0])
    sheared = HexMesh(cube.points @ np.array([[1, 0.5, 0], [0, 1, 0], [0, 0, 1.0]]).T, cube.cells)
    assert sheared.scaled_jacobians() == pytest.approx([1 / math.sqrt(1.25)])
    inverted = cube.points.copy()
    inverted[6] = [0.2, 0.2, 0.2]  # the far corner pushed through the element
    assert scaled_jacobians(inverted, cube.cells)[0] < 0


def test_meshio_export_round_trip(tmp_path):
    import meshio

    mesh = octant_mesh(radius=R, n=2, m=1)
    strain = np.arange(mesh.n_elements, dtype=float)
    out = mesh.as_meshio(displacement=0.01 * mesh.points, cell_data={"plastic_strain": strain})
    path = tmp_path / "octant.vtu"
    out.write(path)
    back = meshio.read(path)
    assert np.allclose(back.points, 1.01 * mesh.points)
    assert np.array_equal(back.cells_dict["hexahedron"], mesh.cells)
    assert np.allclose(back.cell_data["plastic_strain"][0], strain)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(n=0), "n must be an integer in"),
        (dict(m=2.5), "m must be an integer"),
        (dict(radius=-1.0), "radius must be in"),
        (dict(inner_fraction=0.6), "inner_fraction must be in"),
        (dict(bulge=1.0), "bulge must be in"),
    ],
)
def test_bad_mesh_parameters_are_refused(kwargs, message):
    with pytest.raises(ValueError, match=message):
        octant_mesh(**kwargs)


def test_bad_cells_are_refused():
    with pytest.raises(ValueError, match="cells must index points"):
        HexMesh(np.zeros((4, 3)), np.arange(8)[None])
    from fem_reference import ElementReference

    cube = 0.5 * (twins.NODES + 1)
    with pytest.raises(ValueError, match="right-handed"):
        ElementReference(cube, np.array([[4, 5, 6, 7, 0, 1, 2, 3]]))
