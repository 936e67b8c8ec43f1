"""Off-screen pictures of a sensitivity (pyvista, PNG): the sensitivity volume coloured by
log10 |VRD| inside the translucent body (like the paper's Fig. 3m), and isopotential lines
of a solve on the body's surface (like Supplementary Figs. 5-8).  Lengths in mm.

``camera``: (position, focal point, view up) in mm, as pyvista's ``camera_position``.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

PATCH_COLOURS = ["#ff2d2d", "#ff2d2d", "#2d6bff", "#2d6bff"]   # drive pair red, sense blue


def tet_grid(mesh, scale: float = 1.0):
    """A pyvista UnstructuredGrid of a scikit-fem `MeshTet`, coordinates times ``scale``."""
    import pyvista as pv
    t = mesh.t.T
    cells = np.hstack([np.full((t.shape[0], 1), 4), t]).ravel()
    return pv.UnstructuredGrid(cells, np.full(t.shape[0], pv.CellType.TETRA, np.uint8),
                               np.ascontiguousarray(mesh.p.T * scale))


def _grid_mm(tmesh):
    return tet_grid(tmesh.mesh, 1e3)


def _add_electrodes(plotter, tmesh, order=None, lift: float = 0.2):
    """Patch outlines (coloured by their place in ``order``: drive pair red, sense pair
    blue) and point electrodes, lifted ``lift`` mm off the surface so that it cannot hide
    them."""
    import pyvista as pv
    m = tmesh.mesh
    names = list(order) if order else list(tmesh.patches) + list(tmesh.electrodes)
    centre = m.p.mean(axis=1) * 1e3

    def colour(name):
        return PATCH_COLOURS[names.index(name)] if name in names[:4] else "#999999"
    for name in tmesh.patches:
        tri = m.facets[:, tmesh.patches[name]].T
        faces = np.hstack([np.full((tri.shape[0], 1), 3), tri]).ravel()
        patch = pv.PolyData(m.p.T * 1e3, faces).clean().compute_normals(
            cell_normals=False, consistent_normals=True)
        normals = patch.point_data["Normals"]
        if np.mean(np.sum(normals * (patch.points - centre), axis=1)) < 0:
            normals = -normals                        # outwards, away from the body
        patch.points += lift * normals
        plotter.add_mesh(patch.extract_feature_edges(boundary_edges=True, feature_edges=False,
                                                     manifold_edges=False),
                         color=colour(name), line_width=4)
    for name, pos in tmesh.electrodes.items():
        plotter.add_mesh(pv.Sphere(radius=0.7, center=pos * 1e3), color=colour(name))


def save_screenshot(plotter, path) -> Path:
    """Write the plotter's PNG to ``path`` under a temporary name, then rename (no
    half-written picture), and close the plotter."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.stem + ".part.png")
    plotter.screenshot(str(tmp))
    plotter.close()
    tmp.replace(path)
    return path


def render_volume(tmesh, density: np.ndarray, mask: np.ndarray, path, cameras,
                  clip_normal, clip_origin, electrodes=None, title="log10 |VRD| (ohm/m3)",
                  label="sensitivity volume", window=(1800, 900)) -> Path:
    """PNG of two views: the elements in ``mask`` coloured by log10 |density| inside the
    body's translucent surface (from ``cameras[0]``), and the same volume cut by the plane
    (``clip_normal``, ``clip_origin`` mm; whole cells kept) seen from ``cameras[1]``, to
    show its inside.  ``electrodes``: the configuration's (I+, I-, V+, V-) names."""
    import pyvista as pv

    path = Path(path)
    grid = _grid_mm(tmesh)
    grid.cell_data["value"] = np.log10(np.maximum(np.abs(density), 1e-30))
    volume = grid.extract_cells(np.flatnonzero(mask))
    values = volume.cell_data["value"]
    clim = (float(np.percentile(values, 1)), float(values.max()))
    body = grid.extract_surface(algorithm="dataset_surface")
    plotter = pv.Plotter(off_screen=True, window_size=window, shape=(1, 2))
    for col, (shown, camera) in enumerate(((volume, cameras[0]),
                                           (volume.clip(normal=clip_normal, origin=clip_origin,
                                                        crinkle=True), cameras[1]))):
        plotter.subplot(0, col)
        plotter.set_background("white")
        plotter.add_mesh(body, color="#e8b89a", opacity=0.15)
        plotter.add_mesh(shown, scalars="value", cmap="jet", clim=clim,
                         show_scalar_bar=col == 1,
                         scalar_bar_args={"title": title, "color": "black",
                                          "vertical": True, "position_x": 0.78,
                                          "width": 0.08})
        _add_electrodes(plotter, tmesh, electrodes)
        plotter.add_text(label if col == 0 else
                         "cut through the centre, seen from the side", color="black",
                         font_size=12)
        plotter.camera_position = camera
    return save_screenshot(plotter, path)


def asinh_levels(values: np.ndarray, count: int) -> np.ndarray:
    """``count`` contour levels at equal steps of asinh(v / v0), v0 = 2 % of max |v|: a
    skin potential falls by orders of magnitude away from the electrodes, so equal steps
    in v would crowd every line at the electrode edges."""
    v0 = 0.02 * np.max(np.abs(values))
    lo, hi = np.arcsinh(np.array([values.min(), values.max()]) / v0)
    return v0 * np.sinh(np.linspace(lo, hi, count + 2)[1:-1])


def render_isopotentials(tmesh, vertex_potential: np.ndarray, path, camera, lines: int = 30,
                         electrodes=None, title="potential (V/A)",
                         window=(1400, 1000)) -> Path:
    """PNG: ``vertex_potential`` (real, one value per vertex) on the body's surface with
    ``lines`` isopotential lines (levels: `asinh_levels`)."""
    import pyvista as pv

    path = Path(path)
    grid = _grid_mm(tmesh)
    grid.point_data["potential"] = np.asarray(vertex_potential, float)
    surface = grid.extract_surface(algorithm="dataset_surface").compute_normals(
        cell_normals=False, auto_orient_normals=True)
    v = surface.point_data["potential"]
    contours = surface.contour(isosurfaces=asinh_levels(v, lines), scalars="potential")
    if contours.n_points:        # lift the lines off the surface so that it cannot hide them
        contours.points += 0.15 * contours.point_data["Normals"]
    plotter = pv.Plotter(off_screen=True, window_size=window)
    plotter.set_background("white")
    plotter.add_mesh(surface, scalars="potential", cmap="coolwarm",
                     scalar_bar_args={"title": title, "color": "black", "vertical": True,
                                      "position_x": 0.8, "width": 0.08})
    if contours.n_points:
        plotter.add_mesh(contours, color="black", line_width=2)
    _add_electrodes(plotter, tmesh, electrodes)
    plotter.add_text("isopotential lines at equal steps of asinh(V / V0), "
                     "V0 = 2 % of the largest", color="black", font_size=10)
    plotter.camera_position = camera
    return save_screenshot(plotter, path)
