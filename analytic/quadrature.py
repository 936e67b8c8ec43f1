"""Composite Gauss-Legendre rules, the quadrature behind the fast analytical paths."""
from __future__ import annotations

from functools import lru_cache

import numpy as np


@lru_cache(maxsize=64)
def gauss_legendre(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Nodes and weights of the n-point Gauss-Legendre rule on [-1, 1] (read-only arrays)."""
    x, w = np.polynomial.legendre.leggauss(n)
    x.setflags(write=False)
    w.setflags(write=False)
    return x, w


def composite_rule(edges: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Nodes and weights of an n-point Gauss-Legendre rule on each panel [edges[i], edges[i+1]].

    ``edges`` may carry leading batch dimensions (..., P + 1); the result has shape
    (..., P * n).
    """
    x, w = gauss_legendre(n)
    edges = np.asarray(edges, dtype=float)
    lo, hi = edges[..., :-1, None], edges[..., 1:, None]
    half = 0.5 * (hi - lo)
    nodes = half * x + 0.5 * (hi + lo)
    weights = half * w
    batch = edges.shape[:-1]
    return nodes.reshape(batch + (-1,)), weights.reshape(batch + (-1,))


def mapped_interval_rule(upper: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """n-point Gauss-Legendre rule on [0, upper] for every entry of ``upper`` (shape (..., n))."""
    x, w = gauss_legendre(n)
    upper = np.asarray(upper, dtype=float)[..., None]
    return 0.5 * upper * (x + 1.0), 0.5 * upper * w
