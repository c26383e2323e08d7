"""Training: the loss drops, the export reloads to identical predictions, runs are seeded,
the output folder appears only when complete, and a 2-process torchrun DDP run works."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch
from conftest import write_trial

from bilate import train as train_module
from bilate import train_output
from bilate.distributed import DistContext, dist_from_env
from bilate.export import load_model
from bilate.train import masked_mse, train
from bilate.train_config import TrainConfig, TrainConfigError, TrainError

# Trial lengths [samples]: unequal, so the training split is padded and the loss masked.
LENGTHS = (1500, 1500, 1200, 1000)


@pytest.fixture(scope="module")
def demos(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("demos")
    for r, n in enumerate(LENGTHS):
        write_trial(folder / f"trial_{r:03d}.mcap", r, samples=n)
    return folder


def small(**overrides: object) -> TrainConfig:
    options = {
        "method": "sm-4ch",
        "epochs": 3,
        "batch_size": 20,
        "lr": 1e-2,
        "device": "cpu",
        "hidden_size": 16,
        "val_fraction": 0.25,
    }
    options.update(overrides)
    return TrainConfig(**options)  # type: ignore[arg-type]


def test_training_lowers_the_loss_and_the_export_reloads_identically(
    demos: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "model"
    result = train(demos, out, small(epochs=30), progress=True)
    losses = [h["train_loss"] for h in result.history]
    assert len(losses) == 30
    assert losses[-1] < 0.2 * losses[0], losses
    vals = [h["val_loss"] for h in result.history]
    assert all(v is not None for v in vals) and vals[-1] < 0.5 * vals[0], vals
    assert "loss=" in capsys.readouterr().err  # the progress bar shows the loss

    assert sorted(p.name for p in out.iterdir()) == [
        "history.json",
        "loss.png",
        "model.json",
        "model.safetensors",
        "train_config.json",
    ]
    assert (out / "loss.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert [p.name for p in tmp_path.iterdir()] == ["model"]  # no temporary folders left
    resolved = json.loads((out / "train_config.json").read_text())
    assert resolved["train"]["epochs"] == 30 and resolved["device"] == "cpu"
    assert resolved["dataset"]["target"] == "absolute"

    loaded = load_model(out)
    summary = loaded.header.training
    assert summary["final_train_loss"] == losses[-1] and summary["world_size"] == 1
    assert summary["train_sequences"] == 60 and summary["val_sequences"] == 20
    assert loaded.header.target == "absolute"
    x = torch.randn(4, 30, 9)
    with torch.no_grad():
        assert torch.equal(loaded.model(x)[0], result.model(x)[0])


def test_validation_stopping_keeps_the_best_epochs_weights(demos: Path, tmp_path: Path) -> None:
    # A learning rate this high makes the validation loss wander, so "best" is not "last".
    config = small(epochs=40, patience=4, lr=0.05)
    result = train(demos, tmp_path / "model", config, progress=False)
    vals = [h["val_loss"] for h in result.history]
    best = min(range(len(vals)), key=vals.__getitem__)
    summary = load_model(tmp_path / "model").header.training
    assert summary["best_val_epoch"] == best + 1 and summary["epochs_run"] == len(vals)
    # It ran until `patience` epochs passed without a new best, or to the end.
    assert len(vals) == 40 or len(vals) == best + 1 + 4
    assert all(v >= vals[best] for v in vals[best + 1 :])
    # The saved weights are the best epoch's: their validation loss is the best one.
    data = train_module.load_dataset(demos, config.dataset_config())
    model = load_model(tmp_path / "model").model.eval()
    val = train_module._split_to(data.val, torch.device("cpu"))
    again = train_module._evaluate(model, val, config.batch_size)
    assert again == pytest.approx(vals[best], rel=1e-5)


def test_init_starts_from_the_models_weights_and_keeps_its_normalisation(
    demos: Path, tmp_path: Path
) -> None:
    first = train(demos, tmp_path / "first", small(epochs=5), progress=False)
    # Fine-tune on other data: the normalisation stays the first model's, and the first
    # epoch starts from its weights (its validation loss on the first data is reproduced).
    other = tmp_path / "other"
    other.mkdir()
    for r, n in enumerate((900, 1100, 1300, 800)):
        write_trial(other / f"trial_{r:03d}.mcap", 10 + r, samples=n)
    init = small(epochs=1, lr=1e-12, init=str(tmp_path / "first"))
    tuned = train(other, tmp_path / "tuned", init, progress=False)
    h0, h1 = load_model(tmp_path / "first").header, load_model(tmp_path / "tuned").header
    assert h1.input_norm == h0.input_norm and h1.target_norm == h0.target_norm
    assert h1.training["init"] == str(tmp_path / "first")
    a, b = first.model.state_dict(), tuned.model.state_dict()
    assert all(torch.allclose(a[k], b[k], atol=1e-9) for k in a)  # lr 1e-12: barely moved


def test_init_refuses_a_model_of_another_method_or_size(demos: Path, tmp_path: Path) -> None:
    train(demos, tmp_path / "ss", small(method="ss-4ch", epochs=1), progress=False)
    with pytest.raises(TrainError, match="ss-4ch model"):
        train(demos, tmp_path / "x", small(init=str(tmp_path / "ss")), progress=False)
    train(demos, tmp_path / "big", small(epochs=1, hidden_size=8), progress=False)
    with pytest.raises(TrainError, match="network size"):
        train(demos, tmp_path / "y", small(init=str(tmp_path / "big")), progress=False)
    # A fine-tuning keeps the starting model's initial state: a mismatch is named.
    train(demos, tmp_path / "h0", small(epochs=1, initial_state="learned"), progress=False)
    with pytest.raises(TrainError, match="initial_state is 'learned', this run's 'zero'"):
        train(demos, tmp_path / "z", small(init=str(tmp_path / "h0")), progress=False)


def test_a_seed_fixes_the_run_on_cpu(demos: Path, tmp_path: Path) -> None:
    def weights(seed: int, name: str) -> dict[str, torch.Tensor]:
        train(demos, tmp_path / name, small(epochs=2, seed=seed), progress=False)
        return load_model(tmp_path / name).model.state_dict()

    a, b, c = weights(0, "a"), weights(0, "b"), weights(1, "c")
    assert all(torch.equal(a[k], b[k]) for k in a)
    assert not all(torch.equal(a[k], c[k]) for k in a)


def test_an_existing_output_is_refused_unless_overwrite(demos: Path, tmp_path: Path) -> None:
    out = tmp_path / "model"
    out.mkdir()
    (out / "keep.txt").write_text("x")
    with pytest.raises(TrainError, match="not empty"):
        train(demos, out, small(epochs=1), progress=False)
    assert (out / "keep.txt").exists()
    train(demos, out, small(epochs=1, target="residual"), progress=False, overwrite=True)
    assert load_model(out).header.target == "residual" and not (out / "keep.txt").exists()
    assert [p.name for p in tmp_path.iterdir()] == ["model"]


def test_a_failure_while_writing_leaves_no_model_folder(
    demos: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    def broken_plot(*args: object) -> None:
        raise OSError("disk full")

    monkeypatch.setattr(train_output, "plot_losses", broken_plot)
    with pytest.raises(TrainError, match=r"cannot write the model.*disk full"):
        train(demos, tmp_path / "model", small(epochs=1), progress=False)
    assert list(tmp_path.iterdir()) == []


def test_missing_parents_of_the_output_are_created(demos: Path, tmp_path: Path) -> None:
    out = tmp_path / "models" / "sm-4ch"
    train(demos, out, small(epochs=1), progress=False)
    assert load_model(out).header.method == "sm-4ch"
    (tmp_path / "file").write_text("x")
    with pytest.raises(TrainError, match="is not a folder"):
        train(demos, tmp_path / "file" / "m", small(epochs=1), progress=False)


def test_masked_mse_ignores_padded_steps() -> None:
    pred = torch.zeros(2, 4, 3)
    target = torch.ones(2, 4, 3)
    target[1, 2:] = 100.0  # padding of the second sequence: huge error, masked out
    mask = torch.ones(2, 4, 1)
    mask[1, 2:] = 0.0
    assert float(masked_mse(pred, target, mask)) == pytest.approx(1.0)


@pytest.mark.parametrize(
    "overrides",
    [
        {"method": "sm-9ch"},
        {"target": "relative"},
        {"device": "tpu"},
        {"epochs": 0},
        {"batch_size": -1},
        {"lr": 0.0},
        {"lr": float("nan")},
        {"val_fraction": 1.0},
        {"seed": -1},
        {"hidden_size": 0},
        {"patience": -1},
        {"patience": 3, "val_fraction": 0.0},
    ],
)
def test_bad_train_configs_are_refused(overrides: dict) -> None:
    with pytest.raises(TrainConfigError):
        small(**overrides)


def test_torchrun_environment_is_detected() -> None:
    assert dist_from_env({}) == DistContext()
    ctx = dist_from_env({"RANK": "1", "WORLD_SIZE": "2", "LOCAL_RANK": "1"})
    assert ctx == DistContext(rank=1, world_size=2, local_rank=1)
    assert ctx.distributed and not ctx.is_main
    with pytest.raises(TrainConfigError):
        dist_from_env({"RANK": "2", "WORLD_SIZE": "2"})


def test_cuda_requested_without_cuda_is_refused(demos: Path, tmp_path: Path) -> None:
    if torch.cuda.is_available():
        pytest.skip("CUDA is available here")
    with pytest.raises(TrainConfigError, match="CUDA is not available"):
        train(demos, tmp_path / "m", small(device="cuda"), progress=False)
    assert not (tmp_path / "m").exists()


def test_torchrun_two_processes_train_and_rank_0_writes_one_model(
    demos: Path, tmp_path: Path
) -> None:
    torchrun = Path(sys.executable).parent / "torchrun"
    if not torchrun.exists():
        pytest.skip(f"no torchrun beside {sys.executable}")
    out = tmp_path / "ddp-model"
    env = {k: v for k, v in os.environ.items() if k not in ("RANK", "WORLD_SIZE", "LOCAL_RANK")}
    env["OMP_NUM_THREADS"] = "1"
    proc = subprocess.run(
        [
            str(torchrun),
            "--standalone",
            "--nproc_per_node=2",
            "-m",
            "bilate.cli",
            "train",
            "--method",
            "sm-wo-force",
            "--data",
            str(demos),
            "--out",
            str(out),
            "--epochs",
            "2",
            "--batch-size",
            "20",
            "--device",
            "cpu",
            "--no-progress",
        ],
        capture_output=True,
        text=True,
        timeout=300,
        env=env,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    summary = json.loads(proc.stdout)  # rank 0 alone prints one JSON summary
    assert summary["world_size"] == 2 and summary["epochs"] == 2
    assert [p.name for p in tmp_path.iterdir()] == ["ddp-model"]
    loaded = load_model(out)
    assert loaded.header.training["world_size"] == 2
    assert loaded.header.config.input_dim == 6
    history = json.loads((out / "history.json").read_text())
    assert len(history) == 2 and all(h["train_loss"] > 0 for h in history)
