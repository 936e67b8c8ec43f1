"""The ``wrist-bioz`` command line: values, errors (exit 2, one line), demo outputs."""
import csv
import json
import subprocess
import sys

import pytest

from analytic import LayeredWrist, tetrapolar_impedance
from analytic.artery import artery_effect


def run(*args):
    return subprocess.run([sys.executable, "-m", "studies.cli", *args], capture_output=True,
                          text=True)


def test_analytic_default_is_nominal():
    res = run("analytic", "--json")
    assert res.returncode == 0
    out = json.loads(res.stdout)
    assert out["Z_ohm"] == pytest.approx(tetrapolar_impedance(LayeredWrist.nominal()), rel=1e-12)


def test_analytic_options_in_mm():
    res = run("analytic", "--json", "--skin-thickness-mm", "2.5", "--fat-thickness-mm", "1",
              "--artery-depth-mm", "6.5", "--artery-radius-mm", "1.5", "--sigma-blood", "0.8")
    expected = tetrapolar_impedance(LayeredWrist(skin_thickness=2.5e-3, fat_thickness=1e-3,
                                                 artery_depth=6.5e-3, artery_radius=1.5e-3,
                                                 sigma_blood=0.8))
    assert json.loads(res.stdout)["Z_ohm"] == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("args,field", [
    (["--sigma-skin", "-1"], "sigma_skin"),
    (["--artery-depth-mm", "2"], "artery_depth"),
    (["--e1-mm", "0"], "e1"),
])
def test_analytic_bad_input_one_line_exit_2(args, field):
    res = run("analytic", *args)
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("wrist-bioz: error:") and field in lines[0]
    assert "Traceback" not in res.stderr


def test_demo_writes_table_and_figure(tmp_path):
    res = run("demo", "--analytic-only", "--out", str(tmp_path / "demo"))
    assert res.returncode == 0, res.stderr
    table, figure = tmp_path / "demo" / "demo.csv", tmp_path / "demo" / "demo.png"
    assert f"table: {table}" in res.stdout and f"figure: {figure}" in res.stdout
    rows = list(csv.DictReader(table.open()))
    assert len(rows) == 50
    nominal = [r for r in rows if r["sweep"] == "sigma_blood_S_per_m"
               and abs(float(r["value"]) - 0.7) < 1e-9]
    assert float(nominal[0]["Z_ohm"]) == pytest.approx(tetrapolar_impedance(), rel=1e-8)
    assert figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not list((tmp_path / "demo").glob("*.part"))


@pytest.mark.slow
def test_validate_quick_writes_all_outputs(tmp_path):
    """The validate command end to end (133 s, the largest CI test: slow since 2026-12-17;
    its analytic-vs-FEM checks run in CI through tests/test_fem_layered.py and
    tests/test_artery.py)."""
    import xarray as xr

    out = tmp_path / "val"
    res = run("validate", "--quick", "--quiet", "--out", str(out))
    assert res.returncode == 0, res.stderr
    rows = list(csv.DictReader((out / "validation.csv").open()))
    assert list(rows[0]) == ["case", "model", "parameter", "value", "z_analytic", "z_fem",
                             "rel_diff", "dz_analytic", "dz_fem", "dz_rel_diff"]
    cases = {r["case"] for r in rows}
    assert {"potential", "sigma_blood", "gap", "nominal", "convergence", "artery"} <= cases
    # the artery case (issue 9): both analytical models against the FEM, row by row
    artery = [r for r in rows if r["case"] == "artery"]
    assert {(r["model"], r["parameter"], float(r["value"])) for r in artery} == {
        (m, p, v) for m in ("paper", "corrected")
        for p, v in (("sigma_blood_S_per_m", 0.3), ("sigma_blood_S_per_m", 1.1),
                     ("artery_radius_mm", 1.8))}
    nominal_wrist = LayeredWrist.nominal()
    for r in artery:
        changes = ({"sigma_blood": float(r["value"])} if r["parameter"].startswith("sigma")
                   else {"artery_radius": 1.8e-3, "artery_depth": 4.5e-3 + 1.8e-3})
        # the corrected column is analytic.artery's dZ, recomputed here from the module
        if r["model"] == "corrected":
            assert float(r["dz_analytic"]) == pytest.approx(
                float(artery_effect(nominal_wrist, **changes)), rel=1e-9)
            # within 3 % of this coarse FEM (the converged FEM: 0.32 %, docs/artery.md)
            assert float(r["dz_rel_diff"]) < 0.03
        else:
            # the paper's term: 14 % to 27x off (zero contrast is not zero in it)
            assert float(r["dz_rel_diff"]) > 0.1
    nominal = [r for r in rows if r["case"] == "nominal"][0]
    # the analytical column is the paper's model, recomputed here independently of the run
    assert float(nominal["z_analytic"]) == pytest.approx(tetrapolar_impedance(), rel=1e-9)
    # FEM artery effect at the nominal case: negative, and within 10 % of the converged
    # value of the full run (-1.2516 ohm; this quick mesh is coarse)
    assert -1.38 < float(nominal["dz_fem"]) < -1.12
    # Z agrees with the paper's model to 0.5 % at the nominal case (the layered part is exact)
    assert float(nominal["rel_diff"]) < 5e-3
    ds = xr.open_dataset(out / "validation.nc")
    assert ds.sizes["row"] == len(rows)
    assert (out / "validation.png").read_bytes()[:4] == b"\x89PNG"


def test_phantom_commands_refuse_bad_input_with_one_line(tmp_path, capsys):
    from studies.cli import main
    cases = [["impedance", "--phantom", "female-99"],
             ["impedance", "--phantom", "female-26-bmi22", "--config", "z"],
             ["impedance", "--phantom", "female-26-bmi22", "--offset-mm", "40"],
             ["impedance", "--phantom", "female-26-bmi22", "--frequency", "1"],
             ["phantom", "female-26-bmi22", "--out", str(tmp_path / "x.txt")],
             ["phantom", "female-26-bmi22", "--resolution", "coarse",
              "--out", str(tmp_path / "x.msh")]]
    for argv in cases:
        with pytest.raises(SystemExit) as exit_info:
            main(argv)
        assert exit_info.value.code == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("wrist-bioz: error: "), err
    assert list(tmp_path.iterdir()) == []
