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
(τcmd = -τ̂s, DESIGN §3), so the policy does not.

Two backends compute this (`BACKENDS`, `make_policy`):

    native  the Rust LSTM of `crates/policy` (`bilate_sim.NativePolicy`): arithmetic specified
            to the operation (f32 LSTM, f64 normalisation, fixed summation order, no fused
            multiply-add, no dispatch on the CPU), so a model file gives the same commands
            bit for bit on every machine. Evaluation, shared-control collection and the
            diagnostics step this one: a verdict depends on scenario, seed, model file and
            code only.
    torch   `Policy` / `BatchPolicy` below: torch's CPU kernels (oneDNN/MKL) choose their
            summation order by CPU, batch size and row, so the last bits differ between
            machines and between a row alone and in a batch. Agrees with native to < 1e-5
            (tested), never bit for bit. `Policy` on the CPU steps the LSTM cell written out
            (`bilate.lstm_step.LstmStepper`: the same parameters, to float32 rounding of
            `nn.LSTM`); `BatchPolicy` and other devices call `nn.LSTM`.
"""

from __future__ import annotations

import os

import numpy as np
import torch

from bilate.export import LoadedModel, ModelError, ModelHeader, load_model
from bilate.frames import FULL_DIMS
from bilate.lstm_step import LstmStepper
from bilate.methods import input_from_state, residual_base
from bilate.models import State

BACKENDS: tuple[str, ...] = ("native", "torch")
"""Policy implementations, the default first (see the module docstring)."""


def step_rows(
    model, z: np.ndarray, state: State | None, device: torch.device
) -> tuple[np.ndarray, State]:
    """One LSTM step of n episodes: normalised inputs z [n, D] → (outputs [n, O] float64,
    new state)."""
    with torch.inference_mode():
        x = torch.from_numpy(np.ascontiguousarray(z[:, None, :], dtype=np.float32))
        if state is None:  # a new episode: zeros, or the model's learned initial state
            state = model.initial_state(x.shape[0], device)
        hidden, state = model.lstm(x.to(device), state)
        out = model.head(hidden)[:, 0]
        return out.to("cpu", torch.float64).numpy(), state


class PolicyError(ValueError):
    """A state vector the policy cannot act on (wrong shape, NaN/Inf); one line."""


class Policy:
    """A loaded model run step by step with carried state (see the module docstring).

    On the CPU `act` steps `LstmStepper` (`written_out=True`, the default), which reads the
    parameters once, here: changing `model`'s weights afterwards does not change what `act`
    computes (make a new `Policy`). `written_out=False`, or another device, steps `nn.LSTM`.
    """

    def __init__(
        self, loaded: LoadedModel, device: str | torch.device = "cpu", written_out: bool = True
    ) -> None:
        self.header: ModelHeader = loaded.header
        self.model = loaded.model.to(device).eval()
        self.device = torch.device(device)
        self._state: State | None = None
        fast = written_out and self.device.type == "cpu"
        self._stepper = LstmStepper(self.model) if fast else None
        header = self.header
        self._dims = header.config.input_dim
        self._in_offset = np.asarray(header.input_norm.offset, dtype=np.float64)
        self._in_scale = np.asarray(header.input_norm.scale, dtype=np.float64)
        self._out_offset = np.asarray(header.target_norm.offset, dtype=np.float64)
        self._out_scale = np.asarray(header.target_norm.scale, dtype=np.float64)
        residual = header.target == "residual"
        ones = np.ones(self._dims)
        self._residual_sign = residual_base(header.method, ones) if residual else None

    @classmethod
    def load(
        cls,
        folder: str | os.PathLike[str],
        device: str | torch.device = "cpu",
        written_out: bool = True,
    ) -> Policy:
        """Load a model folder (`bilate.export.load_model`) as a policy."""
        return cls(load_model(folder), device, written_out)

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
        if self._stepper is not None:
            self._stepper.reset()

    def act(self, slave9: np.ndarray) -> np.ndarray:
        """Slave (θ, θ̇, τ) 9-vector → command 9-vector (float64); advances the state.

        A wrong shape or a non-finite entry raises `PolicyError` and leaves the state as it was.
        """
        s = np.asarray(slave9, dtype=np.float64)
        if s.shape != (FULL_DIMS,):
            raise PolicyError(f"slave state must have shape ({FULL_DIMS},), got {s.shape}")
        if not np.isfinite(s).all():
            raise PolicyError(f"slave state holds NaN or Inf: {s.tolist()}")
        # The arithmetic of `Normalizer.normalize` / `.denormalize` and `residual_base`, on
        # arrays made once (float64; the LSTM in float32).
        x = s[: self._dims]
        z = (x - self._in_offset) / self._in_scale
        if self._stepper is not None:
            y_norm = self._stepper.step(z)[0]
        else:
            rows, self._state = step_rows(self.model, z[None, :], self._state, self.device)
            y_norm = rows[0]
        y = y_norm * self._out_scale + self._out_offset
        if self._residual_sign is not None:
            y += x * self._residual_sign
        command = np.zeros(FULL_DIMS, dtype=np.float64)
        command[: y.shape[0]] = y
        return command


class BatchPolicy:
    """N independent episodes of one model stepped together: one batched LSTM call per period.

    The batch policy of `bilate_sim.run_batch`: `reset(n)` starts n episodes, `act_batch(rows)`
    takes their n slave 9-vectors and returns n command 9-vectors (lists of floats): per row
    what `Policy.act` gives, to torch's rounding (a batched kernel sums in another order than a
    lone row: < 1e-6 apart, tested).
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
        """Start n new episodes (each from the model's initial state: zeros, or learned)."""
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


def make_policy(model: str | os.PathLike[str], backend: str = "native"):
    """A fresh single-episode policy of the model folder (`reset()`, `act(slave9)`).

    "native" gives a `bilate_sim.NativePolicy`, "torch" a `Policy`. A folder the backend cannot
    run raises `ModelError` (one line naming the file and the field).
    """
    if backend == "native":
        import bilate_sim

        try:
            return bilate_sim.NativePolicy(str(model))
        except ValueError as exc:
            raise ModelError(str(exc).removeprefix("model_dir: ")) from None
    if backend == "torch":
        return Policy.load(model)
    raise PolicyError(f"unknown backend '{backend}' (expected {' or '.join(BACKENDS)})")
