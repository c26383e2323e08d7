"""The closed-loop Policy: step by step with carried state = the sequence forward, plus the
residual base and the 9-dim command layout."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch
from test_export import make_model

from bilate.dataset import residual_base
from bilate.policy import Policy, PolicyError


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
        policy = Policy.load(tmp_path / method)
        with torch.no_grad():
            policy.model.head.weight.zero_()
            policy.model.head.bias.zero_()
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
    np.testing.assert_array_equal(policy.act(x), twin.act(x))
