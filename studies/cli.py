"""The ``wrist-bioz`` command line.

Every subcommand validates its input before any work: a bad value prints one line
``wrist-bioz: error: ...`` and exits with code 2 (no traceback, no output file).
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

#: CLI option -> (LayeredWrist field, factor to SI units)
_ANALYTIC_OPTIONS = {
    "sigma_skin": ("sigma_skin", 1.0, "skin conductivity (S/m)"),
    "sigma_fat": ("sigma_fat", 1.0, "subcutaneous fat conductivity (S/m)"),
    "sigma_muscle": ("sigma_muscle", 1.0, "muscle conductivity (S/m)"),
    "sigma_blood": ("sigma_blood", 1.0, "blood conductivity (S/m)"),
    "skin_thickness_mm": ("skin_thickness", 1e-3, "skin thickness (mm)"),
    "fat_thickness_mm": ("fat_thickness", 1e-3, "subcutaneous fat thickness (mm)"),
    "artery_radius_mm": ("artery_radius", 1e-3, "artery radius (mm, 0 = no artery)"),
    "artery_depth_mm": ("artery_depth", 1e-3, "depth of the artery centre line (mm)"),
    "artery_offset_mm": ("artery_offset", 1e-3, "lateral offset of the artery (mm)"),
    "e1_mm": ("e1", 1e-3, "current-to-voltage electrode gap e1 (mm)"),
    "e2_mm": ("e2", 1e-3, "voltage electrode gap e2 (mm)"),
}


def _cmd_analytic(args) -> int:
    from analytic import LayeredWrist, tetrapolar_impedance

    values = {}
    for option, (field, factor, _) in _ANALYTIC_OPTIONS.items():
        given = getattr(args, option)
        if given is not None:
            values[field] = given * factor
    params = LayeredWrist.nominal().replace(**values)
    z = tetrapolar_impedance(params)
    z_layered = tetrapolar_impedance(params, artery_radius=0.0)
    dz = z - tetrapolar_impedance(params, sigma_blood=params.sigma_muscle)
    if args.json:
        print(json.dumps({"Z_ohm": z, "Z_no_artery_ohm": z_layered, "dZ_ohm": dz}))
    else:
        print(f"Z = {z:.6f} ohm  (tetrapolar, paper eq. 37)")
        print(f"Z without artery = {z_layered:.6f} ohm")
        print(f"artery effect dZ = Z - Z(sigma_blood = sigma_muscle) = {dz:.6f} ohm")
    return 0


def _cmd_demo(args) -> int:
    from studies.demo import run_analytic_demo, run_demo

    if args.analytic_only:
        table, figure = run_analytic_demo(Path(args.out))
        print(f"table: {table}")
        print(f"figure: {figure}")
        return 0
    from studies.cli_sweeps import report_failures

    if args.workers is not None and args.workers < 1:
        raise ValueError(f"--workers {args.workers}: at least 1 needed")
    summary, paths = run_demo(Path(args.out), workers=args.workers, progress=not args.quiet)
    code = report_failures(summary, paths["store"])
    print(summary.line())
    print(f"analytical model: {paths['analytic_table']}, {paths['analytic_figure']}")
    print(f"table: {paths['table']}")
    print(f"figure: {paths['figure']}")
    return code


def _cmd_validate(args) -> int:
    from studies.validate import run_validation

    paths = run_validation(Path(args.out), quick=args.quick,
                           log=(lambda *_: None) if args.quiet else print,
                           resolution=args.resolution, cases=args.case)
    for kind, path in paths.items():
        print(f"{kind}: {path}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="wrist-bioz", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)

    analytic = sub.add_parser("analytic", help="tetrapolar impedance of the three-layer "
                                               "analytical model (defaults: nominal)")
    for option, (_, _, text) in _ANALYTIC_OPTIONS.items():
        analytic.add_argument("--" + option.replace("_", "-"), type=float, default=None,
                              help=text)
    analytic.add_argument("--json", action="store_true", help="print one JSON object")
    analytic.set_defaults(run=_cmd_analytic)

    demo = sub.add_parser("demo", help="small complete FEM study (blood conductivity sweep "
                                       "on one preset, a few minutes) and the analytical "
                                       "sweeps; prints where its table and figure are")
    demo.add_argument("--out", default="out/demo", help="output folder (default out/demo)")
    demo.add_argument("--analytic-only", action="store_true",
                      help="only the analytical sweeps (seconds)")
    demo.add_argument("--workers", type=int, default=None, help="local worker processes")
    demo.add_argument("--quiet", action="store_true", help="no progress bar")
    demo.set_defaults(run=_cmd_demo)
    validate = sub.add_parser("validate", help="analytical model vs FEM on the slab "
                                               "(Supp. Disc. 5.3 cases, convergence, truncation)")
    validate.add_argument("--quick", action="store_true", help="reduced set for CI (minutes)")
    validate.add_argument("--out", default="out/validate", help="output folder")
    validate.add_argument("--quiet", action="store_true", help="no progress lines")
    validate.add_argument("--resolution", type=float, default=1.0,
                          help="mesh size factor of the full run (default 1; 2 = coarser)")
    validate.add_argument("--case", action="append", default=None,
                          help="run only this case (repeatable; default all): potential, "
                               "sigma_blood, gap, nominal, convergence, truncation, artery")
    validate.set_defaults(run=_cmd_validate)

    from studies import cli_hemodynamics, cli_phantoms, cli_sensitivity, cli_sweeps
    cli_phantoms.add_commands(sub)
    cli_sweeps.add_commands(sub)
    cli_sensitivity.add_commands(sub)
    cli_hemodynamics.add_commands(sub)
    from spinn import cli as cli_spinn
    cli_spinn.add_commands(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.run(args)
    except ValueError as exc:
        parser.exit(2, f"wrist-bioz: error: {exc}\n")


if __name__ == "__main__":
    sys.exit(main())
