"""Tables of sPINN comparison runs (issue 29; docs/spinn.md "Comparison runs").

Reads the ``metrics.json`` and ``losses.csv`` of trained model folders (``wrist-bioz spinn
train``) and writes one CSV row per (run, split, model) with SBP / DBP r2, MAE +- SD, the
u_z RMSE and the training time (the epochs' seconds of phases 1-3); with ``--seeds`` the runs
whose names differ only in a ``_seed<N>`` suffix are also summarised as mean +- sd over the
seeds, and ``--diff A B`` gives the per-seed differences B - A of two such groups (paired
by seed: same splits, same initial draws)::

    python benchmarks/spinn_forward_runs.py RUN_DIR [RUN_DIR ...] --csv out/table.csv \
        [--seeds] [--diff cohort_r cohort_rx]
"""
from __future__ import annotations

import argparse
import csv
import json
import re
import sys
from pathlib import Path

import numpy as np

METRICS = ("sbp_r2", "dbp_r2", "sbp_mae", "sbp_sd", "dbp_mae", "dbp_sd", "velocity_rmse_cm_s")
SEED = re.compile(r"^(?P<group>.+)_seed(?P<seed>\d+)$")


def run_rows(folder: Path) -> list[dict]:
    """One row per (split, model) of a run folder's metrics.json."""
    m = json.loads((folder / "metrics.json").read_text())
    seconds = {}
    with open(folder / "losses.csv") as f:
        for row in csv.DictReader(f):
            if row["seconds"]:                    # the phase-2 start row has none
                seconds[row["phase"]] = seconds.get(row["phase"], 0.0) + float(row["seconds"])
    blocks = [("test", {k: v for k, v in m.items() if isinstance(v, dict) and "sbp_r2" in v})]
    for split in ("test_subjects", "test_anatomies"):
        blocks.append((split, m.get(split, {})))
    blocks += [(f"external:{k}", v) for k, v in m.get("external", {}).items()]
    rows = []
    for split, block in blocks:
        for model, vals in block.items():
            if not vals.get("n"):
                continue
            rows.append({"run": folder.name, "split": split, "model": model, "n": vals["n"],
                         **{k: vals.get(k) for k in METRICS},
                         "train_s": round(sum(seconds.values()), 1),
                         **{f"phase{p}_s": round(s, 1) for p, s in sorted(seconds.items())}})
    return rows


def seed_groups(rows: list[dict]) -> dict:
    """{(group, split, model): {seed: row}} for runs named ``<group>_seed<N>``."""
    out: dict = {}
    for r in rows:
        hit = SEED.match(r["run"])
        if hit:
            out.setdefault((hit["group"], r["split"], r["model"]), {})[int(hit["seed"])] = r
    return out


def _mean_sd(values) -> str:
    v = np.array([x for x in values if x is not None], float)
    if v.size == 0:
        return "-"
    return f"{v.mean():.3f} +- {v.std(ddof=1) if v.size > 1 else 0.0:.3f} (n={v.size})"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("runs", nargs="+", type=Path)
    p.add_argument("--csv", type=Path, default=None)
    p.add_argument("--seeds", action="store_true")
    p.add_argument("--diff", nargs=2, metavar=("A", "B"), default=None)
    args = p.parse_args(argv)
    missing = [str(r) for r in args.runs if not (r / "metrics.json").is_file()]
    if missing:
        sys.exit(f"no metrics.json in {missing}")
    rows = [row for r in args.runs for row in run_rows(r)]
    keys = list(dict.fromkeys(k for r in rows for k in r))
    if args.csv:
        with open(args.csv, "w", newline="") as f:
            w = csv.DictWriter(f, keys)
            w.writeheader()
            w.writerows(rows)
    f = lambda v: "-" if v is None else f"{v:.3f}"  # noqa: E731
    print("run | split | model | n | SBP r2 | DBP r2 | SBP MAE +- SD | DBP MAE +- SD | "
          "u_z RMSE cm/s | train s")
    for r in rows:
        print(f"{r['run']} | {r['split']} | {r['model']} | {r['n']} | {f(r['sbp_r2'])} | "
              f"{f(r['dbp_r2'])} | {f(r['sbp_mae'])} +- {f(r['sbp_sd'])} | "
              f"{f(r['dbp_mae'])} +- {f(r['dbp_sd'])} | {f(r['velocity_rmse_cm_s'])} | "
              f"{r['train_s']}")
    groups = seed_groups(rows)
    if args.seeds:
        print("\nover seeds: group | split | model | " + " | ".join(METRICS))
        for (g, s, mname), by_seed in sorted(groups.items()):
            print(f"{g} | {s} | {mname} | "
                  + " | ".join(_mean_sd(r[k] for r in by_seed.values()) for k in METRICS))
    if args.diff:
        a, b = args.diff
        print(f"\nper-seed differences {b} - {a}: split | model | " + " | ".join(METRICS))
        for (g, s, mname), by_seed in sorted(groups.items()):
            other = groups.get((b, s, mname)) if g == a else None
            if not other:
                continue
            seeds = sorted(set(by_seed) & set(other))
            diffs = {k: [other[i][k] - by_seed[i][k] for i in seeds
                         if other[i][k] is not None and by_seed[i][k] is not None]
                     for k in METRICS}
            print(f"{s} | {mname} | " + " | ".join(_mean_sd(diffs[k]) for k in METRICS))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
