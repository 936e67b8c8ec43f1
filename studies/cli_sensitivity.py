"""``wrist-bioz sensitivity``: tissue contributions, sensitivity volumes, VTU and pictures of
one configuration of a preset's montage (docs/sensitivity.md).

Writes DIR/contributions.csv, DIR/volume.csv, DIR/sensitivity.vtu (optionally
DIR/sensitivity.vti), DIR/volume_resistance.png, DIR/isopotentials.png and DIR/summary.json
(inputs, mesh, impedance, the reciprocity identity's error).
"""
from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

from studies.outputs import write_atomically

MM = 1e-3
CONTRIBUTION_COLUMNS = ("tissue", "resistance_ohm", "reactance_ohm", "resistance_percent",
                        "reactance_percent")
VOLUME_COLUMNS = ("quantity", "threshold", "length_mm", "width_mm", "depth_mm",
                  "volume_mm3", "elements")


def _write_csv(path: Path, columns, rows) -> Path:
    def write(tmp):
        with open(tmp, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=columns, extrasaction="ignore")
            w.writeheader()
            for r in rows:
                w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v)
                            for k, v in r.items()})
    write_atomically(path, write)
    return path


def cameras(phantom) -> dict:
    """pyvista cameras (mm) in the montage's skin frame: ``top`` looks straight down the
    inward normal onto the electrodes, ``oblique`` from the radial side and above, ``side``
    along the width axis onto the longitudinal section through the centre; forearm axis up."""
    origin, axes = phantom.montage.frame(phantom.anatomy)
    o = origin / MM
    length, width, depth = axes
    up = tuple(length)
    return {"top": (tuple(o - 170 * depth), tuple(o), up),
            "oblique": (tuple(o - 130 * depth + 110 * width), tuple(o + 15 * depth), up),
            "side": (tuple(o + 180 * width + 15 * depth), tuple(o + 15 * depth), up)}


def write_outputs(phantom, sens, out: Path, thresholds=(0.95, 0.99), voxel: float | None = None,
                  inputs: dict | None = None) -> dict[str, Path]:
    """Every output of ``wrist-bioz sensitivity`` for a computed ``sens``; returns paths."""
    from fem.export import to_pyvista, voxelise, write_vti, write_vtu
    from fem.pictures import render_isopotentials, render_volume
    from studies.phantom_sensitivity import volume_rows

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"contributions": _write_csv(out / "contributions.csv", CONTRIBUTION_COLUMNS,
                                         sens.contributions_table()),
             "volume": _write_csv(out / "volume.csv", VOLUME_COLUMNS,
                                  volume_rows(sens, phantom, thresholds))}
    mesh = phantom.tmesh.mesh
    paths["vtu"] = write_vtu(out / "sensitivity.vtu", mesh, sens, thresholds)
    if voxel is not None:
        paths["vti"] = write_vti(out / "sensitivity.vti",
                                 voxelise(to_pyvista(mesh, sens, thresholds), voxel))
    view = cameras(phantom)
    origin, axes = phantom.montage.frame(phantom.anatomy)
    paths["volume_picture"] = render_volume(
        phantom.tmesh, sens.density.real, sens.volume_mask(0.95, "resistance"),
        out / "volume_resistance.png", (view["oblique"], view["side"]),
        clip_normal=tuple(axes[1]), clip_origin=tuple(origin / MM),
        electrodes=sens.configuration, label="95 % resistance volume")
    paths["isopotential_picture"] = render_isopotentials(
        phantom.tmesh, np.real(sens.u_drive[sens.vertex_dofs]), out / "isopotentials.png",
        view["top"], electrodes=sens.configuration,
        title="drive potential (V/A)")
    z = sens.impedance
    summary = dict(inputs or {})
    summary.update({"configuration": list(sens.configuration),
                    "impedance_ohm": {"R": z.real, "X": z.imag},
                    "identity_relative_error": dict(zip(("R", "X"), sens.identity_error())),
                    "mesh": {k: phantom.info.get(k) for k in
                             ("tetrahedra", "vertices", "resolution", "min_quality")},
                    "frame": {"origin_m": origin.tolist(), "axes": axes.tolist()}})
    paths["summary"] = out / "summary.json"
    write_atomically(paths["summary"],
                     lambda tmp: Path(tmp).write_text(json.dumps(summary, indent=1)))
    return paths


def _cmd_sensitivity(args) -> int:
    from importlib.metadata import version

    from phantoms.wrist import anatomy_hash, build_wrist, resolution_factors
    from studies.cli_phantoms import _phantom_inputs, _resolution
    from studies.phantom_sensitivity import phantom_sensitivity

    resolution = _resolution(args)
    resolution_factors(resolution)
    thresholds = tuple(args.threshold)
    for q in thresholds:
        if not 0 < q <= 1:
            raise ValueError(f"--threshold {q!r}: allowed range (0, 1]")
    if args.voxel_mm is not None and not args.voxel_mm > 0:
        raise ValueError(f"--voxel-mm {args.voxel_mm!r}: allowed > 0")
    anatomy, layout = _phantom_inputs(args)
    layout.configuration(args.config)
    phantom = build_wrist(anatomy, layout, resolution)
    sens = phantom_sensitivity(phantom, args.frequency, args.config, order=args.order)
    inputs = {"phantom": args.phantom, "montage": args.montage, "config": args.config,
              "frequency_hz": args.frequency, "offset_mm": args.offset_mm,
              "order": args.order, "resolution": list(resolution_factors(resolution)),
              "mesh_hash": anatomy_hash(anatomy, layout, resolution),
              "version": version("wrist-bioz")}
    paths = write_outputs(phantom, sens, Path(args.out), thresholds,
                          None if args.voxel_mm is None else args.voxel_mm * MM, inputs)
    z = sens.impedance
    print(f"{args.phantom}, {args.montage} {args.config}, {args.frequency:g} Hz: "
          f"Z = {z.real:.3f} {z.imag:+.3f}i ohm ({phantom.info['tetrahedra']} tetrahedra, "
          f"P{args.order}); sum of K_e v_e off by {max(sens.identity_error()):.1e}")
    for kind, path in paths.items():
        print(f"{kind}: {path}")
    return 0


def add_commands(sub) -> None:
    from phantoms import montage as montages

    p = sub.add_parser("sensitivity", help="volume impedance density of a configuration: "
                                           "tissue contributions, 95 % volume, VTU, pictures")
    p.add_argument("--phantom", required=True, help="preset name or .toml file")
    p.add_argument("--montage", default="smartwatch",
                   help=f"electrode layout: {', '.join(montages.names())}")
    p.add_argument("--config", default="a", help="configuration name (default a)")
    p.add_argument("--frequency", type=float, default=50e3, help="Hz (default 50e3)")
    p.add_argument("--offset-mm", type=float, default=0.0,
                   help="lateral shift of the electrodes along the skin (mm)")
    p.add_argument("--resolution", default="default",
                   help="quick, default, fine, a size factor or 'body,electrodes'")
    p.add_argument("--quick", action="store_true", help="same as --resolution quick")
    p.add_argument("--order", type=int, default=2, choices=(1, 2),
                   help="Lagrange element order (default 2)")
    p.add_argument("--threshold", type=float, nargs="+", default=[0.95, 0.99],
                   help="volume thresholds as fractions (default 0.95 0.99)")
    p.add_argument("--voxel-mm", type=float, default=None,
                   help="also write sensitivity.vti resampled at this voxel size (mm)")
    p.add_argument("--out", required=True, help="output folder")
    p.set_defaults(run=_cmd_sensitivity)
