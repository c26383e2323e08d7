"""A learned initial LSTM state (issue 14, rung 4: never command from a cold state): the
network starts every sequence at its parameters `h0`, `c0`, the model folder carries them,
every backend resets to them, and training moves them."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import safetensors.torch
import torch
from conftest import write_trial
from test_export import make_model, refused

from bilate.export import HEADER_FILE, WEIGHTS_FILE, load_model, read_header
from bilate.models import LstmModel, ModelConfig, ModelConfigError, tensor_shapes
from bilate.policy import BatchPolicy, Policy, make_policy
from bilate.train import train
from bilate.train_config import TrainConfig


def test_the_learned_state_is_two_parameters_and_starts_every_sequence() -> None:
    config = ModelConfig(hidden_size=6, initial_state="learned")
    torch.manual_seed(1)
    model = LstmModel(config)
    assert tensor_shapes(config) == {n: tuple(t.shape) for n, t in model.state_dict().items()}
    assert tensor_shapes(config)["h0"] == (2, 6) == tensor_shapes(config)["c0"]
    with torch.no_grad():
        model.h0.uniform_(-1, 1)
        model.c0.uniform_(-1, 1)
    x = torch.randn(3, 7, 9)
    implicit, _ = model(x)
    h, c = model.initial_state(3)
    assert torch.equal(h[:, 1], model.h0) and torch.equal(c[:, 2], model.c0)
    explicit, _ = model(x, (h, c))
    assert torch.equal(implicit, explicit)
    cold, _ = model(x, LstmModel(ModelConfig(hidden_size=6)).initial_state(3))
    assert not torch.allclose(implicit[:, 0], cold[:, 0]), "h0, c0 change the first output"
    with pytest.raises(ModelConfigError, match="initial_state"):
        ModelConfig(initial_state="primed")


def test_the_model_folder_carries_it_and_zero_state_files_stay_as_before(tmp_path: Path) -> None:
    net = make_model(tmp_path / "learned", initial_state="learned")
    make_model(tmp_path / "zero")
    learned = json.loads((tmp_path / "learned" / HEADER_FILE).read_text())
    assert learned["initial_state"] == "learned"
    assert "initial_state" not in json.loads((tmp_path / "zero" / HEADER_FILE).read_text())
    assert read_header(tmp_path / "zero").config.initial_state == "zero"
    loaded = load_model(tmp_path / "learned").model
    assert torch.equal(loaded.h0, net.h0) and torch.equal(loaded.c0, net.c0)


def test_a_learned_state_the_folder_lacks_or_cannot_name_is_refused(tmp_path: Path) -> None:
    make_model(tmp_path / "m", initial_state="learned")
    header = tmp_path / "m" / HEADER_FILE
    data = json.loads(header.read_text())
    header.write_text(json.dumps({**data, "initial_state": "warm"}))
    assert "initial_state" in refused(tmp_path / "m")
    header.write_text(json.dumps(data))
    weights = tmp_path / "m" / WEIGHTS_FILE
    tensors = safetensors.torch.load(weights.read_bytes())
    weights.write_bytes(safetensors.torch.save({k: v for k, v in tensors.items() if k != "c0"}))
    assert "missing tensor 'c0'" in refused(tmp_path / "m")
    # A zero-state header beside weights that hold h0, c0: they would be silently unused.
    header.write_text(json.dumps({k: v for k, v in data.items() if k != "initial_state"}))
    weights.write_bytes(safetensors.torch.save(tensors))
    assert "unexpected tensor 'c0'" in refused(tmp_path / "m")


@pytest.mark.parametrize("method", ["sm-4ch", "sm-wo-force"])
def test_every_backend_resets_to_the_learned_state(tmp_path: Path, method: str) -> None:
    """The first command after a reset is the network's first output from (h0, c0), in the
    torch policy (written out and nn.LSTM), the batch policy and the native backend."""
    net = make_model(tmp_path / "m", method, initial_state="learned", hidden_size=12, seed=5)
    slave = np.random.default_rng(6).normal(scale=0.5, size=(40, 9))
    policies = [
        Policy.load(tmp_path / "m"),
        Policy.load(tmp_path / "m", written_out=False),
        make_policy(tmp_path / "m", "native"),
    ]
    batch = BatchPolicy(load_model(tmp_path / "m"))
    batch.reset(2)
    runs = []
    for policy in policies:
        first = [np.asarray(policy.act(s.tolist())) for s in slave]
        policy.reset()
        np.testing.assert_array_equal(np.asarray(policy.act(slave[0].tolist())), first[0])
        runs.append(np.stack(first))
    runs.append(np.stack([np.asarray(batch.act_batch([s, s])[1]) for s in slave]))
    for run in runs[1:]:
        np.testing.assert_allclose(run, runs[0], rtol=0, atol=1e-5)
    header = read_header(tmp_path / "m")
    dims = header.config.input_dim
    z = torch.as_tensor(header.input_norm.normalize(slave[:1, :dims]), dtype=torch.float32)
    with torch.no_grad():
        out = net(z[None])[0][0].double().numpy()
    np.testing.assert_allclose(runs[0][0, :dims], header.target_norm.denormalize(out)[0], atol=1e-5)


def test_training_moves_the_learned_state_and_exports_it(tmp_path: Path) -> None:
    (tmp_path / "demos").mkdir()
    for r in range(3):
        write_trial(tmp_path / "demos" / f"trial_{r:03d}.mcap", r, samples=800)
    config = TrainConfig(
        method="sm-4ch",
        epochs=2,
        batch_size=20,
        lr=1e-2,
        device="cpu",
        hidden_size=8,
        val_fraction=0.0,
        initial_state="learned",
    )
    result = train(tmp_path / "demos", tmp_path / "model", config, progress=False)
    loaded = load_model(result.out).model
    assert loaded.config.initial_state == "learned"
    assert float(loaded.h0.detach().abs().max()) > 0 and float(loaded.c0.detach().abs().max()) > 0
    saved = json.loads((result.out / "train_config.json").read_text())
    assert saved["train"]["initial_state"] == "learned"
