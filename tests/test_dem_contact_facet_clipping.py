"""The particle-state kernels the speed work rewrote, against independent references.

``contact_facets`` (the facets as far as a ball of radius ``reach`` sees them) must give the same
contact areas, solid angles and clipped volume as the full cell facets of ``build_facets`` at any
free radius up to ``reach``; ``gurson_point`` must find the root of its normality equation that a
plain bisection finds, also where its Newton step lands exactly on the bracket.
"""

import math

import numpy as np
import pytest

from dem_contact import _cell_kernels as cell
from dem_contact import _particle_state_kernels as kernels


def random_cell(rng, k, low, high):
    normals = rng.normal(size=(k, 3))
    normals /= np.linalg.norm(normals, axis=1)[:, None]
    return normals, rng.uniform(low, high, k)


def patches(polygons, counts, inner, distances, radius):
    k = distances.size
    areas, omegas = np.empty(k), np.empty(k)
    volume, slope = cell.clipped_volume(polygons, counts, inner, distances, k, radius, areas, omegas)
    return np.concatenate([[volume, slope], areas, omegas])


@pytest.mark.parametrize("low, high", [(0.75, 1.02), (0.6, 1.3), (0.9, 1.1)])
def test_contact_facets_equal_the_cell_facets_inside_the_ball(low, high):
    rng = np.random.default_rng(7)
    worst = 0.0
    checked = 0
    for _ in range(40):
        normals, distances = random_cell(rng, int(rng.integers(6, 20)), low, high)
        full = cell.work_arrays(distances.size)
        cell.build_facets(normals, distances, distances.size, *full)
        for reach in (0.95, 1.05, 1.2):
            seen = cell.work_arrays(distances.size)
            cell.contact_facets(normals, distances, distances.size, reach, *seen)
            for radius in (0.8 * reach, 0.97 * reach, reach):
                ours = patches(seen[0], seen[1], seen[4], distances, radius)
                reference = patches(full[0], full[1], full[4], distances, radius)
                worst = max(worst, np.max(np.abs(ours - reference)))
                checked += int(np.count_nonzero(reference[2:2 + distances.size]))
    assert checked > 500  # contacts with area, not only empty patches
    assert worst < 1e-12


def bisection_root(f, ratio):
    """x in [0, ln(1/f)] with (1.5 xi f sinh x)^2 + 2 f cosh x - 1 - f^2 = 0, by 200 halvings."""
    c = 1.5 * ratio * f
    low, high = 0.0, -math.log(f)
    for _ in range(200):
        middle = 0.5 * (low + high)
        if (c * math.sinh(middle)) ** 2 + 2.0 * f * math.cosh(middle) - 1.0 - f * f > 0.0:
            high = middle
        else:
            low = middle
    return 0.5 * (low + high)


@pytest.mark.parametrize("f", [1e-3, 0.05, 0.2, 0.5, 0.9, 0.999])
@pytest.mark.parametrize("ratio", [1e-3, 0.05, 0.3, 1.0, 3.0, 100.0])
def test_gurson_point_finds_the_bisection_root(f, ratio):
    x = bisection_root(f, ratio)
    mean, equivalent = kernels.gurson_point(f, ratio)
    assert mean == pytest.approx(2.0 / 3.0 * x, rel=1e-13, abs=1e-14)
    assert equivalent == pytest.approx(1.5 * ratio * f * math.sinh(x), rel=1e-12, abs=1e-14)
