"""Sensitivity of a wrist phantom's configuration: tissue contributions and volumes.

`phantom_sensitivity` runs the two reciprocal solves of `fem.sensitivity` on a meshed
phantom; `Sensitivity.contributions_table` and `volume_rows` are the tables of ``wrist-bioz
sensitivity`` (contributions.csv, volume.csv), with extents measured in the skin's frame
under the montage's centre (length along the forearm, width along the skin, depth along
the inward normal).
"""
from __future__ import annotations

from fem.assemble import TissueOperators
from fem.electrodes import ElectrodeSystem
from fem.sensitivity import QUANTITIES, Sensitivity, extents, sensitivity

MM = 1e-3
THRESHOLDS = (0.95, 0.99)


def phantom_sensitivity(phantom, frequency: float, config: str = "a",
                        overrides: dict | None = None, order: int = 2, tol: float = 1e-10,
                        method: str = "auto") -> Sensitivity:
    """`fem.sensitivity.Sensitivity` of ``phantom``'s montage configuration ``config`` at
    ``frequency`` (Hz); admittivities from the Gabriel model with ``overrides``."""
    quad = phantom.montage.configuration(config)
    gamma = phantom.admittivities(frequency, overrides)
    ops = TissueOperators(phantom.tmesh, order=order)
    system = ElectrodeSystem(ops, contact_impedance=phantom.montage.contact_impedance)
    return sensitivity(system, gamma, quad, tol=tol, method=method)


def volume_rows(sens: Sensitivity, phantom, thresholds=THRESHOLDS) -> list[dict]:
    """volume.csv rows {quantity, threshold, length_mm, width_mm, depth_mm, volume_mm3,
    elements}: the sensitivity volume of each quantity and threshold and its extents in
    the montage's skin frame."""
    origin, axes = phantom.montage.frame(phantom.anatomy)
    mesh = phantom.tmesh.mesh
    rows = []
    for quantity in QUANTITIES:
        for q in thresholds:
            mask = sens.volume_mask(q, quantity)
            size = extents(mesh, mask, origin, axes) / MM
            rows.append({"quantity": quantity, "threshold": q, "length_mm": float(size[0]),
                         "width_mm": float(size[1]), "depth_mm": float(size[2]),
                         "volume_mm3": float(sens.volume[mask].sum() / MM ** 3),
                         "elements": int(mask.sum())})
    return rows
