"""The prototype pressure law docs/model.md (P-1) and the generic hydrostatic solve of validation.pressure_model."""

import numpy as np
import pytest

from dem_contact import FrenningLaw, hydrostatic
from validation.cases import HYDROSTATIC_CASES, Case
from validation.pressure_model import (
    ProposedLaw,
    cavity_pressure,
    confinement_stress,
    dense_force,
    proposed_master_curve,
    softened_hardness,
    solve_hydrostatic,
)
from validation.triaxial_comparison import master_curve_of, particle_forces

RHO = np.linspace(0.76, 0.999, 400)


@pytest.mark.parametrize("case", HYDROSTATIC_CASES[::3], ids=lambda c: c.name)
@pytest.mark.parametrize("hardening", [True, False])
def test_bracketed_solve_is_an_independent_twin_of_the_frenning_law(case, hardening):
    """With dem_contact's master curve, the numpy bisection in porosity gives FrenningLaw's force.

    The two differ only where the law switches to its bulk branch at porosity ε = 1e-6 (the twin
    at 1e-12): by at most the law's documented bound 4 r² κ ε (dem_contact.frenning).
    """
    law = FrenningLaw(case.E, case.nu, case.yield_stress, case.radius, alpha=2.2, beta=1.4, hardening=hardening,
                      pressure="hardness")
    curve = lambda r, phi: hydrostatic.scaled_force(np.maximum(r, hydrostatic.R_BAR_FULL_DENSITY), 2.2, 1.4, hardening)
    state = solve_hydrostatic(curve, RHO, case.bulk_ratio)
    force = state["scaled_force"] * case.force_scale
    wall = RHO * case.radius
    switch_bound = 4.0 * wall**2 * case.bulk_modulus * law.full_density_porosity
    assert np.all(np.abs(force - law.wall_force(wall)) <= 1e-9 * force + switch_bound)
    np.testing.assert_allclose(state["radius_ratio"], law.equivalent_radius(wall) / case.radius, rtol=1e-6)


@pytest.mark.parametrize("case", HYDROSTATIC_CASES, ids=lambda c: c.name)
def test_prototype_is_an_independent_twin_of_the_default_state_pressure_law(case):
    """(P-1): the numpy prototype (own master curve, own bisection) gives the default FrenningLaw's force,
    up to the law's documented bulk-switch bound 4 r² κ ε."""
    law = FrenningLaw(case.E, case.nu, case.yield_stress, case.radius)
    parameters = {name: getattr(law, name) for name in ("hardness", "softening", "exponent", "beta", "onset_density")}
    twin = ProposedLaw(case.E, case.nu, case.yield_stress, case.radius, **parameters)
    wall = np.linspace(0.55, 0.9999, 600) * case.radius
    force = twin.wall_force(wall)
    switch_bound = 4.0 * wall**2 * case.bulk_modulus * law.full_density_porosity
    assert np.all(np.abs(force - law.wall_force(wall)) <= 1e-9 * force + switch_bound)
    plastic = twin.state(wall)["porosity"] > 10 * law.full_density_porosity  # the law is exact up to its switch
    np.testing.assert_allclose(twin.equivalent_radius(wall)[plastic], law.equivalent_radius(wall)[plastic], rtol=1e-8)


def test_solution_satisfies_the_elastic_correction_s5():
    """P = (3/(2π)) r̄ f(r̄) (S-3) equals κ(1 − J) (S-4) at the returned state, off the bulk branch."""
    case = Case(0.3, 200e6)
    law = ProposedLaw(case.E, case.nu, case.yield_stress, case.radius, beta=1.2, onset_density=0.8)
    state = solve_hydrostatic(law.master_curve, RHO, case.bulk_ratio)
    plastic = state["porosity"] > 0
    r_bar, phi = state["r_bar"][plastic], state["porosity"][plastic]
    contact = 1.5 / np.pi * r_bar * law.master_curve(r_bar, phi)
    bulk = case.bulk_ratio * (1.0 - state["radius_ratio"][plastic] ** 3)
    np.testing.assert_allclose(contact, bulk, rtol=1e-9)
    assert plastic.sum() > 300


def test_closed_forms_of_the_three_regimes():
    # Hertz mean pressure 4x/(3 pi) below first yield, the 1.1 plateau, then the cavity model
    np.testing.assert_allclose(cavity_pressure(np.array([1.0, 4.0, 30.0])),
                               [4.0 / (3.0 * np.pi), 1.1, (2.0 / 3.0) * (1.0 + np.log(10.0))])
    np.testing.assert_allclose(softened_hardness(np.array([1e-9, 0.6]), 2.84, 0.82, 0.7),
                               [2.84, 2.84 * (1.0 - np.exp(-0.82 * 0.6**-0.7))])
    phi = np.array([0.2, 0.1, 0.01])
    np.testing.assert_allclose(confinement_stress(phi, 1.5, 0.85), [0.0, 1.0 * np.log(1.5), 1.0 * np.log(15.0)])


def test_special_cases_reduce_to_model_a():
    """h = α with no softening (k huge), no elastic onset (x huge) and β = 0 is Model A."""
    r_bar = np.linspace(0.807, 0.999, 200)
    phi = 1.0 - np.pi / (6.0 * r_bar**3)
    force, pressure = proposed_master_curve(r_bar, phi, 1e12, hardness=2.5, softening=1e6, beta=0.0)
    np.testing.assert_allclose(force, hydrostatic.scaled_force(r_bar, 2.5, hardening=False), rtol=1e-12)
    np.testing.assert_allclose(pressure, 2.5, rtol=1e-12)


def test_proposed_law_is_finite_monotone_and_continuous_into_the_bulk_branch():
    for case in (Case(0.3, 100e6), Case(0.49, 200e6)):
        law = ProposedLaw(case.E, case.nu, case.yield_stress, case.radius, hardness=3.4, softening=0.5,
                          beta=1.2, onset_density=0.6)
        rho = np.linspace(1.0, 0.5, 4001)
        force = law.wall_force(rho * case.radius)
        assert np.all(np.isfinite(force)) and force[0] == 0.0
        assert np.all(np.diff(force) >= 0.0)
        dense = law.state(rho * case.radius)["porosity"] == 0.0
        switch = rho[np.argmax(dense)]  # where the bulk branch takes over: the force is continuous there
        either_side = law.wall_force(switch * case.radius * (1.0 + np.array([-1e-10, 1e-10])))
        assert abs(either_side[0] / either_side[1] - 1.0) < 1e-6


def test_dense_force_continues_linearly_below_half_volume():
    kappa = 100.0
    rho = np.linspace(0.5, 0.8, 301)
    force = dense_force(rho, kappa)
    assert np.all(np.diff(force) < 0.0)  # grows with overlap everywhere
    floor = hydrostatic.R_BAR_FULL_DENSITY * np.cbrt(0.5)
    above = rho > floor
    np.testing.assert_allclose(force[above], 4 * rho[above] ** 2 * kappa * (1 - (rho[above] / hydrostatic.R_BAR_FULL_DENSITY) ** 3))


def test_particle_variant_solve_reproduces_the_hydrostatic_law_on_hydrostatic_walls():
    case = Case(0.3, 100e6)
    law = FrenningLaw(case.E, case.nu, case.yield_stress, case.radius, alpha=2.1, beta=1.3, pressure="hardness")
    walls = np.repeat(RHO[:, None] * case.radius, 3, axis=1)
    forces = particle_forces(master_curve_of("Model A+G", {"alpha": 2.1, "beta": 1.3}), walls, case)
    wall = RHO * case.radius
    switch_bound = 4.0 * wall**2 * case.bulk_modulus * law.full_density_porosity  # law's bulk switch
    assert np.all(np.abs(forces[:, 0] - law.wall_force(wall)) <= 1e-9 * forces[:, 0] + switch_bound)
    np.testing.assert_allclose(forces[:, 1], forces[:, 0], rtol=1e-14)


@pytest.mark.parametrize("bad", [{"nu": 0.5}, {"onset_density": 1.2}, {"hardness": 0.0}, {"beta": -1.0}])
def test_bad_parameters_are_refused_with_their_name(bad):
    arguments = {"E": 10e9, "nu": 0.3, "yield_stress": 100e6, "radius": 0.5e-3} | bad
    with pytest.raises(ValueError, match=next(iter(bad))):
        ProposedLaw(**arguments)
