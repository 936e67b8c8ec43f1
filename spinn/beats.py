"""Training beats on the device: normalised inputs, BP, alpha^2 and the forward model's
reference fields as non-dimensional tables (built once per split, vectorised), with the
wall-velocity series that the "sliding" and "forward" wall conditions read."""
from __future__ import annotations

import numpy as np
import torch

from .fields import reference_fields
from .physics import Grid, Scales


class Beats:
    """One split on the device: normalised inputs, BP, alpha^2, systole/diastole indices and
    (for the physics phases) non-dimensional reference tables."""

    def __init__(self, split, data, scales: Scales, grid: Grid, dtype, device, tables: bool,
                 wall_tables: bool = False):
        f = lambda x: torch.as_tensor(np.asarray(x), dtype=dtype, device=device)  # noqa: E731
        self.n = split.n
        self.res = f(data.encoder_input(split))           # (n, L), or (n, C, L) channels
        self.aug = f(split.aug)
        self.bp = f(data.normalise_bp(split.bp))
        self.alpha2 = f(scales.alpha2(np.asarray(split.period, float)))
        self.t_sys = torch.as_tensor(split.bp.argmax(axis=1), device=device)
        self.t_dia = torch.as_tensor(split.bp.argmin(axis=1), device=device)
        self.split = split
        if tables and self.n:
            hemo = getattr(split, "hemodynamics", None) or None
            a, L = scales.a_bar, split.bp.shape[1]
            zd = np.array([0.0, grid.z_length * a])
            ref = reference_fields(split.bp, split.period, grid.r.numpy(), zd, L,
                                   hemodynamics=hemo, a_bar=a)
            self.data_p = f(scales.p_nd(ref["p"]))                        # (n, 2, L)
            self.data_uz = f(ref["u_z"] / scales.velocity)                # (n, nr, 2, L)
            self.ur_sd = float(np.std(ref["u_r"]) / scales.velocity)
            ic = reference_fields(split.bp, split.period, grid.r.numpy(), grid.z.numpy() * a,
                                  1, hemodynamics=hemo, a_bar=a)
            self.ic_p = f(scales.p_nd(ic["p"][..., 0]))                   # (n, nz)
            self.ic_uz = f(ic["u_z"][..., 0] / scales.velocity)           # (n, nr, nz)
            if wall_tables:         # the fluid on each beat's mean radius: the wall's velocity
                wall = reference_fields(split.bp, split.period, [1.0], zd, L,
                                        hemodynamics=hemo)
                self.wall_uz = wall_series(f(wall["u_z"][:, 0] / scales.velocity))
                self.wall_ur = wall_series(f(wall["u_r"][:, 0] / scales.velocity))


def wall_series(samples):
    """Wall-velocity samples (n, 2, L) at the inlet and the outlet at L uniform times ->
    the coefficients (n, 2, L // 2 + 1) of their trigonometric interpolant (`wall_velocity`),
    computed once per training split."""
    n_t = samples.shape[-1]
    c = torch.fft.rfft(samples, dim=-1) / n_t
    c[..., 1:(n_t + 1) // 2] *= 2               # both signs of k but for k = 0 and Nyquist
    return c


def wall_velocity(series, beat, z, t, z_length: float):
    """A component of the forward model's wall velocity at non-dimensional (z, t) (N,) of
    beats ``beat`` (N,) from its `wall_series` (n, 2, K + 1): trigonometric in t (exact for
    the forward model's harmonics), linear in z (the domain, a few mm, is a small fraction
    of the pulse wavelengths, metres to decimetres)."""
    c = series[beat]                                               # (N, 2, K + 1)
    kt = t.detach()[:, None] * torch.arange(c.shape[-1], dtype=t.dtype, device=t.device)
    y = (c.real * torch.cos(kt)[:, None, :] - c.imag * torch.sin(kt)[:, None, :]).sum(dim=-1)
    wz = (z.detach() / z_length).clamp(0.0, 1.0)
    return y[:, 0] * (1 - wz) + y[:, 1] * wz


def velocity_scale(split, grid: Grid, a_bar: float) -> float:
    """RMS axial velocity (m/s) of the forward model over (up to 256) training beats."""
    sub = split.take(np.arange(min(split.n, 256)))
    ref = reference_fields(sub.bp, sub.period, grid.r.numpy(), [0.0], sub.bp.shape[1],
                           hemodynamics=getattr(sub, "hemodynamics", None) or None, a_bar=a_bar)
    return float(np.sqrt(np.mean(ref["u_z"] ** 2)))
