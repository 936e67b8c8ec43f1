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
    t1 = time.perf_counter()
    # one system of all electrodes; a shifted montage carries overlapping positions, of
    # which one is used at a time: one system per set of electrodes the configurations use
    groups: dict = {None: configs}
    if montage.overlapping:
        groups = {}
        for c, q in zip(configs, quads):
            groups.setdefault(frozenset(q), []).append(c)
    out, solver_info = {}, []
    for used, group in groups.items():
        contact = {n: z for n, z in montage.contact_impedance.items()
                   if used is None or n in used}
        system = ElectrodeSystem(ops, contact_impedance=contact,
                                 electrodes=None if used is None else sorted(used))
        z = system.transfer_impedances(gamma, [montage.configuration(c) for c in group],
                                       tol=tol, method=method)
        out.update({c: complex(v) for c, v in zip(group, np.atleast_1d(z))})
        solver_info.append(getattr(system, "info", None))
    if info is not None:
        info.update({"dofs": ops.ndofs, "assembly_s": round(t1 - t0, 2),
                     "solve_s": round(time.perf_counter() - t1, 2),
                     "solver": solver_info[0] if len(solver_info) == 1 else solver_info})
    return {c: out[c] for c in configs}
