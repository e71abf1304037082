"""The faster kernels reproduce the histories of the code before them (branch p1, commit in the file).

``data/fem_history_reference.npz`` holds the full history of two small plastic scenes, run by the
code before the element kernel was restructured (one call per element then; a loop over blocks of
elements now): a hydrostatic compression (axis walls, :func:`~fem_reference._solver_kernels.node_pass`)
and a bcc lattice die with a hold (an oblique wall, :func:`~fem_reference._solver_kernels.node_pass_oblique`),
both into plasticity with nodes entering contact. Regenerate it (only from that commit) with
``python -m tests.test_fem_reference_history <commit>``.
"""

import sys
from pathlib import Path

import numpy as np
import pytest

from fem_reference import Material, hydrostatic, lattice, octant_mesh

REFERENCE = Path(__file__).parent / "data" / "fem_history_reference.npz"
R = 0.5e-3
PLASTIC = Material(E=10e9, nu=0.3, yield_stress=100e6)


def reference_scenes():
    mesh = octant_mesh(radius=R, n=4, m=3)
    return {
        "hydrostatic": hydrostatic(PLASTIC, mesh, to=0.85, loading_periods=6.0, outputs=12),
        "bcc": lattice(PLASTIC, mesh, kind="bcc", density=1.1, loading_periods=6.0, hold_periods=2.0, outputs=12),
    }


@pytest.mark.parametrize("name", ["hydrostatic", "bcc"])
def test_history_is_that_of_the_code_before_the_block_kernels(name):
    """Every column to 1e-12 of its largest value (bit for bit on this machine, numba on one thread
    below 2000 elements; the tolerance leaves room for another libm), contact counts exactly."""
    reference = np.load(REFERENCE)
    history = reference_scenes()[name].run(progress=False)
    columns = [key.split("/", 1)[1] for key in reference.files if key.startswith(f"{name}/")]
    assert sorted(columns) == sorted(history)
    for column in columns:
        expected = reference[f"{name}/{column}"]
        scale = max(np.abs(expected).max(), 1e-300)
        assert np.abs(history[column] - expected).max() <= 1e-12 * scale, column
    for column in [c for c in columns if c.startswith("contact_nodes")]:
        assert np.array_equal(history[column], reference[f"{name}/{column}"]), column
    assert history["plastic_dissipation"][-1] > 0.0 and history["contact_nodes_x"][-1] > 0


def write_reference(commit):
    arrays = {"commit": np.array(commit)}
    for name, scene in reference_scenes().items():
        for column, values in scene.run(progress=False).items():
            arrays[f"{name}/{column}"] = np.asarray(values, dtype=np.float64)
    np.savez_compressed(REFERENCE, **arrays)


if __name__ == "__main__":
    write_reference(sys.argv[1])
