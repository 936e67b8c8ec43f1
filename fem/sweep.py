"""One-parameter sweeps (a blood conductivity, a frequency-free contrast) without one full
solve per value.

Changing one tissue's admittivity c changes the system affinely: (A0 + c A1) x = b0 + c b1.
x(c) is a smooth (rational) function of c, so a handful of full solutions span it to solver
accuracy.  `affine_sweep` is a greedy reduced basis: it solves fully at the value whose
reduced (Galerkin) solution has the largest residual, adds that solution to the basis, and
stops when every value's residual, computed in the full space, is below the tolerance, the
same criterion as a full solve.  Snapshots are solved 100x tighter than that tolerance (a
basis of inexact snapshots cannot certify its own tolerance); full solves after the first
reuse the first one's AMG preconditioner and start from the reduced solution.
"""
from __future__ import annotations

import numpy as np

from .solve import LinearSolver, SolverError


def affine_sweep(a0, a1, b0, b1, values, tol: float = 1e-10, method: str = "auto",
                 max_full_solves: int | None = None, coarse_space=None):
    """Solutions x(c) (n, len(values)) of (a0 + c a1) x = b0 + c b1 and an info dict
    (number of full solves, residuals).  b0, b1: (n,) arrays."""
    values = np.asarray(values)
    if values.ndim != 1 or values.size == 0:
        raise ValueError("values: need a non-empty 1-D sequence")
    a0, a1 = a0.tocsr(), a1.tocsr()
    dtype = np.result_type(a0.dtype, a1.dtype, b0.dtype, b1.dtype, values.dtype)
    n = a0.shape[0]
    limit = max_full_solves or values.size
    basis = np.zeros((n, 0), dtype=dtype)
    a0v, a1v = basis.copy(), basis.copy()   # a0 @ basis, a1 @ basis
    first: LinearSolver | None = None
    x = np.zeros((n, values.size), dtype=dtype)
    residual = np.full(values.size, np.inf)
    rhs = [b0 + c * b1 for c in values]
    norms = np.array([max(np.linalg.norm(r), 1e-300) for r in rhs])
    full = []
    while True:
        if basis.shape[1]:
            g0, g1 = basis.conj().T @ a0v, basis.conj().T @ a1v
            for i, c in enumerate(values):
                y = np.linalg.solve(g0 + c * g1, basis.conj().T @ rhs[i])
                x[:, i] = basis @ y
                residual[i] = np.linalg.norm(a0v @ y + c * (a1v @ y) - rhs[i]) / norms[i]
        worst = int(np.argmax(residual))
        if residual[worst] <= tol:
            break
        if len(full) >= limit:
            raise SolverError(f"parameter sweep: residual {residual[worst]:.2e} above "
                              f"{tol:.1e} after {len(full)} full solves")
        a = (a0 + values[worst] * a1).tocsr()
        solver = LinearSolver(a, method, 1e-2 * tol, preconditioner_from=first,
                              coarse_space=coarse_space)
        if solver.method == "amg" and first is None:
            first = solver
        guess = x[:, worst] if basis.shape[1] else None
        sol, _ = solver.solve(rhs[worst], x0=guess)
        full.append(float(values[worst]))
        # orthonormalise the new snapshot against the basis (twice, for stability)
        v = sol.astype(dtype)
        for _ in range(2):
            v = v - basis @ (basis.conj().T @ v)
        norm = np.linalg.norm(v)
        if norm <= 1e-14 * np.linalg.norm(sol):
            # already in the span: the reduced system, not the basis, misses the tolerance
            raise SolverError(f"parameter sweep: the reduced system at {values[worst]!r} "
                              f"misses the tolerance {tol:.1e} with an exact basis")
        basis = np.column_stack([basis, v / norm])
        a0v = np.column_stack([a0v, a0 @ basis[:, -1]])
        a1v = np.column_stack([a1v, a1 @ basis[:, -1]])
    return x, {"full_solves": len(full), "solved_at": full, "residual": residual.tolist()}
