"""Per-element fields of a deformed solid and the ``.vtu`` frames that carry them.

A frame is the deformed octant as a meshio hexahedron mesh with the point field ``displacement``
[m] and the cell fields ``von_mises_stress`` [Pa] (of the Cauchy stress σ = τ/J),
``equivalent_plastic_strain`` [-] (ε̄p), ``pressure`` [Pa] (−tr σ/3, compression positive) and
``volume_ratio`` [-] (J = det F). Frames are written as ``frames/frame_NNNN.vtu`` with a
``frames.pvd`` index whose time stamps are the simulated times [s].
"""

from pathlib import Path

import numpy as np

from densecontact import io


def element_fields(solid, displacement):
    """Cauchy von Mises stress, pressure, J and ε̄p of every element at ``displacement``, as a dict."""
    F = solid.deformation_gradients(displacement)
    tau, _ = solid.material.kirchhoff_stress(F, solid.state)  # at the committed state: no new flow
    J = np.linalg.det(F)
    sigma = tau / J[:, None, None]
    pressure = -np.trace(sigma, axis1=1, axis2=2) / 3.0
    deviator = sigma + pressure[:, None, None] * np.eye(3)
    von_mises = np.sqrt(1.5 * np.einsum("eab,eab->e", deviator, deviator))
    return {
        "von_mises_stress": von_mises,
        "equivalent_plastic_strain": solid.state.plastic_strain.copy(),
        "pressure": pressure,
        "volume_ratio": J,
    }


class FrameWriter:
    """Writes numbered ``.vtu`` frames of a simulation and keeps ``frames.pvd`` current.

    Parameters
    ----------
    directory : path
        Run directory; frames go to ``directory/frames``.
    times : sequence of float, optional
        Times of frames already written (when resuming).
    """

    def __init__(self, directory, times=()):
        self.directory = Path(directory)
        self.times = list(times)

    def write(self, simulation, time):
        """Write the next frame of ``simulation`` at simulated ``time`` [s] and update the index."""
        import meshio

        name = f"frames/frame_{len(self.times):04d}.vtu"
        mesh = simulation.mesh.as_meshio(
            simulation.displacement,
            point_data={"displacement": simulation.displacement.copy()},
            cell_data=element_fields(simulation.solid, simulation.displacement),
        )
        path = self.directory / name
        path.parent.mkdir(parents=True, exist_ok=True)
        temporary = path.with_name(f".{path.name}.tmp.vtu")
        meshio.write(temporary, mesh, binary=True)
        temporary.replace(path)
        self.times.append(float(time))
        io.write_pvd(
            self.directory / "frames.pvd",
            [(t, f"frames/frame_{k:04d}.vtu") for k, t in enumerate(self.times)],
        )
        return path
