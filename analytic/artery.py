"""The artery's effect on the tetrapolar impedance: a corrected model (issue 9).

The paper's artery term (``analytic.layered``, model "paper") keeps only the axial
(angular order n = 0) response of the cylinder, with a denominator that is not infinite at
zero contrast.  This module computes the artery's effect

    dZ = Z(sigma_b) - Z(no artery) = Z(sigma_b) - Z(sigma_b = sigma_m)

for the same geometry (skin / fat / muscle half-space, an infinite cylinder of radius a in
the muscle along the electrode line x, centre at depth h and lateral offset d, point
electrodes I+ at x = -L, V+ at -e2/2, V- at +e2/2, I- at +L, L = e1 + e2/2) as the exact
series solution of the cylinder in the layered half-space, per axial wavenumber and
angular order.

1. Reciprocity (exact).  With u1 the drive pair's potential with the artery and u2 the
   sense pair's potential without it (both per unit current),

       dZ = -(sigma_b - sigma_m) int_artery grad u1 . grad u2 dV
          = -(sigma_b - sigma_m) oint_{r = a} u1 d_r u2 dS           (both harmonic inside).

2. Primary field as cylinder modes.  The layered potential of a unit surface source at
   (x_s, 0, 0), in the muscle (``analytic.primary_field``), is
   u_p = c int_0^inf D(u) e^{-u z} J0(u rho) du, c = (1 + Gamma1)(1 + Gamma2)/(2 pi sigma_1),
   = c/(2 pi) int dk int dk_y D(u)/u e^{-u z + i k (x - x_s) + i k_y y}, u^2 = k^2 + k_y^2.
   With k_y = kappa sinh(alpha) (kappa = |k|, dk_y/u = d alpha) and the generating function
   of I_n, around the artery's centre (Y = y - d = r cos theta, Z = z - h = r sin theta,
   Z downwards) e^{i k_y Y - u Z} = sum_n I_n(kappa r) (i e^alpha)^n e^{i n theta}, so

       u_p = c/(2 pi) int dk e^{ik(x - x_s)} sum_n a_n(kappa) I_n(kappa r) e^{i n theta},
       a_n(kappa) = i^n int_R e^{n alpha} D(kappa cosh alpha) e^{-kappa (h cosh alpha - i d sinh alpha)} d alpha.

   The contour alpha = t - i phi, tan(phi) = -d/h, turns the exponent into
   -kappa rho0 cosh t (rho0 = sqrt(h^2 + d^2)); D is analytic for Re u > 0, so the shift is
   exact.  Homogeneous medium (D = 1): a_n = 2 i^n e^{-i n phi} K_n(kappa rho0) (tested).

3. Isolated cylinder (exact per (k, n)).  An incident mode A I_n(kappa r) e^{i n theta}
   produces the interior field C_n A I_n and the outgoing field B K_n with

       C_n(x) = sigma_m / x / (sigma_b I_n'(x) K_n(x) - sigma_m I_n(x) K_n'(x)),  x = kappa a,
       C_n - 1 = -(sigma_b - sigma_m) I_n' K_n / (x (...)) * x,   B/A = (C_n - 1) I_n / K_n.

   C_n -> 2 sigma_m/(sigma_b + sigma_m) (n >= 1) and -> 1 (n = 0) as x -> 0: the 2-D
   transverse polarisation and the unchanged axial field.

4. Interaction with the layers above (exact).  The outgoing mode, written as plane waves
   towards the surface, K_n(kappa r) e^{i n theta} = (1/2) int (-i e^alpha)^n
   e^{i kappa sinh(alpha) Y + kappa cosh(alpha) Z} d alpha (Z < 0), is reflected at the top of
   the muscle (distance Dm = h - s1 - d2 above the centre) by the stack's reflection
   coefficient R(u) (muscle -> fat -> skin -> insulating air, ``stack_reflection``) and comes
   back as regular modes:

       reflected_m = sum_n R_mn B_n,  R_mn = (-i)^n i^m S_{n+m},
       S_N(kappa) = int_0^inf cosh(N alpha) R(kappa cosh alpha) e^{-2 Dm kappa cosh alpha} d alpha

   (an insulating plane, R = 1: S_N = K_N(2 kappa Dm), the 2-D image).  The total regular
   field at the cylinder solves (1 - R diag(T)) A_tot = A, T_n = (C_n - 1) I_n/K_n.

5. Result.  With the sources' phases (drive 2i sin(kL), sense -2i sin(k e2/2)) and the
   theta and x orthogonality of the modes on r = a,

       dZ = -(sigma_b - sigma_m) 8 c^2 a int_0^inf sin(kappa L) sin(kappa e2/2)
            sum_n C_n(x) atot_n(kappa) a_{-n}(kappa) kappa I_n(x) I_n'(x) d kappa.

   Everything is carried in scaled amplitudes (a_n I_n(x), B_n K_n(x)), so no Bessel
   function over- or underflows.  dZ is exactly zero at zero contrast, odd in the
   contrast to first order, and bounded as sigma_b -> inf (perfect conductor:
   (sigma_b - sigma_m) C_n -> sigma_m / (x I_n' K_n)).

Numerics: kappa on Gauss-Legendre panels in x = 2 kappa (rho0 - a) up to ``k_xmax`` (the
integrand decays like e^{-x}), panels never longer than ``k_panel_phase`` of
cos(kappa (e1 + e2)); the alpha/t integrals by Gauss-Legendre on [-T, T] with T where
e^{-c cosh t + N t} has fallen by e^{-t_decades}; angular orders |n| <= ``modes``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import special

from .layered import (primary_unit_potential, reflection_coefficients, transmission_kernel)
from .parameters import LayeredWrist
from .quadrature import composite_rule, gauss_legendre


@dataclass(frozen=True)
class ArterySettings:
    """Truncation and node counts of the corrected artery model."""

    modes: int = 6                   # angular orders |n| <= modes
    k_xmax: float = 34.0             # kappa * 2 (rho0 - a) upper limit
    k_near_edges: tuple[float, ...] = (0.0, 0.1, 0.5, 1.5)
    k_panel_width: float = 2.0
    k_panel_growth: float = 0.25
    k_panel_phase: float = 2 * np.pi  # largest phase of cos(kappa (e1 + e2)) across a panel
    k_nodes: int = 8
    t_nodes: int = 64                # nodes of the incident-mode t integral
    s_nodes: int = 64                # nodes of the image sums S_N
    t_decades: float = 34.0
    chunk_rows: int = 64


DEFAULT_ARTERY = ArterySettings()


# ---------------------------------------------------------------------------------------
# building blocks
# ---------------------------------------------------------------------------------------

def stack_reflection(u, sigma_skin, sigma_fat, sigma_muscle, s1, d2):
    """Reflection coefficient R(u) of the fat / skin / air stack for a potential wave
    e^{u Z} travelling up through the muscle (reference plane: the muscle's top).

    R = (r_mf + R_fs e^{-2 u d2}) / (1 + r_mf R_fs e^{-2 u d2}),
    R_fs = (r_fs + e^{-2 u s1}) / (1 + r_fs e^{-2 u s1}),  r_ij = (s_i - s_j)/(s_i + s_j).
    """
    r_mf = (sigma_muscle - sigma_fat) / (sigma_muscle + sigma_fat)
    r_fs = (sigma_fat - sigma_skin) / (sigma_fat + sigma_skin)
    e_s = np.exp(-2.0 * u * s1)
    r_fsk = (r_fs + e_s) / (1.0 + r_fs * e_s)
    e_f = np.exp(-2.0 * u * d2) * r_fsk
    return (r_mf + e_f) / (1.0 + r_mf * e_f)


def _bessel_scaled(n_max, x):
    """ive(n, x), kve(n, x) for n = 0..n_max + 1 (leading axis), x any shape."""
    orders = np.arange(n_max + 2).reshape((-1,) + (1,) * np.ndim(x))
    return special.ive(orders, x), special.kve(orders, x)


def cylinder_factors(n_max, x, sigma_blood, sigma_muscle):
    """Per order n = 0..n_max (leading axis): C_n(x), (sigma_b - sigma_m) C_n, C_n - 1,
    and the scaled Bessel values ive_n, ive_n' (derivative), kve_n.

    ``sigma_blood`` may be ``np.inf`` (perfect conductor)."""
    iv, kv = _bessel_scaled(n_max, x)
    ivm = np.concatenate([iv[1:2], iv[:-2]])       # I_{n-1}: I_{-1} = I_1
    kvm = np.concatenate([kv[1:2], kv[:-2]])
    ip = 0.5 * (ivm[: n_max + 1] + iv[1: n_max + 2])
    kp = 0.5 * (kvm[: n_max + 1] + kv[1: n_max + 2])     # -K_n' (scaled)
    i_n, k_n = iv[: n_max + 1], kv[: n_max + 1]
    sb = np.asarray(sigma_blood, float)
    sm = np.asarray(sigma_muscle, float)
    ipk, ikp = ip * k_n, i_n * kp
    with np.errstate(invalid="ignore", divide="ignore"):
        finite = np.isfinite(sb)
        sbf = np.where(finite, sb, 0.0)
        den = np.where(finite, sbf * ipk + sm * ikp, ipk)          # per sigma_b if infinite
        c = np.where(finite, sm / (x * den), 0.0)
        dc = np.where(finite, (sbf - sm) * sm / (x * den), sm / (x * ipk))
        cm1 = np.where(finite, -(sbf - sm) * ipk / den, -1.0)
    return c, dc, cm1, i_n, ip, k_n


def _t_rule(c, n_max, nodes, decades):
    """Gauss-Legendre rule in t on [-T, T] with e^{-c (cosh T - 1) + n_max T} = e^{-decades}."""
    x, w = gauss_legendre(nodes)
    c = np.asarray(c, float)
    upper = np.arccosh(1.0 + decades / c)
    for _ in range(4):
        upper = np.arccosh(1.0 + (decades + n_max * upper) / c)
    t = upper[..., None] * x
    return t, upper[..., None] * w


def incident_modes(kappa, g1, g2, s1, d2, h, d, n_max, settings=DEFAULT_ARTERY):
    """a_n(kappa) for n = -n_max..n_max (last axis), ``kappa`` (R, K), parameters (R,)."""
    col = lambda v: np.asarray(v, float)[:, None, None]
    rho0 = np.hypot(h, d)
    phi = -np.arctan2(d, h)
    t, w = _t_rule(kappa * rho0[:, None], n_max, settings.t_nodes, settings.t_decades)
    u = kappa[..., None] * np.cosh(t - 1j * col(phi))
    f = w * np.exp(-kappa[..., None] * col(rho0) * np.cosh(t)) \
        * transmission_kernel(u, col(g1), col(g2), col(s1), col(d2))
    orders = np.arange(-n_max, n_max + 1)
    expo = np.exp(t[..., None] * orders)                        # (R, K, T, M)
    a = np.einsum("rkt,rktm->rkm", f, expo)
    return a * (1j ** orders) * np.exp(-1j * orders * phi[:, None, None])


def image_sums(kappa, sigma_skin, sigma_fat, sigma_muscle, s1, d2, gap, n_max,
               settings=DEFAULT_ARTERY):
    """S_N(kappa) for N = 0..n_max (last axis); ``gap`` = Dm, the centre's height above the
    muscle's top."""
    col = lambda v: np.asarray(v, float)[:, None, None]
    c = 2.0 * kappa * gap[:, None]
    t, w = _t_rule(c, n_max, settings.s_nodes, settings.t_decades)
    t, w = np.abs(t), 0.5 * w                                   # even integrand
    u = kappa[..., None] * np.cosh(t)
    f = w * stack_reflection(u, col(sigma_skin), col(sigma_fat), col(sigma_muscle),
                             col(s1), col(d2)) * np.exp(-c[..., None] * np.cosh(t))
    return np.einsum("rkt,rktn->rkn", f, np.cosh(t[..., None] * np.arange(n_max + 1)))


def k_rule(scale, ratio, settings=DEFAULT_ARTERY):
    """Gauss-Legendre nodes in kappa for rows with decay scale ``scale`` (integrand
    ~ e^{-kappa scale}); oscillation phase capped for distances up to ``ratio`` * scale."""
    cap = settings.k_panel_phase / ratio
    edges = list(settings.k_near_edges)
    while edges[-1] < settings.k_xmax:
        width = min(cap, settings.k_panel_width * (1.0 + settings.k_panel_growth * edges[-1]))
        edges.append(min(edges[-1] + width, settings.k_xmax))
    x, wx = composite_rule(np.asarray(edges), settings.k_nodes)
    return x[None, :] / scale[:, None], wx[None, :] / scale[:, None]


# ---------------------------------------------------------------------------------------
# the artery's effect
# ---------------------------------------------------------------------------------------

def _rows_effect(v, settings, sigma_override=None, interaction=True):
    """dZ for flat parameter dict ``v`` (arrays (R,)), rows with a > 0."""
    n_max = settings.modes
    g1, g2 = reflection_coefficients(v["sigma_skin"], v["sigma_fat"], v["sigma_muscle"])
    s1, d2, h, d, a = (v[k] for k in ("skin_thickness", "fat_thickness", "artery_depth",
                                      "artery_offset", "artery_radius"))
    sb = v["sigma_blood"] if sigma_override is None else sigma_override
    sm = v["sigma_muscle"]
    rho0 = np.hypot(h, d)
    L = v["e1"] + 0.5 * v["e2"]
    scale = 2.0 * (rho0 - a)
    kappa, wk = k_rule(scale, float(np.max((v["e1"] + v["e2"]) / scale)), settings)
    gap = h - s1 - d2
    a_n = incident_modes(kappa, g1, g2, s1, d2, h, d, n_max, settings)       # (R, K, M)
    x = kappa * a[:, None]
    c, dc, cm1, i_n, ip, k_n = cylinder_factors(n_max, x, sb[:, None], sm[:, None])
    idx = np.abs(np.arange(-n_max, n_max + 1))
    # scaled amplitudes: a_n I_n(x) = a_n ive_n e^{x}
    ex = np.exp(x)
    ahat = a_n * np.moveaxis(i_n[idx], 0, -1) * ex[..., None]
    if interaction:
        s_n = image_sums(kappa, v["sigma_skin"], v["sigma_fat"], sm, s1, d2, gap, 2 * n_max,
                         settings)                                           # (R, K, 2M-1)
        orders = np.arange(-n_max, n_max + 1)
        nm = np.abs(orders[:, None] + orders[None, :])
        phase = (1j ** orders)[:, None] * ((-1j) ** orders)[None, :]          # i^m (-i)^n
        # R_hat_mn = I_m(x) R_mn / K_n(x) = e^{2x} ive_m S_{n+m} / kve_n (row m, column n)
        scale_mn = (np.moveaxis(i_n[idx], 0, -1)[..., :, None]
                    / np.moveaxis(k_n[idx], 0, -1)[..., None, :])
        rhat = phase * s_n[..., nm] * (np.exp(2 * x))[..., None, None] * scale_mn
        tcoef = np.moveaxis(cm1[idx], 0, -1)                                 # (R, K, M)
        mat = np.eye(2 * n_max + 1) - rhat * tcoef[..., None, :]
        atot = np.linalg.solve(mat, ahat[..., None])[..., 0]
    else:
        atot = ahat
    # sum_n C_n atot_n a_{-n} kappa I_n I_n' = sum_n C_n atot_hat_n ahat_{-n} kappa I_n'/I_n
    ratio = np.moveaxis((ip / i_n)[idx], 0, -1)
    dcn = np.moveaxis(dc[idx], 0, -1)
    modal = np.sum(dcn * atot * ahat[..., ::-1] * ratio, axis=-1) * kappa
    integrand = modal * np.sin(kappa * L[:, None]) * np.sin(kappa * 0.5 * v["e2"][:, None])
    cc = (1 + g1) * (1 + g2) / (2 * np.pi * v["sigma_skin"])
    return -8.0 * cc ** 2 * a * np.sum(wk * integrand.real, axis=1)


def artery_effect(params: LayeredWrist | None = None, *, settings: ArterySettings = DEFAULT_ARTERY,
                  interaction: bool = True, **overrides):
    """The artery's effect dZ = Z - Z(sigma_blood = sigma_muscle) (ohm), corrected model.

    Same API and broadcasting as ``analytic.layered.tetrapolar_impedance``.
    ``interaction=False`` drops the cylinder's interaction with the layers (step 4).
    """
    params = params or LayeredWrist.nominal()
    if overrides:
        params = params.replace(**overrides)
    flat = params.flat()
    out = np.zeros(flat["e1"].size)
    rows = np.flatnonzero(flat["artery_radius"] > 0)
    step = settings.chunk_rows
    for s in range(0, rows.size, step):
        r = rows[s:s + step]
        out[r] = _rows_effect({k: val[r] for k, val in flat.items()}, settings,
                              interaction=interaction)
    out = out.reshape(params.shape)
    return float(out) if out.ndim == 0 else out


def saturated_effect(params: LayeredWrist | None = None, *,
                     settings: ArterySettings = DEFAULT_ARTERY, **overrides):
    """dZ of a perfectly conducting artery (sigma_b -> inf), the bound of the saturation."""
    params = params or LayeredWrist.nominal()
    if overrides:
        params = params.replace(**overrides)
    flat = params.flat()
    out = np.zeros(flat["e1"].size)
    rows = np.flatnonzero(flat["artery_radius"] > 0)
    if rows.size:
        v = {k: val[rows] for k, val in flat.items()}
        out[rows] = _rows_effect(v, settings, sigma_override=np.full(rows.size, np.inf))
    out = out.reshape(params.shape)
    return float(out) if out.ndim == 0 else out


def layered_impedance(params: LayeredWrist):
    """Z without the artery (ohm), the exact layered Hankel transform of analytic.layered."""
    flat = params.flat()
    g1, g2 = reflection_coefficients(flat["sigma_skin"], flat["sigma_fat"], flat["sigma_muscle"])
    rho = np.column_stack([flat["e1"], flat["e1"] + flat["e2"]])
    phi = primary_unit_potential(flat["sigma_skin"], g1, g2, flat["skin_thickness"],
                                 flat["fat_thickness"], rho)
    out = (2.0 * (phi[:, 0] - phi[:, 1])).reshape(params.shape)
    return float(out) if out.ndim == 0 else out


def tetrapolar_impedance(params: LayeredWrist | None = None, *,
                         settings: ArterySettings = DEFAULT_ARTERY, **overrides):
    """Z = layered Z + corrected artery effect (ohm); API of analytic.layered's."""
    params = params or LayeredWrist.nominal()
    if overrides:
        params = params.replace(**overrides)
    return layered_impedance(params) + artery_effect(params, settings=settings)
