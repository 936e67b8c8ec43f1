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

import numba
import numpy as np

from .parameters import HemodynamicParameters


def fricke_factors(axis_ratio):
    """Geometry factors (C_a, C_b, C_r) of insulating oblate spheroids with a/b = axis_ratio."""
    ratio = np.asarray(axis_ratio, float)
    phi = np.arccos(np.clip(ratio, 0.0, 1.0))
    s = np.sin(phi)
    with np.errstate(invalid="ignore", divide="ignore"):
        m = np.where(ratio < 1.0, (phi - 0.5 * np.sin(2 * phi)) * ratio / np.where(s > 0, s, 1) ** 3,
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


def cross_section_rule(n_radial: int, n_axial: int):
    """Gauss-Legendre nodes for eq. 20: radial x = r/a in (0, 1) with weights 2 x w (sum 1)
    and axial s = (z - z0)/L in (0, 1) with weights summing to 1."""
    xr, wr = np.polynomial.legendre.leggauss(n_radial)
    xr, wr = 0.5 * (xr + 1.0), 0.5 * wr
    xz, wz = np.polynomial.legendre.leggauss(n_axial)
    return xr, 2.0 * xr * wr, 0.5 * (xz + 1.0), 0.5 * wz


def blood_conductivity(shear, radial_weights, axial_weights,
                       p: HemodynamicParameters | None = None, orientation: bool = True,
                       deformation: bool = True):
    """Segment blood conductivity (S/m), eq. 20, from the shear stress on the nodes of
    `cross_section_rule`: ``shear`` has shape (..., n_radial, n_axial, n_t) in Pa; returns
    (..., n_t)."""
    s = control_volume_conductivity(shear, p, orientation, deformation)
    return np.einsum("...ijt,i,j->...t", s, radial_weights, axial_weights)


_TABLE_SIZE = 2048


@numba.njit(parallel=True, fastmath=True, cache=True)
def _segment_conductivity_kernel(shear, wr, wz, table, step, out):
    """out[b,t] = sum_ij wr_i wz_j sigma_cv(|shear[b,i,j,t]|), sigma_cv from a uniform table
    in s = sqrt|tau| with 4-point Lagrange interpolation."""
    nb, nr, nz, nt = shear.shape
    nmax = table.size - 4
    for b in numba.prange(nb):
        for t in range(nt):
            out[b, t] = 0.0
        for i in range(nr):
            for j in range(nz):
                wij = wr[i] * wz[j]
                for t in range(nt):
                    x = math.sqrt(abs(shear[b, i, j, t])) / step
                    k = int(x) - 1
                    if k < 0:
                        k = 0
                    elif k > nmax:
                        k = nmax
                    u = x - k
                    v = (-(u - 1.0) * (u - 2.0) * (u - 3.0) * table[k] / 6.0
                         + u * (u - 2.0) * (u - 3.0) * table[k + 1] / 2.0
                         - u * (u - 1.0) * (u - 3.0) * table[k + 2] / 2.0
                         + u * (u - 1.0) * (u - 2.0) * table[k + 3] / 6.0)
                    out[b, t] += wij * v


def blood_conductivity_fast(shear, radial_weights, axial_weights,
                            p: HemodynamicParameters | None = None, orientation: bool = True,
                            deformation: bool = True):
    """Compiled (numba, parallel) equivalent of `blood_conductivity` for shear of shape
    (n_beats, n_radial, n_axial, n_t) (Pa) -> (n_beats, n_t) (S/m).

    sigma_cv is analytic in s = sqrt|tau|, so it is tabulated on a uniform grid of s over
    the batch's range and interpolated (4-point Lagrange; relative error ~1e-12).
    """
    p = p or HemodynamicParameters()
    shear = np.ascontiguousarray(shear, dtype=float)
    s_max = float(np.sqrt(np.abs(shear).max())) if shear.size else 0.0
    step = max(s_max, 1e-6) / (_TABLE_SIZE - 4)
    s_grid = step * np.arange(_TABLE_SIZE)
    table = control_volume_conductivity(s_grid ** 2, p, orientation, deformation)
    out = np.empty((shear.shape[0], shear.shape[3]))
    _segment_conductivity_kernel(shear, np.asarray(radial_weights, float),
                                 np.asarray(axial_weights, float), table, step, out)
    return out
