"""The README's main job for now: a small, complete analytical study on the nominal wrist.

It sweeps the two quantities a heartbeat modulates, artery radius (Supplementary Table 1
range 0.62-1.82 mm) and blood conductivity (the FEM sweep range 0.3-1.1 S/m), one at a
time around the nominal model (like Fig. 3c), and writes a table and a figure.
"""
from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from analytic import LayeredWrist, tetrapolar_impedance

from .outputs import write_atomically

RADII = np.linspace(0.62e-3, 1.82e-3, 25)
SIGMAS = np.linspace(0.3, 1.1, 25)


def run_demo(out_dir: Path) -> tuple[Path, Path]:
    """Compute the sweeps, write ``demo.csv`` and ``demo.png`` in ``out_dir``."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir.mkdir(parents=True, exist_ok=True)
    nominal = LayeredWrist.nominal()
    z_nominal = tetrapolar_impedance(nominal)
    z_radius = tetrapolar_impedance(nominal, artery_radius=RADII)
    z_sigma = tetrapolar_impedance(nominal, sigma_blood=SIGMAS)
    z_layered = tetrapolar_impedance(nominal, artery_radius=0.0)

    rows = [("artery_radius_m", r, z) for r, z in zip(RADII, z_radius)]
    rows += [("sigma_blood_S_per_m", s, z) for s, z in zip(SIGMAS, z_sigma)]
    table = out_dir / "demo.csv"

    def write_table(tmp):
        with open(tmp, "w", newline="") as handle:
            _write_rows(csv.writer(handle))

    def _write_rows(writer):
        writer.writerow(["sweep", "value", "Z_ohm", "dZ_vs_nominal_ohm",
                         "percent_change_vs_nominal"])
        for sweep, value, z in rows:
            writer.writerow([sweep, f"{value:.6g}", f"{z:.9f}", f"{z - z_nominal:.9f}",
                             f"{100 * (z - z_nominal) / z_nominal:.6f}"])

    write_atomically(table, write_table)

    fig, axes = plt.subplots(1, 2, figsize=(9, 3.6), constrained_layout=True)
    axes[0].plot(RADII * 1e3, z_radius, "o-", ms=3)
    axes[0].set(xlabel="artery radius (mm)", ylabel="Z (ohm)",
                title="radius sweep (sigma_blood = 0.7 S/m)")
    axes[1].plot(SIGMAS, z_sigma, "o-", ms=3, color="C3")
    axes[1].set(xlabel="blood conductivity (S/m)", ylabel="Z (ohm)",
                title="blood conductivity sweep (a = 1.22 mm)")
    for ax in axes:
        ax.axhline(z_nominal, color="0.6", lw=0.8, ls="--")
        ax.grid(alpha=0.3)
    fig.suptitle(f"Three-layer analytical wrist model (paper eq. 37): nominal Z = "
                 f"{z_nominal:.3f} ohm, no artery {z_layered:.3f} ohm")
    figure = out_dir / "demo.png"
    try:
        write_atomically(figure, lambda tmp: fig.savefig(tmp, dpi=120, format="png"))
    finally:
        plt.close(fig)
    return table, figure
