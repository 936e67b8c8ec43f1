"""Reference fields of the forward model for sPINN beats (Supp. Disc. 7.4, 40f-i).

The paper's synthetic set-up (7.1.2; `analytic.batch_forward.BatchForward` with
``bp_location="local"``): a single elastic radial artery with a no-reflection outlet, the
BP beat given where the resistance is measured.  Each harmonic B_n of the beat travels as
the forward wave B_n e^{-i K_n z} of `analytic.hemodynamics.tube_modes` (z: distance
downstream of the BP location, m); the velocity profiles are the tube's per-harmonic fields
(eq. 9a-9b) and the steady part is Poiseuille flow with the mean wall shear stress, the
pressure falling by k_s = -2 tau_0 / a per metre (Supp. Disc. 4.3).  The mean pressure B0
inflates the radius a (`inflated_radius`).  These are the fields `RadialPulseModel.run`
reports at its ``location`` (tests/test_spinn_physics.py checks it), for any z and any
number of times.
"""
from __future__ import annotations

import numpy as np

from analytic.batch_forward import hemodynamic_rows
from analytic.hemodynamics.pulse import pressure_harmonics
from analytic.hemodynamics.tube import inflated_radius, poiseuille_pressure_gradient, tube_modes


def _as_1d(name: str, value, low: float | None = None, high: float | None = None):
    v = np.atleast_1d(np.asarray(value, dtype=float))
    if v.ndim != 1 or v.size == 0 or not np.all(np.isfinite(v)):
        raise ValueError(f"{name} must be a non-empty 1-D array of finite values")
    if (low is not None and v.min() < low) or (high is not None and v.max() > high):
        raise ValueError(f"{name} = {v.min():g}..{v.max():g} is outside the allowed range "
                         f"[{low if low is not None else '-inf'}, "
                         f"{high if high is not None else 'inf'}]")
    return v


def reference_fields(bp, period, r_over_a, z, n_t, hemodynamics=None, a_bar=None,
                     n_harmonics: int = 50, chunk: int = 256) -> dict:
    """The forward model's pressure and velocity for beats ``bp`` (n, L) Pa (one period each
    from its start, given at z = 0) with periods ``period`` (s, scalar or (n,)).

    ``r_over_a``: radii as fractions of each beat's mean (inflated) radius, or of ``a_bar``
    (m) when given; ``z`` (m): distances downstream of the BP location; ``n_t``: uniform
    times t_j = j T / n_t.  ``hemodynamics``: `HemodynamicParameters` field -> scalar or (n,)
    array (unnamed fields nominal).  Returns SI arrays: ``p`` (n, n_z, n_t) Pa (radially
    constant), ``u_z``, ``u_r`` (n, n_r, n_z, n_t) m/s, ``t`` (n, n_t) s, ``r`` (n, n_r) m,
    ``z`` (n_z,) m, ``mean_radius`` (n,) m.
    """
    bp = np.asarray(bp, dtype=float)
    if bp.ndim == 1:
        bp = bp[None]
    if bp.ndim != 2 or bp.shape[1] < 4:
        raise ValueError(f"bp has shape {np.shape(bp)}; allowed: (n_beats, n_samples >= 4)")
    n, ns = bp.shape
    period = np.broadcast_to(np.asarray(period, dtype=float), (n,)).astype(float)
    if not np.all(np.isfinite(period) & (period > 0)):
        raise ValueError(f"period = {period.min():g} s is outside the allowed range (0, inf)")
    x = _as_1d("r_over_a", r_over_a, 0.0, 2.0)
    z = _as_1d("z", z)
    if isinstance(n_t, bool) or not isinstance(n_t, (int, np.integer)) or n_t < 1:
        raise ValueError(f"n_t = {n_t!r} is outside the allowed range: integer >= 1")
    if a_bar is not None and not (np.isfinite(a_bar) and a_bar > 0):
        raise ValueError(f"a_bar = {a_bar!r} is outside the allowed range (0, inf) m")
    h = hemodynamic_rows(n, hemodynamics)
    nh = min(int(n_harmonics), (ns - 1) // 2)
    b0, harm = pressure_harmonics(bp, nh)                     # (n,), (n, nh)
    a = inflated_radius(h["radial_radius_base"] * h["radial_length_scaling"], b0,
                        h["reference_mean_pressure"], h["wall_thickness_ratio"],
                        h["young_modulus"], h["poisson_ratio"])
    ks = poiseuille_pressure_gradient(h["mean_wall_shear_stress"], a)
    phase = np.arange(n_t) / n_t
    osc = np.exp(2j * np.pi * np.arange(1, nh + 1)[:, None] * phase[None, :])   # (nh, nt)
    out = {"p": np.empty((n, z.size, n_t)), "u_z": np.empty((n, x.size, z.size, n_t)),
           "u_r": np.empty((n, x.size, z.size, n_t)), "t": period[:, None] * phase[None],
           "r": (x[None, :] * (a[:, None] if a_bar is None else a_bar)) * np.ones((n, 1)),
           "z": z, "mean_radius": a}
    for s0 in range(0, n, chunk):
        sl = slice(s0, min(s0 + chunk, n))
        c3 = lambda v: v[sl, None, None]                                    # noqa: E731
        w = (2 * np.pi / period[sl])[:, None, None] * np.arange(1, nh + 1)[None, None, :]
        modes = tube_modes(w, c3(a), c3(h["wall_thickness_ratio"] * a), c3(h["young_modulus"]),
                           c3(h["poisson_ratio"]), c3(h["blood_density"]),
                           c3(h["wall_density"]), c3(h["blood_viscosity"]))
        r = out["r"][sl]                                                    # (m, nr)
        B = harm[sl, None, :] * np.exp(-1j * modes.K * z[None, :, None])    # (m, nz, nh)
        uz_h = modes.axial_velocity(r)                                      # (m, nr, nh)
        ur_h = modes.radial_velocity(r)
        # real field = mean + 2 Re sum_n c_n e^{i n w t} (c_n: one-sided FFT / ns)
        out["p"][sl] = (b0[sl, None] + ks[sl, None] * z[None, :])[..., None] + 2 * np.real(
            B @ osc)
        mean_uz = (h["mean_wall_shear_stress"][sl, None] * (a[sl, None] ** 2 - r ** 2)
                   / (2 * a[sl, None] * h["blood_viscosity"][sl, None]))       # (m, nr)
        out["u_z"][sl] = mean_uz[:, :, None, None] + 2 * np.real(
            (uz_h[:, :, None, :] * B[:, None]) @ osc)
        out["u_r"][sl] = 2 * np.real((ur_h[:, :, None, :] * B[:, None]) @ osc)
    return out
