"""The closed-loop Policy: step by step with carried state = the sequence forward, plus the
residual base and the 9-dim command layout."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch
from test_export import make_model

from bilate.dataset import residual_base
from bilate.export import ModelError, load_model
from bilate.policy import BatchPolicy, Policy, PolicyError, make_policy


def sequence_reference(policy: Policy, slave: np.ndarray) -> np.ndarray:
    """Commands for a whole sequence of slave states [T, 9] by one sequence forward."""
    header = policy.header
    dims = header.config.input_dim
    x = slave[:, :dims]
    z = torch.as_tensor(header.input_norm.normalize(x), dtype=torch.float32)[None]
    with torch.no_grad():
        out = policy.model(z)[0][0].double().numpy()
    y = header.target_norm.denormalize(out)
    if header.target == "residual":
        y = y + residual_base(header.method, x)
    commands = np.zeros((slave.shape[0], 9))
    commands[:, :dims] = y
    return commands


@pytest.mark.parametrize(
    ("method", "target"),
    [
        ("sm-4ch", "absolute"),
        ("sm-4ch", "residual"),
        ("ss-4ch", "residual"),
        ("sm-wo-force", "residual"),
    ],
)
def test_act_with_carried_state_equals_the_sequence_forward(
    tmp_path: Path, method: str, target: str
) -> None:
    make_model(tmp_path / "m", method, target, seed=3)
    policy = Policy.load(tmp_path / "m")
    slave = np.random.default_rng(4).normal(size=(120, 9))
    stepped = np.stack([policy.act(s) for s in slave])
    expected = sequence_reference(policy, slave)
    np.testing.assert_allclose(stepped, expected, rtol=0, atol=1e-6)
    if method == "sm-wo-force":
        assert np.all(stepped[:, 6:] == 0.0)  # 6-dim models leave τ at 0
    # reset() starts over: the first command comes back.
    policy.reset()
    np.testing.assert_allclose(policy.act(slave[0]), expected[0], rtol=0, atol=1e-6)


def test_residual_base_signs(tmp_path: Path) -> None:
    """With the network's output zeroed, the command is the target offset + the base:
    SM-4CH (θs, θ̇s, -τs), SS-4CH (θs, θ̇s, τs)."""
    slave = np.array([0.1, 0.2, 0.3, 1.0, 2.0, 3.0, 0.01, 0.02, 0.03])
    for method, tau_sign in (("sm-4ch", -1.0), ("ss-4ch", 1.0)):
        make_model(tmp_path / method, method, "residual")
        loaded = load_model(tmp_path / method)
        with torch.no_grad():  # before the Policy: it reads the parameters once
            loaded.model.head.weight.zero_()
            loaded.model.head.bias.zero_()
        policy = Policy(loaded)
        offset = np.asarray(policy.header.target_norm.offset)
        expected = offset + slave * np.array([1.0] * 6 + [tau_sign] * 3)
        np.testing.assert_allclose(policy.act(slave), expected, rtol=0, atol=1e-12)


def test_bad_states_are_refused_and_leave_the_state(tmp_path: Path) -> None:
    make_model(tmp_path / "m")
    policy, twin = Policy.load(tmp_path / "m"), Policy.load(tmp_path / "m")
    x = np.full(9, 0.1)
    with pytest.raises(PolicyError, match="shape"):
        policy.act(np.zeros(6))
    bad = x.copy()
    bad[2] = np.nan
    with pytest.raises(PolicyError, match="NaN"):
        policy.act(bad)
    np.testing.assert_allclose(policy.act(x), twin.act(x), rtol=0, atol=1e-7)


@pytest.mark.parametrize("n", [1, 2, 7, 60])
def test_a_batch_computes_every_episode_as_a_policy_alone(tmp_path: Path, n: int) -> None:
    """BatchPolicy row i = Policy episode i to torch's rounding, for any batch size (not bit
    for bit: oneDNN/MKL sum a batch in another order than a lone row, by CPU)."""
    make_model(tmp_path / "m", "sm-4ch", "residual", seed=5, hidden_size=50)  # paper size
    loaded = load_model(tmp_path / "m")
    batch = BatchPolicy(loaded)
    batch.reset(n)
    alone = [Policy(loaded) for _ in range(n)]
    slaves = np.random.default_rng(6).normal(scale=0.5, size=(40, n, 9))
    for rows in slaves:
        got = np.asarray(batch.act_batch(rows.tolist()))
        want = np.stack([p.act(r) for p, r in zip(alone, rows, strict=True)])
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-6)


def test_a_batch_refuses_wrong_shapes_and_nan(tmp_path: Path) -> None:
    make_model(tmp_path / "m")
    batch = BatchPolicy(load_model(tmp_path / "m"))
    with pytest.raises(PolicyError, match="at least one"):
        batch.reset(0)
    batch.reset(3)
    with pytest.raises(PolicyError, match=r"shape \(3, 9\)"):
        batch.act_batch(np.zeros((2, 9)))
    bad = np.zeros((3, 9))
    bad[2, 4] = np.inf
    with pytest.raises(PolicyError, match="episode 2"):
        batch.act_batch(bad)


@pytest.mark.parametrize(
    ("method", "target"),
    [("sm-4ch", "absolute"), ("ss-4ch", "residual"), ("sm-wo-force", "residual")],
)
def test_the_native_and_torch_backends_agree_to_1e_5(tmp_path: Path, method: str, target: str):
    """make_policy's two backends on one file: the same commands to < 1e-5 over 300 steps with
    carried state and a reset (torch rounds by CPU, so never compared bit for bit)."""
    make_model(tmp_path / "m", method, target, seed=8, hidden_size=50)
    native, torch_policy = make_policy(tmp_path / "m"), make_policy(tmp_path / "m", "torch")
    assert type(native).__name__ == "NativePolicy", "native is the default backend"
    slave = np.random.default_rng(9).normal(scale=0.5, size=(300, 9))
    worst = 0.0
    for k, s in enumerate(slave):
        if k == 150:
            native.reset()
            torch_policy.reset()
        a, b = np.asarray(native.act(s.tolist())), torch_policy.act(s)
        worst = max(worst, float(np.abs(a - b).max()))
    assert worst < 1e-5, worst


def test_a_model_the_native_backend_cannot_run_is_one_line_naming_file_and_field(
    tmp_path: Path,
):
    make_model(tmp_path / "m")
    header = tmp_path / "m" / "model.json"
    good = header.read_text()
    text = json.loads(good)
    text["hidden_size"] = 0
    header.write_text(json.dumps(text))
    with pytest.raises(ModelError) as err:
        make_policy(tmp_path / "m")
    message = str(err.value)
    assert "\n" not in message and "model.json" in message and "hidden_size" in message
    header.write_text(good)
    (tmp_path / "m" / "model.safetensors").write_bytes(b"\x80\x04 not safetensors")
    with pytest.raises(ModelError, match=r"model\.safetensors"):
        make_policy(tmp_path / "m")
    with pytest.raises(PolicyError, match="unknown backend 'onnx'"):
        make_policy(tmp_path / "m", "onnx")
