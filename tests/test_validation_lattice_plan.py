"""The plan of the lattice and new triaxial runs (validation/studies/study_fem_lattice.py): every command is a
valid scene with the dataset's conventions, repo-relative, and the cost rule is the step count's."""

import math

import pytest

from fem_reference import LATTICES
from fem_reference.__main__ import scene_from_arguments
from validation.studies import study_fem_lattice as lattice_plan


def coarse(arguments):
    """The planned scene on the n = 2 mesh (the plan's other arguments as they are)."""
    words = arguments.split()
    words[words.index("--n") + 1] = "2"
    return scene_from_arguments(words)


def test_every_planned_run_is_a_valid_scene_with_the_dataset_conventions():
    runs = lattice_plan.plan()
    assert len(runs) == 8 * 4 + 2 + 3 * 3 and len({(case, n) for case, n, _, _ in runs}) == len(runs)
    for case, n, arguments, shape in runs:
        scene = coarse(arguments)
        command = lattice_plan.command(lattice_plan.RUNS, case, n, arguments)
        assert command.startswith("nice -n 15 python -m fem_reference ") and f"--out runs/fem/{case}_n{n}" in command
        if case.startswith("lattice_"):
            kind = case.split("_")[1]
            assert scene.kind == f"lattice_{kind}" and scene.names == LATTICES[kind].wall_names
            density = 1.02 if (kind, scene.material.nu) == ("bcc", 0.49) else math.pi / (6 * 0.78**3)
            assert LATTICES[kind].nominal_density(scene.to) == pytest.approx(density, rel=1e-12)
            assert scene.loading_periods == (480 if case.endswith("_P480") else 240)
        else:
            assert scene.kind == "triaxial" and (scene.material.nu, scene.material.yield_stress) == (0.3, 100e6)
        assert scene.damping == 0.05 and scene.ramp_periods == 2.0 and scene.material.E == 10e9
    die_then_sides = coarse(next(a for c, _, a, _ in runs if "then_lateral" in c))
    assert die_then_sides.rates.tolist() == [[1, 0, 0], [0, 1, 1]] and die_then_sides.to == [0.78, 0.78]
    plates = coarse(next(a for c, _, a, _ in runs if "plates" in c))
    assert plates.start.tolist() == [1, 1, 2] and plates.loading_periods == 240


def test_steps_scale_with_loading_time_over_the_smallest_element_length():
    assert lattice_plan.predicted_steps(1000, 12, 2.0, 480, 1.0) == pytest.approx(80_000)
    index = lattice_plan.dataset_index()
    assert index[("hydrostatic_nu0.30_sy100", 24)][0] > index[("hydrostatic_nu0.30_sy100", 12)][0] > 0
