"""Just-jammed packings (dem_mini.jamming): stable, rattler-counted, expanded to touching contacts."""

import numpy as np
import pytest

from dem_mini.jamming import jammed_packing

RADIUS = 0.5e-3


@pytest.fixture(scope="module")
def jammed():
    return jammed_packing(16, RADIUS, seed=2, polydispersity=0.1)


def _gaps(packing):
    """Surface gaps of every pair at its nearest periodic image [m] (brute force, numpy)."""
    i, j = np.triu_indices(packing.n, 1)
    branch = packing.positions[j] - packing.positions[i]
    branch -= packing.lengths * np.round(branch / packing.lengths)
    return i, j, np.linalg.norm(branch, axis=1) - packing.radii[i] - packing.radii[j]


def test_the_expanded_packing_touches_without_overlap(jammed):
    _, _, gaps = _gaps(jammed.packing)
    assert gaps.min() >= -1e-9 * RADIUS
    assert gaps.min() <= 1e-9 * RADIUS  # the closest pair touches
    # the expansion by the largest jamming overlap costs well below 1 % of the density
    assert 0.99 * jammed.jammed_density < jammed.packing.relative_density < jammed.jammed_density


def test_a_rattler_free_packing_holds_every_particle_by_four_near_contacts(jammed):
    assert jammed.rattlers == 0
    assert 0.58 < jammed.jammed_density < 0.66
    i, j, gaps = _gaps(jammed.packing)
    near = gaps < 1e-2 * RADIUS  # Hertz overlaps at P = 1e-5 E are a few 1e-3 R
    counts = np.bincount(i[near], minlength=16) + np.bincount(j[near], minlength=16)
    assert counts.min() >= 4
    # frictionless and isostatic: Z close to 2d = 6 (a 16-particle cell has a few fewer constraints)
    assert 5.5 <= jammed.coordination <= 6.5


@pytest.mark.parametrize("name, value", [("pressure_ratio", 0.0), ("pressure_ratio", 1e-2),
                                         ("inertial_number", -1.0), ("loose_density", 0.7)])
def test_bad_protocol_parameters_are_refused_by_name(name, value):
    with pytest.raises(ValueError, match=name):
        jammed_packing(16, RADIUS, seed=2, **{name: value})
