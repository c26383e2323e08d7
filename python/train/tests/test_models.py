"""The LSTM model: config checks, parameter names/shapes, step = sequence forward."""

from __future__ import annotations

import pytest
import torch

from bilate.models import LstmModel, ModelConfig, ModelConfigError, tensor_shapes


def test_paper_defaults_and_method_dims() -> None:
    assert ModelConfig() == ModelConfig(input_dim=9, output_dim=9, hidden_size=50, num_layers=2)
    assert ModelConfig.for_method("sm-wo-force").input_dim == 6
    assert ModelConfig.for_method("ss-4ch").output_dim == 9


@pytest.mark.parametrize(
    "kwargs",
    [
        {"input_dim": 7, "output_dim": 7},  # neither 6 nor 9
        {"input_dim": 9, "output_dim": 6},  # must map a state onto the same state
        {"hidden_size": 0},
        {"num_layers": True},
        {"hidden_size": 50.0},
    ],
)
def test_bad_configs_are_refused(kwargs: dict) -> None:
    with pytest.raises(ModelConfigError):
        ModelConfig(**kwargs)


def test_tensor_shapes_are_the_state_dict() -> None:
    config = ModelConfig(input_dim=6, output_dim=6, hidden_size=7, num_layers=3)
    model = LstmModel(config)
    assert {k: tuple(v.shape) for k, v in model.state_dict().items()} == tensor_shapes(config)
    # 2 x 50 paper model: 4H (D + H) + 8H per layer, plus the head.
    paper = sum(v.numel() for v in LstmModel(ModelConfig()).parameters())
    assert paper == 200 * 59 + 400 + 200 * 100 + 400 + 9 * 50 + 9


def test_step_with_carried_state_equals_sequence_forward() -> None:
    torch.manual_seed(0)
    model = LstmModel(ModelConfig(hidden_size=16)).eval()
    x = torch.randn(3, 40, 9)
    with torch.no_grad():
        seq, (h_seq, c_seq) = model(x)
        state = None
        steps = []
        for t in range(x.shape[1]):
            y, state = model.step(x[:, t], state)
            steps.append(y)
        single_state = None
        single = []
        for t in range(x.shape[1]):
            y1, single_state = model.step(x[1, t], single_state)
            single.append(y1)
    torch.testing.assert_close(torch.stack(steps, dim=1), seq, rtol=0, atol=1e-6)
    torch.testing.assert_close(state[0], h_seq, rtol=0, atol=1e-6)
    torch.testing.assert_close(state[1], c_seq, rtol=0, atol=1e-6)
    # One unbatched sequence ([D] inputs) gives the same as its row of the batch.
    torch.testing.assert_close(torch.stack(single), seq[1], rtol=0, atol=1e-6)
    # The state matters: restarting from zero at step 20 changes the output.
    with torch.no_grad():
        restarted, _ = model(x[:, 20:])
    assert (restarted[:, 0] - seq[:, 20]).abs().max() > 1e-4


def test_padding_at_the_end_does_not_change_earlier_outputs() -> None:
    torch.manual_seed(1)
    model = LstmModel(ModelConfig(hidden_size=8)).eval()
    x = torch.randn(1, 30, 9)
    padded = torch.cat([x, torch.zeros(1, 10, 9)], dim=1)
    with torch.no_grad():
        torch.testing.assert_close(model(padded)[0][:, :30], model(x)[0], rtol=0, atol=0)


def test_wrong_input_width_is_an_error() -> None:
    with pytest.raises(ValueError, match="expected input"):
        LstmModel(ModelConfig())(torch.zeros(1, 5, 6))
