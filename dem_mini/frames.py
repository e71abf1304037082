"""``.vtu`` frames of a packing (meshio vertex cells; point data radius, force, velocity, R_eq)."""

import numpy as np


def write_frame(directory, index, sim):
    """Write ``directory/frames/frame_<index>.vtu`` of the simulation's current state.

    Point data: ``radius`` [m] (initial radius), ``force`` [N] (net contact force), ``velocity``
    [m/s] (fluctuation velocity) and, for laws with an equivalent radius, ``req`` [m]. Particles
    are written in the input order.
    """
    import meshio

    order = np.argsort(sim.ids)
    points = (sim.s * sim.lengths)[order]
    data = {"radius": sim.radius[order], "force": sim.force[order], "velocity": sim.u[order]}
    if sim.req.shape[0]:
        data["req"] = sim.req[order]
    path = directory / "frames" / f"frame_{index:05d}.vtu"
    path.parent.mkdir(parents=True, exist_ok=True)
    cells = [("vertex", np.arange(sim.n, dtype=np.int64).reshape(-1, 1))]
    meshio.write(path, meshio.Mesh(points, cells, point_data=data))
    return path
