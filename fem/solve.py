"""Linear solvers: sparse direct for small systems, AMG-preconditioned Krylov otherwise.

For large meshes the preconditioner is pyamg smoothed aggregation built on the real part of
A (the conductivity part; DESIGN.md measured this on 256k nodes), used with CG when A is
real symmetric and GMRES when it is complex.  One preconditioner serves every right-hand
side.  A solve that does not converge raises `SolverError`; no NaN is ever returned.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse.linalg as spla

DIRECT_BELOW = 40_000


class SolverError(RuntimeError):
    """The linear solver did not reach its tolerance."""


def _check(a, x, b, tol, what):
    res = np.linalg.norm(a @ x - b) / max(np.linalg.norm(b), 1e-300)
    if not np.all(np.isfinite(x)) or res > max(10 * tol, 1e-12):
        raise SolverError(f"{what}: relative residual {res:.2e} above the tolerance {tol:.1e}")
    return res


def solve(a, b, tol: float = 1e-10, maxiter: int = 2000, method: str = "auto"):
    """Solve A x = b for one (n,) or several (n, m) right-hand sides.

    Returns (x, info) with info = {"method", "iterations", "residual"}.
    """
    if method not in ("auto", "direct", "amg"):
        raise ValueError(f"method = {method!r}: allowed 'auto', 'direct', 'amg'")
    b = np.asarray(b)
    columns = b.reshape(b.shape[0], -1)
    n = a.shape[0]
    use_direct = method == "direct" or (method == "auto" and n < DIRECT_BELOW)
    dtype = np.result_type(a.dtype, columns.dtype)
    out = np.empty(columns.shape, dtype=dtype)
    info = {"method": "direct" if use_direct else "amg", "iterations": [], "residual": []}
    if use_direct:
        lu = spla.splu(a.tocsc().astype(dtype))
        for j in range(columns.shape[1]):
            out[:, j] = lu.solve(columns[:, j].astype(dtype))
            info["residual"].append(_check(a, out[:, j], columns[:, j], tol, "direct solve"))
        return out.reshape(b.shape), info

    import pyamg
    real_part = a.real.tocsr() if np.iscomplexobj(a.data) else a.tocsr()
    ml = pyamg.smoothed_aggregation_solver(real_part, symmetry="hermitian", max_coarse=500)
    pc = ml.aspreconditioner(cycle="V")
    if np.iscomplexobj(a.data) or np.iscomplexobj(columns):
        m_op = spla.LinearOperator(a.shape, dtype=complex,
                                   matvec=lambda r: pc @ r.real + 1j * (pc @ r.imag))
    else:
        m_op = pc
    for j in range(columns.shape[1]):
        count = [0]

        def callback(_):
            count[0] += 1
        rhs = columns[:, j].astype(dtype)
        if dtype == complex:
            x, flag = spla.gmres(a, rhs, rtol=tol, atol=0.0, restart=100, maxiter=maxiter,
                                 M=m_op, callback=callback, callback_type="pr_norm")
        else:
            x, flag = spla.cg(a, rhs, rtol=tol, atol=0.0, maxiter=maxiter, M=m_op,
                              callback=callback)
        if flag != 0:
            raise SolverError(f"Krylov solver stopped with flag {flag} after {count[0]} "
                              f"iterations (tolerance {tol:.1e})")
        out[:, j] = x
        info["iterations"].append(count[0])
        info["residual"].append(_check(a, x, rhs, tol, "AMG-Krylov solve"))
    return out.reshape(b.shape), info
