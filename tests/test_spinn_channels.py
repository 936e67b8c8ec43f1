"""sPINN signal channels (``[data] signals``) and test-exclusive anatomies
(``test_anatomies``, ``n_test_anatomies``) on an impedance dataset of a fake cohort (no FEM):
each channel preprocessed on its own, a tiny training with resistance and reactance whose
encoder reads two channels, the baselines on both, anatomies held out of every other split,
and the bad inputs (a channel the dataset lacks, splits the data cannot give) as one error
before any training."""
import json
import time
from pathlib import Path

import numpy as np
import pytest
import torch
from fake_cohort import fake_cohort

from spinn.baselines import features, fit_baselines
from spinn.data import check_data_config, load_spinn_data, tiny_dataset
from spinn.predict import load_model, predict
from spinn.train import train
from studies.cli import main
from studies.cohort.forward import cohort_surrogates
from studies.hemodynamic.dataset import make_dataset

ROOT = Path(__file__).resolve().parents[1]
RX = {"signals": ["resistance", "reactance"], "pca_resistance": 3, "pca_reactance": 3,
      "pca_bp": 3}
TINY = {"seed": 1,
        "model": {"encoding": 6, "hidden": 16, "layers": 2, "channels": [4, 8, 8],
                  "width": 16, "af_width": 16, "time_series": 4},
        "physics": {"pde": 32, "ic": 16, "bc": 32, "data": 32, "eval_points": 64,
                    "n_r": 4, "n_z": 3},
        "train": {"phase1_epochs": 2, "phase2_epochs": 1, "phase3_epochs": 1,
                  "batch_beats": 8, "threads": 1}}


@pytest.fixture(scope="module")
def rx_file(tmp_path_factory):
    """80 generator beats over the four members of a fake cohort (R and X)."""
    folder = tmp_path_factory.mktemp("rx")
    model = cohort_surrogates(fake_cohort(folder / "cohort", n=4))
    path = folder / "rx.nc"
    make_dataset("generator", "none", 80, seed=0, impedance_model=model).to_netcdf(path)
    return path


@pytest.fixture(scope="module")
def analytic_file(tmp_path_factory):
    return tiny_dataset(tmp_path_factory.mktemp("an") / "tiny.nc", n_beats=40, n_subjects=4)


def test_each_channel_is_normalised_on_its_own(rx_file):
    d = load_spinn_data(rx_file, {"data": RX}, seed=0)
    assert d.signals == ["resistance", "reactance"]
    assert d.train.signals.shape == (d.train.n, 2, d.scales["n_samples"])
    assert d.scales["aug_names"] == ["period", "mean_resistance", "mean_reactance"]
    assert set(d.scales["pca"]) == {"resistance", "reactance", "bp"}
    x = d.encoder_input(d.train)
    assert x.shape == d.train.signals.shape
    np.testing.assert_allclose(x.mean(axis=2), 0.0, atol=1e-9)          # per beat, channel
    np.testing.assert_allclose(x.reshape(d.train.n, 2, -1).transpose(1, 0, 2).reshape(2, -1)
                               .std(axis=1), 1.0, rtol=1e-9)             # training scale 1
    np.testing.assert_array_equal(d.train.signals[:, 0], d.train.resistance)
    one = load_spinn_data(rx_file, {"data": {**RX, "signals": ["reactance"]}}, seed=0)
    assert one.encoder_input(one.train).ndim == 2                     # (n, L): one channel
    assert one.scales["aug_names"] == ["period", "mean_reactance"]


def test_two_channel_training_runs_and_reads_two_channels(rx_file, tmp_path):
    cfg = {**TINY, "data": {**RX, "n_test_anatomies": 1}}
    data = load_spinn_data(rx_file, cfg, seed=1)
    out = train(cfg, data, tmp_path / "run", log=lambda *_: None)
    model, meta = load_model(out)
    assert model.encoder.conv[0].in_channels == 2 == model.n_signals
    assert model.decoder.deconv[-1].out_channels == 2
    assert meta["normalisation"]["signals"] == ["resistance", "reactance"]
    with torch.no_grad():
        code = model.encode(torch.as_tensor(data.encoder_input(data.val), dtype=torch.float32),
                            torch.as_tensor(data.val.aug, dtype=torch.float32))
        assert model.reconstruct(code).shape == (data.val.n, 2, data.scales["n_samples"])
    bp = predict(model, meta, data.test)["bp"]
    assert bp.shape == data.test.bp.shape and np.all(np.isfinite(bp))
    n_aug = data.train.aug.shape[1]
    assert features(data, data.test).shape == (data.test.n, 2 * data.scales["n_samples"] + n_aug)
    fitted = fit_baselines(data, {"baselines": {"models": ["linear"]}})
    assert np.all(np.isfinite(fitted["linear"].predict(data, data.test)))
    from spinn.evaluate import evaluate
    m = evaluate(out, rx_file, velocity_beats=2, log=None,
                 baseline_config={"baselines": {"models": ["linear"]}})
    held = sorted(set(data.test_anatomies.anatomy.tolist()))
    assert m["info"]["test_exclusive_anatomies"] == held and m["info"]["same_data"]
    assert m["info"]["signals"] == ["resistance", "reactance"]
    for name in ("spinn", "encoder_af", "linear"):
        assert m["test_anatomies"][name]["n"] == data.test_anatomies.n > 0


def test_held_out_anatomies_appear_in_no_other_split(rx_file):
    cfg = {"data": {**RX, "test_anatomies": ["member-002"], "n_test_anatomies": 1}}
    d = load_spinn_data(rx_file, cfg, seed=3)
    held = set(d.test_anatomies.anatomy.tolist())
    assert len(held) == 2 and "member-002" in held
    for split in (d.train, d.val, d.test, d.test_subjects):
        assert not held & set(split.anatomy.tolist())
    total = d.scales["counts"]["split"]["test_anatomies"]
    import xarray as xr
    with xr.open_dataset(rx_file) as ds:
        assert total == int(np.isin(ds["anatomy"].values, sorted(held)).sum())
    again = load_spinn_data(rx_file, cfg, seed=3)
    assert set(again.test_anatomies.anatomy.tolist()) == held


@pytest.mark.parametrize("data_cfg, message", [
    ({"n_test_anatomies": 4}, "n_test_anatomies = 4 is outside the allowed range: <= 3"),
    ({"test_anatomies": ["member-099"]}, "test_anatomies ['member-099'] are not anatomies"),
])
def test_anatomy_splits_the_data_cannot_give(rx_file, data_cfg, message):
    with pytest.raises(ValueError, match=message.replace("[", r"\[").replace("]", r"\]")):
        load_spinn_data(rx_file, {"data": data_cfg})


def test_a_dataset_without_the_requested_channel_or_anatomy(analytic_file):
    with pytest.raises(ValueError, match=r"data.signals .* asks for 'reactance', but data = "
                                         r".* has no variable 'reactance'"):
        load_spinn_data(analytic_file, {"data": RX})
    with pytest.raises(ValueError, match="data.n_test_anatomies holds out anatomies, but "
                                         ".* has no variable 'anatomy'"):
        load_spinn_data(analytic_file, {"data": {"n_test_anatomies": 1}})


@pytest.mark.parametrize("signals", [[], ["resistance", "resistance"], ["bp"], "resistance"])
def test_bad_signals_name_the_field(signals):
    with pytest.raises(ValueError, match="data.signals"):
        check_data_config({"data": {"signals": signals}})


def test_train_refuses_an_rx_config_on_an_analytic_dataset(analytic_file, tmp_path, capsys,
                                                           monkeypatch):
    def no_training(*args, **kwargs):
        raise AssertionError("the error must come before training")
    monkeypatch.setattr("spinn.train.train", no_training)
    t0 = time.perf_counter()
    with pytest.raises(SystemExit) as info:
        main(["spinn", "train", str(ROOT / "spinn" / "configs" / "quick-rx.toml"), "--data",
              str(analytic_file), "--out", str(tmp_path / "new"), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert info.value.code == 2 and len(err) == 1, err
    assert "data.signals" in err[0] and "'reactance'" in err[0] and "--forward" in err[0]
    assert not (tmp_path / "new").exists() and time.perf_counter() - t0 < 10


def test_quick_rx_is_quick_with_both_channels():
    from studies.io import read_toml
    quick = read_toml(ROOT / "spinn" / "configs" / "quick.toml", "config")
    rx = read_toml(ROOT / "spinn" / "configs" / "quick-rx.toml", "config")
    assert rx["data"].pop("signals") == ["resistance", "reactance"]
    assert rx["data"].pop("pca_reactance") == quick["data"]["pca_resistance"]
    assert rx == quick
    assert json.dumps(check_data_config(quick)["signals"]) == '["resistance"]'
