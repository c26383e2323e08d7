"""`bilate.lstm_step.LstmStepper`, the written-out LSTM step: equal to `nn.LSTM` + head stepped
with carried state, to float32 rounding (other kernels sum in another order, by CPU: compared
to a tolerance, never bit for bit)."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from test_export import make_model

from bilate.export import load_model
from bilate.lstm_step import LstmStepper
from bilate.models import LstmModel, ModelConfig
from bilate.policy import Policy

TOLERANCE = 1e-5
"""Largest |stepper - nn.LSTM| allowed on normalised float32 outputs of order 1."""


def reference_steps(model: LstmModel, z: torch.Tensor, reset_at: int) -> np.ndarray:
    """`model.step` (nn.LSTM) over z [B, T, D] with state carried, dropped at `reset_at`."""
    state, out = None, []
    with torch.no_grad():
        for t in range(z.shape[1]):
            if t == reset_at:
                state = None
            y, state = model.step(z[:, t], state)
            out.append(y.numpy())
    return np.stack(out, axis=1)


@pytest.mark.parametrize(
    ("config", "batch"),
    [
        (ModelConfig(), 1),  # the paper's 2x50, 9 → 9
        (ModelConfig(input_dim=6, output_dim=6, hidden_size=50), 1),  # sm-wo-force
        (ModelConfig(hidden_size=7, num_layers=3), 4),  # deeper, several rows
        (ModelConfig(hidden_size=5, num_layers=1), 2),
    ],
)
def test_the_stepper_equals_nn_lstm_with_carried_state_and_a_reset(
    config: ModelConfig, batch: int
) -> None:
    torch.manual_seed(11)
    model = LstmModel(config).eval()
    z = torch.randn(batch, 300, config.input_dim)
    want = reference_steps(model, z, reset_at=170)
    stepper = LstmStepper(model, batch)
    got = []
    for t in range(z.shape[1]):
        if t == 170:
            stepper.reset()
        got.append(stepper.step(z[:, t].numpy().astype(np.float64)).copy())
    got = np.stack(got, axis=1)
    assert got.dtype == np.float32 and got.shape == want.shape
    worst = float(np.abs(got - want).max())
    assert worst < TOLERANCE, worst
    assert np.abs(want).max() > 0.05, "the outputs are not trivially ~0"


def test_a_reset_gives_the_first_outputs_again_and_states_do_not_leak_between_steppers() -> None:
    torch.manual_seed(12)
    model = LstmModel(ModelConfig()).eval()
    a, b = LstmStepper(model), LstmStepper(model)
    zs = np.random.default_rng(13).normal(size=(20, 9))
    first = [a.step(zi).copy() for zi in zs]
    b.step(zs[0])  # b's state is its own
    a.reset()
    again = [a.step(zi).copy() for zi in zs]
    np.testing.assert_array_equal(np.array(again), np.array(first))  # same kernels, same bits


def test_the_stepper_reads_the_parameters_once() -> None:
    """Built from the module's parameters, then independent of them (and never their owner)."""
    torch.manual_seed(14)
    model = LstmModel(ModelConfig(hidden_size=8)).eval()
    stepper = LstmStepper(model)
    z = np.full(9, 0.3)
    before = stepper.step(z).copy()
    with torch.no_grad():
        model.head.bias.add_(1.0)
    stepper.reset()
    np.testing.assert_array_equal(stepper.step(z), before)
    assert all(p.requires_grad for p in model.parameters()), "training is untouched"


@pytest.mark.parametrize("method", ["sm-4ch", "sm-wo-force"])
def test_policy_act_on_the_stepper_equals_policy_act_on_nn_lstm(tmp_path, method: str) -> None:
    """The whole command (normalisation, residual, padding) on the CPU stepper and on the
    `nn.LSTM` path (`written_out=False`), with a reset half-way."""
    make_model(tmp_path / "m", method, "residual", seed=15, hidden_size=50)
    fast = Policy(load_model(tmp_path / "m"))
    slow = Policy(load_model(tmp_path / "m"), written_out=False)  # nn.LSTM
    slave = np.random.default_rng(16).normal(scale=0.5, size=(200, 9))
    worst = 0.0
    for k, s in enumerate(slave):
        if k == 120:
            fast.reset()
            slow.reset()
        a, b = fast.act(s), slow.act(s)
        assert a.shape == (9,) and a.dtype == np.float64
        worst = max(worst, float(np.abs(a - b).max()))
    # Commands are denormalised (target scale ~1 here): the same tolerance holds.
    assert worst < TOLERANCE, worst
