"""Speed of the analytical model's paths, measured in one run on one random batch.

GSA-style batch: skin and SAT thickness, artery offset, radius and blood conductivity
drawn uniformly over Supplementary Table 1's ranges, everything else nominal.

    python benchmarks/analytic_speed.py            # full run (~3-4 min on 2 cores)
    python benchmarks/analytic_speed.py --quick    # smaller batches

Prints evaluations per second of the general path, of the fast time-series path (one
geometry, long series; and per 100-sample beat including the per-geometry set-up), of the
adaptive reference, the ratios, the wall time of a 700,000-evaluation batch, and the
largest difference between the paths and the reference on the samples the reference ran.
"""
from __future__ import annotations

import argparse
import os
import platform
import sys
import time
import warnings

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from analytic import TABLE1_RANGES, ArterySeries, LayeredWrist, tetrapolar_impedance  # noqa: E402
from analytic.reference import reference_tetrapolar_impedance  # noqa: E402


def gsa_batch(n: int, seed: int = 1) -> LayeredWrist:
    rng = np.random.default_rng(seed)
    u = lambda k: rng.uniform(TABLE1_RANGES[k][1], TABLE1_RANGES[k][2], n)
    radius = u("artery_radius")
    return LayeredWrist(skin_thickness=u("skin_thickness"), fat_thickness=u("fat_thickness"),
                        artery_offset=u("artery_offset"), artery_radius=radius,
                        sigma_blood=u("sigma_blood"),
                        artery_depth=TABLE1_RANGES["artery_top_depth"][0] + radius)


def row(p: LayeredWrist, i: int) -> LayeredWrist:
    return LayeredWrist(**{k: float(v[i]) for k, v in p.flat().items()})


def timed(fn, *args, **kw):
    start = time.perf_counter()
    out = fn(*args, **kw)
    return out, time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args()
    n_general = 5_000 if args.quick else 20_000
    n_big = 70_000 if args.quick else 700_000
    n_series = 1_000_000
    n_beats = 200 if args.quick else 1000
    n_reference = 2 if args.quick else 4

    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"python {platform.python_version()}")
    batch = gsa_batch(n_general)
    tetrapolar_impedance(row(batch, 0))                       # compile / warm up

    z_general, t_general = timed(tetrapolar_impedance, batch)
    rate_general = n_general / t_general

    # fast path, one geometry, one long series (radius +-6 %, blood conductivity +-2 %)
    geometry = row(batch, 0)
    phase = np.linspace(0, 2 * np.pi * 1000, n_series)
    radius = geometry.artery_radius * (1 + 0.06 * np.sin(phase))
    sigma = geometry.sigma_blood * (1 + 0.02 * np.cos(phase))
    _, t_setup = timed(ArterySeries, geometry)
    series = ArterySeries(geometry)
    _, t_series = timed(series.impedance, radius, sigma)
    rate_series = n_series / t_series

    # fast path per beat: a new geometry (from the batch) and 100 samples each time
    beat = np.sin(np.linspace(0, np.pi, 100)) ** 2
    start = time.perf_counter()
    for i in range(n_beats):
        g = row(batch, i)
        ArterySeries(g).impedance(g.artery_radius * (1 + 0.06 * beat),
                                  g.sigma_blood * (1 + 0.02 * beat))
    t_beats = time.perf_counter() - start
    rate_beats = 100 * n_beats / t_beats

    # adaptive reference on a few of the same samples
    warnings.simplefilter("ignore")
    t_ref, worst_z, worst_fast = 0.0, 0.0, 0.0
    for i in range(n_reference):
        g = row(batch, i)
        z_ref, dt = timed(reference_tetrapolar_impedance, g)
        t_ref += dt
        worst_z = max(worst_z, abs(z_general[i] / z_ref - 1))
        fast = ArterySeries(g).impedance(g.artery_radius, g.sigma_blood)
        worst_fast = max(worst_fast, abs(float(fast) / z_ref - 1))
    rate_ref = n_reference / t_ref

    _, t_big = timed(tetrapolar_impedance, gsa_batch(n_big, seed=2))

    print(f"general path : {rate_general:12,.0f} evaluations/s  ({n_general} GSA-style samples)")
    print(f"fast path    : {rate_series:12,.0f} samples/s      (one geometry, {n_series:,} "
          f"samples; set-up {1e3 * t_setup:.1f} ms)")
    print(f"fast per beat: {rate_beats:12,.0f} samples/s      ({n_beats} geometries x 100 "
          f"samples, set-up included)")
    print(f"reference    : {rate_ref:12.3f} evaluations/s  ({n_reference} samples, nested "
          f"adaptive quad)")
    print(f"ratio general / reference : {rate_general / rate_ref:12,.0f}")
    print(f"ratio fast / general      : {rate_series / rate_general:12,.0f}")
    print(f"{n_big:,}-sample batch, general path: {t_big:.1f} s")
    print(f"max |Z / Z_ref - 1| on the reference samples: general {worst_z:.1e}, "
          f"fast {worst_fast:.1e}")


if __name__ == "__main__":
    main()
