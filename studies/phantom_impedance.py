"""Electrode impedances of a wrist phantom: FEM transfer impedances of a montage's
configurations at one frequency, from tissue admittivities (Gabriel model)."""
from __future__ import annotations

import time

import numpy as np

from fem.assemble import TissueOperators
from fem.electrodes import ElectrodeSystem


def phantom_impedances(phantom, frequency: float, configs=None, overrides: dict | None = None,
                       order: int = 2, tol: float = 1e-9, method: str = "auto",
                       info: dict | None = None) -> dict[str, complex]:
    """{config: Z (ohm)} of ``phantom``'s montage at ``frequency`` (Hz).

    ``configs``: configuration names (default all of the montage's); ``overrides``
    {tissue or region: sigma (S/m)} (see `phantoms.tissues.admittivities`); Lagrange
    elements of ``order`` 1 or 2; electrodes are perfect conductors unless the montage
    gives contact impedances (complete electrode model)."""
    montage = phantom.montage
    configs = list(montage.configurations) if configs is None else list(configs)
    quads = [montage.configuration(c) for c in configs]
    gamma = phantom.admittivities(frequency, overrides)
    t0 = time.perf_counter()
    ops = TissueOperators(phantom.tmesh, order=order)
    system = ElectrodeSystem(ops, contact_impedance=montage.contact_impedance)
    t1 = time.perf_counter()
    z = system.transfer_impedances(gamma, quads, tol=tol, method=method)
    if info is not None:
        info.update({"dofs": ops.ndofs, "assembly_s": round(t1 - t0, 2),
                     "solve_s": round(time.perf_counter() - t1, 2),
                     "solver": getattr(system, "info", None)})
    return {c: complex(v) for c, v in zip(configs, np.atleast_1d(z))}
