"""Compiled inner loops of the artery term: the t integrals P(lambda) and Q(lambda).

They are the only part of the analytical model whose cost grows with the product of two
node counts, so they run fused and in parallel (numba) instead of as numpy temporaries.
The formulas are documented in ``analytic.layered``; ``artery_transforms_numpy`` there is
the same computation written with numpy and is used to test this kernel.
"""
from __future__ import annotations

import cmath
import math

import numpy as np
from numba import njit, prange


@njit(cache=True, parallel=True, fastmath=True)
def artery_transforms(lam, g1, g2, s1, d2, h, d, nodes, weights, q_nodes, q_weights, decades):
    """P and Q (arrays (G, L)) for geometries g and lambda nodes lam[g, l].

    ``nodes``/``weights`` (P) and ``q_nodes``/``q_weights`` (Q): Gauss-Legendre rules on
    [-1, 1]; each t integral runs over
    [0, acosh(1 + decades / c)] with c the decay rate of its exponential factor.
    """
    n_geo, n_lam = lam.shape
    p_out = np.empty((n_geo, n_lam))
    q_out = np.empty((n_geo, n_lam))
    for g in prange(n_geo):
        dist = math.hypot(h[g], d[g])
        phi = -math.atan2(d[g], h[g])
        cphi, sphi = math.cos(phi), math.sin(phi)
        a1, a2 = g1[g], g2[g]
        a12 = a1 * a2
        th, tk, tf = s1[g], d2[g], h[g]
        gap = tf - th - tk
        for l in range(n_lam):
            lm = lam[g, l]
            # P on the shifted contour t + i phi
            upper = math.acosh(1.0 + decades / (lm * dist))
            acc = 0.0
            for j in range(nodes.size):
                t = 0.5 * upper * (nodes[j] + 1.0)
                et = math.exp(t)
                ch, sh = 0.5 * (et + 1.0 / et), 0.5 * (et - 1.0 / et)
                u = complex(lm * ch * cphi, lm * sh * sphi)
                e1 = cmath.exp(-2.0 * u * th)
                e2 = cmath.exp(-2.0 * u * tk)
                den = 1.0 + a12 * e2 - (a1 + a2 * e2) * e1
                re_d = den.real / (den.real * den.real + den.imag * den.imag)
                acc += weights[j] * math.exp(-lm * dist * ch) * re_d
            p_out[g, l] = 0.5 * upper * acc
            # Q on the real contour
            upper = math.acosh(1.0 + decades / (2.0 * lm * gap))
            acc = 0.0
            for j in range(q_nodes.size):
                t = 0.5 * upper * (q_nodes[j] + 1.0)
                u = lm * math.cosh(t)
                e1 = math.exp(-2.0 * u * th)
                e2 = math.exp(-2.0 * u * tk)
                dker = 1.0 / (1.0 + a12 * e2 - (a1 + a2 * e2) * e1)
                # e^{-2uh} N(u) with h = gap + s1 + d2, in decaying exponentials only
                numer = math.exp(-2.0 * u * gap) * (e1 * e2 + a12 * e1 - a2 - a1 * e2)
                acc += q_weights[j] * numer * dker
            q_out[g, l] = 0.5 * upper * acc
    return p_out, q_out
