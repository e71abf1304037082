"""fem_reference: explicit FEM of one elastoplastic particle octant between rigid walls.

The reference data of the distribution: a sphere octant meshed with one-point mean-strain
hexahedra (physical, EAS-derived hourglass stabilisation), compressible neo-Hookean elasticity with
J2 plasticity (Simo's b̄e return map), integrated by central differences with lumped masses,
rollers on the symmetry planes and kinematic rigid walls. Design notes: ``shared/design/fem.md``.

::

    mesh = octant_mesh(radius=0.5e-3, n=12, m=8)
    material = Material(E=10e9, nu=0.3, yield_stress=100e6)
    walls = WallSchedule(start=mesh.radius).move(duration=2e-5, rates=-1.0).hold(duration=5e-6)
    result = Simulation(mesh, material, walls).run()
    print(result.wall_force[-1])          # octant wall forces [N]
"""

from .element import ElementReference, Solid, hourglass_moduli
from .material import VOLUMETRIC_FUNCTIONS, Material, MaterialState, volumetric_pressure
from .mesh import HexMesh, OctantMesh, hexahedron_volumes, octant_mesh, scaled_jacobians
from .solver import Output, RunResult, Simulation
from .walls import WallSchedule

__all__ = [
    "ElementReference",
    "HexMesh",
    "Material",
    "MaterialState",
    "OctantMesh",
    "Output",
    "RunResult",
    "Simulation",
    "Solid",
    "VOLUMETRIC_FUNCTIONS",
    "WallSchedule",
    "hexahedron_volumes",
    "hourglass_moduli",
    "octant_mesh",
    "scaled_jacobians",
    "volumetric_pressure",
]
