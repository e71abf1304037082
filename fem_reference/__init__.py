"""fem_reference: explicit FEM of one elastoplastic particle octant between rigid walls.

The reference data of the distribution: a sphere octant meshed with one-point mean-strain
hexahedra (physical, EAS-derived hourglass stabilisation), compressible neo-Hookean elasticity with
J2 plasticity (Simo's b̄e return map), integrated by central differences with lumped masses,
rollers on the symmetry planes and kinematic rigid walls. Documentation: ``docs/fem.md``.

::

    mesh = octant_mesh(radius=0.5e-3, n=12, m=8)
    material = Material(E=10e9, nu=0.3, yield_stress=100e6)
    walls = WallSchedule(start=mesh.radius).move(duration=2e-5, rates=-1.0).hold(duration=5e-6)
    result = Simulation(mesh, material, walls).run()
    print(result.wall_force[-1])          # octant wall forces [N]

Scenes (:mod:`fem_reference.scenes`) wrap this into the loading paths of the reference dataset and
write run directories with full-particle histories (``python -m fem_reference`` on the shell)::

    history = hydrostatic(material, mesh, to=0.78).run(out="runs/h")
    print(history["relative_position_x"][-1], history["force_x"][-1])   # ρ, full-particle F [N]
    history = lattice(material, mesh, kind="fcc", density=1.1).run(out="runs/fcc")
    print(history["relative_position_110"][-1], history["force_110"][-1])  # walls 110, 101, 011

Walls with any normal (:class:`PlaneWall`, each on its own :class:`WallSchedule`) make the dies
of the cubic lattices (:mod:`fem_reference.lattices`).

Several full spheres (:func:`sphere_mesh`) in a periodic cell with driven lengths, touching each
other through penalty contact, are :mod:`fem_reference.packing` (docs/fem.md §7)::

    packing = Packing(centres, radii, lengths, n=6, m=4)
    cell = WallSchedule(start=packing.lengths).move(duration=1e-5, to=0.97 * packing.lengths)
    outputs = PackingSimulation(packing, material, cell).run()
    print(outputs[-1].contact_stress, outputs[-1].pair_force)
"""

from .element import ElementReference, Solid, hourglass_moduli
from .material import VOLUMETRIC_FUNCTIONS, Material, MaterialState, volumetric_pressure
from .mesh import (
    HexMesh, OctantMesh, SphereMesh, boundary_faces, hexahedron_volumes, octant_mesh, scaled_jacobians, sphere_mesh,
)
from .packing import Packing, PackingOutput, PackingSimulation
from .solver import Output, RunResult, Simulation
from .quality import QualityWarning, force_smoothness, quality_warnings
from .lattices import LATTICES, Lattice, octant_cell_volume
from .scenes import COLUMN_DOCS, COLUMNS, Scene, column_docs, hydrostatic, lattice, triaxial
from .surface import ContactSurface, outer_faces
from .fields import FrameWriter, element_fields
from .walls import PlaneWall, WallSchedule, WallSet

__all__ = [
    "COLUMNS",
    "COLUMN_DOCS",
    "ContactSurface",
    "FrameWriter",
    "ElementReference",
    "HexMesh",
    "LATTICES",
    "Lattice",
    "Material",
    "MaterialState",
    "OctantMesh",
    "Output",
    "Packing",
    "PackingOutput",
    "PackingSimulation",
    "PlaneWall",
    "QualityWarning",
    "RunResult",
    "Scene",
    "Simulation",
    "Solid",
    "SphereMesh",
    "VOLUMETRIC_FUNCTIONS",
    "WallSchedule",
    "WallSet",
    "boundary_faces",
    "column_docs",
    "element_fields",
    "force_smoothness",
    "hexahedron_volumes",
    "hydrostatic",
    "hourglass_moduli",
    "lattice",
    "octant_cell_volume",
    "octant_mesh",
    "outer_faces",
    "quality_warnings",
    "scaled_jacobians",
    "sphere_mesh",
    "triaxial",
    "volumetric_pressure",
]
