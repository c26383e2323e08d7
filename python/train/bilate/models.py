"""The paper's model: 2 LSTM layers of 50 units + a linear layer (DESIGN §5, paper Fig. 4).

Input: the normalised slave state (θ, θ̇, τ) 9-dim, or (θ, θ̇) 6-dim for sm-wo-force; output:
the normalised target `horizon_s` later, of the same dimension (see `bilate.dataset`).

Two ways to run it, with the same weights and the same numbers:

- `forward(x [B, T, D], state)`: a whole sequence (training, teacher-forced evaluation);
- `step(x_t [B, D] or [D], state)`: one 20 ms step with the recurrent state carried by the
  caller (closed loop; `bilate.policy.Policy` wraps it).

The recurrent state is `(h, c)`, each [num_layers, B, hidden_size] (PyTorch's `nn.LSTM`
convention). A sequence starts from `initial_state()`: zeros (the paper, `initial_state =
"zero"`), or, with `initial_state = "learned"` (issue 14, rung 4: never command from a cold
state), the parameters `h0`, `c0` [num_layers, hidden_size] trained with the rest, the same for
every sequence, so the first output is made from a state that knows where a trial starts.
Padding at the end of a sequence cannot change earlier outputs (the LSTM is causal), so
padded batches need only a masked loss, not packed sequences.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import torch
from torch import nn

from bilate.methods import input_dim

State = tuple[torch.Tensor, torch.Tensor]
"""LSTM state (h, c), each [num_layers, batch, hidden_size]."""

SUPPORTED_DIMS: tuple[int, ...] = (6, 9)
"""Input/output dimensions a model may have: 9 (θ, θ̇, τ) or 6 (θ, θ̇)."""

INITIAL_STATES: tuple[str, ...] = ("zero", "learned")
"""Where a sequence's recurrent state starts: zeros (the paper) or the learned `h0`, `c0`."""


class ModelConfigError(ValueError):
    """An invalid `ModelConfig`; the message is one line."""


@dataclass(frozen=True)
class ModelConfig:
    """Shape of an `LstmModel` (the paper's values by default)."""

    input_dim: int = 9
    """Input channels: 9 (slave θ, θ̇, τ) or 6 (θ, θ̇; sm-wo-force)."""
    output_dim: int = 9
    """Output channels; equal to `input_dim` (the same state 20 ms later)."""
    hidden_size: int = 50
    """Units per LSTM layer (paper: 50)."""
    num_layers: int = 2
    """Stacked LSTM layers (paper: 2)."""
    initial_state: str = "zero"
    """Recurrent state at a sequence's start: "zero" (the paper) or "learned" (trained
    parameters `h0`, `c0`; see the module docstring)."""

    def __post_init__(self) -> None:
        if self.initial_state not in INITIAL_STATES:
            raise ModelConfigError(
                f"initial_state must be one of {', '.join(INITIAL_STATES)}, got "
                f"{self.initial_state!r}"
            )
        for name in ("input_dim", "output_dim", "hidden_size", "num_layers"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ModelConfigError(f"{name} must be a positive int, got {value!r}")
        if self.input_dim not in SUPPORTED_DIMS:
            raise ModelConfigError(f"input_dim must be 6 or 9, got {self.input_dim}")
        if self.output_dim != self.input_dim:
            raise ModelConfigError(
                f"output_dim ({self.output_dim}) must equal input_dim ({self.input_dim})"
            )
        if self.hidden_size > 4096 or self.num_layers > 16:
            raise ModelConfigError(
                f"hidden_size {self.hidden_size} / num_layers {self.num_layers} out of range "
                "(at most 4096 / 16)"
            )

    @classmethod
    def for_method(
        cls,
        method: str,
        hidden_size: int = 50,
        num_layers: int = 2,
        initial_state: str = "zero",
    ) -> ModelConfig:
        """The config of a method: 9 → 9, or 6 → 6 for sm-wo-force."""
        dims = input_dim(method)
        return cls(
            input_dim=dims,
            output_dim=dims,
            hidden_size=hidden_size,
            num_layers=num_layers,
            initial_state=initial_state,
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON-able form."""
        return asdict(self)


def tensor_shapes(config: ModelConfig) -> dict[str, tuple[int, ...]]:
    """Every parameter of `LstmModel(config)` by its state-dict name, with its shape.

    These are also the safetensors tensor names (`bilate.export`). For layer k (k = 0..L-1),
    with H = hidden_size, D_k = input_dim for k = 0 and H above, gates stacked i, f, g, o:

        lstm.weight_ih_l{k}  [4H, D_k]     lstm.bias_ih_l{k}  [4H]
        lstm.weight_hh_l{k}  [4H, H]       lstm.bias_hh_l{k}  [4H]
        head.weight          [D_out, H]    head.bias          [D_out]

    and, with `initial_state = "learned"`, `h0` and `c0` [L, H] (layer k's row k).
    """
    h = config.hidden_size
    shapes: dict[str, tuple[int, ...]] = {}
    for k in range(config.num_layers):
        d_k = config.input_dim if k == 0 else h
        shapes[f"lstm.weight_ih_l{k}"] = (4 * h, d_k)
        shapes[f"lstm.weight_hh_l{k}"] = (4 * h, h)
        shapes[f"lstm.bias_ih_l{k}"] = (4 * h,)
        shapes[f"lstm.bias_hh_l{k}"] = (4 * h,)
    shapes["head.weight"] = (config.output_dim, h)
    shapes["head.bias"] = (config.output_dim,)
    if config.initial_state == "learned":
        shapes["h0"] = (config.num_layers, h)
        shapes["c0"] = (config.num_layers, h)
    return shapes


class LstmModel(nn.Module):
    """Stacked LSTM + linear head on normalised data (see the module docstring)."""

    def __init__(self, config: ModelConfig) -> None:
        super().__init__()
        self.config = config
        self.lstm = nn.LSTM(
            input_size=config.input_dim,
            hidden_size=config.hidden_size,
            num_layers=config.num_layers,
            batch_first=True,
        )
        self.head = nn.Linear(config.hidden_size, config.output_dim)
        self.h0: nn.Parameter | None = None
        self.c0: nn.Parameter | None = None
        if config.initial_state == "learned":
            # Zeros at first: training starts from the paper's cold state and moves it.
            shape = (config.num_layers, config.hidden_size)
            self.h0 = nn.Parameter(torch.zeros(shape))
            self.c0 = nn.Parameter(torch.zeros(shape))

    def initial_state(self, batch: int = 1, device: torch.device | str | None = None) -> State:
        """The state (h, c) `batch` sequences start from (what `state=None` means): zeros, or
        the learned `h0`, `c0` repeated per sequence (differentiable: training moves them)."""
        ref = self.head.weight
        shape = (self.config.num_layers, batch, self.config.hidden_size)
        device = ref.device if device is None else device
        if self.h0 is None or self.c0 is None:
            zeros = torch.zeros(shape, dtype=ref.dtype, device=device)
            return zeros, zeros.clone()
        h = self.h0.to(device).unsqueeze(1).expand(shape).contiguous()
        c = self.c0.to(device).unsqueeze(1).expand(shape).contiguous()
        return h, c

    def forward(self, x: torch.Tensor, state: State | None = None) -> tuple[torch.Tensor, State]:
        """Sequence forward: x [B, T, D_in] → (y [B, T, D_out], final state)."""
        if x.ndim != 3 or x.shape[-1] != self.config.input_dim:
            raise ValueError(f"expected input [B, T, {self.config.input_dim}], got {list(x.shape)}")
        if state is None and self.h0 is not None:
            state = self.initial_state(x.shape[0], x.device)
        hidden, state = self.lstm(x, state)
        return self.head(hidden), state

    def step(self, x_t: torch.Tensor, state: State | None = None) -> tuple[torch.Tensor, State]:
        """One step: x_t [B, D_in] or [D_in] → (y_t of the same rank, new state).

        Equal to `forward` on the sequence when the state is carried from step to step.
        """
        single = x_t.ndim == 1
        x = x_t.reshape(1, 1, -1) if single else x_t.unsqueeze(1)
        y, state = self.forward(x, state)
        return (y.reshape(-1) if single else y.squeeze(1)), state
