"""The virtual cohort (`studies.cohort`, ``wrist-bioz cohort``) without FEM: the draws are
deterministic, in the tables' ranges and of Group 1's sex proportion; every member is a valid
anatomy; a stand-in compute writes the promised files and a rerun reuses every member; bad
inputs fail with one line and write nothing."""
import csv
import json
import math

import pytest
from fake_compute import fake_cohort_compute

from studies.cli import main
from studies.cohort import sampling, study
from studies.cohort.execute import run_cohort
from studies.cohort.sampling import TABLE, CohortSpec, member_anatomy, sample_cohort
from studies.cohort.study import CohortOptions, plan_cohort

N = 12


@pytest.fixture(scope="module")
def cohort():
    return sample_cohort(N, seed=3)


def test_draws_are_deterministic_and_prefix_stable(cohort):
    assert sample_cohort(N, seed=3) == cohort
    assert sample_cohort(5, seed=3) == cohort[:5]          # member k: the same in any size
    assert sample_cohort(5, seed=4) != cohort[:5]
    assert [m.id for m in cohort] == [f"member-{i:03d}" for i in range(N)]


def test_draws_within_the_tables_ranges(cohort):
    spec = CohortSpec()
    names = {"wrist_circumference_cm": "wrist_circumference", "bmi": "bmi",
             "radial_depth_mm": "radial_depth", "ulnar_depth_mm": "ulnar_depth",
             "radial_major_diameter_mm": "radial_major_diameter",
             "radial_minor_diameter_mm": "radial_minor_diameter",
             "ulnar_major_diameter_mm": "ulnar_major_diameter",
             "ulnar_minor_diameter_mm": "ulnar_minor_diameter",
             "dermis_thickness_mm": "dermis_thickness"}
    for m in cohort:
        for p, field in names.items():
            d = spec.get(m.sex, p)
            assert d.low <= getattr(m, field) <= d.high, (m.id, p)
        assert 0.25e-3 <= m.fat_thickness <= 1.0e-3
        assert m.radial_minor_diameter <= m.radial_major_diameter
    # the female wrist comes from Group 1a (13-16.5 cm), not the row with the 4.7 cm outlier
    assert TABLE["wrist_circumference_cm"]["female"][:4] == (14.97, 0.88, 13.0, 16.5)


def test_sex_proportion_is_group1s():
    sexes = [sampling.sex_of(i) for i in range(75)]
    assert sexes.count("male") == 39 and sexes.count("female") == 36
    for k in (1, 10, 40):
        assert sexes[:k].count("male") == math.floor(k * 39 / 75 + 0.5)


def test_every_member_builds_a_valid_anatomy(cohort):
    for m in cohort:
        a = member_anatomy(m)                         # validated by WristAnatomy itself
        radial = a.artery("radial_artery")
        assert radial.radius == pytest.approx(m.radial_radius, rel=1e-6)
        assert radial.depth == pytest.approx(m.centre_depth("radial"), rel=1e-6)
        assert a.circumference == pytest.approx(m.wrist_circumference, rel=1e-6)
        assert a.meta["sex"] == m.sex


def test_a_refused_draw_is_redrawn(monkeypatch):
    plain = sample_cohort(2, seed=3)
    real = sampling.member_anatomy

    def refuse_three(member):
        if member.index == 1 and member.redraws < 3:
            raise ValueError("refused")
        return real(member)
    monkeypatch.setattr(sampling, "member_anatomy", refuse_three)
    members = sampling.sample_cohort(2, seed=3)
    assert members[0] == plain[0]
    assert members[1].redraws >= max(3, plain[1].redraws)
    assert members[1] == sampling.draw_member(1, 3, CohortSpec(), members[1].redraws)


def test_points_hold_what_the_result_depends_on(cohort):
    a, = plan_cohort(cohort[:1], CohortOptions(n=1))
    b, = plan_cohort(cohort[:1], CohortOptions(n=1, skin="dry", contact="none"))
    c, = plan_cohort(cohort[:1], CohortOptions(n=1, checks=2))
    point = a.points[0]
    for key in ("member", "anatomy_digest", "preset_digest", "resolution", "skin", "contact",
                "frequency", "config", "order", "source", "n_beats", "beat_seed", "n_checks"):
        assert key in point, key
    assert a.key == "member-000" and point != b.points[0] and point != c.points[0]
    assert (point["skin"], point["contact"]) == ("layered", "rosell1988")    # the default


def test_run_writes_the_promised_files_and_a_rerun_reuses_every_member(tmp_path, capsys,
                                                                        monkeypatch):
    monkeypatch.setattr(study, "compute_member", fake_cohort_compute)
    out = tmp_path / "out"
    argv = ["cohort", "--n", "6", "--seed", "3", "--quick", "--out", str(out), "--quiet",
            "--workers", "1"]
    assert main(argv) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[-1] == "points: 6 computed, 0 reused"
    with open(out / "cohort.csv") as handle:
        reader = csv.DictReader(handle)
        rows = list(reader)
    head = ["id", "sex", "wrist_circumference_cm", "bmi", "radial_depth_mm", "radial_radius_mm",
            "skin_thickness_mm", "fat_thickness_mm"]
    assert reader.fieldnames[:len(head)] == head
    assert {"R_ohm", "X_ohm", "p2p_R_mohm"} <= set(reader.fieldnames)
    assert len(rows) == 6 and all(float(r["R_ohm"]) > 0 for r in rows)
    summary = json.loads((out / "summary.json").read_text())
    for key in ("n", "R_ohm_mean", "R_ohm_sd", "p2p_R_mohm_mean", "p2p_R_mohm_sd", "by_sex",
                "measured", "comparison", "p2p_R_mohm_floored_mean"):
        assert key in summary, key
    assert summary["n"] == 6
    assert summary["measured"]["group1"]["R_ohm_mean"] == 26.37
    assert summary["measured"]["clinical"]["p2p_R_mohm_min"] == 7.01
    assert (out / "cohort.png").stat().st_size > 1000
    assert main(argv) == 0
    assert capsys.readouterr().out.strip().splitlines()[-1] == "points: 0 computed, 6 reused"


def test_run_cohort_api_with_a_larger_n_reuses_the_smaller(tmp_path):
    out = tmp_path / "o"
    run_cohort(CohortOptions(n=3, seed=3), out, workers=1, progress=False,
               compute=fake_cohort_compute)
    s, _ = run_cohort(CohortOptions(n=4, seed=3), out, workers=1, progress=False,
                      compute=fake_cohort_compute)
    assert s.line() == "points: 1 computed, 3 reused"


@pytest.mark.parametrize("extra,words", [
    (["--n", "0"], ["n = 0", ">= 1"]),
    (["--skin", "oily"], ["skin = 'oily'", "dry", "layered"]),
    (["--contact", "nan"], ["contact", "real part >= 0"]),
    (["--contact", "-0.02"], ["contact", "real part >= 0"]),
    (["--checks", "0"], ["checks = 0", "1 to 50"]),
    (["--beats", "0"], ["beats"]),
    (["--resolution", "coarse"], ["resolution"]),
    (["--n", "100000"], ["--n", "--force"]),
])
def test_bad_input_one_line_nothing_written(tmp_path, capsys, extra, words):
    out = tmp_path / "out"
    with pytest.raises(SystemExit) as info:
        main(["cohort", "--out", str(out), "--quiet"] + extra)
    assert info.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("wrist-bioz: error: "), err
    assert all(w in err[0] for w in words), err[0]
    assert not out.exists()


@pytest.mark.parametrize("body,words", [
    ("[female.wrist_circumference_cm]\nmean = 4.7\n",
     ["female.wrist_circumference_cm.mean = 4.7 cm", "allowed range 13 to 16.5 cm",
      "Group 1a"]),
    ("[male.radial_depth_mm]\nmax = 6.0\n", ["male.radial_depth_mm.max = 6 mm", "1.5 to 5 mm"]),
    ("[male.bmi]\nsd = -1\n", ["sd", ">= 0"]),
    ("[male.shoe_size]\nmean = 1\n", ["shoe_size", "unknown parameter"]),
])
def test_a_distribution_outside_its_tables_range_fails(tmp_path, capsys, body, words):
    path = tmp_path / "d.toml"
    path.write_text(body)
    out = tmp_path / "out"
    with pytest.raises(SystemExit):
        main(["cohort", "--distributions", str(path), "--out", str(out), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and all(w in err[0] for w in words), err
    assert not out.exists()


def test_overrides_within_range_change_the_draws():
    spec = CohortSpec().with_overrides({"female": {"wrist_circumference_cm": {
        "mean": 15.5, "sd": 0.0}}})
    women = [m for m in sample_cohort(6, 3, spec) if m.sex == "female"]
    assert women and all(m.wrist_circumference == pytest.approx(0.155) for m in women)


def test_sensitivity_moves_one_parameter_per_case_on_the_same_beats(tmp_path):
    """`studies.cohort.sensitivity`: each case differs from the nominal member in its group's
    fields alone (one SD, or the watch offset), all on member 0's beats; the rows' changes
    are against the nominal case (the fake compute's closed form gives the signs)."""
    from studies.cohort import sensitivity
    from studies.runner import run_tasks
    cases = sensitivity.sensitivity_cases("female")
    base = cases[0][1]
    dist = sensitivity.distributions("female")
    for case, member, offset in cases[1:]:
        changed = {f for f in sensitivity.GROUPS.get(case, ())
                   if getattr(member, f) != getattr(base, f)}
        assert changed == set(sensitivity.GROUPS.get(case, ())), case
        for f in changed:
            assert getattr(member, f) == pytest.approx(
                min(dist[f].mean + dist[f].sd, dist[f].high))
        assert (offset > 0) == (case == "watch_offset")
    tasks = sensitivity.plan_sensitivity(cases, CohortOptions(n=1, resolution="quick"))
    points = [t.points[0] for t in tasks]
    assert len({json.dumps(p, sort_keys=True) for p in points}) == len(cases)
    assert {p["beat_seed"] for p in points} == {points[0]["beat_seed"]}
    assert points[-1]["montage_offset"] == sensitivity.WATCH_OFFSET
    assert "montage_offset" not in points[0]
    summary = run_tasks(tasks, fake_cohort_compute, tmp_path, workers=1, progress=False)
    assert summary.failed == 0
    rows = {r["case"]: r for r in sensitivity.sensitivity_rows(cases, tasks, tmp_path)}
    assert rows["nominal"]["d_R_ohm"] == 0
    assert rows["dermis_thickness"]["d_R_ohm"] > 0        # fake: R grows with the skin
    assert rows["radial_depth"]["d_p2p_R_mohm"] < 0       # fake: p2p falls with depth
    assert rows["radial_diameters"]["d_p2p_R_mohm"] > 0
