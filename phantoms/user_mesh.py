"""A user's own segmented model (e.g. a ViP or MRI-based wrist) as a phantom.

Any meshio-readable tetrahedral mesh with a tissue tag per cell and tagged electrode
surfaces (gmsh physical names, or {tag: name} maps) becomes a `WristPhantom`, usable
wherever a preset is (impedances, sensitivity, sweeps).  Region names map to canonical
tissues (``phantoms.tissues.names()``) either directly or through ``region_tissue``.
"""
from __future__ import annotations

from fem.io import read_mesh

from . import tissues
from .montage import Electrode, Montage
from .quality import tet_quality
from .wrist import WristPhantom


def phantom_from_mesh(source, tissue_tags: dict[int, str] | None = None,
                      surface_tags: dict[int, str] | None = None,
                      region_tissue: dict[str, str] | None = None,
                      configurations: dict | None = None, contact_impedance: dict | None = None,
                      tag_key: str | None = None) -> WristPhantom:
    """Read ``source`` (path or meshio.Mesh, coordinates in m) as a phantom.

    ``tissue_tags`` / ``surface_tags``: {tag: name} for cells / electrode surfaces (default:
    the file's physical names); ``region_tissue``: {region: canonical tissue} for regions
    not named after a tissue; ``configurations``: {name: (I+, I-, V+, V-)} of electrode
    names (default: the smartwatch's a-f when the electrodes are E1-E4)."""
    tmesh = read_mesh(source, tissue_tags, surface_tags, tag_key)
    mapping = {}
    known = set(tissues.names())
    for region in tmesh.tissue_names:
        tissue = (region_tissue or {}).get(region, region)
        if tissue not in known:
            raise ValueError(f"mesh region {region!r} is not a tissue; give region_tissue="
                             f"{{{region!r}: one of {sorted(known)}}}")
        mapping[region] = tissue
    names = list(tmesh.patches)
    if configurations is None:
        if set(names) != {"E1", "E2", "E3", "E4"}:
            raise ValueError(f"the mesh's electrodes are {names}; give configurations="
                             f"{{name: (I+, I-, V+, V-)}}")
        from .montage import SMARTWATCH_CONFIGURATIONS
        configurations = dict(SMARTWATCH_CONFIGURATIONS)
    montage = Montage("user", tuple(Electrode(n) for n in names), dict(configurations),
                      (0.0, 0.0), dict(contact_impedance or {}))
    info = {"tetrahedra": int(tmesh.mesh.t.shape[1]), "vertices": int(tmesh.mesh.p.shape[1]),
            "min_quality": float(tet_quality(tmesh.mesh.p, tmesh.mesh.t).min())}
    return WristPhantom(tmesh, None, montage, mapping, {}, {}, info)
