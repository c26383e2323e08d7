"""Closed-loop policy: a loaded model as slave state → 9-dim command, one call per period.

`Policy.act(slave9)` takes the slave's (θ1..3, θ̇1..3, τ1..3) of the latest state frame and
returns the contents of the command frame (`bilate.frames`, the same order):

    x = input_from_state(method, slave9)          9-dim, or (θ, θ̇) 6-dim for sm-wo-force
    z = input_norm.normalize(x)                   float64, then float32 into the LSTM
    ẑ, state = lstm.step(z, state)                the recurrent state is carried between calls
                                                  (row 0 of a batch of 2: `step_rows`)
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

ROW_STRIDE = 2
"""Episode i of a step is row `ROW_STRIDE * i` of the LSTM's batch (zero rows between).
torch's CPU kernels compute rows in pairs, the second of a pair with other rounding than the
first, and a lone row with yet another kernel: last-bit differences that a diverging closed
loop amplifies into other verdicts. On even rows every episode is computed bit for bit alike,
alone or in a batch of any size, so a trial's result does not depend on what runs beside it
(tested in test_policy.py)."""


def step_rows(
    model, z: np.ndarray, state: State | None, device: torch.device
) -> tuple[np.ndarray, State]:
    """One LSTM step of n episodes: normalised inputs z [n, D] → (outputs [n, O] float64,
    new state), episode i on row `ROW_STRIDE * i` (the zero rows between are dropped)."""
    n = z.shape[0]
    rows = np.zeros((ROW_STRIDE * n, 1, z.shape[1]), dtype=np.float32)  # [rows, T = 1, D]
    rows[::ROW_STRIDE, 0] = z
    with torch.inference_mode():
        hidden, state = model.lstm(torch.from_numpy(rows).to(device), state)
        out = model.head(hidden)[::ROW_STRIDE, 0]
        return out.to("cpu", torch.float64).numpy(), state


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
        y_norm, self._state = step_rows(self.model, z[None, :], self._state, self.device)
        y = self.header.target_norm.denormalize(y_norm[0])
        if self.header.target == "residual":
            y = y + residual_base(self.method, x)
        command = np.zeros(FULL_DIMS, dtype=np.float64)
        command[: y.shape[0]] = y
        return command


class BatchPolicy:
    """N independent episodes of one model stepped together: one batched LSTM call per period.

    The batch policy of `bilate_sim.run_batch`: `reset(n)` starts n episodes, `act_batch(rows)`
    takes their n slave 9-vectors and returns n command 9-vectors (lists of floats), the same
    per row as `Policy.act`, bit for bit (`ROW_STRIDE`).
    """

    def __init__(self, loaded: LoadedModel, device: str | torch.device = "cpu") -> None:
        self.header: ModelHeader = loaded.header
        self.model = loaded.model.to(device).eval()
        self.device = torch.device(device)
        self._state: State | None = None
        self._n = 0

    @property
    def method(self) -> str:
        """The model's method ("sm-4ch", "ss-4ch", "sm-wo-force")."""
        return self.header.method

    def reset(self, n: int) -> None:
        """Start n new episodes (the recurrent state of each is zero)."""
        if n < 1:
            raise PolicyError(f"a batch needs at least one episode, got {n}")
        self._state = None
        self._n = n

    def act_batch(self, slaves) -> list[list[float]]:
        """n slave (θ, θ̇, τ) rows → n command rows; advances every episode's state."""
        s = np.asarray(slaves, dtype=np.float64)
        if s.shape != (self._n, FULL_DIMS):
            want = (self._n, FULL_DIMS)
            raise PolicyError(f"slave states must have shape {want}, got {s.shape}")
        if not np.isfinite(s).all():
            bad = int(np.flatnonzero(~np.isfinite(s).all(axis=1))[0])
            raise PolicyError(f"slave state of episode {bad} holds NaN or Inf")
        x = input_from_state(self.method, s)
        z = self.header.input_norm.normalize(x)
        y_norm, self._state = step_rows(self.model, z, self._state, self.device)
        y = self.header.target_norm.denormalize(y_norm)
        if self.header.target == "residual":
            y = y + residual_base(self.method, x)
        command = np.zeros((self._n, FULL_DIMS), dtype=np.float64)
        command[:, : y.shape[1]] = y
        return command.tolist()
