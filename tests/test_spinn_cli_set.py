"""``spinn train --set KEY=VALUE``: config overrides applied before the config checks."""
import pytest

from spinn.cli import apply_overrides, load_config
from studies.cli import main

QUICK = "spinn/configs/quick.toml"


def test_overrides_set_nested_values_and_leave_the_original():
    base = {"seed": 0, "data": {"pca_bp": 8}}
    out = apply_overrides(base, ["seed=2", "data.n_test_anatomies=4",
                                 'data.signals=["resistance", "reactance"]', "new.x=1.5"])
    assert out == {"seed": 2, "data": {"pca_bp": 8, "n_test_anatomies": 4,
                                       "signals": ["resistance", "reactance"]},
                   "new": {"x": 1.5}}
    assert base == {"seed": 0, "data": {"pca_bp": 8}}


@pytest.mark.parametrize("item, message", [
    ("seed", "KEY=VALUE"), ("=3", "KEY=VALUE"), ("data..x=1", "KEY=VALUE"),
    ("seed=abc", "not a TOML value"), ("seed.x=1", "not a table")])
def test_bad_overrides_are_one_error(item, message):
    with pytest.raises(ValueError, match=message):
        apply_overrides({"seed": 0}, [item])


def test_an_override_is_checked_like_the_file(tmp_path):
    cfg = load_config(QUICK, ["seed=3", "data.n_test_subjects=2"])
    assert cfg["seed"] == 3 and cfg["data"]["n_test_subjects"] == 2
    with pytest.raises(ValueError, match="nonsense"):
        load_config(QUICK, ["data.nonsense=1"])


def test_train_refuses_a_bad_override_before_any_work(tmp_path, capsys):
    data = tmp_path / "d.nc"
    data.write_bytes(b"")
    out = tmp_path / "out"
    with pytest.raises(SystemExit) as exc:
        main(["spinn", "train", QUICK, "--data", str(data), "--out", str(out),
              "--set", "train.phase1_epochs=-1"])
    assert exc.value.code == 2 and "phase1_epochs" in capsys.readouterr().err
    assert not out.exists()


def test_every_shipped_config_loads():
    from pathlib import Path
    configs = sorted((Path(__file__).resolve().parents[1] / "spinn" / "configs").glob("*.toml"))
    assert {p.name for p in configs} >= {"quick.toml", "quick-rx.toml", "cpu.toml", "study.toml"}
    for p in configs:
        load_config(p)


def test_study_config_is_cpu_config_with_less_physics_training():
    cpu, study = load_config("spinn/configs/cpu.toml"), load_config("spinn/configs/study.toml")
    differ = {k for k in cpu["train"] if cpu["train"][k] != study["train"].get(k)}
    assert differ == {"phase2_epochs", "phase3_epochs", "threads"}
    assert study["train"]["phase2_epochs"] < cpu["train"]["phase2_epochs"]
    assert study["train"]["phase3_epochs"] < cpu["train"]["phase3_epochs"]
    assert {k: v for k, v in cpu.items() if k != "train"} == \
        {k: v for k, v in study.items() if k != "train"}
