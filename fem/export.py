"""Export of a sensitivity to VTK: the tetrahedral mesh (VTU) and a regular voxel grid (VTI).

VTU cell data: ``region`` (index into the mesh's region names, which are stored as field
data ``region:<name>`` = index), ``VRD`` and ``VXD`` (ohm/m^3), ``abs_K`` (|K|),
``contribution_R`` and ``contribution_X`` (ohm, c_e), ``in_95_resistance`` and
``in_95_reactance`` (1 inside the 95 % volume; other thresholds on request); point data:
``potential_drive_re/_im`` and ``potential_sense_re/_im`` (V per A of each reciprocal solve,
at the vertices).  Coordinates in metres.  Files are written to a temporary name and
renamed, so a killed export never leaves a half-written file.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .sensitivity import QUANTITIES, Sensitivity


def cell_arrays(sens: Sensitivity, thresholds=(0.95,)) -> dict[str, np.ndarray]:
    """The VTU cell arrays of ``sens`` (see the module docstring)."""
    k = sens.density
    arrays = {"region": sens.region.astype(np.int32), "VRD": k.real, "VXD": k.imag,
              "abs_K": np.abs(k), "contribution_R": sens.contribution.real,
              "contribution_X": sens.contribution.imag}
    for q in thresholds:
        for quantity in QUANTITIES:
            arrays[f"in_{_percent_label(q)}_{quantity}"] = \
                sens.volume_mask(q, quantity).astype(np.uint8)
    return arrays


def _percent_label(q: float) -> str:
    return f"{100 * q:g}".replace(".", "p")


def point_arrays(sens: Sensitivity) -> dict[str, np.ndarray]:
    """Vertex potentials of both solves (real and imaginary parts)."""
    out = {}
    for name, u in (("drive", sens.u_drive), ("sense", sens.u_sense)):
        v = np.asarray(u)[sens.vertex_dofs]
        out[f"potential_{name}_re"] = np.real(v).astype(float)
        out[f"potential_{name}_im"] = np.imag(v).astype(float)
    return out


def to_pyvista(mesh, sens: Sensitivity, thresholds=(0.95,)):
    """A pyvista UnstructuredGrid (m) with the cell and point arrays."""
    from .pictures import tet_grid

    grid = tet_grid(mesh)
    for name, values in cell_arrays(sens, thresholds).items():
        grid.cell_data[name] = values
    for name, values in point_arrays(sens).items():
        grid.point_data[name] = values
    return grid


def write_vtu(path, mesh, sens: Sensitivity, thresholds=(0.95,)) -> Path:
    """VTU of the sensitivity (readable by ParaView and pyvista); returns the path."""
    import meshio

    path = Path(path)
    if path.suffix != ".vtu":
        raise ValueError(f"path {path}: expected the suffix .vtu")
    cells = {name: [values] for name, values in cell_arrays(sens, thresholds).items()}
    field = {f"region:{name}": np.array([k], np.int32)
             for k, name in enumerate(sens.region_names)}
    out = meshio.Mesh(mesh.p.T, [("tetra", mesh.t.T.astype(np.int64))],
                      point_data=point_arrays(sens), cell_data=cells,
                      field_data=field)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.stem + ".part.vtu")
    meshio.write(tmp, out, binary=True, compression="zlib")
    tmp.replace(path)
    return path


def voxelise(grid, spacing: float, bounds=None):
    """Resample ``grid``'s arrays onto a regular grid of voxel centres ``spacing`` (m)
    apart covering ``bounds`` (xmin, xmax, ymin, ymax, zmin, zmax; default the mesh's),
    as Sim4Life's voxel exports; cell arrays are taken from the cell that holds each
    voxel centre, ``vtkValidPointMask`` is 0 outside the mesh.  Returns pyvista ImageData."""
    import pyvista as pv

    if not np.isfinite(spacing) or spacing <= 0:
        raise ValueError(f"spacing = {spacing!r} m: allowed > 0")
    b = np.asarray(grid.bounds if bounds is None else bounds, float)
    lo, hi = b[0::2], b[1::2]
    counts = np.floor((hi - lo) / spacing).astype(int) + 1
    if np.prod(counts) > 5e7:
        raise ValueError(f"spacing = {spacing:g} m gives {int(np.prod(counts))} voxels; "
                         f"allowed at most 5e7 (choose a larger spacing or smaller bounds)")
    origin = lo + 0.5 * ((hi - lo) - (counts - 1) * spacing)
    image = pv.ImageData(dimensions=tuple(int(c) for c in counts),
                         spacing=(spacing,) * 3, origin=tuple(origin))
    return image.sample(grid, categorical=True)


def write_vti(path, image) -> Path:
    """Write a voxel image (pyvista ImageData) to ``path`` (.vti), atomically."""
    path = Path(path)
    if path.suffix != ".vti":
        raise ValueError(f"path {path}: expected the suffix .vti")
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.stem + ".part.vti")
    image.save(str(tmp))
    tmp.replace(path)
    return path
