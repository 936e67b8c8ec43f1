"""Point current electrodes on the skin with the singular part subtracted analytically.

A point source on the surface of a medium has a 1/r potential that no mesh resolves; the
error it leaves pollutes the whole solution.  We split u = u_s + w, with u_s the exact
potential of each source in a half-space of the host tissue (admittivity gamma_h):
u_s = I / (2 pi gamma_h |x - x_k|).  u_s already satisfies the point source and the
insulated skin surface, so w solves the same operator with smooth data only:

    a(w, v) = - sum_t (gamma_t - gamma_h) int_t grad u_s . grad v
              - int_outer (gamma_h d_n u_s + gamma_t k (r_hat . n)/r u_s) v,

where a(., .) includes the far-field Robin term.  The tissue terms vanish in the host
tissue, where u_s is singular; elsewhere the integrands are smooth.  The loads are linear in
the admittivities, so they are assembled once per source and tissue.
"""
from __future__ import annotations

import numpy as np
from skfem import Basis, FacetBasis, LinearForm, asm
from skfem.helpers import dot, grad

from .assemble import TissueOperators
from .solve import solve

_QUADRATURE_ORDER = 6


def _unit_field(centre):
    """grad of 1/(2 pi |x - c|) and the value, at quadrature points x (3, ...)."""
    c = np.asarray(centre, float).reshape(3, 1, 1)

    def value_and_grad(x):
        r = x - c
        dist = np.sqrt(np.sum(r ** 2, axis=0))
        return 1.0 / (2 * np.pi * dist), -r / (2 * np.pi * dist ** 3)
    return value_and_grad


class PointSourceSolver:
    """Potentials of point current electrodes (on the skin) for any admittivities."""

    def __init__(self, ops: TissueOperators, electrodes: list[str], host: str = "skin"):
        self.ops = ops
        self.host = host
        if host not in ops.stiffness:
            raise ValueError(f"host tissue {host!r} is not in the mesh {tuple(ops.stiffness)}")
        mesh, element = ops.tmesh.mesh, ops.element
        centre = ops.far_field_centre.reshape(3, 1, 1)
        self.positions = {name: ops.tmesh.electrode(name) for name in electrodes}
        self.volume_loads = {}      # (electrode, tissue) -> int_t grad u1 . grad v
        self.flux_loads = {}        # (electrode, tissue) -> int_outer,t d_n u1 v
        self.robin_loads = {}       # (electrode, tissue) -> int_outer,t (r.n)/r^2 u1 v
        for name, pos in self.positions.items():
            field = _unit_field(pos)

            @LinearForm
            def volume(v, w):
                return dot(field(np.asarray(w.x))[1], grad(v))

            @LinearForm
            def flux(v, w):
                return dot(field(np.asarray(w.x))[1], np.asarray(w.n)) * v

            @LinearForm
            def robin(v, w):
                x, n = np.asarray(w.x), np.asarray(w.n)
                r = x - centre
                return np.sum(r * n, axis=0) / np.sum(r ** 2, axis=0) * field(x)[0] * v

            for t in ops.stiffness:
                if t != host:
                    basis = Basis(mesh, element, elements=ops.tmesh.elements(t),
                                  intorder=_QUADRATURE_ORDER)
                    self.volume_loads[(name, t)] = asm(volume, basis)
                facets = ops.tmesh.outer_facets_of(t)
                if facets.size:
                    fb = FacetBasis(mesh, element, facets=facets, intorder=_QUADRATURE_ORDER)
                    self.flux_loads[(name, t)] = asm(flux, fb)
                    self.robin_loads[(name, t)] = asm(robin, fb)

    def rhs(self, gamma: dict, currents: dict, far_field_order: int) -> np.ndarray:
        gh = gamma[self.host]
        b = np.zeros(self.ops.ndofs, dtype=np.result_type(*map(type, gamma.values()), float))
        for name, current in currents.items():
            scale = current / gh           # u_s = scale * 1/(2 pi r)
            for t in self.ops.stiffness:
                if t != self.host:
                    b = b - scale * (gamma[t] - gh) * self.volume_loads[(name, t)]
                if (name, t) in self.flux_loads:
                    b = b - scale * (gh * self.flux_loads[(name, t)] + far_field_order
                                     * gamma[t] * self.robin_loads[(name, t)])
        return b

    def solve(self, gamma: dict, drives: list[dict], far_field_order: int | None = None,
              tol: float = 1e-10):
        """Regular parts w for several current patterns {electrode: current (A)}; one
        matrix and one preconditioner for all.  The far-field order defaults to 2 (dipole)
        when every pattern's net current is zero, else 1 (monopole)."""
        unknown = {e for d in drives for e in d} - set(self.positions)
        if unknown:
            raise ValueError(f"electrode(s) {sorted(unknown)} not set up; have "
                             f"{sorted(self.positions)}")
        if far_field_order is None:
            far_field_order = 2 if all(abs(sum(d.values())) < 1e-15 for d in drives) else 1
        a = self.ops.matrix(gamma, far_field_order)
        b = np.column_stack([self.rhs(gamma, d, far_field_order) for d in drives])
        w, info = solve(a, b, tol=tol, coarse_space=self.ops.coarse_space())
        return [PointSourceField(self, gamma, d, w[:, j]) for j, d in enumerate(drives)], info


class PointSourceField:
    """Total potential u = u_s + w of one current pattern."""

    def __init__(self, solver: PointSourceSolver, gamma, currents, w):
        self.solver, self.gamma, self.currents, self.w = solver, gamma, currents, w

    def potential(self, points) -> np.ndarray:
        """u at points (3, n) in m; points must not coincide with a driven electrode."""
        points = np.asarray(points, float).reshape(3, -1)
        gh = self.gamma[self.solver.host]
        singular = np.zeros(points.shape[1], dtype=np.result_type(gh, float))
        for name, current in self.currents.items():
            dist = np.linalg.norm(points - self.solver.positions[name][:, None], axis=0)
            if np.any(dist < 1e-12):
                raise ValueError(f"potential requested at the driven electrode {name}")
            singular = singular + current / (2 * np.pi * gh * dist)
        probes = self.solver.ops.basis.probes(points)
        return singular + probes @ self.w
