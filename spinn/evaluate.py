"""Evaluation of a trained sPINN and its baselines (Supp. Disc. 8.3, Supp. Table 11).

Metrics on whole predicted BP beats (``bp_metrics``), in mmHg: SBP = maximum and DBP =
minimum of each beat; ``*_r2`` the coefficient of determination 1 - SS_res / SS_tot of the
SBP (DBP) values (as ``sklearn.metrics.r2_score``); ``*_mae`` the mean absolute error and
``*_sd`` the sd of the absolute errors (the paper's "MAE +- SD": its Group 1 numbers, MAE
7.24 +- 6.98 with limits of agreement +-16.6, fit the sd of |e|, not of e); ``*_rmse``;
Bland-Altman ``*_me`` (mean error, predicted - reference) and ``*_loa`` (me +- 1.96 sd of the
signed errors); waveform ``armse`` / ``amae`` (RMS / mean absolute error over all samples of
all beats).  ``velocity_rmse_cm_s``: RMS difference of the sPINN's axial velocity and the
forward model's (`spinn.fields.reference_fields`) on a fixed (r, z, t) grid over every beat
of the split (or evenly spaced ones), also per source (real, generator) in ``info``.

`evaluate` rebuilds the model's splits from the dataset file (same data options and seed,
from ``model.json``), predicts the test split, the test-exclusive subjects and, when the
data options hold anatomies out, the test-exclusive anatomies (block ``test_anatomies``)
with the sPINN
(`spinn.predict.predict`), the encoder + AF network of phase 1 and the scikit-learn baselines
(`spinn.baselines`, fitted here on the training split), writes ``metrics.json`` and the
Bland-Altman, error-histogram and velocity-profile figures.
"""
from __future__ import annotations

import json
import math
import time
from pathlib import Path

import numpy as np

from analytic.units import MMHG

from .data import BeatSplit, SpinnData, check_data_paths, load_external_split, load_spinn_data

#: the keys every model's block of metrics.json has (issue 8)
METRIC_KEYS = ("sbp_r2", "dbp_r2", "sbp_mae", "sbp_sd", "dbp_mae", "dbp_sd",
               "velocity_rmse_cm_s")
#: the fixed velocity grid: radii as fractions of the mean radius, times per period
VELOCITY_R_OVER_A = tuple(np.linspace(0.0, 0.9, 7).round(6).tolist())
VELOCITY_N_T = 16
#: prefix of the external test sets' split names inside `evaluate`
EXTERNAL = "external:"


def _finite(x) -> float | None:
    x = float(x)
    return x if math.isfinite(x) else None


def r2_score(ref, pred) -> float:
    """Coefficient of determination 1 - sum (ref - pred)^2 / sum (ref - mean ref)^2."""
    ref, pred = np.asarray(ref, float), np.asarray(pred, float)
    ss_tot = np.sum((ref - ref.mean()) ** 2)
    if ref.size < 2 or ss_tot == 0:
        return float("nan")
    return float(1.0 - np.sum((ref - pred) ** 2) / ss_tot)


def value_metrics(ref, pred, prefix: str) -> dict:
    """r2, MAE, sd of |e|, RMSE, mean error and limits of agreement of values in mmHg."""
    ref, pred = np.asarray(ref, float), np.asarray(pred, float)
    if ref.shape != pred.shape:
        raise ValueError(f"pred has shape {pred.shape}, ref {ref.shape}; they must match")
    if ref.size == 0:
        nan = float("nan")
        return {f"{prefix}_{k}": nan for k in ("r2", "mae", "sd", "rmse", "me")} | {
            f"{prefix}_loa": [nan, nan]}
    e = pred - ref
    sd_e = e.std(ddof=1) if e.size > 1 else 0.0
    return {f"{prefix}_r2": r2_score(ref, pred), f"{prefix}_mae": float(np.abs(e).mean()),
            f"{prefix}_sd": float(np.abs(e).std(ddof=1)) if e.size > 1 else 0.0,
            f"{prefix}_rmse": float(np.sqrt(np.mean(e ** 2))), f"{prefix}_me": float(e.mean()),
            f"{prefix}_loa": [float(e.mean() - 1.96 * sd_e), float(e.mean() + 1.96 * sd_e)]}


def bp_metrics(pred_bp, ref_bp) -> dict:
    """Metrics (mmHg) of predicted vs reference BP beats (n, L) given in Pa (see module)."""
    pred, ref = np.asarray(pred_bp, float) / MMHG, np.asarray(ref_bp, float) / MMHG
    if pred.shape != ref.shape or pred.ndim != 2:
        raise ValueError(f"pred_bp has shape {pred.shape}, ref_bp {ref.shape}; allowed: the "
                         "same (n_beats, n_samples)")
    out = {"n": int(ref.shape[0])}
    out |= value_metrics(ref.max(axis=1), pred.max(axis=1), "sbp")
    out |= value_metrics(ref.min(axis=1), pred.min(axis=1), "dbp")
    e = pred - ref
    out["armse"] = float(np.sqrt(np.mean(e ** 2))) if e.size else float("nan")
    out["amae"] = float(np.abs(e).mean()) if e.size else float("nan")
    return out


def velocity_rmse_cm_s(pred_uz, ref_uz) -> float:
    """RMS of predicted - reference axial velocity (m/s arrays of equal size), in cm/s."""
    pred, ref = np.asarray(pred_uz, float), np.asarray(ref_uz, float)
    if pred.size != ref.size or pred.size == 0:
        raise ValueError(f"pred_uz has {pred.size} values, ref_uz {ref.size}; they must match")
    return float(100.0 * np.sqrt(np.mean((pred.reshape(ref.shape) - ref) ** 2)))


def clean(d):
    """JSON-safe copy: NaN / inf -> None, numpy scalars -> Python."""
    if isinstance(d, dict):
        return {str(k): clean(v) for k, v in d.items()}
    if isinstance(d, (list, tuple)):
        return [clean(v) for v in d]
    if isinstance(d, (float, np.floating)):
        return _finite(d)
    if isinstance(d, np.integer):
        return int(d)
    return d


# -- figures ---------------------------------------------------------------------------------

def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _save(fig, path: Path) -> Path:
    from studies.io import write_atomically
    write_atomically(path, lambda tmp: fig.savefig(tmp, format="png", dpi=110))
    _plt().close(fig)
    return path


def _groups(groups) -> list[tuple[str, dict, np.ndarray]]:
    """[(label, {model: pred (n, L) Pa}, ref (n, L) Pa)] with beats, in mmHg."""
    out = []
    for label, (preds, ref) in groups.items():
        ref = np.asarray(ref, float) / MMHG
        if ref.shape[0]:
            out.append((label, {n: np.asarray(p, float) / MMHG for n, p in preds.items()},
                        ref))
    if not out:
        raise ValueError("groups have no beats; nothing to plot")
    return out


def _bland_altman_panel(ax, a, b, label: str, head: str) -> None:
    """Predicted ``a`` - reference ``b`` (mmHg) against their mean, with the mean error and
    the 95 % limits of agreement (in the title too)."""
    diff, mean = a - b, 0.5 * (a + b)
    ax.scatter(mean, diff, s=8 if diff.size < 500 else 3, alpha=0.6, lw=0, color="tab:blue")
    if diff.size > 1:
        me, sd = diff.mean(), diff.std(ddof=1)
        for y, ls in ((me, "-"), (me - 1.96 * sd, "--"), (me + 1.96 * sd, "--")):
            ax.axhline(y, color="k", ls=ls, lw=0.8)
        head += f"\nME {me:.2f}, LOA [{me - 1.96 * sd:.2f}, {me + 1.96 * sd:.2f}] mmHg"
    ax.set_title(head, fontsize=7)
    ax.set_xlabel(f"mean of predicted and reference {label} (mmHg)", fontsize=7)
    ax.set_ylabel("predicted - reference (mmHg)", fontsize=7)


def bland_altman_figure(groups: dict, path, title: str = "") -> Path:
    """Bland-Altman plots of predicted vs reference beats: ``groups`` maps a label (e.g.
    "test split") to (``{model: pred}``, ``ref``), beats (n, L) in Pa; rows: models,
    columns: SBP and DBP of each group; difference against mean with the mean error (solid)
    and 95 % limits of agreement (dashed)."""
    plt = _plt()
    gs = _groups(groups)
    models = list(gs[0][1])
    fig, axes = plt.subplots(len(models), 2 * len(gs), figsize=(4.6 * 2 * len(gs),
                                                                2.5 * len(models)),
                             squeeze=False)
    for g, (glabel, preds, ref) in enumerate(gs):
        for i, name in enumerate(models):
            for j, (label, f) in enumerate((("SBP", np.max), ("DBP", np.min))):
                ax = axes[i, 2 * g + j]
                _bland_altman_panel(ax, f(preds[name], axis=1), f(ref, axis=1), label,
                                    f"{glabel}: {name} {label}")
                ax.tick_params(labelsize=6)
                ax.ticklabel_format(useOffset=False)
    if title:
        fig.suptitle(title, fontsize=9)
    fig.subplots_adjust(left=0.07, right=0.98, bottom=0.1 / len(models) + 0.02,
                        top=1 - 0.12 / len(models) - 0.02, wspace=0.3, hspace=0.6)
    return _save(fig, Path(path))


def prediction_figure(groups: dict, path, model: str = "spinn", title: str = "") -> Path:
    """One model's predicted against reference SBP and DBP (with r2, MAE +- SD and the
    identity line) and their Bland-Altman plots: one row per group of ``groups`` (as
    `bland_altman_figure`), four columns."""
    plt = _plt()
    gs = _groups(groups)
    fig, axes = plt.subplots(len(gs), 4, figsize=(17, 3.4 * len(gs)), squeeze=False)
    for g, (glabel, preds, ref) in enumerate(gs):
        for j, (label, f) in enumerate((("SBP", np.max), ("DBP", np.min))):
            a, b = f(preds[model], axis=1), f(ref, axis=1)
            ax = axes[g, j]
            ax.scatter(b, a, s=6 if a.size < 500 else 2, alpha=0.5, lw=0, color="tab:blue")
            lo, hi = float(min(a.min(), b.min())), float(max(a.max(), b.max()))
            ax.plot([lo, hi], [lo, hi], color="k", lw=0.8)
            e = np.abs(a - b)
            ax.set_title(f"{glabel}: {model} {label} ({a.size} beats)\nr2 {r2_score(b, a):.3f},"
                         f" MAE {e.mean():.2f} +- {e.std():.2f} mmHg", fontsize=7)
            ax.set_xlabel(f"reference {label} (mmHg)", fontsize=7)
            ax.set_ylabel(f"predicted {label} (mmHg)", fontsize=7)
            _bland_altman_panel(axes[g, 2 + j], a, b, label,
                                f"{glabel}: {model} {label}, Bland-Altman")
        for ax in axes[g]:
            ax.tick_params(labelsize=6)
    if title:
        fig.suptitle(title, fontsize=9)
    fig.subplots_adjust(left=0.05, right=0.99, bottom=0.12 / len(gs) + 0.02,
                        top=1 - 0.22 / len(gs) - 0.02, wspace=0.28, hspace=0.6)
    return _save(fig, Path(path))


def error_histogram_figure(groups: dict, path, title: str = "") -> Path:
    """Histograms of SBP and DBP errors (predicted - reference, mmHg), one outline per model;
    one row per group (see `bland_altman_figure`)."""
    plt = _plt()
    gs = _groups(groups)
    fig, axes = plt.subplots(len(gs), 2, figsize=(10, 3.3 * len(gs)), squeeze=False)
    for g, (glabel, preds, ref) in enumerate(gs):
        for j, (label, f) in enumerate((("SBP", np.max), ("DBP", np.min))):
            ax = axes[g, j]
            e = {n: f(p, axis=1) - f(ref, axis=1) for n, p in preds.items()}
            allv = np.concatenate(list(e.values()))
            lim = max(float(np.percentile(np.abs(allv), 99)), 0.1)
            bins = np.linspace(-lim, lim, 41)
            for n, v in e.items():
                ax.hist(np.clip(v, -lim, lim), bins=bins, histtype="step", lw=1.4,
                        label=f"{n} (MAE {np.abs(v).mean():.2f})")
            ax.axvline(0, color="k", lw=0.6)
            ax.set_title(f"{glabel} ({ref.shape[0]} beats)", fontsize=8)
            ax.set_xlabel(f"{label} error, predicted - reference (mmHg; clipped at the 99th "
                          "percentile)", fontsize=7)
            ax.set_ylabel("beats", fontsize=7)
            ax.legend(fontsize=7)
            ax.tick_params(labelsize=6)
    if title:
        fig.suptitle(title, fontsize=9)
    fig.subplots_adjust(left=0.07, right=0.98, bottom=0.1 / len(gs) + 0.03,
                        top=0.9 if title else 0.94, wspace=0.2, hspace=0.45)
    return _save(fig, Path(path))


# -- evaluation of a trained model -----------------------------------------------------------

def use_scales(data: SpinnData, scales: dict) -> SpinnData:
    """``data`` with the normalisation constants of a saved model (``scales``): the augmented
    inputs of every split are re-standardised with the saved means and sds."""
    old_m, old_s = np.asarray(data.scales["aug_mean"]), np.asarray(data.scales["aug_sd"])
    new_m, new_s = np.asarray(scales["aug_mean"]), np.asarray(scales["aug_sd"])
    if old_m.shape != new_m.shape:
        raise ValueError(f"the model takes {new_m.size} augmented inputs "
                         f"({scales.get('aug_names')}); the data gives {old_m.size}")
    for s in data.splits().values():
        s.aug = ((s.aug * old_s + old_m) - new_m) / new_s
    if "signal_scales" not in scales:          # a model saved before channels: R only
        scales = {**scales, "signals": ["resistance"],
                  "signal_scales": [scales["resistance_scale"]]}
    data.scales = {**data.scales, **{k: scales[k] for k in
                                     ("resistance_scale", "signals", "signal_scales",
                                      "bp_mean", "bp_scale", "aug_mean", "aug_sd")
                                     if k in scales}}
    return data


def af_predict(model, data: SpinnData, split: BeatSplit) -> np.ndarray:
    """(n, L) Pa: the encoder + adaptive-filter network's BP (``model.bp(code, head="af")``)."""
    import torch

    if split.n == 0:
        return np.empty((0, data.scales["n_samples"]))
    p = next(model.parameters())
    with torch.no_grad():
        r = torch.as_tensor(data.encoder_input(split), dtype=p.dtype, device=p.device)
        y = torch.as_tensor(split.aug, dtype=p.dtype, device=p.device)
        out = model.bp(model.encode(r, y), head="af").cpu().numpy().astype(float)
    return data.denormalise_bp(out)


def velocity_beat_indices(n: int, max_beats: int | None) -> np.ndarray:
    """Beats of an n-beat split on the velocity grid: all (``max_beats`` None or >= n), else
    ``max_beats`` evenly spaced over the split, first and last included.  Why spaced: a
    split is ordered by record, so its first beats are a few records' (the first 64 test
    beats of the acceptance data come from 5 of its 114 subjects)."""
    if max_beats is None or max_beats >= n:
        return np.arange(n)
    if max_beats == 1:
        return np.array([0])
    return np.unique(np.round(np.linspace(0, n - 1, max_beats)).astype(int))


def velocity_grid_fields(model, meta, split: BeatSplit, max_beats: int | None,
                         z: np.ndarray) -> tuple[BeatSplit, dict, dict, np.ndarray]:
    """The beats of ``split`` on the velocity grid (`velocity_beat_indices`), the grid
    (``r_over_a``, ``z`` m, ``n_t``), the sPINN's prediction there (`spinn.predict.predict`:
    ``bp``, ``p``, ``u_z``, ``u_r``) and the forward model's u_z (m/s) for the true beats."""
    from .fields import reference_fields
    from .predict import predict

    sub = split.take(velocity_beat_indices(split.n, max_beats))
    at = {"r_over_a": np.asarray(VELOCITY_R_OVER_A), "z": z, "n_t": VELOCITY_N_T}
    pred = predict(model, meta, sub, fields_at=at)
    ref = reference_fields(sub.bp, sub.period, at["r_over_a"], at["z"], at["n_t"],
                           hemodynamics=sub.hemodynamics or None)
    return sub, at, pred, ref["u_z"]


def generator_beats(split: BeatSplit) -> np.ndarray:
    """(n,) bool: the beats of the synthetic generator (`spinn.data.GENERATOR_SUBJECT`)."""
    from .data import GENERATOR_SUBJECT
    return np.asarray(split.subject) == GENERATOR_SUBJECT


def _velocity(model, meta, split: BeatSplit, max_beats: int | None, z: np.ndarray):
    """(u_z RMSE in cm/s or None, the RMSE of the real and of the generator beats among
    them, the first beat's predicted and reference u_z on the grid)."""
    if split.n == 0:
        return None, {}, None
    sub, _, pred, ref = velocity_grid_fields(model, meta, split, max_beats, z)
    gen = generator_beats(sub)
    by_source = {name: velocity_rmse_cm_s(pred["u_z"][m], ref[m])
                 for name, m in (("real", ~gen), ("generator", gen)) if m.any()}
    by_source["beats"] = int(sub.n)
    return velocity_rmse_cm_s(pred["u_z"], ref), by_source, \
        {"pred": pred["u_z"][0], "ref": ref[0], "z": z}


def velocity_profile_figure(profile: dict, path, title: str = "") -> Path:
    """One beat's axial velocity, sPINN (dashed) against the forward model (solid): top row
    u_z over r / a at four times, bottom row u_z(t) on the axis and at r / a = 0.6, one
    column per axial position; ``profile``: ``pred``, ``ref`` (n_r, n_z, n_t) m/s, ``z`` (m)."""
    plt = _plt()
    pred, ref, z = (np.asarray(profile[k]) for k in ("pred", "ref", "z"))
    x = np.asarray(VELOCITY_R_OVER_A)
    n_t = ref.shape[2]
    t = np.arange(n_t) / n_t
    times = np.unique(np.linspace(0, n_t, 5)[:4].astype(int))
    fig, axes = plt.subplots(2, z.size, figsize=(4.2 * z.size, 6.4), squeeze=False)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for k in range(z.size):
        ax = axes[0, k]
        for c, j in zip(colours, times):
            ax.plot(x, 100 * ref[:, k, j], color=c, label=f"t = {t[j]:.2f} T")
            ax.plot(x, 100 * pred[:, k, j], color=c, ls="--")
        ax.set_title(f"z = {1e3 * z[k]:.2f} mm (solid: forward model, dashed: sPINN)",
                     fontsize=8)
        ax.set_xlabel("r / a")
        ax.set_ylabel("u_z (cm/s)")
        ax.legend(fontsize=7)
        ax = axes[1, k]
        for c, i in zip(colours, (0, int(np.argmin(np.abs(x - 0.6))))):
            ax.plot(t, 100 * ref[i, k], color=c, label=f"r / a = {x[i]:.2f}")
            ax.plot(t, 100 * pred[i, k], color=c, ls="--")
        ax.set_xlabel("t / T")
        ax.set_ylabel("u_z (cm/s)")
        ax.legend(fontsize=7)
    if title:
        fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    return _save(fig, Path(path))


def velocity_z_grid(meta: dict, model) -> np.ndarray:
    """Axial positions (m) of the velocity grid: inlet, middle and outlet of the domain."""
    a_bar = None
    for block in (meta.get("physics") or {}, meta.get("scales") or {}, meta):
        if isinstance(block, dict) and "a_bar" in block:
            a_bar = float(block["a_bar"])
            break
    length = getattr(model, "z_length", None)
    if a_bar is None or length is None:
        return np.array([0.0])
    return np.array([0.0, 0.5, 1.0]) * length * a_bar


def evaluate(model_dir, data_path, out_dir=None, baselines: bool = True,
             velocity_beats: int | None = None, baseline_config: dict | None = None,
             log=print, external: dict | None = None) -> dict:
    """Evaluate the model in ``model_dir`` (written by `spinn.train.train`) on the test split
    and test-exclusive subjects of ``data_path`` (one dataset file or a list); writes
    ``model_dir/metrics.json`` and the figures (in ``out_dir``, default ``model_dir``) and
    returns the metrics.  ``velocity_beats``: beats of each split on the velocity grid (None:
    all; N: N evenly spaced, `velocity_beat_indices`; 0: no velocity metric);
    ``baseline_config``: a config whose ``[baselines]`` table sets the baselines (default:
    that of the model's config, else `spinn.baselines.BASELINE_DEFAULTS`); ``external``:
    {name: dataset file(s)} of test sets built apart from the training data, every beat
    preprocessed with the model's constants (`spinn.data.load_external_split`), reported in
    the block ``external`` (with ``spinn_unseen_beats``: the sPINN on the beats whose source
    beat is not in the training split, `unseen_beats`) and ``external_prediction.png``."""
    from .predict import load_model

    model_dir = Path(model_dir)
    out_dir = Path(out_dir) if out_dir is not None else model_dir
    _check_evaluate_args(model_dir, out_dir, velocity_beats)
    external = check_external(external)
    t0 = time.perf_counter()
    model, meta = load_model(model_dir)
    model.eval()
    saved = meta["scales"]
    data = load_spinn_data(data_path, {"data": saved["data_config"]}, seed=saved["seed"])
    same = all(np.allclose(data.scales[k], saved[k], rtol=1e-9) for k in
               ("resistance_scale", "bp_mean", "bp_scale", "aug_mean", "aug_sd",
                "signal_scales") if k in saved)
    data = use_scales(data, saved)
    splits = {"test": data.test, "test_subjects": data.test_subjects}
    held = data.test_anatomies is not None and data.test_anatomies.n > 0
    if held:
        splits["test_anatomies"] = data.test_anatomies
    info: dict = {"model_dir": str(model_dir), "data": data.source, "same_data": bool(same),
                  "counts": data.scales["counts"], "units": {"bp": "mmHg", "velocity": "cm/s"},
                  "test_exclusive_subjects": sorted(set(data.test_subjects.subject.tolist())),
                  "subject_key": saved["data_config"]["subject_key"],
                  "signals": data.signals, "seconds": {}}
    if held:
        info["test_exclusive_anatomies"] = sorted(set(data.test_anatomies.anatomy.tolist()))
    if external:
        info["external"] = {}
    for name, paths in external.items():
        splits[EXTERNAL + name], info["external"][name] = load_external_split(paths, saved)
    fit_config = (baseline_config or meta.get("config", {})) if baselines else None
    preds = _bp_predictions(model, meta, model_dir, data, splits, info, fit_config)
    t1 = time.perf_counter()
    vel, profiles = {}, {}
    if velocity_beats != 0:
        vel, profiles = _velocity_metrics(model, meta, splits, velocity_beats, info)
    info["seconds"]["velocity"] = time.perf_counter() - t1
    metrics = _metric_blocks(preds, splits, vel, data.train, info)
    info["figures"] = _figures(preds, splits, profiles, out_dir)
    info["seconds"]["total"] = time.perf_counter() - t0
    metrics["info"] = info
    metrics = clean(metrics)
    from studies.io import write_atomically
    write_atomically(model_dir / "metrics.json",
                     lambda tmp: Path(tmp).write_text(json.dumps(metrics, indent=2)))
    if log:
        log(format_table(metrics))
    return metrics


def _check_evaluate_args(model_dir: Path, out_dir: Path, velocity_beats) -> None:
    if not (model_dir / "model.json").is_file():
        raise ValueError(f"model = {str(model_dir)!r} has no model.json (a folder written by "
                         "`wrist-bioz spinn train`)")
    if not out_dir.is_dir():
        raise ValueError(f"out_dir = {str(out_dir)!r} does not exist")
    if velocity_beats is not None and (isinstance(velocity_beats, bool) or not isinstance(
            velocity_beats, int) or velocity_beats < 0):
        raise ValueError(f"velocity_beats = {velocity_beats!r} is outside the allowed range: "
                         "None (all beats) or an integer >= 0")


def _metric_blocks(preds: dict, splits: dict, vel: dict, train: BeatSplit,
                   info: dict) -> dict:
    """metrics.json's model blocks: the test split's at the top level, the others under
    their split's name, the external sets under ``external`` (with the sPINN on their
    beats unseen in ``train``, counted in ``info``)."""
    metrics: dict = {}
    for s, split in splits.items():
        block = {}
        for name, p in preds[s].items():
            m = bp_metrics(p, split.bp)
            m["velocity_rmse_cm_s"] = vel.get(s) if name == "spinn" else None
            block[name] = m
        if s == "test":
            metrics.update(block)
        elif s.startswith(EXTERNAL):
            name = s[len(EXTERNAL):]
            unseen = unseen_beats(split, train)
            info["external"][name]["beats_unseen_in_training"] = int(unseen.sum())
            if unseen.any():
                block["spinn_unseen_beats"] = {**bp_metrics(preds[s]["spinn"][unseen],
                                                            split.bp[unseen]),
                                               "velocity_rmse_cm_s": None}
            metrics.setdefault("external", {})[name] = block
        else:
            metrics[s] = block
    return metrics


def unseen_beats(split: BeatSplit, train: BeatSplit) -> np.ndarray:
    """(n,) bool: the beats of ``split`` whose source beat (record, beat index) is not in
    ``train`` (an external set may reuse training BP beats with new parameters, as the
    paper's biological-variability test sets do)."""
    seen = set(zip(train.record.tolist(), train.beat_index.tolist()))
    return np.array([(r, int(b)) not in seen for r, b in
                     zip(split.record.tolist(), split.beat_index.tolist())], bool)


def check_external(external) -> dict:
    """``external`` ({name: file or files}, or None) with its files checked to exist."""
    if not external:
        return {}
    if not isinstance(external, dict):
        raise ValueError(f"external = {external!r}; allowed: {{name: dataset file(s)}}")
    out = {}
    for name, paths in external.items():
        if not isinstance(name, str) or not name or ":" in name or "/" in name:
            raise ValueError(f"external name {name!r}; allowed: a non-empty NAME without "
                             "':' or '/'")
        out[name] = check_data_paths(paths)
    return out


def _bp_predictions(model, meta: dict, model_dir: Path, data: SpinnData, splits: dict,
                    info: dict, baseline_config: dict | None) -> dict:
    """{split: {model name: BP beats (n, L) Pa}}: the sPINN, the encoder + AF network (the
    phase-1 snapshot when there is one) and, unless ``baseline_config`` is None, the
    baselines fitted on the training split; notes which AF weights and fit times in ``info``."""
    from .baselines import fit_baselines
    from .predict import load_model, predict

    preds: dict[str, dict[str, np.ndarray]] = {s: {} for s in splits}
    for s, split in splits.items():
        preds[s]["spinn"] = predict(model, meta, split)["bp"] if split.n else \
            np.empty((0, data.scales["n_samples"]))
    phase1 = model_dir / "phase1"
    if (phase1 / "model.json").is_file():
        af_model, _ = load_model(phase1)
        af_model.eval()
        info["encoder_af_weights"] = "phase1 (end of phase 1)"
    else:
        af_model = model
        info["encoder_af_weights"] = "final model (no phase1/ snapshot found)"
    for s, split in splits.items():
        preds[s]["encoder_af"] = af_predict(af_model, data, split)
    if baseline_config is not None:
        fitted = fit_baselines(data, baseline_config, seed=int(meta["scales"]["seed"]))
        info["seconds"]["baseline_fit"] = {k: b.fit_seconds for k, b in fitted.items()}
        for s, split in splits.items():
            for name, b in fitted.items():
                preds[s][name] = b.predict(data, split)
    return preds


def _velocity_metrics(model, meta: dict, splits: dict, velocity_beats: int | None,
                      info: dict) -> tuple[dict, dict]:
    """({split: u_z RMSE cm/s}, {split: first beat's profile}); the grid and the RMSE per
    source go to ``info["velocity_grid"]``."""
    z = velocity_z_grid(meta, model)
    info["velocity_grid"] = {"r_over_a": list(VELOCITY_R_OVER_A), "z_m": z.tolist(),
                             "n_t": VELOCITY_N_T, "max_beats": velocity_beats,
                             "rmse_by_source_cm_s": {}}
    vel, profiles = {}, {}
    for s, split in splits.items():
        vel[s], by_source, profiles[s] = _velocity(model, meta, split, velocity_beats, z)
        info["velocity_grid"]["rmse_by_source_cm_s"][s] = by_source
    return vel, profiles


def _figures(preds: dict, splits: dict, profiles: dict, out_dir: Path) -> dict:
    """Bland-Altman and error-histogram figures of the non-empty splits and the first test
    beat's velocity profiles; {figure: path}."""
    names = {"test": "test split", "test_subjects": "test-exclusive subjects",
             "test_anatomies": "test-exclusive anatomies"}
    groups = {names[k]: (preds[k], split.bp) for k, split in splits.items()
              if split.n and k in names}
    figs = {}
    if groups:
        figs["prediction"] = str(prediction_figure(groups, out_dir / "prediction.png",
                                                   title="sPINN: predicted vs reference"))
    ext = {k[len(EXTERNAL):]: (preds[k], split.bp) for k, split in splits.items()
           if split.n and k.startswith(EXTERNAL)}
    if ext:
        figs["external_prediction"] = str(prediction_figure(
            ext, out_dir / "external_prediction.png",
            title="sPINN on the external test sets: predicted vs reference"))
    if groups:
        figs["bland_altman"] = str(bland_altman_figure(groups, out_dir / "bland_altman.png",
                                                       "Bland-Altman"))
        figs["error_histogram"] = str(error_histogram_figure(
            groups, out_dir / "error_histogram.png", "SBP and DBP errors"))
    if profiles.get("test") is not None:
        figs["velocity_profiles"] = str(velocity_profile_figure(
            profiles["test"], out_dir / "velocity_profiles.png",
            "Axial velocity of the first test beat"))
    return figs


def format_table(metrics: dict) -> str:
    """A plain-text table of the main metrics per model (test split, then test subjects)."""
    rows = ["split          model        n  SBP r2  DBP r2  SBP MAE+-SD    DBP MAE+-SD  "
            "  u_z RMS cm/s"]
    blocks = [("test", metrics), ("test_subjects", metrics.get("test_subjects", {})),
              ("test_anatomies", metrics.get("test_anatomies", {})),
              *metrics.get("external", {}).items()]
    for s, block in blocks:
        for name, m in block.items():
            if not isinstance(m, dict) or "sbp_r2" not in m:
                continue
            f = lambda v, w=6, p=3: "-".rjust(w) if v is None else f"{v:{w}.{p}f}"  # noqa
            rows.append(f"{s:14s} {name:10s} {m['n']:4d} {f(m['sbp_r2'])}  {f(m['dbp_r2'])}  "
                        f"{f(m['sbp_mae'], 5, 2)}+-{f(m['sbp_sd'], 5, 2)}  "
                        f"{f(m['dbp_mae'], 5, 2)}+-{f(m['dbp_sd'], 5, 2)}  "
                        f"{f(m.get('velocity_rmse_cm_s'), 8, 3)}")
    return "\n".join(rows)
