"""FEM referee values of the artery's effect dZ over Supplementary Table 1's ranges.

    .venv/bin/python benchmarks/artery_fem_referee.py [--resolution quick|default|F]
        [--out docs/results/artery_fem_quick.json]

The validation issue's secondary-field P2 FEM (`studies.slab_fem.SlabArteryFEM`: layered
background from Hankel transforms, FEM for the artery's field only) on the nominal slab with
one field changed at a time: blood conductivity 0.3-1.1 S/m (every row), artery radius
0.6-3 mm (top depth kept), depth to the artery's top 3-7.5 mm, lateral offset 0-10 mm, and a
3 mm artery 0.5 mm under the fat.  Rows {parameter, value, params, sigma_blood, dz_fem,
tets, cpu_s} are appended to ``--out`` as they finish; a rerun computes only the missing
rows (resumable).  Quick: about 25 CPU minutes for all 14 rows; the quick FEM is 0.1 % from
the default resolution except for the artery 0.5 mm under the fat (quick -0.2537, default
-0.2577 ohm at 0.7 S/m).  The corrected model (analytic/artery.py) is compared with these
in docs/artery.md and tests/test_artery.py.
"""
from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np

from studies.validate import ARTERY_SIGMAS

SIGMAS = list(ARTERY_SIGMAS)


def main(argv=None) -> None:
    from analytic import LayeredWrist
    from studies.slab_fem import SlabArteryFEM
    from studies.validate import artery_cases

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--resolution", default="quick")
    ap.add_argument("--out", type=Path, default=Path("artery_fem_referee.json"))
    args = ap.parse_args(argv)
    try:
        resolution = float(args.resolution)
    except ValueError:
        resolution = args.resolution
    nominal = LayeredWrist.nominal()
    base = {k: float(np.ravel(v)[0]) for k, v in nominal.flat().items()}
    rows = json.loads(args.out.read_text()) if args.out.exists() else []
    done = {(r["parameter"], r["value"]) for r in rows}
    for name, value, change in artery_cases(nominal):
        if (name, value) in done:
            continue
        p = LayeredWrist(**{**base, **change})
        c0 = time.process_time()
        fem = SlabArteryFEM(p, resolution)
        dz = fem.artery_effect(SIGMAS, [(float(p.e1), float(p.e2))])[:, 0]
        rows.append({"parameter": name, "value": value,
                     "params": {k: float(np.ravel(v)[0]) for k, v in p.flat().items()},
                     "sigma_blood": SIGMAS, "dz_fem": dz.tolist(), "tets": int(fem.n_tets),
                     "cpu_s": round(time.process_time() - c0, 1)})
        tmp = args.out.with_name(args.out.name + ".part")
        tmp.write_text(json.dumps(rows, indent=1))
        os.replace(tmp, args.out)
        print(name, value, np.round(dz, 5), f"{rows[-1]['cpu_s']} s", flush=True)


if __name__ == "__main__":
    main()
