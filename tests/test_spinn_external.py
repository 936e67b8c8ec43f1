"""External test sets (`spinn.data.load_external_split`, ``evaluate(external=...)``,
``spinn evaluate --external``): every beat of a separately built dataset preprocessed with a
trained model's constants, its metrics block and figure, and the bad inputs."""
import json
import sys
import types

import numpy as np
import pytest
from test_spinn_evaluate import _StandIn

from analytic.units import MMHG
from spinn.data import PCAFilter, load_external_split, load_spinn_data, tiny_dataset
from spinn.evaluate import METRIC_KEYS
from studies.cli import main

CONFIG = {"data": {"n_test_subjects": 1, "metadata": ["young_modulus"]},
          "baselines": {"mlp_hidden": [8], "mlp_max_iter": 10}}


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    folder = tmp_path_factory.mktemp("ext")
    train = tiny_dataset(folder / "train.nc", n_beats=90, n_subjects=4, seed=0)
    other = tiny_dataset(folder / "other.nc", n_beats=40, n_subjects=2, seed=5)
    return train, other


def test_external_split_uses_the_models_filters_and_normalisation(files):
    train, other = files
    data = load_spinn_data(train, CONFIG, seed=3)
    ext, counts = load_external_split(other, data.scales)
    import xarray as xr
    with xr.open_dataset(other) as ds:
        bp, res = ds["bp"].values, ds["resistance"].values
        period, young = ds["period"].values, ds["young_modulus"].values
    # which beats pass: recomputed here from the saved filters' mean, components, threshold
    keep = np.ones(bp.shape[0], bool)
    for name, x in (("resistance", res), ("bp", bp)):
        rec = data.scales["pca"][name]
        comp, mean = np.asarray(rec["components"]), np.asarray(rec["mean"])
        d = x - mean
        err = np.linalg.norm(d - d @ comp.T @ comp, axis=1) / np.linalg.norm(x, axis=1)
        keep &= err <= rec["threshold"]
    assert counts["beats_in_files"] == 40 and counts["kept"] == keep.sum() == ext.n
    assert np.array_equal(ext.bp, bp[keep])
    m, s = np.asarray(data.scales["aug_mean"]), np.asarray(data.scales["aug_sd"])
    raw = np.column_stack([period, res.mean(axis=1), young])[keep]
    assert np.allclose(ext.aug, (raw - m) / s, rtol=0, atol=1e-12)
    assert data.scales["aug_names"] == ["period", "mean_resistance", "young_modulus"]


def test_external_split_of_the_training_file_keeps_what_the_splits_kept(files):
    train, _ = files
    data = load_spinn_data(train, CONFIG, seed=3)
    ext, _ = load_external_split(train, data.scales)
    kept = np.sort(np.concatenate([s.row for s in data.splits().values()]))
    assert np.array_equal(ext.row, kept)
    test = data.test
    rows = np.searchsorted(ext.row, test.row)
    assert np.allclose(ext.aug[rows], test.aug, atol=1e-12)


def test_unseen_beats_are_those_whose_source_beat_is_not_in_training(files):
    from spinn.evaluate import unseen_beats
    train, _ = files
    data = load_spinn_data(train, CONFIG, seed=3)
    ext, _ = load_external_split(train, data.scales)
    mask = unseen_beats(ext, data.train)
    assert mask.sum() == ext.n - data.train.n
    assert not np.isin(ext.row[mask], data.train.row).any()


def test_pca_filter_error_matches_the_definition():
    x = np.random.default_rng(1).normal(size=(30, 8)) + 5.0
    f = PCAFilter.fit(x, 2)
    y = x[:3]
    d = y - f.mean
    ref = np.linalg.norm(d - d @ f.components.T @ f.components, axis=1) / np.linalg.norm(y, axis=1)
    assert np.allclose(f.error(y), ref)


def _stand_in_model(monkeypatch, tmp_path, train):
    data = load_spinn_data(train, CONFIG, seed=2)
    model_dir = tmp_path / "model"
    model_dir.mkdir()
    (model_dir / "model.json").write_text(json.dumps({"config": CONFIG,
                                                      "scales": data.scales}))
    fake = types.ModuleType("spinn.predict")
    fake.load_model = lambda d, device="cpu": (_StandIn(), json.loads(
        (d / "model.json").read_text()))
    fake.predict = lambda model, meta, split, fields_at=None: {"bp": split.bp + 2 * MMHG}
    monkeypatch.setitem(sys.modules, "spinn.predict", fake)
    return model_dir


def test_evaluate_reports_each_external_set(files, tmp_path, monkeypatch):
    train, other = files
    model_dir = _stand_in_model(monkeypatch, tmp_path, train)
    from spinn.evaluate import evaluate
    lines = []
    m = evaluate(model_dir, train, velocity_beats=0, log=lines.append,
                 external={"other": other, "again": [other]})
    table = lines[-1].splitlines()
    assert any(r.startswith("other ") and " spinn " in r for r in table)
    assert set(m["external"]) == {"other", "again"}
    block = m["external"]["other"]
    assert {"spinn", "encoder_af", "linear", "mlp"} <= set(block)
    assert block["spinn"]["sbp_mae"] == pytest.approx(2.0) and block["spinn"]["n"] > 0
    assert m["external"]["again"]["linear"] == block["linear"]
    assert m["info"]["external"]["other"]["beats_in_files"] == 40
    # tiny datasets number their beats from 0: the other file's beats share (record, index)
    # with training beats only where the records' names coincide
    unseen = m["info"]["external"]["other"]["beats_unseen_in_training"]
    assert 0 <= unseen <= block["spinn"]["n"]
    assert ("spinn_unseen_beats" in block) == (unseen > 0)
    for b in block.values():
        assert set(METRIC_KEYS) <= set(b)
    for f in ("prediction.png", "external_prediction.png"):
        assert (model_dir / f).read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize("item, message", [
    ("nofile", "NAME=FILE"), ("a:b=x.nc", "NAME=FILE"), ("ok=missing.nc", "does not exist")])
def test_cli_refuses_a_bad_external_before_any_work(files, tmp_path, capsys, item, message):
    train, _ = files
    model = tmp_path / "m"
    model.mkdir()
    (model / "model.json").write_text("{}")
    with pytest.raises(SystemExit) as exc:
        main(["spinn", "evaluate", "--model", str(model), "--data", str(train),
              "--external", item])
    assert exc.value.code == 2 and message in capsys.readouterr().err
    assert sorted(p.name for p in model.iterdir()) == ["model.json"]


def test_an_external_set_without_the_models_metadata_is_one_error(files, tmp_path):
    train, other = files
    data = load_spinn_data(train, CONFIG, seed=3)
    import xarray as xr
    with xr.open_dataset(other) as ds:
        ds.drop_vars("young_modulus").to_netcdf(tmp_path / "no_young.nc")
    with pytest.raises(ValueError, match="young_modulus"):
        load_external_split(tmp_path / "no_young.nc", data.scales)
