"""Fast path for heartbeat time series: only artery radius and blood conductivity change.

Everything that does not depend on them is computed once per geometry: the layered
(primary) impedance, the lambda rule and the artery transforms P(lambda), Q(lambda).  The
remaining artery term

    Z_s(a, sigma_a) = sum_k c_k / (K0(lambda_k a) + (sigma_3/sigma_a) I0 K1 / I1 (lambda_k a) + Q_k)

is analytic in (a, sigma_3/sigma_a) over any admissible range, so it is replaced by a
tensor Chebyshev interpolant on the range the series spans, whose degree is raised until
its trailing coefficients fall below ``tolerance`` (relative to |Z|).  A sample then costs
a few dozen multiply-adds instead of ~90 Bessel evaluations.
"""
from __future__ import annotations

import numpy as np

from .layered import (DEFAULT_QUADRATURE, QuadratureSettings, artery_bessel_terms,
                      artery_transforms, lambda_rule, primary_unit_potential,
                      reflection_coefficients, secondary_prefactor)
from .parameters import LayeredWrist

_SERIES_FIELDS = ("artery_radius", "sigma_blood")
_MAX_DEGREE = 96


def _chebyshev_points(n: int) -> np.ndarray:
    """The n + 1 Chebyshev points of the first kind on [-1, 1]."""
    return np.cos(np.pi * (np.arange(n + 1) + 0.5) / (n + 1))


def _chebyshev_coefficients_2d(values: np.ndarray) -> np.ndarray:
    """Tensor Chebyshev coefficients from values on first-kind points (discrete orthogonality)."""
    n, m = values.shape[0] - 1, values.shape[1] - 1
    ta = np.polynomial.chebyshev.chebvander(_chebyshev_points(n), n)   # (n+1, n+1)
    ts = np.polynomial.chebyshev.chebvander(_chebyshev_points(m), m)
    coef = (2.0 / (n + 1)) * (2.0 / (m + 1)) * ta.T @ values @ ts
    coef[0, :] *= 0.5
    coef[:, 0] *= 0.5
    return coef


def _basis(values: np.ndarray, lo: float, hi: float, degree: int) -> np.ndarray:
    """Chebyshev basis T_0..T_degree of ``values`` mapped from [lo, hi] to [-1, 1]."""
    if degree == 0:
        return np.ones((values.size, 1))
    return np.polynomial.chebyshev.chebvander((2.0 * values - (hi + lo)) / (hi - lo), degree)


def checked_samples(artery_radius, sigma_blood, max_radius: float):
    """Broadcast per-sample radii and blood conductivities, with a ValueError naming the
    field unless every radius lies in (0, max_radius] m and every conductivity is > 0."""
    radius, sigma = np.broadcast_arrays(np.asarray(artery_radius, float),
                                        np.asarray(sigma_blood, float))
    if radius.size == 0:
        return radius, sigma
    if not np.all(np.isfinite(radius)) or not np.all(np.isfinite(sigma)):
        raise ValueError("artery_radius and sigma_blood must be finite (NaN or inf found)")
    if radius.min() <= 0 or radius.max() > max_radius * (1 + 1e-12):
        bad = radius.min() if radius.min() <= 0 else radius.max()
        raise ValueError(f"artery_radius = {bad:g} m is outside the allowed range "
                         f"(0, {max_radius:g}] m (artery inside the muscle)")
    if sigma.min() <= 0:
        raise ValueError(f"sigma_blood = {sigma.min():g} S/m is outside the allowed "
                         f"range: > 0 S/m")
    return radius, sigma


class ArterySeries:
    """Tetrapolar impedance of one geometry for many (artery radius, blood conductivity).

    ``params`` fixes everything else (scalar fields; its own radius and blood conductivity
    are ignored).  Call ``impedance(radius, sigma_blood)`` with arrays (m, S/m) of any
    broadcastable shapes; the result (ohm) matches ``tetrapolar_impedance`` to
    ``tolerance`` relative.
    """

    def __init__(self, params: LayeredWrist | None = None, tolerance: float = 1e-11,
                 settings: QuadratureSettings = DEFAULT_QUADRATURE):
        params = params or LayeredWrist.nominal()
        fixed = [k for k in params.flat() if k not in _SERIES_FIELDS
                 and np.ndim(getattr(params, k)) != 0]
        if fixed:
            raise ValueError(f"ArterySeries takes one geometry: fields {fixed} must be scalars "
                             f"(only {_SERIES_FIELDS} vary along a series)")
        if not 0 < tolerance < 1e-3:
            raise ValueError(f"tolerance = {tolerance:g} is outside the allowed range (0, 1e-3)")
        self.params = params
        self.tolerance = tolerance
        v = {k: float(np.asarray(getattr(params, k))) for k in params.flat()}
        self._v = v
        g1, g2 = reflection_coefficients(v["sigma_skin"], v["sigma_fat"], v["sigma_muscle"])
        col = lambda x: np.array([x])
        rho = np.array([[v["e1"], v["e1"] + v["e2"]]])
        phi0 = primary_unit_potential(col(v["sigma_skin"]), col(g1), col(g2),
                                      col(v["skin_thickness"]), col(v["fat_thickness"]), rho,
                                      settings)[0]
        self.layered_impedance = float(2.0 * (phi0[0] - phi0[1]))
        #: largest radius that keeps the artery in the muscle
        self.max_radius = v["artery_depth"] - v["skin_thickness"] - v["fat_thickness"]
        scale = 2.0 * np.hypot(v["artery_depth"], v["artery_offset"]) - self.max_radius
        lam, wl = lambda_rule(col(scale), (v["e1"] + v["e2"]) / scale, settings)
        p, q = artery_transforms(lam, col(g1), col(g2), col(v["skin_thickness"]),
                                 col(v["fat_thickness"]), col(v["artery_depth"]),
                                 col(v["artery_offset"]), settings)
        self._lam, self._q = lam[0], q[0]
        cos_diff = np.cos(lam[0] * v["e1"]) - np.cos(lam[0] * (v["e1"] + v["e2"]))
        pref = secondary_prefactor(v["sigma_skin"], g1, g2)
        self._numer = 2.0 * pref * wl[0] * p[0] ** 2 * cos_diff
        self._cache: dict[tuple, np.ndarray] = {}

    def _interpolant(self, a_lo, a_hi, s_lo, s_hi):
        key = (a_lo, a_hi, s_lo, s_hi)
        if key in self._cache:
            return self._cache[key]
        scale = abs(self.layered_impedance)
        na = 0 if a_hi == a_lo else 6
        ns = 0 if s_hi == s_lo else 6
        while True:
            xa = 0.5 * (a_hi + a_lo) + 0.5 * (a_hi - a_lo) * _chebyshev_points(na)
            xs = 0.5 * (s_hi + s_lo) + 0.5 * (s_hi - s_lo) * _chebyshev_points(ns)
            k0, ratio_term = artery_bessel_terms(self._lam, xa[:, None])    # (na+1, L)
            den = (k0 + self._q)[:, None, :] + xs[None, :, None] * ratio_term[:, None, :]
            coef = _chebyshev_coefficients_2d(np.sum(self._numer / den, axis=-1))
            tail_a = np.max(np.abs(coef[-2:, :])) if na > 2 else 0.0
            tail_s = np.max(np.abs(coef[:, -2:])) if ns > 2 else 0.0
            done_a = tail_a <= self.tolerance * scale
            done_s = tail_s <= self.tolerance * scale
            if (done_a and done_s) or max(na, ns) >= _MAX_DEGREE:
                break
            na = na if done_a else 2 * na
            ns = ns if done_s else 2 * ns
        if len(self._cache) >= 32:
            self._cache.clear()
        self._cache[key] = coef
        return coef

    # -- public ---------------------------------------------------------------------------
    def impedance(self, artery_radius, sigma_blood) -> np.ndarray:
        """Tetrapolar impedance (ohm) for each (radius, blood conductivity) sample."""
        radius, sigma = checked_samples(artery_radius, sigma_blood, self.max_radius)
        if radius.size == 0:
            return np.empty(radius.shape)
        ratio = self._v["sigma_muscle"] / sigma
        a_lo, a_hi = float(radius.min()), float(radius.max())
        s_lo, s_hi = float(ratio.min()), float(ratio.max())
        coef = self._interpolant(a_lo, a_hi, s_lo, s_hi)
        out = np.empty(radius.size)
        flat_r, flat_s = radius.ravel(), ratio.ravel()
        na, ns = coef.shape[0] - 1, coef.shape[1] - 1
        step = 1 << 17
        for start in range(0, radius.size, step):
            sl = slice(start, start + step)
            va = _basis(flat_r[sl], a_lo, a_hi, na)
            vs = _basis(flat_s[sl], s_lo, s_hi, ns)
            out[sl] = np.einsum("ni,ni->n", va @ coef, vs)
        return (self.layered_impedance + out).reshape(radius.shape)


def tetrapolar_impedance_series(params: LayeredWrist | None, artery_radius, sigma_blood,
                                tolerance: float = 1e-11, model: str = "paper") -> np.ndarray:
    """One-call fast path: ``ArterySeries(params).impedance(artery_radius, sigma_blood)``;
    ``model="corrected"`` uses ``analytic.artery.CorrectedArterySeries`` instead."""
    if model == "corrected":
        from .artery import CorrectedArterySeries
        return CorrectedArterySeries(params, tolerance).impedance(artery_radius, sigma_blood)
    if model != "paper":
        raise ValueError(f"model = {model!r} is not one of: 'paper', 'corrected'")
    return ArterySeries(params, tolerance).impedance(artery_radius, sigma_blood)
