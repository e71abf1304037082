"""The shipped calibration of the default FrenningLaw is what the calibration gives on the dataset."""

import json

import numpy as np
import pytest

from dem_contact import FrenningLaw
from dem_contact.frenning import STATE_PARAMETERS, calibrated_parameters
from validation import default_law
from validation.cases import HELD_OUT, TRAINING


@pytest.fixture(scope="module")
def curves():
    return default_law.training_curves()


@pytest.fixture(scope="module")
def refit(curves):
    return default_law.calibrate_defaults(curves)


def test_rerunning_the_calibration_gives_the_shipped_parameters(refit):
    shipped = json.loads(default_law.SHIPPED.read_text())
    for name in STATE_PARAMETERS:
        assert refit.parameters[name] == pytest.approx(shipped["parameters"][name], rel=1e-5), name
    assert refit.rms_log_error == pytest.approx(shipped["rms_log_error"], rel=1e-5)
    assert list(refit.training) == shipped["training_cases"] == [c.name for c in TRAINING]
    assert shipped["fixed"] == default_law.FIXED and shipped["free"] == list(default_law.START)
    assert calibrated_parameters() == shipped["parameters"]


def test_no_free_parameter_of_the_fit_sits_on_a_bound(refit):
    for name, (low, high) in default_law.BOUNDS.items():
        assert low < refit.parameters[name] < high, name


def test_default_law_meets_the_held_out_goal(curves):
    """The goal of the hydrostatic validation: median <= 5 %, max <= 10 % on every held-out case."""
    errors = default_law.held_out_errors(calibrated_parameters(), curves)
    assert set(errors) == {c.name for c in HELD_OUT}
    assert max(median for median, _ in errors.values()) <= 0.05
    assert max(largest for _, largest in errors.values()) <= 0.10


def test_the_record_round_trips_through_the_file(refit, tmp_path):
    path = default_law.write_defaults(refit, tmp_path / "defaults.json")
    record = json.loads(path.read_text())
    assert record["parameters"] == {name: refit.parameters[name] for name in STATE_PARAMETERS}
    law = FrenningLaw(10e9, 0.3, 100e6, 0.5e-3, pressure="state", **record["parameters"])
    refitted = {name: refit.parameters[name] for name in STATE_PARAMETERS}
    np.testing.assert_array_equal(law.params, FrenningLaw(10e9, 0.3, 100e6, 0.5e-3, **refitted).params)
