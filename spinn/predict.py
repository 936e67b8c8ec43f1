"""A trained sPINN from its folder (`load_model`) and its predictions (`predict`): BP beats
and, on request, the flow fields on a grid."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import torch

from .data import normalise_signals, signal_input
from .model import SPINN
from .physics import Scales


def load_model(model_dir, device="cpu") -> tuple[SPINN, dict]:
    """The model in ``model_dir`` (model.pt, model.json) on ``device`` and its metadata."""
    d = Path(model_dir)
    if not (d / "model.json").is_file() or not (d / "model.pt").is_file():
        raise ValueError(f"model_dir = {str(d)!r} has no model.json / model.pt")
    meta = json.loads((d / "model.json").read_text())
    s = meta["sizes"]
    opts = dict(s["options"])
    hidden, layers = opts.pop("hidden"), opts.pop("layers")
    model = SPINN(s["n_samples"], s["n_aug"], s["encoding"], hidden, layers, **opts)
    state = torch.load(d / "model.pt", map_location=device, weights_only=True)
    dtype = next(iter(state.values())).dtype
    model = model.to(device=device, dtype=dtype)
    model.load_state_dict(state)
    model.eval()
    return model, meta


def predict(model: SPINN, meta: dict, split, fields_at: dict | None = None,
            chunk: int = 256) -> dict:
    """BP beats (``"bp"``, (n, L) Pa) of ``split`` from the sPINN's inlet pressure; with
    ``fields_at = {"r_over_a", "z", "n_t"}`` also ``u_z``, ``u_r`` (n, n_r, n_z, n_t) m/s
    and ``p`` (n, n_r, n_z, n_t) Pa at radii r_over_a x the beat's mean radius (inflated by
    the *predicted* mean pressure, the forward model's law), z (m) downstream of the BP
    location, and n_t uniform times over the beat (as `reference_fields`)."""
    p0 = next(model.parameters())
    dev, dt = p0.device, p0.dtype
    sc = Scales.from_json(meta["physics"])
    norm = meta["normalisation"]
    n = split.n
    res = normalise_signals(signal_input(split, norm.get("signals", ["resistance"])),
                            norm.get("signal_scales", [norm["resistance_scale"]]))
    out = {"bp": np.empty((n, model.n_samples))}
    with torch.no_grad():
        for i in range(0, n, chunk):
            r = torch.as_tensor(res[i:i + chunk], dtype=dt, device=dev)
            y = torch.as_tensor(split.aug[i:i + chunk], dtype=dt, device=dev)
            out["bp"][i:i + chunk] = model.bp(model.encode(r, y)).double().cpu().numpy()
    out["bp"] = out["bp"] * norm["bp_scale"] + norm["bp_mean"]
    if fields_at is None:
        return out
    from analytic.hemodynamics import HemodynamicParameters
    from analytic.hemodynamics.tube import inflated_radius
    hp = HemodynamicParameters()
    x = np.asarray(fields_at["r_over_a"], float)
    z = np.asarray(fields_at["z"], float)
    n_t = int(fields_at["n_t"])
    a = inflated_radius(hp.radial_radius, out["bp"].mean(axis=1), hp.reference_mean_pressure,
                        hp.wall_thickness_ratio, hp.young_modulus, hp.poisson_ratio)
    shape = (n, x.size, z.size, n_t)
    fr = (x[None, :, None, None] * (a / sc.a_bar)[:, None, None, None]) * np.ones(shape)
    fz = (z[None, None, :, None] / sc.a_bar) * np.ones(shape)
    ft = (2 * np.pi * np.arange(n_t) / n_t)[None, None, None, :] * np.ones(shape)
    for k in ("p", "u_z", "u_r"):
        out[k] = np.empty(shape)
    per = x.size * z.size * n_t
    with torch.no_grad():
        for i in range(n):
            r = torch.as_tensor(res[i:i + 1], dtype=dt, device=dev)
            y = torch.as_tensor(split.aug[i:i + 1], dtype=dt, device=dev)
            tag = model.encode(r, y)
            one = torch.zeros(per, dtype=torch.long, device=dev)
            f = lambda v: torch.as_tensor(v[i].ravel(), dtype=dt, device=dev)  # noqa: E731
            p, uz, ur = model.fields(f(fr), f(fz), f(ft), tag, one)
            out["p"][i] = sc.p_si(p.double().cpu().numpy()).reshape(shape[1:])
            out["u_z"][i] = (uz.double().cpu().numpy() * sc.velocity).reshape(shape[1:])
            out["u_r"][i] = (ur.double().cpu().numpy() * sc.velocity).reshape(shape[1:])
    return out
