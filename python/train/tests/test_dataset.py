"""The dataset loader: shapes, exact 20 ms targets, normalisation, split, errors."""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
import torch

from bilate.dataset import (
    BadRecordError,
    CorruptFileError,
    DatasetConfig,
    DatasetConfigError,
    DatasetError,
    EmptyFolderError,
    LengthMismatchError,
    MissingChannelError,
    Normalizer,
    load_trials,
    read_trial,
    residual_base,
    sequences,
)

STEPS = 349  # 7000 samples, stride 20, lead 20: floor((7000 - 1 - 20 - phi) / 20) + 1


@pytest.mark.parametrize(("method", "dims"), [("sm-4ch", 9), ("ss-4ch", 9), ("sm-wo-force", 6)])
def test_shapes_three_trials_all_phases(three_trials: Path, method: str, dims: int) -> None:
    data = load_trials(three_trials, method, val_fraction=0.0)
    assert data.train.x.shape == (3 * 20, STEPS, dims)
    assert data.train.y.shape == (3 * 20, STEPS, dims)
    assert data.train.x.dtype == torch.float32 and data.train.y.dtype == torch.float32
    assert torch.all(data.train.lengths == STEPS) and bool(data.train.mask.all())
    assert len(data.val) == 0
    assert sorted({phase for _, phase in data.train.sources}) == list(range(20))
    assert [t.n_samples for t in data.trials] == [7000] * 3
    assert data.trials[0].metadata["scenario_name"] == "test-formula"


def test_phase0_only_and_split_by_whole_trial(three_trials: Path) -> None:
    data = load_trials(three_trials, "sm-4ch", all_phases=False, val_fraction=0.2, seed=1)
    assert data.train.x.shape == (2, STEPS, 9)
    assert data.val.x.shape == (1, STEPS, 9)
    assert {phase for _, phase in data.train.sources} == {0}
    assert not set(data.train.trials) & set(data.val.trials)
    assert sorted(data.train.trials + data.val.trials) == [f"trial_{r:03d}.mcap" for r in range(3)]
    again = load_trials(three_trials, "sm-4ch", all_phases=False, val_fraction=0.2, seed=1)
    assert again.val.trials == data.val.trials  # seeded: the same split every time


@pytest.mark.parametrize(
    ("method", "target_device", "dims"),
    [("sm-4ch", "master", 9), ("ss-4ch", "slave", 9), ("sm-wo-force", "master", 6)],
)
def test_target_is_the_sample_20ms_later(
    three_trials: Path, trial_formula: Callable, method: str, target_device: str, dims: int
) -> None:
    trial = read_trial(three_trials / "trial_002.mcap")
    config = DatasetConfig(method=method)
    seqs = sequences(trial, config)
    assert [phase for phase, _, _ in seqs] == list(range(20))
    for phase, step in [(0, 0), (0, 1), (7, 100), (19, 348)]:
        _, x, y = seqs[phase]
        k_in = phase + 20 * step
        slave, master = trial_formula(2, np.array([k_in, k_in + 20]))
        source = master if target_device == "master" else slave
        # exact: JSON carries the float64 repr; nothing is interpolated
        assert np.array_equal(x[step], slave[0, :dims])
        assert np.array_equal(y[step], source[1, :dims])
        if step + 1 < len(x):
            target_is_next_input = slave[1, :dims]
            assert np.array_equal(x[step + 1], target_is_next_input)


def test_normalised_tensors_denormalise_to_the_formula(
    three_trials: Path, trial_formula: Callable
) -> None:
    data = load_trials(three_trials, "sm-4ch", val_fraction=0.0)
    k = data.train.sources.index(("trial_001.mcap", 5))
    idx = 5 + 20 * np.arange(STEPS)
    slave, _ = trial_formula(1, idx)
    _, master_later = trial_formula(1, idx + 20)
    x = data.input_norm.denormalize(data.train.x[k].double()).numpy()
    y = data.target_norm.denormalize(data.train.y[k].double()).numpy()
    np.testing.assert_allclose(x, slave, atol=1e-6)
    np.testing.assert_allclose(y, master_later, atol=1e-6)


def test_residual_target_is_master_minus_slave_with_reaction_sign(
    three_trials: Path, trial_formula: Callable
) -> None:
    trial = read_trial(three_trials / "trial_000.mcap")
    _, x, y = sequences(trial, DatasetConfig(method="sm-4ch", target="residual"))[3]
    slave, _ = trial_formula(0, np.array([3 + 20 * 10]))
    _, master = trial_formula(0, np.array([3 + 20 * 11]))
    expected = master[0] - np.concatenate([slave[0, :6], -slave[0, 6:]])
    np.testing.assert_allclose(y[10], expected, rtol=0, atol=1e-15)
    # adding the base back gives the absolute target
    np.testing.assert_allclose(y[10] + residual_base("sm-4ch", x[10]), master[0], atol=1e-15)
    t = torch.from_numpy(x[10])
    np.testing.assert_allclose(residual_base("sm-4ch", t).numpy(), residual_base("sm-4ch", x[10]))


def test_hold_mean_target_is_the_masters_mean_over_the_next_period(
    three_trials: Path, trial_formula: Callable
) -> None:
    trial = read_trial(three_trials / "trial_000.mcap")
    config = DatasetConfig(method="sm-4ch", target_mean_s=0.02)
    phase, _, y = sequences(trial, config)[3]
    _, master = trial_formula(0, np.arange(3 + 20 * 11, 3 + 20 * 12))
    np.testing.assert_allclose(y[10], master.mean(axis=0), rtol=0, atol=1e-12)
    # one step fewer than the point target: the last window must fit in the trial
    n = trial.n_samples
    assert phase == 3 and len(y) == (n - 20 - 20 - 3) // 20 + 1
    point = sequences(trial, DatasetConfig(method="sm-4ch"))[3][2]
    assert not np.allclose(y[10], point[10])
    with pytest.raises(DatasetConfigError, match="target_mean_s"):
        DatasetConfig(method="sm-4ch", target_mean_s=0.0105)


def test_minmax_normalisation_spans_minus_one_to_one(three_trials: Path) -> None:
    for target in ("absolute", "residual"):
        data = load_trials(three_trials, "sm-4ch", val_fraction=0.0, target=target)
        for tensor in (data.train.x, data.train.y):
            flat = tensor.reshape(-1, tensor.shape[-1])
            torch.testing.assert_close(flat.min(0).values, -torch.ones(9), atol=1e-6, rtol=0)
            torch.testing.assert_close(flat.max(0).values, torch.ones(9), atol=1e-6, rtol=0)


def test_zscore_normalisation_zero_mean_unit_std(three_trials: Path) -> None:
    data = load_trials(three_trials, "ss-4ch", val_fraction=0.0, normalization="zscore")
    for tensor in (data.train.x, data.train.y):
        flat = tensor.reshape(-1, tensor.shape[-1]).double()
        torch.testing.assert_close(
            flat.mean(0), torch.zeros(9, dtype=torch.float64), atol=1e-5, rtol=0
        )
        torch.testing.assert_close(
            flat.std(0, correction=0), torch.ones(9, dtype=torch.float64), atol=1e-5, rtol=0
        )


def test_statistics_come_from_the_training_split_only(
    three_trials: Path, tmp_path: Path, trial_writer: Callable
) -> None:
    folder = tmp_path / "offset"
    shutil.copytree(three_trials, folder)
    options = {"val_fraction": 0.3, "seed": 4}
    before = load_trials(folder, "sm-4ch", **options)
    (val_name,) = before.val.trials
    trial_writer(folder / val_name, int(val_name[6:9]), offset=1000.0)
    after = load_trials(folder, "sm-4ch", **options)
    assert after.val.trials == [val_name]
    assert after.normalization() == before.normalization()
    assert float(after.val.x.min()) > 100.0  # the validation data is off the training range
    assert after.input_norm.count == 2 * 20 * STEPS


def test_normalizer_json_round_trip(three_trials: Path) -> None:
    data = load_trials(three_trials, "sm-wo-force", val_fraction=0.0)
    stored = json.loads(json.dumps(data.normalization()))
    restored = Normalizer.from_dict(stored["input"])
    assert restored == data.input_norm
    assert len(restored.offset) == 6
    z = np.linspace(-1, 1, 6)
    np.testing.assert_allclose(restored.normalize(restored.denormalize(z)), z)
    with pytest.raises(DatasetConfigError, match="unknown normalizer key"):
        Normalizer.from_dict({**stored["input"], "extra": 1})


def test_constant_channel_normalises_to_zero() -> None:
    data = np.column_stack([np.linspace(0, 1, 11), np.full(11, 3.0)])
    norm = Normalizer.fit(data, "minmax")
    z = norm.normalize(data)
    assert z[:, 1].tolist() == [0.0] * 11
    assert (z[0, 0], z[-1, 0]) == (-1.0, 1.0)


def test_truncated_file_is_an_error_naming_the_file(tmp_path: Path, trial_writer: Callable) -> None:
    path = trial_writer(tmp_path / "cut.mcap")
    raw = path.read_bytes()
    path.write_bytes(raw[: len(raw) // 2])
    with pytest.raises(CorruptFileError) as info:
        load_trials(tmp_path, "sm-4ch")
    message = str(info.value)
    assert str(path) in message and "\n" not in message


@pytest.mark.parametrize("content", [b"", b"not an mcap file at all" * 10])
def test_garbage_file_is_an_error_naming_the_file(tmp_path: Path, content: bytes) -> None:
    (tmp_path / "bad.mcap").write_bytes(content)
    with pytest.raises(DatasetError, match=r"bad\.mcap"):
        load_trials(tmp_path, "ss-4ch")


def test_missing_master_channel_names_channel_and_file(
    tmp_path: Path, trial_writer: Callable
) -> None:
    trial_writer(tmp_path / "good.mcap", samples=200)
    trial_writer(tmp_path / "slave_only.mcap", samples=200, with_master=False)
    with pytest.raises(MissingChannelError) as info:
        load_trials(tmp_path, "sm-4ch")
    assert "/master/joints" in str(info.value) and "slave_only.mcap" in str(info.value)


def test_mismatched_lengths_name_the_file(tmp_path: Path, trial_writer: Callable) -> None:
    trial_writer(tmp_path / "short_master.mcap", samples=300, master_samples=290)
    with pytest.raises(LengthMismatchError, match=r"short_master\.mcap.*300.*290"):
        load_trials(tmp_path, "sm-4ch")


def test_gap_in_sample_times_names_the_file(tmp_path: Path, trial_writer: Callable) -> None:
    trial_writer(tmp_path / "gap.mcap", samples=300, drop_sample=150)
    with pytest.raises(
        BadRecordError, match=r"gap\.mcap: samples 149 and 150 are 2000000 ns apart"
    ):
        load_trials(tmp_path, "sm-4ch")


def test_empty_or_missing_folder(tmp_path: Path) -> None:
    (tmp_path / "notes.txt").write_text("no trials here")
    with pytest.raises(EmptyFolderError, match=r"no \*\.mcap files"):
        load_trials(tmp_path, "sm-4ch")
    with pytest.raises(EmptyFolderError, match="no such folder"):
        load_trials(tmp_path / "absent", "sm-4ch")


def test_unknown_method_and_bad_options(three_trials: Path) -> None:
    with pytest.raises(DatasetConfigError, match="unknown method 'sm-5ch'"):
        load_trials(three_trials, "sm-5ch")
    with pytest.raises(DatasetConfigError, match="unknown dataset option 'epochs'"):
        load_trials(three_trials, "sm-4ch", epochs=3)
    with pytest.raises(DatasetConfigError, match="multiple of source_period_s"):
        DatasetConfig(method="sm-4ch", period_s=0.0205)
    with pytest.raises(DatasetConfigError, match="val_fraction"):
        DatasetConfig(method="sm-4ch", val_fraction=1.0)
    with pytest.raises(DatasetConfigError, match="not in the folder"):
        load_trials(three_trials, "sm-4ch", val_trials=("trial_999.mcap",))


def test_unequal_trial_lengths_are_padded_and_masked(
    tmp_path: Path, trial_writer: Callable
) -> None:
    trial_writer(tmp_path / "a.mcap", 0, samples=1000)
    trial_writer(tmp_path / "b.mcap", 1, samples=600)
    data = load_trials(tmp_path, "sm-4ch", val_fraction=0.0, all_phases=False)
    assert data.train.x.shape == (2, 49, 9)  # floor((1000 - 21) / 20) + 1
    assert data.train.lengths.tolist() == [49, 29]
    assert bool(data.train.mask[1, 28]) and not bool(data.train.mask[1, 29])
    assert float(data.train.x[1, 29:].abs().max()) == 0.0
