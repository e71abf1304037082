"""fem_reference and dem_contact share the volumetric function by name: same pressure p(J).

The FEM's material kernel under a homogeneous hydrostatic deformation F = J^(1/3) I (no deviatoric
stress, so no yield) must give the Cauchy pressure that dem_contact's bulk branch (docs/model.md (M-33)) and
equivalent-radius solve (S-4) use for the same name.
"""

import numpy as np
import pytest

from dem_contact import bulk
from fem_reference import Material


@pytest.mark.parametrize("volumetric", ["quadratic", "simo_hughes", "logarithmic"])
@pytest.mark.parametrize("nu", [0.3, 0.49])
def test_fem_material_pressure_equals_contact_law_bulk_pressure(volumetric, nu):
    material = Material(E=10e9, nu=nu, yield_stress=100e6, volumetric=volumetric)
    J = np.array([0.85, 0.9, 0.95, 0.99, 1.0, 1.02])
    F = J[:, None, None] ** (1.0 / 3.0) * np.eye(3)
    tau, _ = material.kirchhoff_stress(F)
    fem_pressure = -np.trace(tau, axis1=1, axis2=2) / 3.0 / J  # Cauchy pressure, compression > 0
    kappa = bulk.bulk_modulus(10e9, nu)
    assert material.bulk_modulus == pytest.approx(kappa, rel=1e-15)
    law_pressure = bulk.cauchy_pressure(J, kappa, volumetric)
    np.testing.assert_allclose(fem_pressure, law_pressure, rtol=1e-12, atol=1e-6)
    np.testing.assert_allclose(material.pressure(J), law_pressure, rtol=1e-14, atol=1e-6)
