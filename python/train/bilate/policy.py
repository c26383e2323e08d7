"""Closed-loop policy: a loaded model as slave state → 9-dim command, one call per period.

`Policy.act(slave9)` takes the slave's (θ1..3, θ̇1..3, τ1..3) of the latest state frame and
returns the contents of the command frame (`bilate.frames`, the same order):

    x = input_from_state(method, slave9)          9-dim, or (θ, θ̇) 6-dim for sm-wo-force
    z = input_norm.normalize(x)                   float64, then float32 into the LSTM
    ẑ, state = lstm.step(z, state)                the recurrent state is carried between calls
    y = target_norm.denormalize(ẑ)                float64
    y += residual_base(method, x)                 target "residual" only: (θs, θ̇s, -τs) for
                                                  sm-4ch, (θs, θ̇s, τs) for ss-4ch, (θs, θ̇s)
                                                  for sm-wo-force
    command = y, padded with τ = 0 to 9 entries   (6-dim models: the τ entries are 0 and the
                                                  frame's `dims` is 6)

SM-4CH outputs the predicted master (θ, θ̇, τ): the slave's command as is. SS-4CH outputs the
predicted *slave* response, τ included; the daemon's autonomous SS-4CH law negates that τ
(τcmd = -τ̂s, DESIGN §3), so the policy does not. The native Rust policy (`crates/policy`)
computes the same numbers (< 1e-5, tested).
"""

from __future__ import annotations

import os

import numpy as np
import torch

from bilate.dataset import input_from_state, residual_base
from bilate.export import LoadedModel, ModelHeader, load_model
from bilate.frames import FULL_DIMS
from bilate.models import State


class PolicyError(ValueError):
    """A state vector the policy cannot act on (wrong shape, NaN/Inf); one line."""


class Policy:
    """A loaded model run step by step with carried state (see the module docstring)."""

    def __init__(self, loaded: LoadedModel, device: str | torch.device = "cpu") -> None:
        self.header: ModelHeader = loaded.header
        self.model = loaded.model.to(device).eval()
        self.device = torch.device(device)
        self._state: State | None = None

    @classmethod
    def load(cls, folder: str | os.PathLike[str], device: str | torch.device = "cpu") -> Policy:
        """Load a model folder (`bilate.export.load_model`) as a policy."""
        return cls(load_model(folder), device)

    @property
    def method(self) -> str:
        """The model's method ("sm-4ch", "ss-4ch", "sm-wo-force")."""
        return self.header.method

    @property
    def dims(self) -> int:
        """Command dimensions the model fills: 9, or 6 (θ, θ̇) for sm-wo-force."""
        return self.header.config.output_dim

    @property
    def period_s(self) -> float:
        """Call `act` once per this period [s]."""
        return self.header.period_s

    def reset(self) -> None:
        """Forget the recurrent state (start of a trial)."""
        self._state = None

    def act(self, slave9: np.ndarray) -> np.ndarray:
        """Slave (θ, θ̇, τ) 9-vector → command 9-vector (float64); advances the state.

        A wrong shape or a non-finite entry raises `PolicyError` and leaves the state as it was.
        """
        s = np.asarray(slave9, dtype=np.float64)
        if s.shape != (FULL_DIMS,):
            raise PolicyError(f"slave state must have shape ({FULL_DIMS},), got {s.shape}")
        if not np.isfinite(s).all():
            raise PolicyError(f"slave state holds NaN or Inf: {s.tolist()}")
        x = input_from_state(self.method, s)
        z = self.header.input_norm.normalize(x)
        with torch.inference_mode():
            zt = torch.as_tensor(z, dtype=torch.float32, device=self.device)
            out, self._state = self.model.step(zt, self._state)
            y_norm = out.to("cpu", torch.float64).numpy()
        y = self.header.target_norm.denormalize(y_norm)
        if self.header.target == "residual":
            y = y + residual_base(self.method, x)
        command = np.zeros(FULL_DIMS, dtype=np.float64)
        command[: y.shape[0]] = y
        return command
