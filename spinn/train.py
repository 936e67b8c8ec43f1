"""Three-phase sPINN training (Supp. Disc. 7.6) with exact resume and the model files.

* Phase 1: encoder + decoder + AF, loss 0.65 L_recon + 0.35 L_AF (eq. 41, means of squares
  of normalised signals).
* Phase 2: the sPINN's 6 x 100 network with the encoder and the pressure head fixed, loss
  eq. 42 (`spinn.physics`) plus our term L_bp, the inlet pressure's mean square error at
  all L sample times of every beat of the minibatch (one pressure-head pass per beat:
  cheap; the paper's data points sample it sparsely); phase 3: the same with the encoder
  and the pressure head trained too.  At the start of phase 2 the pressure head is set to
  reproduce the AF network's BP (`SPINN.pressure_from_af`), so the fields learn around the
  BP that phase 1 learnt.  The decoder and AF are not used after phase 1 (a copy of the
  model at the end of phase 1 is written to ``out_dir/phase1`` for the encoder + AF
  baseline).
* NAdam (a fresh optimiser per phase), ``ReduceLROnPlateau`` on the epoch's mean loss or
  ``CosineAnnealingLR`` over the phase; adaptive loss weights (`AdaptiveWeights`).
* An epoch is one pass over the training beats in minibatches of ``batch_beats``
  (``phase1_batch_beats`` in phase 1 when > 0; at most ``steps_per_epoch`` minibatches when
  that is > 0).  ``phase3_lr`` and ``phase3_pinn_lr`` (> 0): the learning rates of the
  encoder and pressure head and of the 6 x 100 network in phase 3 (0: ``lr``), so that
  fine-tuning what phases 1-2 learnt does not undo it.  Each phase-2/3 step draws collocation
  points for its beats (`sample_collocation`) from the run's sampling generator (passed to
  whatever samples, never module state); the reference values of the IC and inlet/outlet
  points come from the tables of `spinn.beats.Beats`; the loss terms are `spinn.losses`'.
* ``out_dir/checkpoint.pt`` after every epoch (atomic): model, optimiser, scheduler, loss
  weights, all RNG states (torch, the sampling generator that also orders the data, numpy,
  python), phase and epoch, loss history, and a ``checksum`` of all that; the checkpoint it
  replaces is kept as ``checkpoint.prev.pt``.  ``train(resume=True)`` continues from it and
  reproduces the uninterrupted run exactly (same config, data, device and thread count).  A
  checkpoint that cannot be read or whose checksum does not match is moved to
  ``out_dir/quarantine/`` (a warning on stderr names it) and the run resumes from
  ``checkpoint.prev.pt`` when that one is good, else starts over.
* ``out_dir/model.pt``: weights only (``torch.load(weights_only=True)``); ``model.json``:
  config, data scales, physics scales, sizes (`spinn.predict.load_model` reads them);
  ``losses.csv``: one row per epoch and term.

Non-dimensional output scales (`SPINN.out_shift`/`out_scale`) and U are set from the
training reference fields: U = RMS of u_z (``physics.velocity = "auto"``), and the network's
raw outputs are multiplied by the standard deviations of p, u_z, u_r and of the mean axial
pressure gradient G over the domain (non-dimensional, `spinn.model`'s pressure split); data,
IC, wall and stitch residuals are divided by the same scales before squaring so that the
velocity and pressure parts of a term weigh alike.
"""
from __future__ import annotations

import csv
import io
import json
import os
import random
import time
from pathlib import Path

import numpy as np
import torch

from analytic.hemodynamics import HemodynamicParameters
from studies.io import checksum, error_summary, quarantine, write_atomically

from .beats import Beats, velocity_scale
from .config import check_config, resolve_device
from .losses import ns_residual_metric, phase1_losses, physics_losses, val_bp_rmse_mmhg
from .model import SPINN
from .physics import LOSS_TERMS, AdaptiveWeights, Grid, Scales, sample_collocation

LOSS_COLUMNS = ("phase", "epoch", "phase_epoch", "lr", "seconds", "total", "recon", "af",
                *LOSS_TERMS, *[f"w_{n}" for n in LOSS_TERMS[1:]], "ns_residual",
                "ns_relative", "val_bp_rmse_mmhg")
LOG_TERMS = ("total", "recon", "af", *LOSS_TERMS, "ns_residual", "ns_relative",
             "val_bp_rmse_mmhg")
CHECKPOINT, PREVIOUS = "checkpoint.pt", "checkpoint.prev.pt"


def train(config: dict, data, out_dir, resume: bool = True, device: str | None = None,
          log=print) -> Path:
    """Train phases 1-3 on ``data`` (`spinn.data.SpinnData`) per ``config``
    (`spinn.config.DEFAULTS`), writing ``out_dir`` (module docstring); returns ``out_dir``.
    ``resume``: continue from ``out_dir/checkpoint.pt`` when it exists (its config must
    equal this one; a corrupt one: see the module docstring).  ``log``: called with one line
    per epoch, after the checkpoint is written."""
    cfg = check_config(config)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    dev = resolve_device(device)
    dtype = torch.float32 if cfg["dtype"] == "float32" else torch.float64
    if cfg["train"]["threads"]:
        torch.set_num_threads(cfg["train"]["threads"])
    if data.train.n < 1:
        raise ValueError("the training split is empty")
    scales, grid = physics_setup(cfg["physics"], data.train)
    tables = cfg["train"]["phase2_epochs"] + cfg["train"]["phase3_epochs"] > 0
    t0 = time.perf_counter()
    train_b = Beats(data.train, data, scales, grid, dtype, dev, tables,
                    wall_tables=cfg["physics"]["wall"] != "paper")
    val_b = Beats(data.val, data, scales, grid, dtype, dev, False)
    t_tables = time.perf_counter() - t0

    model = build_model(cfg, data, scales).to(device=dev, dtype=dtype)
    set_output_scales(model, train_b if tables else None, grid, data, scales)
    meta = model_meta(cfg, data, scales, grid, model, dev)
    run = _Run(cfg, data, model, train_b, val_b, scales, grid, seed_all(cfg["seed"]))
    ckpt = out / CHECKPOINT
    state, path = _resume_state(out, dev) if resume else (None, None)
    if state is not None:
        run.restore(state, path)
        log(f"resumed from {path}: phase {run.phase}, epoch {run.done}")
    own = state is not None                 # checkpoint.pt, if any, is this run's
    log(f"sPINN training on {dev}: {data.train.n} train beats, U = {scales.velocity:.4g} m/s, "
        f"Re = {scales.reynolds:.3g}, L_D/a = {grid.z_length:.3g}, tables "
        f"{t_tables:.1f} s, parameters {model.sizes()['parameters']}")
    while run.phase <= 3:
        n_epochs = cfg["train"][f"phase{run.phase}_epochs"]
        if run.done >= n_epochs:
            if run.phase == 1 and n_epochs and not (out / "phase1" / "model.json").exists():
                _write_model(out / "phase1", model, meta | {"phase": 1})
            run.next_phase()
            continue
        row = run.epoch()
        _save_checkpoint(ckpt, run.checkpoint(), keep_previous=own)
        own = True
        _write_losses(out / "losses.csv", run.history)
        log(f"phase {run.phase} epoch {run.done}/{n_epochs}: "
            + ", ".join(f"{n} {row[n]:.4g}" for n in LOG_TERMS if n in row)
            + f" ({row['seconds']:.1f} s)")
    _write_model(out, model, meta | {"phase": 3})
    _write_losses(out / "losses.csv", run.history)
    return out


# -- set-up -------------------------------------------------------------------------------

def physics_setup(physics_cfg: dict, split) -> tuple[Scales, Grid]:
    """Non-dimensional scales and the reference-table grid of the nominal radial artery;
    U = the RMS u_z of ``split``'s beats when ``physics.velocity = "auto"``."""
    hp = HemodynamicParameters()
    grid = Grid(physics_cfg["n_r"], physics_cfg["n_z"], split.bp.shape[1],
                physics_cfg["z_fraction"] * hp.segment_length / hp.radial_radius)
    u = physics_cfg["velocity"]
    if u == "auto":
        u = velocity_scale(split, grid, hp.radial_radius)
    scales = Scales.from_hemodynamics(hp, velocity=float(u),
                                      z_fraction=physics_cfg["z_fraction"])
    return scales, grid


def build_model(cfg: dict, data, scales: Scales) -> SPINN:
    """The untrained `SPINN` of ``cfg["model"]`` for ``data``'s beat length and inputs."""
    m = cfg["model"]
    return SPINN(int(data.scales.get("n_samples", data.train.bp.shape[1])),
                 data.train.aug.shape[1],
                 encoding=m["encoding"], hidden=m["hidden"], layers=m["layers"],
                 channels=m["channels"], kernel=m["kernel"], width=m["width"],
                 af_width=m["af_width"], z_length=scales.z_length, seed=cfg["seed"],
                 time_features=m["time_features"],
                 pressure_harmonics=m["pressure_harmonics"] or None,
                 pressure_conditioning=m["pressure_conditioning"],
                 time_series=m["time_series"], n_signals=len(data.signals))


def set_output_scales(model: SPINN, beats: Beats | None, grid: Grid, data,
                      scales: Scales) -> None:
    """The model's output shifts and scales: means and sds of the reference p, u_z, u_r and
    axial pressure gradient of ``beats``' tables (None: 0 and 1); and the BP map from
    non-dimensional pressure to normalised BP."""
    if beats is not None:
        grad = (beats.data_p[:, 1] - beats.data_p[:, 0]) / grid.z_length
        sd = [float(beats.data_p.std()), float(beats.data_uz.std()), beats.ur_sd,
              float(grad.std())]
        mean = [float(beats.data_p.mean()), float(beats.data_uz.mean()), 0.0,
                float(grad.mean())]
    else:
        sd, mean = [1.0] * 4, [0.0] * 4
    model.out_scale.copy_(torch.tensor([max(v, 1e-12) for v in sd]))
    model.out_shift.copy_(torch.tensor(mean))
    y0 = float(data.normalise_bp(scales.p_si(0.0)))
    y1 = float(data.normalise_bp(scales.p_si(1.0)))
    model.bp_affine.copy_(torch.tensor([y0, y1 - y0]))


def model_meta(cfg: dict, data, scales: Scales, grid: Grid, model: SPINN, dev) -> dict:
    """The contents of model.json (all `spinn.predict` needs besides the weights)."""
    return {"config": cfg, "scales": data.scales, "physics": scales.to_json() | {
                "reynolds": scales.reynolds, "pressure": scales.pressure,
                "wall_pressure_coefficient": scales.wall_pressure_coefficient},
            "sizes": model.sizes(), "grid": {"n_r": grid.n_r, "n_z": grid.n_z,
                                             "n_t": grid.n_t, "z_length": grid.z_length},
            "normalisation": {"resistance_scale": float(data.scales["resistance_scale"]),
                              "signals": data.signals,
                              "signal_scales": [float(v) for v in data.signal_scales],
                              "bp_mean": float(data.scales["bp_mean"]),
                              "bp_scale": float(data.scales["bp_scale"])},
            "source": data.source, "device": str(dev)}


def seed_all(seed: int) -> torch.Generator:
    """Seed torch, numpy and python; returns the run's sampling generator (it orders the
    data and draws the collocation points; its state is saved in the checkpoint)."""
    gen = torch.Generator().manual_seed(seed)
    torch.manual_seed(seed)
    np.random.seed(seed)
    random.seed(seed)
    return gen


# -- the run ------------------------------------------------------------------------------

class _Run:
    """One training run: model, optimiser, scheduler, loss weights, the sampling generator
    ``gen``, the loss history, and where it stands (``phase`` to run, ``done`` epochs of it)."""

    def __init__(self, cfg: dict, data, model: SPINN, train_b: Beats, val_b: Beats,
                 scales: Scales, grid: Grid, gen: torch.Generator):
        self.cfg, self.data, self.model, self.gen = cfg, data, model, gen
        self.train_b, self.val_b, self.scales, self.grid = train_b, val_b, scales, grid
        t = cfg["train"]
        self.weights = AdaptiveWeights(names=tuple(t["adaptive_terms"]),
                                       alpha=t["adaptive_alpha"], every=t["adaptive_every"],
                                       enabled=t["adaptive"], mode=t["adaptive_mode"])
        self.fixed_weights = {n: float(t["weights"].get(n, 1.0)) for n in LOSS_TERMS[1:]}
        self.pde_weight = float(t["weights"].get("pde", 1.0))
        self.history: list[dict] = []
        self.phase, self.done = 1, 0
        self.opt = self.sched = self.params = None

    def loss_weights(self) -> dict:
        """Weights of the loss terms but pde: the adaptive ones replace the fixed ones of
        their terms only when adaptive weighting is on."""
        if self.weights.enabled:
            return {**self.fixed_weights, **self.weights.weights}
        return self.fixed_weights

    def restore(self, state: dict, path: Path) -> None:
        """Continue from a checkpoint (`checkpoint`) written with the same config."""
        if state["config"] != json.loads(json.dumps(self.cfg)):
            raise ValueError(f"{path} was written with a different config; use another "
                             "out_dir or resume=False")
        self.model.load_state_dict(state["model"])
        self.weights.load_state_dict(state["weights"])
        self.history = state["history"]
        self.phase, self.done = state["phase"], state["phase_epoch"]
        _set_frozen(self.model, self.phase)
        self.opt, self.sched, self.params = _optimiser(self.model, self.phase,
                                                       self.cfg["train"])
        self.opt.load_state_dict(state["optimizer"])
        self.sched.load_state_dict(state["scheduler"])
        _set_rng_state(state["rng"], self.gen)

    def checkpoint(self) -> dict:
        """Everything `restore` needs to continue exactly."""
        return {"model": self.model.state_dict(), "optimizer": self.opt.state_dict(),
                "scheduler": self.sched.state_dict(), "weights": self.weights.state_dict(),
                "phase": self.phase, "phase_epoch": self.done, "history": self.history,
                "rng": _rng_state(self.gen), "config": json.loads(json.dumps(self.cfg))}

    def next_phase(self) -> None:
        self.phase, self.done, self.opt = self.phase + 1, 0, None

    def epoch(self) -> dict:
        """One epoch of the current phase (its optimiser made first when needed): appends
        its row to the history and returns it."""
        if self.opt is None:
            self._start_phase()
        t = self.cfg["train"]
        tic = time.perf_counter()
        order = torch.randperm(self.train_b.n, generator=self.gen).to(self.train_b.res.device)
        k = t["phase1_batch_beats"] if self.phase == 1 and t["phase1_batch_beats"] \
            else t["batch_beats"]
        batches = [order[i:i + k] for i in range(0, self.train_b.n, k)]
        if t["steps_per_epoch"]:
            batches = batches[:t["steps_per_epoch"]]
        sums: dict[str, float] = {}
        for idx in batches:
            losses = self._losses(idx)
            self.opt.zero_grad(set_to_none=True)
            losses["total"].backward()
            self.opt.step()
            for n, v in losses.items():
                sums[n] = sums.get(n, 0.0) + float(v.detach())
        row = {n: v / len(batches) for n, v in sums.items()}
        lr = self.opt.param_groups[-1]["lr"]
        if isinstance(self.sched, torch.optim.lr_scheduler.ReduceLROnPlateau):
            self.sched.step(row["total"])
        else:
            self.sched.step()
        self.done += 1
        row.update({"phase": self.phase, "epoch": len(self.history),
                    "phase_epoch": self.done, "lr": lr, "seconds": time.perf_counter() - tic,
                    **{f"w_{n}": self.loss_weights()[n] for n in LOSS_TERMS[1:]}})
        if self.phase >= 2:
            row["ns_residual"], row["ns_relative"] = self._ns_metric()
        row["val_bp_rmse_mmhg"] = val_bp_rmse_mmhg(self.model, self.val_b, self.data,
                                                   "af" if self.phase == 1 else "pinn")
        self.history.append(row)
        return row

    def _losses(self, idx) -> dict:
        """The loss terms and their weighted ``total`` of one minibatch of beats ``idx``."""
        if self.phase == 1:
            return phase1_losses(self.model, self.train_b, idx, self.cfg["train"])
        b, ph = self.train_b, self.cfg["physics"]
        counts = {k: ph[k] for k in ("pde", "ic", "bc", "data")}
        pts = sample_collocation(idx.numel(), counts, self.grid, b.t_sys[idx].cpu(),
                                 b.t_dia[idx].cpu(), self.gen)
        losses = physics_losses(self.model, b, idx, pts, self.scales, self.grid, ph,
                                frozen_encoder=(self.phase == 2), gen=self.gen)
        self.weights.update(losses, self.params)
        lam = self.loss_weights()
        losses["total"] = self.pde_weight * losses["pde"] + sum(lam[n] * losses[n]
                                                                for n in LOSS_TERMS[1:])
        return losses

    def _start_phase(self) -> None:
        _set_frozen(self.model, self.phase)
        self.opt, self.sched, self.params = _optimiser(self.model, self.phase,
                                                       self.cfg["train"])
        if self.phase >= 2 and not any(r["phase"] >= 2 for r in self.history):
            self._start_physics()

    def _start_physics(self) -> None:
        """Before the first physics epoch: standardise the tags over the training beats,
        start the pressure head from the AF network's BP (`SPINN.pressure_from_af`) and log
        the NS residual of the untrained fields (a row with phase_epoch 0)."""
        m, b = self.model, self.train_b
        with torch.no_grad():
            tags = torch.cat([m.encode(b.res[i:i + 512], b.aug[i:i + 512])
                              for i in range(0, b.n, 512)])
            m.code_shift.copy_(tags.mean(dim=0))
            m.code_scale.copy_(tags.std(dim=0).clamp_min(1e-3) if b.n > 1
                               else torch.ones_like(tags[0]))
            m.pressure_from_af()
        res, rel = self._ns_metric()
        self.history.append({"phase": self.phase, "epoch": len(self.history),
                             "phase_epoch": 0, "ns_residual": res, "ns_relative": rel})

    def _ns_metric(self) -> tuple[float, float]:
        """`ns_residual_metric` on the validation beats (the training beats if none)."""
        beats = self.val_b if self.val_b.n else self.train_b
        return ns_residual_metric(self.model, beats, self.scales, self.grid,
                                  self.cfg["physics"]["eval_points"], self.cfg["seed"])


def _optimiser(model: SPINN, phase: int, t: dict):
    """NAdam and its scheduler for ``phase`` (train config ``t``), and the trained
    parameters (for the adaptive weights)."""
    if phase == 1:
        params = [*model.encoder.parameters(), *model.decoder.parameters(),
                  *model.af.parameters()]
        lr = t["phase1_lr"]
    elif phase == 2:
        params = list(model.pinn.parameters())
        lr = t["lr"]
    else:
        pretrained = [*model.encoder.parameters(), *model.pressure.parameters()]
        params = [*pretrained, *model.pinn.parameters()]
        lr = t["phase3_pinn_lr"] or t["lr"]
    if phase == 3 and t["phase3_lr"]:
        opt = torch.optim.NAdam([{"params": pretrained, "lr": t["phase3_lr"]},
                                 {"params": list(model.pinn.parameters())}], lr=lr)
    else:
        opt = torch.optim.NAdam(params, lr=lr)
    if t["scheduler"] == "cosine":
        sched = torch.optim.lr_scheduler.CosineAnnealingLR(
            opt, T_max=max(1, t[f"phase{phase}_epochs"]))
    else:
        sched = torch.optim.lr_scheduler.ReduceLROnPlateau(
            opt, factor=t["plateau_factor"], patience=t["plateau_patience"])
    return opt, sched, params


def _set_frozen(model: SPINN, phase: int) -> None:
    """Train only the parts of ``phase``: 1 encoder, decoder, AF; 2 the 6 x 100 network;
    3 encoder, pressure head and the 6 x 100 network."""
    for name in ("encoder", "decoder", "af", "pinn", "pressure"):
        on = (phase == 1 and name in ("encoder", "decoder", "af")) or \
            (phase == 2 and name == "pinn") or \
            (phase == 3 and name in ("encoder", "pinn", "pressure"))
        for p in getattr(model, name).parameters():
            p.requires_grad_(on)


# -- files --------------------------------------------------------------------------------

def _rng_state(gen: torch.Generator) -> dict:
    np_state = np.random.get_state()
    return {"torch": torch.random.get_rng_state(), "gen": gen.get_state(),
            "numpy": [np_state[0], np_state[1].tolist(), *np_state[2:]],
            "python": random.getstate(),
            "cuda": torch.cuda.get_rng_state_all() if torch.cuda.is_available() else []}


def _set_rng_state(s: dict, gen: torch.Generator) -> None:
    torch.random.set_rng_state(s["torch"])
    gen.set_state(s["gen"])
    n = s["numpy"]
    np.random.set_state((n[0], np.array(n[1], dtype=np.uint32), *n[2:]))
    py = s["python"]
    random.setstate((py[0], tuple(py[1]), py[2]))
    if s["cuda"] and torch.cuda.is_available():
        torch.cuda.set_rng_state_all(s["cuda"])


def _state_chunks(obj):
    """Bytes that identify a checkpoint's content (tensors by dtype, shape and bytes)."""
    if isinstance(obj, torch.Tensor):
        t = obj.detach().cpu().contiguous().reshape(-1)
        yield f"T{t.dtype}{tuple(obj.shape)}".encode()
        yield t.view(torch.uint8).numpy().tobytes()
    elif isinstance(obj, dict):
        yield b"{"
        for k in sorted(obj, key=repr):
            yield repr(k).encode() + b":"
            yield from _state_chunks(obj[k])
        yield b"}"
    elif isinstance(obj, (list, tuple)):
        yield b"["
        for v in obj:
            yield from _state_chunks(v)
            yield b","
        yield b"]"
    elif obj is None or isinstance(obj, (bool, int, float, str)):
        yield f"{type(obj).__name__}{obj!r}".encode()
    else:
        raise TypeError(f"checkpoint entry of type {type(obj).__name__}: no checksum rule")


def state_checksum(state: dict) -> str:
    """sha256 of a checkpoint's content without its ``checksum`` entry."""
    return checksum(_state_chunks({k: v for k, v in state.items() if k != "checksum"}))


def _save_checkpoint(path: Path, state: dict, keep_previous: bool) -> None:
    """Write ``state`` and its checksum to ``path`` atomically; the checkpoint it replaces
    becomes checkpoint.prev.pt when ``keep_previous`` (else one left by an earlier run
    goes: it is not this run's)."""
    prev = path.with_name(PREVIOUS)
    state = {**state, "checksum": state_checksum(state)}

    def write(tmp):
        torch.save(state, tmp)
        if keep_previous and path.exists():
            os.replace(path, prev)                 # then tmp replaces path at once

    if not keep_previous:
        prev.unlink(missing_ok=True)
    write_atomically(path, write)


def _read_checkpoint(path: Path, dev) -> tuple[dict | None, str | None]:
    """(state, None) for a good checkpoint, (None, why) for a bad one; a checkpoint without
    ``checksum`` (written before checksums) is good when it loads."""
    try:
        state = torch.load(path, map_location=dev, weights_only=True)
    except Exception as exc:           # truncated, garbled, not a torch file: all unreadable
        return None, f"unreadable ({error_summary(exc)})"
    if not isinstance(state, dict) or "model" not in state:
        return None, "not a training checkpoint"
    if "checksum" in state and state.pop("checksum") != state_checksum(state):
        return None, "checksum mismatch (edited or corrupt)"
    return state, None


def _resume_state(out: Path, dev) -> tuple[dict | None, Path | None]:
    """The checkpoint to resume from and its path: checkpoint.pt, or checkpoint.prev.pt when
    checkpoint.pt is bad; (None, None): start from scratch.  Bad ones are quarantined."""
    ckpt, prev = out / CHECKPOINT, out / PREVIOUS
    if not ckpt.exists():
        return None, None
    state, why = _read_checkpoint(ckpt, dev)
    if why is None:
        return state, ckpt
    folder = out / "quarantine"
    back, why_prev = _read_checkpoint(prev, dev) if prev.exists() else (None, None)
    if back is not None:
        quarantine(ckpt, folder, why, f"resuming from {prev}")
        return back, prev
    if why_prev is not None:
        quarantine(prev, folder, why_prev, "it cannot be resumed from either")
    quarantine(ckpt, folder, why, f"no good {PREVIOUS} to resume from: training starts over "
                                  "(--no-resume starts afresh deliberately)")
    return None, None


def _save_torch(path: Path, obj) -> None:
    write_atomically(path, lambda tmp: torch.save(obj, tmp))


def _write_text(path: Path, text: str) -> None:
    def w(tmp):
        with open(tmp, "w") as fh:
            fh.write(text)
    write_atomically(path, w)


def _write_model(out: Path, model: SPINN, meta: dict) -> None:
    out.mkdir(parents=True, exist_ok=True)
    _save_torch(out / "model.pt", {k: v.detach().cpu() for k, v in model.state_dict().items()})
    _write_text(out / "model.json", json.dumps(meta, indent=1, default=float))


def _write_losses(path: Path, history: list[dict]) -> None:
    buf = io.StringIO()
    w = csv.DictWriter(buf, LOSS_COLUMNS, extrasaction="ignore")
    w.writeheader()
    for row in history:
        w.writerow({c: row.get(c, "") for c in LOSS_COLUMNS})
    _write_text(path, buf.getvalue())
