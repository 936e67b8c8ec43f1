"""Local sensitivity of the cohort's baseline R, X and peak-to-peak R to its parameters.

    python benchmarks/cohort_sensitivity.py --out DIR [--sex female] [--quick] [--order 1]
        [--skin S] [--contact C] [--step-sd 1] [--workers W] [--store DIR]

The member at the means of one sex's distributions, each drawn parameter moved by
``--step-sd`` SD, and the watch moved 5 mm off the radial artery
(`studies.cohort.sensitivity`); each case a stored, resumable point.  Writes
DIR/sensitivity.csv and DIR/sensitivity.json and prints the table.
"""
from __future__ import annotations

import argparse
import csv
import io
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from phantoms.skin import MEASURED_CONTACT, MEASURED_SKIN  # noqa: E402
from studies.cohort import sensitivity, study  # noqa: E402
from studies.io import write_atomically  # noqa: E402
from studies.runner import run_tasks  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True)
    ap.add_argument("--sex", default="female", choices=("female", "male"))
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--order", type=int, default=2, choices=(1, 2))
    ap.add_argument("--skin", default=MEASURED_SKIN)
    ap.add_argument("--contact", default=MEASURED_CONTACT)
    ap.add_argument("--step-sd", type=float, default=1.0)
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--store", default=None)
    a = ap.parse_args(argv)
    options = study.CohortOptions(n=1, skin=a.skin, contact=a.contact, order=a.order,
                                  resolution="quick" if a.quick else "default")
    cases = sensitivity.sensitivity_cases(a.sex, step_sd=a.step_sd)
    tasks = sensitivity.plan_sensitivity(cases, options)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    store = Path(a.store) if a.store else out / "store"
    t0 = time.time()
    summary = run_tasks(tasks, study.compute_member, store, workers=a.workers)
    rows = sensitivity.sensitivity_rows(cases, tasks, store)
    text = io.StringIO()
    writer = csv.DictWriter(text, fieldnames=list(rows[0]))
    writer.writeheader()
    writer.writerows(rows)
    write_atomically(out / "sensitivity.csv", lambda tmp: Path(tmp).write_text(text.getvalue()))
    meta = {"sex": a.sex, "step_sd": a.step_sd, "skin": a.skin, "contact": a.contact,
            "order": a.order, "resolution": options.resolution, "rows": rows,
            "wall_s": round(time.time() - t0, 1)}
    body = json.dumps(meta, indent=2) + "\n"
    write_atomically(out / "sensitivity.json", lambda tmp: Path(tmp).write_text(body))
    for r in rows:
        print(f"{r['case']:20s} R {r['R_ohm']:8.3f} ({r.get('d_R_percent', 0):+6.2f} %)  "
              f"X {r['X_ohm']:7.3f}  p2p {r['p2p_R_mohm']:7.2f} mohm "
              f"({r.get('d_p2p_R_percent', 0):+6.1f} %)  {r['moved']}")
    print(summary.line())
    return 0 if summary.failed == 0 else 1


if __name__ == "__main__":
    raise SystemExit(main())
