"""``wrist-bioz spinn ...``: train, evaluate, and a tiny test dataset (registered on the
main parser through the ``wrist_bioz.commands`` entry point: studies never imports spinn).

* ``spinn train CONFIG.toml --data FILE [FILE ...] --out DIR [--set KEY=VALUE ...]
  [--external NAME=FILE ...] [--device cpu|cuda] [--no-resume] [--no-evaluate]``:
  `spinn.train.train`, then `spinn.evaluate.evaluate`;
* ``spinn evaluate --model DIR --data FILE [FILE ...] [--external NAME=FILE ...]``:
  DIR/metrics.json and the figures (external test sets: block ``external``);
* ``spinn tiny-data --out FILE.nc``: a small synthetic dataset for trying the pipeline.

Everything is checked before any training: the config (TOML; unknown keys are errors naming
the key), the data files, the output folder and the device; a bad value is one
``wrist-bioz: error: ...`` line and exit code 2.
"""
from __future__ import annotations

import json
from pathlib import Path

from studies.io import check_output_file, check_output_folder


def apply_overrides(config: dict, items) -> dict:
    """``config`` with ``--set KEY=VALUE`` items applied: KEY a dotted path (``seed``,
    ``data.n_test_anatomies``), VALUE a TOML value (``4``, ``"x"``, ``["resistance"]``)."""
    import tomllib

    out = json.loads(json.dumps(config))
    for item in items or ():
        key, sep, value = item.partition("=")
        parts = key.strip().split(".")
        if not sep or not all(parts):
            raise ValueError(f"--set = {item!r}; allowed: KEY=VALUE, e.g. seed=1 or "
                             "data.n_test_anatomies=4")
        try:
            v = tomllib.loads(f"v = {value.strip()}")["v"]
        except tomllib.TOMLDecodeError:
            raise ValueError(f"--set = {item!r}: {value.strip()!r} is not a TOML value "
                             "(strings in double quotes)") from None
        table = out
        for k in parts[:-1]:
            table = table.setdefault(k, {})
            if not isinstance(table, dict):
                raise ValueError(f"--set = {item!r}: {k!r} is not a table of the config")
        table[parts[-1]] = v
    return out


def load_config(path, overrides=None) -> dict:
    """Read and validate a TOML configuration (``[data]``, ``[baselines]`` here; the model
    and training sections by `spinn.config.check_config`), with ``--set`` ``overrides``
    (`apply_overrides`) applied before the checks."""
    from studies.io import read_toml

    config = apply_overrides(read_toml(path, "config"), overrides)
    from .baselines import check_baseline_config  # torch: after the cheap checks
    from .config import check_config
    from .data import check_data_config

    check_data_config(config)
    check_baseline_config(config)
    check_config(training_config(config))
    return config


def training_config(config: dict) -> dict:
    """``config`` without the sections `spinn.train` does not read (``[baselines]``)."""
    return {k: v for k, v in config.items() if k != "baselines"}


def config_seed(config: dict) -> int:
    """The seed of a configuration (top-level ``seed`` or ``[train] seed``; default 0)."""
    seed = config.get("seed", (config.get("train") or {}).get("seed", 0))
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"seed = {seed!r} is outside the allowed range: integer >= 0")
    return seed


def _check_device(device: str | None) -> None:
    if device is None or device == "cpu":
        return
    import torch
    if device == "cuda" and not torch.cuda.is_available():
        raise ValueError("--device = 'cuda' but no CUDA device is available here; use "
                         "--device cpu (or leave it out: CUDA when present, else CPU)")


def _cmd_train(args) -> int:
    from .data import check_data_paths, load_spinn_data
    from .evaluate import evaluate

    check_data_paths(args.data)                         # exist, before anything else
    external = parse_external(args.external)
    out = check_output_folder(args.out)
    config = load_config(args.config, args.set)
    seed = config_seed(config)
    _check_device(args.device)
    data = load_spinn_data(args.data, config, seed=seed)
    log = (lambda *_: None) if args.quiet else print
    held = data.test_anatomies.n if data.test_anatomies is not None else 0
    log(f"data: train {data.train.n}, val {data.val.n}, test {data.test.n}, "
        f"test-exclusive subjects {data.test_subjects.n}"
        + (f", test-exclusive anatomies {held}" if held else "") + " beats; signals "
        + ", ".join(data.signals))
    from .train import train
    out.mkdir(parents=True, exist_ok=True)
    model_dir = train(training_config(config), data, out, resume=not args.no_resume,
                      device=args.device, log=log)
    print(f"model: {model_dir}")
    if not args.no_evaluate:
        evaluate(model_dir, args.data, baseline_config=config, log=print, external=external)
        print(f"metrics: {Path(model_dir) / 'metrics.json'}")
    return 0


def _cmd_evaluate(args) -> int:
    from .data import check_data_paths
    from .evaluate import evaluate

    model = Path(args.model)
    if not (model / "model.json").is_file():
        raise ValueError(f"--model = {str(model)!r} has no model.json (a folder written by "
                         "`wrist-bioz spinn train`)")
    check_output_folder(model, "--model")              # metrics.json goes there
    check_data_paths(args.data)
    if args.velocity_beats is not None and args.velocity_beats < 0:
        raise ValueError(f"--velocity-beats = {args.velocity_beats} is outside the allowed "
                         "range: >= 0")
    out = Path(args.out) if args.out else None
    if out is not None and not out.is_dir():
        raise ValueError(f"--out = {str(out)!r} is not an existing folder")
    external = parse_external(args.external)
    evaluate(model, args.data, out_dir=out, baselines=not args.no_baselines,
             velocity_beats=args.velocity_beats, log=print, external=external)
    print(f"metrics: {model / 'metrics.json'}")
    return 0


def parse_external(items) -> dict:
    """``--external NAME=FILE[,FILE ...]`` items -> {name: [files]}, checked by
    `spinn.evaluate.check_external` (names and files)."""
    from .evaluate import check_external

    out: dict = {}
    for item in items or ():
        name, sep, files = item.partition("=")
        allowed = f"--external = {item!r}; allowed: NAME=FILE[,FILE ...] with a new NAME"
        if not sep or not files or name in out:
            raise ValueError(allowed)
        try:
            out.update(check_external({name: files.split(",")}))
        except ValueError as exc:
            raise ValueError(f"{allowed}: {exc}") from None
    return out


def _cmd_tiny(args) -> int:
    from studies.hemodynamic.dataset import BYTES_PER_BEAT, SECONDS_PER_BEAT
    from studies.io import check_size

    from .data import tiny_dataset

    check_output_file(args.out, "--out", (".nc",))
    if args.n < 2:
        raise ValueError(f"--n = {args.n} is outside the allowed range: >= 2")
    check_size("--n", args.n, BYTES_PER_BEAT, SECONDS_PER_BEAT, force=args.force)
    path = tiny_dataset(Path(args.out), n_beats=args.n, seed=args.seed,
                        n_subjects=args.subjects)
    print(f"dataset: {path}")
    return 0


def add_commands(sub) -> None:
    """Register ``spinn`` and its subcommands on ``sub`` (argparse subparsers)."""
    spinn = sub.add_parser("spinn", help="signal-tagged PINN (Supp. Disc. 7): train, "
                                         "evaluate, tiny test dataset")
    ssub = spinn.add_subparsers(dest="spinn_command", required=True)

    tr = ssub.add_parser("train", help="train (phases 1-3, resumable), then evaluate")
    tr.add_argument("config", help="TOML configuration, e.g. spinn/configs/quick.toml")
    tr.add_argument("--data", nargs="+", required=True,
                    help="dataset NetCDF file(s) written by `wrist-bioz dataset`")
    tr.add_argument("--out", required=True, help="output folder (checkpoint.pt, model.pt, "
                                                 "model.json, losses.csv, metrics.json)")
    tr.add_argument("--set", action="append", default=None, metavar="KEY=VALUE",
                    help="override a config value (dotted key, TOML value), repeatable: "
                         "--set seed=1 --set data.n_test_anatomies=4")
    tr.add_argument("--external", nargs="+", default=None, metavar="NAME=FILE[,FILE]",
                    help="external test sets for the evaluation (as spinn evaluate)")
    tr.add_argument("--device", default=None, choices=("cpu", "cuda"),
                    help="default: CUDA when present, else CPU")
    tr.add_argument("--no-resume", action="store_true",
                    help="start afresh even if DIR/checkpoint.pt exists")
    tr.add_argument("--no-evaluate", action="store_true", help="train only")
    tr.add_argument("--quiet", action="store_true", help="no per-epoch lines")
    tr.set_defaults(run=_cmd_train)

    ev = ssub.add_parser("evaluate", help="metrics.json and figures of a trained model and "
                                          "the baselines")
    ev.add_argument("--model", required=True, help="model folder written by spinn train")
    ev.add_argument("--data", nargs="+", required=True, help="dataset NetCDF file(s)")
    ev.add_argument("--out", default=None, help="folder of the figures (default: --model)")
    ev.add_argument("--no-baselines", action="store_true",
                    help="skip the linear and MLP baselines")
    ev.add_argument("--velocity-beats", type=int, default=None,
                    help="beats of each split compared with the forward model's velocity, "
                         "evenly spaced (default: all; 0: none)")
    ev.add_argument("--external", nargs="+", default=None, metavar="NAME=FILE[,FILE]",
                    help="test sets built apart from the training data (e.g. the "
                         "one-parameter biological-variability sets): every beat, with the "
                         "model's filters and normalisation; metrics block 'external'")
    ev.set_defaults(run=_cmd_evaluate)

    tiny = ssub.add_parser("tiny-data", help="small synthetic dataset (generator beats, "
                                             "nominal parameters) for trying the pipeline")
    tiny.add_argument("--out", required=True, help="output NetCDF file (.nc)")
    tiny.add_argument("--n", type=int, default=300, help="beats (default 300)")
    tiny.add_argument("--subjects", type=int, default=6, help="labelled subjects (default 6)")
    tiny.add_argument("--seed", type=int, default=0)
    tiny.add_argument("--force", action="store_true", help="run even if the memory or time "
                                                           "estimate is too large")
    tiny.set_defaults(run=_cmd_tiny)
