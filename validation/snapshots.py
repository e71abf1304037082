"""Off-screen snapshots (pyvista): the deformed FEM octant and a compressed DEM packing.

- ``octant_von_mises.png`` and ``octant_plastic_strain.png``: the deformed octant of a quick FEM
  run at several wall positions ρ, coloured by the von Mises stress [MPa] and by the equivalent
  plastic strain ε̄p (the ``.vtu`` frames of :mod:`fem_reference.fields`), with the three rigid
  walls drawn as translucent squares;
- ``packing_pressure.png``: the last frame of a DEM compaction, spheres coloured by the particle
  pressure p = κ(1 − (R_eq/R_p0)³) [MPa] from each particle's equivalent radius (docs/model.md (S-4)).

pyvista is imported here only, inside the functions. Rendering is off-screen through EGL
(``VTK_DEFAULT_OPENGL_WINDOW=vtkEGLRenderWindow``, set unless already set); no X server needed.
"""

import os
import xml.etree.ElementTree as ElementTree
from pathlib import Path

import numpy as np

from densecontact import io

WINDOW = (1700, 460)


def _pyvista():
    os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
    import pyvista

    pyvista.OFF_SCREEN = True
    return pyvista


def frame_times(run_dir):
    """(time [s], path) of every frame listed in ``frames.pvd`` of a run directory."""
    run_dir = Path(run_dir)
    root = ElementTree.parse(run_dir / "frames.pvd").getroot()
    return [(float(e.get("timestep")), run_dir / e.get("file")) for e in root.iter("DataSet")]


def _add_walls(plotter, pyvista, wall, size):
    """The three walls x = w, y = w, z = w as faint squares with outlines (octant side ``size``)."""
    for normal in np.eye(3):
        centre = normal * wall + (1.0 - normal) * 0.5 * size
        plane = pyvista.Plane(center=centre, direction=normal, i_size=size, j_size=size)
        plotter.add_mesh(plane, color="#9ab8d8", opacity=0.07)
        plotter.add_mesh(plane.extract_feature_edges(boundary_edges=True, feature_edges=False,
                                                     manifold_edges=False), color="#4a6fa0", line_width=1.2)


def octant_snapshots(run_dir, history, out_dir, count=4):
    """Render the FEM frames of ``run_dir`` (``history``: the run's history, for ρ and D).

    Returns the paths of the two PNGs (von Mises stress, equivalent plastic strain).
    """
    pyvista = _pyvista()
    frames = frame_times(run_dir)[1:]  # the first is the undeformed sphere
    frames = [frames[round(k * (len(frames) - 1) / max(count - 1, 1))] for k in range(count)] if len(frames) > count else frames
    time, rho, density = history["time"], history["relative_position_x"], history["relative_density"]
    meshes = [(pyvista.read(path), float(np.interp(t, time, rho)), float(np.interp(t, time, density)))
              for t, path in frames]
    radius = float(history["wall_position_x"][0])
    paths = []
    fields = (("von_mises_stress", "von Mises\nstress [MPa]", 1e-6, "octant_von_mises.png", "viridis"),
              ("equivalent_plastic_strain", "equivalent\nplastic strain", 1.0, "octant_plastic_strain.png", "YlOrRd"))
    for field, title, scale, name, colormap in fields:
        high = max(float(np.max(mesh.cell_data[field])) for mesh, _, _ in meshes) * scale
        weights = [1.0] * len(meshes) + [0.42]
        plotter = pyvista.Plotter(off_screen=True, shape=(1, len(meshes) + 1), col_weights=weights,
                                  window_size=WINDOW, border=False)
        for k, (mesh, position, dense) in enumerate(meshes):
            plotter.subplot(0, k)
            shown = mesh.copy()
            shown.cell_data["value"] = mesh.cell_data[field] * scale
            actor = plotter.add_mesh(shown, scalars="value", cmap=colormap, clim=(0.0, high),
                                     show_edges=True, edge_color="#707070", line_width=0.3,
                                     show_scalar_bar=False)
            _add_walls(plotter, pyvista, position * radius, 1.05 * radius)
            # VTK's default font has no Greek letters: rho spelled out
            plotter.add_text(f"rho = w/R_p0 = {position:.3f}\nD = {dense:.3f}", font_size=9,
                             position="upper_edge")
            plotter.camera_position = [(3.3 * radius, 2.6 * radius, 2.4 * radius),
                                       (0.42 * radius, 0.42 * radius, 0.38 * radius), (0.0, 0.0, 1.0)]
        plotter.subplot(0, len(meshes))
        plotter.add_scalar_bar(title=title, vertical=True, position_x=0.25, position_y=0.1, height=0.8,
                               width=0.3, title_font_size=12, label_font_size=11, fmt="%.3g",
                               mapper=actor.mapper)
        path = Path(out_dir) / name
        plotter.screenshot(str(path))
        plotter.close()
        paths.append(path)
    return paths


def packing_snapshot(run_dir, out_dir, bulk_modulus, name="packing_pressure.png"):
    """Render the last DEM frame of ``run_dir`` coloured by the particle pressure from R_eq."""
    pyvista = _pyvista()
    _, path = frame_times(run_dir)[-1]
    cloud = pyvista.read(path)
    req_ratio = np.asarray(cloud.point_data["req"]) / np.asarray(cloud.point_data["radius"])
    cloud.point_data["pressure"] = bulk_modulus * (1.0 - req_ratio**3) * 1e-6
    spheres = cloud.glyph(scale="radius", geom=pyvista.Sphere(radius=1.0, theta_resolution=18,
                                                               phi_resolution=18), orient=False)
    points = np.asarray(cloud.points)
    low, high = points.min(axis=0), points.max(axis=0)
    plotter = pyvista.Plotter(off_screen=True, window_size=(900, 760))
    plotter.add_mesh(spheres, scalars="pressure", cmap="plasma", smooth_shading=True,
                     scalar_bar_args={"title": "particle pressure\nkappa (1 - J) [MPa]\n", "vertical": True,
                                      "position_x": 0.80, "position_y": 0.15, "height": 0.65, "width": 0.08,
                                      "title_font_size": 12, "label_font_size": 11, "fmt": "%.0f"})
    plotter.add_mesh(pyvista.Box(bounds=(low[0], high[0], low[1], high[1], low[2], high[2])).outline(),
                     color="k", line_width=1.5)
    pressure = cloud.point_data["pressure"]
    density = float(io.read_history(run_dir)["relative_density"][-1])
    plotter.add_text(f"DEM, {cloud.n_points} particles compressed to D = {density:.3f}\n"
                     f"p from each particle's R_eq: median {np.median(pressure):.0f} MPa, "
                     f"range {pressure.min():.0f}-{pressure.max():.0f} MPa", font_size=10)
    plotter.camera_position = "iso"
    plotter.camera.zoom(0.95)
    out = Path(out_dir) / name
    plotter.screenshot(str(out))
    plotter.close()
    return out
