"""The electrode-pair check: two-terminal impedance of the watch's pair E1-E2 on a phantom and
configuration a, for every skin and contact model (`studies.phantom.electrode_check`).

    python benchmarks/electrode_pair_check.py [--phantom female-26-bmi22] [--resolution quick]
        [--order 2] [--json FILE]

Prints one row per model beside the paper's electrode measurement (13.4 kohm, -15.9 deg:
a three-electrode saline cell, docs/measured.md) and the time taken.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from phantoms import montage as montages  # noqa: E402
from phantoms import presets  # noqa: E402
from studies.io import write_atomically  # noqa: E402
from studies.phantom import electrode_check  # noqa: E402
from studies.sweeps import study as sweeps  # noqa: E402
from studies.sweeps.compute import build_phantom  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--phantom", default="female-26-bmi22")
    ap.add_argument("--resolution", default="quick")
    ap.add_argument("--order", type=int, default=2, choices=(1, 2))
    ap.add_argument("--json", default=None)
    a = ap.parse_args(argv)
    t0 = time.perf_counter()
    anatomy = presets.load(a.phantom)
    phantom = build_phantom(anatomy, montages.montage("smartwatch", anatomy),
                            sweeps.mesh_resolution(a.resolution))
    t_mesh = time.perf_counter() - t0
    rows = electrode_check.check_rows(phantom, order=a.order)
    dt = time.perf_counter() - t0
    print(f"{a.phantom}, {a.resolution}, P{a.order}: {phantom.info.get('tetrahedra')} "
          f"tetrahedra (mesh {t_mesh:.0f} s, all {dt:.0f} s)")
    for r in rows:
        two, za = r["two_terminal_ohm"], r["config_a_ohm"]
        print(f"{r['skin']:8s} {r['contact']:12s} |Z| {r['magnitude_ohm']:8.0f} ohm "
              f"{r['phase_deg']:6.1f} deg  Z2 {two.real:7.0f} {two.imag:+7.0f}i   "
              f"a {za.real:6.2f} {za.imag:+6.2f}i")
    if a.json:
        data = {"phantom": a.phantom, "resolution": a.resolution, "order": a.order,
                "tetrahedra": phantom.info.get("tetrahedra"), "seconds": round(dt, 1),
                "rows": [{k: ([v.real, v.imag] if isinstance(v, complex) else v)
                          for k, v in r.items()} for r in rows]}
        text = json.dumps(data, indent=2) + "\n"
        write_atomically(a.json, lambda tmp: Path(tmp).write_text(text))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
