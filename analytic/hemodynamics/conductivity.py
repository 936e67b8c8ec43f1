"""Blood electrical conductivity from shear stress (Supp. Disc. 4.6, eq. 18-20).

Red cells are insulating oblate spheroids (semi-axes a <= b, b0 = 4 um, a0/b0 = 0.38) in
plasma.  Maxwell-Fricke for a control volume:

    sigma_cv / sigma_plasma = (1 - H) / (1 + (C - 1) H)                       (18)

with the geometry factor C of eq. 19,

    C = f C_b + (1 - f) C_r,  C_a = 1/M,  C_b = 2/(2 - M),  C_r = C_a/3 + 2 C_b/3,
    M = (phi - sin(2 phi)/2) cos(phi) / sin(phi)^3,  cos(phi) = a/b,

the Bitbol orientation fraction f = k sqrt|tau| / (1 + k sqrt|tau|) (k in Pa^-1/2) and the
shear-driven deformation a/b = (a0/b0) (1 + |tau| b0 / (4 mu_m))^-3.  The blood conductivity
is the area- and length-average of sigma_cv over the artery segment (eq. 20).  At zero shear
(f = 0, a/b = a0/b0) it is the random-orientation Maxwell-Fricke value.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from .parameters import HemodynamicParameters


def fricke_factors(axis_ratio):
    """Geometry factors (C_a, C_b, C_r) of insulating oblate spheroids with a/b = axis_ratio."""
    ratio = np.asarray(axis_ratio, float)
    phi = np.arccos(np.clip(ratio, 0.0, 1.0))
    s = np.sin(phi)
    with np.errstate(invalid="ignore", divide="ignore"):
        m = np.where(ratio < 1.0,
                     (phi - 0.5 * np.sin(2 * phi)) * ratio / np.where(s > 0, s, 1) ** 3,
                     2.0 / 3.0)
    ca = 1.0 / m
    cb = 2.0 / (2.0 - m)
    return ca, cb, ca / 3.0 + 2.0 * cb / 3.0


def deformed_axis_ratio(tau_abs, p: HemodynamicParameters):
    """a/b = (a0/b0) (1 + |tau| b0 / (4 mu_m))^-3 for shear stress magnitude |tau| (Pa)."""
    return p.rbc_axis_ratio * (1.0 + np.asarray(tau_abs, float) * p.rbc_semi_axis
                               / (4.0 * p.membrane_shear_modulus)) ** -3


def orientation_fraction(tau_abs, p: HemodynamicParameters):
    """Bitbol orientation f = k sqrt|tau| / (1 + k sqrt|tau|)."""
    s = p.orientation_constant * np.sqrt(np.asarray(tau_abs, float))
    return s / (1.0 + s)


def control_volume_conductivity(tau_abs, p: HemodynamicParameters | None = None,
                                orientation: bool = True, deformation: bool = True):
    """sigma_cv (S/m) for shear-stress magnitudes |tau| (Pa), eq. 18-19.

    ``orientation=False`` keeps the cells randomly oriented (f = 0); ``deformation=False``
    keeps their rest shape (the paper's scenarios separating the two effects).
    """
    p = p or HemodynamicParameters()
    tau_abs = np.abs(np.asarray(tau_abs, float))
    ratio = deformed_axis_ratio(tau_abs, p) if deformation else np.full_like(tau_abs,
                                                                              p.rbc_axis_ratio)
    _, cb, cr = fricke_factors(ratio)
    f = orientation_fraction(tau_abs, p) if orientation else 0.0
    c = f * cb + (1.0 - f) * cr
    h = p.hematocrit
    return p.plasma_conductivity * (1.0 - h) / (1.0 + (c - 1.0) * h)


def random_orientation_conductivity(p: HemodynamicParameters | None = None) -> float:
    """Zero-shear (stationary blood) conductivity (S/m): Maxwell-Fricke with C_r(a0/b0)."""
    return float(control_volume_conductivity(0.0, p))


@dataclass(frozen=True)
class CrossSectionRule:
    """Quadrature of eq. 20 over the cross-section and the axial segment.

    The shear stress is sampled at ``x`` (r/a, n_radial nodes whose squares are Chebyshev
    points in (r/a)^2) and ``z`` (axial fractions in (0, 1), Gauss-Legendre, weights ``wz``
    summing to 1).  Since tau(r) is odd in r and smooth (Bessel functions), it is
    interpolated as r P(r^2) (``interp``, n_fine x n_radial) onto a fine Gauss-Legendre rule in
    r/a with weights ``wf`` = 2 (r/a) w (summing to 1), where sigma_cv is evaluated: the
    sqrt|tau| cusps where tau(r) changes sign then cost little accuracy.  ``n_fine = 0``
    evaluates sigma_cv directly on Gauss-Legendre nodes ``x`` (no interpolation).
    """

    x: np.ndarray
    z: np.ndarray
    wz: np.ndarray
    interp: np.ndarray
    wf: np.ndarray


def cross_section_rule(n_radial: int = 16, n_axial: int = 4, n_fine: int = 96
                       ) -> CrossSectionRule:
    """The `CrossSectionRule` with the given numbers of nodes."""
    if n_radial < 2 or n_axial < 1 or n_fine < 0:
        raise ValueError(f"n_radial = {n_radial}, n_axial = {n_axial}, n_fine = {n_fine}: "
                         f"allowed n_radial >= 2, n_axial >= 1, n_fine >= 0")
    xz, wz = np.polynomial.legendre.leggauss(n_axial)
    xz, wz = 0.5 * (xz + 1.0), 0.5 * wz
    if n_fine == 0:
        xr, wr = np.polynomial.legendre.leggauss(n_radial)
        xr, wr = 0.5 * (xr + 1.0), 0.5 * wr
        return CrossSectionRule(xr, xz, wz, np.eye(n_radial), 2.0 * xr * wr)
    s_nodes = 0.5 * (1.0 + np.cos(np.pi * (np.arange(n_radial) + 0.5) / n_radial))[::-1]
    x = np.sqrt(s_nodes)
    yf, wf = np.polynomial.legendre.leggauss(n_fine)
    yf, wf = 0.5 * (yf + 1.0), 0.5 * wf
    # Lagrange basis in s = x^2 on the Chebyshev points (barycentric weights)
    bary = np.array([1.0 / np.prod(s_nodes[k] - np.delete(s_nodes, k))
                     for k in range(n_radial)])
    sf = yf ** 2
    diff = sf[:, None] - s_nodes[None, :]
    basis = bary[None, :] / diff
    basis /= basis.sum(axis=1, keepdims=True)
    interp = yf[:, None] * basis / x[None, :]                 # tau = x P(x^2)
    return CrossSectionRule(x, xz, wz, interp, 2.0 * yf * wf)


def blood_conductivity(shear, rule: CrossSectionRule, p: HemodynamicParameters | None = None,
                       orientation: bool = True, deformation: bool = True):
    """Segment blood conductivity (S/m), eq. 20, from the shear stress (Pa) on the nodes of
    ``rule``: ``shear`` has shape (..., n_radial, n_axial, n_t); returns (..., n_t)."""
    fine = np.einsum("mk,...kjt->...mjt", rule.interp, np.asarray(shear, float))
    s = control_volume_conductivity(fine, p, orientation, deformation)
    return np.einsum("...ijt,i,j->...t", s, rule.wf, rule.wz)


_TABLE_SIZE = 1 << 15


@numba.njit(parallel=True, fastmath=True, cache=True)
def _segment_conductivity_kernel(shear, interp, wf, wz, table, step, out):
    """out[b,t] = sum_mj wf_m wz_j sigma_cv(|sum_k interp[m,k] shear[b,j,k,t]|), sigma_cv
    from a fine uniform table in s = sqrt|tau|, linearly interpolated.
    ``shear`` is (n_beats, n_axial, n_radial, n_t), C-contiguous."""
    nb, nz, nr, nt = shear.shape
    nf = interp.shape[0]
    nmax = table.size - 2
    inv_step = 1.0 / step
    for b in numba.prange(nb):
        for t in range(nt):
            out[b, t] = 0.0
        for j in range(nz):
            fine = np.dot(interp, shear[b, j])                # (nf, nt)
            for m in range(nf):
                wmj = wf[m] * wz[j]
                for t in range(nt):
                    x = math.sqrt(abs(fine[m, t])) * inv_step
                    i = int(x)
                    if i > nmax:
                        i = nmax
                    u = x - i
                    v = table[i] + u * (table[i + 1] - table[i])
                    out[b, t] += wmj * v


def blood_conductivity_fast(shear, rule: CrossSectionRule,
                            p: HemodynamicParameters | None = None, orientation: bool = True,
                            deformation: bool = True):
    """Compiled (numba, parallel) equivalent of `blood_conductivity` for shear of shape
    (n_beats, n_radial, n_axial, n_t) (Pa) -> (n_beats, n_t) (S/m).

    sigma_cv is analytic in s = sqrt|tau|, so it is tabulated on a uniform grid of s over
    the batch's range (2^15 points) and linearly interpolated (relative error ~1e-9).
    """
    p = p or HemodynamicParameters()
    shear = np.ascontiguousarray(np.swapaxes(np.asarray(shear, float), 1, 2))
    fine_max = np.abs(rule.interp).sum(axis=1).max()          # bound on interpolated |tau|
    s_max = float(np.sqrt(np.abs(shear).max() * fine_max)) if shear.size else 0.0
    step = max(s_max, 1e-6) / (_TABLE_SIZE - 2)
    s_grid = step * np.arange(_TABLE_SIZE)
    table = control_volume_conductivity(s_grid ** 2, p, orientation, deformation)
    out = np.empty((shear.shape[0], shear.shape[3]))
    _segment_conductivity_kernel(shear, np.ascontiguousarray(rule.interp), rule.wf, rule.wz,
                                 table, step, out)
    return out
