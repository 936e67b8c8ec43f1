"""Side-by-side Sobol indices: ours (DIR/sobol.csv from `wrist-bioz gsa`) vs the paper's
Supplementary Tables 2 (conductivity) and 3 (resistance).

    python benchmarks/gsa_vs_paper.py conductivity out/gsa_conductivity
    python benchmarks/gsa_vs_paper.py resistance out/gsa_resistance

Prints one markdown table per output (S1 and ST, ours and the paper's, |difference|) and,
per output, whether the parameters with S1 >= 0.1 in the paper come in the same order with
S1 within 0.1.  The paper's numbers below are transcribed from the tables (S1, ST).
"""
from __future__ import annotations

import sys

import pandas as pd

PAPER = {
    "conductivity": {
        "order": ["heart_rate", "young_modulus", "wall_thickness_ratio", "blood_density",
                  "wall_density", "blood_viscosity", "radial_radius_base",
                  "mean_wall_shear_stress", "hematocrit", "plasma_conductivity",
                  "rbc_axis_ratio", "membrane_shear_modulus", "bp"],
        "mean": [(1.424e-04, 3.103e-04), (9.734e-04, 1.222e-03), (1.046e-03, 1.214e-03),
                 (1.156e-06, 1.935e-07), (6.063e-08, 1.490e-10), (1.570e-05, 5.795e-05),
                 (2.129e-04, 2.776e-04), (3.662e-04, 7.334e-04), (5.725e-01, 5.787e-01),
                 (4.156e-01, 4.214e-01), (1.565e-04, 2.973e-04), (-1.380e-05, 2.946e-05),
                 (3.014e-03, 3.357e-03)],
        "peak_to_peak": [(4.072e-02, 1.674e-01), (2.730e-02, 2.212e-01),
                         (2.433e-02, 2.190e-01), (-7.910e-05, 4.809e-04),
                         (3.113e-06, 5.468e-07), (9.166e-06, 4.947e-02),
                         (5.464e-02, 2.086e-01), (4.967e-02, 3.119e-01),
                         (2.091e-03, 2.505e-03), (9.031e-02, 1.005e-01),
                         (1.836e-02, 1.050e-01), (-1.684e-04, 1.122e-02),
                         (2.460e-01, 6.518e-01)],
        "time_of_min": [(-6.917e-04, 2.817e-01), (3.634e-03, 3.144e-01),
                        (5.291e-03, 3.161e-01), (-1.608e-04, 1.272e-02),
                        (-7.990e-05, 8.307e-04), (1.650e-03, 1.483e-01),
                        (1.303e-03, 4.355e-01), (4.806e-02, 4.103e-01),
                        (-1.396e-04, 1.991e-03), (-3.630e-05, 1.034e-04),
                        (2.903e-03, 1.085e-01), (1.152e-03, 6.226e-02),
                        (2.359e-01, 9.030e-01)],
        "time_of_max": [(7.988e-02, 3.638e-01), (4.392e-02, 2.768e-01),
                        (4.317e-02, 2.756e-01), (1.412e-04, 2.606e-02),
                        (-7.206e-04, 2.039e-02), (2.197e-03, 8.186e-02),
                        (9.542e-02, 3.919e-01), (2.462e-03, 6.989e-02),
                        (-7.267e-04, 2.074e-02), (1.854e-04, 1.918e-02),
                        (5.150e-02, 3.040e-01), (2.152e-02, 1.970e-01),
                        (2.235e-01, 6.280e-01)],
    },
    "resistance": {
        "order": ["skin_thickness", "fat_thickness", "artery_offset", "radial_radius_base",
                  "bp"],
        "mean": [(2.756e-04, 4.849e-03), (5.721e-03, 2.883e-02), (3.817e-01, 4.973e-01),
                 (4.926e-01, 5.875e-01), (2.370e-03, 3.601e-03)],
        "peak_to_peak": [(1.411e-03, 1.750e-02), (2.510e-03, 3.189e-02),
                         (2.114e-01, 3.122e-01), (5.394e-01, 6.542e-01),
                         (1.008e-01, 1.729e-01)],
        "time_of_min": [(4.395e-03, 1.460e-01), (3.688e-04, 2.326e-01),
                        (5.895e-03, 2.551e-01), (2.767e-03, 2.395e-01),
                        (7.218e-01, 9.707e-01)],
        "time_of_max": [(-4.436e-04, 8.017e-02), (8.487e-04, 1.086e-01),
                        (2.252e-02, 2.576e-01), (2.759e-02, 4.589e-01),
                        (4.587e-01, 9.289e-01)],
    },
}


def compare(kind: str, table: pd.DataFrame, ours_for: dict | None = None) -> str:
    """Markdown tables; ``ours_for`` maps a paper output to our output name (e.g. the
    paper's resistance 'mean' to our 'artery_mean')."""
    ref = PAPER[kind]
    ours_for = ours_for or {}
    lines = []
    for out in ("mean", "peak_to_peak", "time_of_min", "time_of_max"):
        name = ours_for.get(out, out)
        t = table[table["output"] == name].set_index("parameter")
        lines.append(f"\n**{out}** (ours: `{name}`)\n")
        lines.append("| parameter | S1 ours | S1 paper | ST ours | ST paper |")
        lines.append("|---|---|---|---|---|")
        for p, (s1, st) in zip(ref["order"], ref[out]):
            lines.append(f"| {p} | {t.loc[p, 'S1']:.3f} ± {t.loc[p, 'S1_conf']:.3f} | "
                         f"{s1:.3f} | {t.loc[p, 'ST']:.3f} ± {t.loc[p, 'ST_conf']:.3f} | "
                         f"{st:.3f} |")
        dom = sorted([(s1, p) for p, (s1, _) in zip(ref["order"], ref[out]) if s1 >= 0.1],
                     reverse=True)
        ours_order = [p for _, p in sorted([(t.loc[p, "S1"], p) for _, p in dom],
                                           reverse=True)]
        within = all(abs(t.loc[p, "S1"] - s) <= 0.1 for s, p in dom)
        lines.append(f"\ndominant (paper S1 >= 0.1): {[p for _, p in dom]}; same order: "
                     f"{ours_order == [p for _, p in dom]}; all within 0.1: {within}")
    return "\n".join(lines)


if __name__ == "__main__":
    kind, folder = sys.argv[1], sys.argv[2]
    tab = pd.read_csv(f"{folder}/sobol.csv")
    print(compare(kind, tab))
    if kind == "resistance" and "artery_mean" in set(tab["output"]):
        print("\n--- with the paper's mean resistance compared to our artery_mean ---")
        print(compare(kind, tab, {"mean": "artery_mean"}).split("\n**peak_to_peak**")[0])
