"""`TrainConfig`: one training run's settings (paper values by default), and its errors.

Kept apart from `bilate.train` (the loop) so that the settings, their checks and their
documentation — which `bilate train`'s options are generated from (`bilate.cli_options`) —
read without the training code.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

from bilate.dataset_config import TARGETS, DatasetConfig
from bilate.dataset_errors import DatasetConfigError
from bilate.methods import parse_method
from bilate.models import ModelConfig, ModelConfigError
from bilate.normalizer import NORMALIZATIONS

DEVICES: tuple[str, ...] = ("auto", "cpu", "cuda")
"""Accepted `TrainConfig.device` values."""


class TrainError(Exception):
    """A run that cannot start or finish (bad config, output exists, NaN loss); one line."""

    def __init__(self, message: str) -> None:
        super().__init__(" ".join(str(message).split()))


class TrainConfigError(TrainError, ValueError):
    """An invalid `TrainConfig`."""


def _check_int(name: str, value: Any, low: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise TrainConfigError(f"{name} must be an int >= {low}, got {value!r}")


@dataclass(frozen=True)
class TrainConfig:
    """One training run (paper values by default)."""

    method: str
    """"sm-4ch", "ss-4ch" or "sm-wo-force" (input/target, see `bilate.methods`)."""
    target: str = "absolute"
    """"absolute" (paper) or "residual" (DESIGN §5): what the network predicts."""
    epochs: int = 1000
    """Passes over the training sequences (paper: 1000); with `patience`, the most."""
    patience: int = 0
    """Stop once the validation loss has not improved for this many epochs, and keep the
    weights of the epoch with the lowest validation loss (0: run every epoch and keep the
    last, the paper). Needs validation trials (`val_fraction` > 0)."""
    batch_size: int = 100
    """Sequences per optimiser step, over all processes (paper: 100)."""
    lr: float = 1e-3
    """Adam learning rate."""
    seed: int = 0
    """Seeds the weights, the epoch order and the train/validation split."""
    device: str = "auto"
    """"auto" (CUDA when available), "cpu" or "cuda"."""
    val_fraction: float = 0.2
    """Fraction of whole trials held out for validation, in [0, 1)."""
    all_phases: bool = True
    """Every 1 kHz phase offset of a trial is an extra sequence (20 per trial)."""
    normalization: str = "minmax"
    """"minmax" (training data to [-1, 1], paper) or "zscore"."""
    hidden_size: int = 50
    """LSTM units per layer (paper: 50)."""
    num_layers: int = 2
    """LSTM layers (paper: 2)."""
    initial_state: str = "zero"
    """Where each sequence's LSTM state starts: "zero" (the paper) or "learned" (parameters
    `h0`, `c0` trained with the weights and exported with them, so a trial's first command
    does not come from a cold state; issue 14, rung 4; `bilate.models`)."""
    target_mean_s: float = 0.0
    """0: predict the target `horizon_s` ahead (the paper); otherwise its mean over that many
    seconds from there (`DatasetConfig.target_mean_s`; the `hold` remedies use one period)."""
    input_noise: float = 0.0
    """Standard deviation of Gaussian noise added to the normalised inputs of every training
    batch (0: none, the paper). A departure from the paper, one of the remedies for
    closed-loop drift the experiment compares (DESIGN §5); seeded by `seed` and the epoch."""
    threads: int = 1
    """CPU threads torch uses during the run (restored after); 0 keeps torch's setting.
    One is fastest for this model: its per-step matrices are small, so more threads add
    synchronisation, not speed (bench/train_throughput.py: 7 s vs 40 s per paper-size epoch
    on a shared 2-core VM). Under torchrun each process is one of the workers."""
    init: str = ""
    """Model folder to start from: its weights and its normalisation (so the weights keep
    their meaning on the new data); its method, target and size must match this run's.
    Fine-tuning, e.g. the DAgger rounds (docs/experiment.md). Empty: fresh weights seeded by
    `seed` and a normalisation fitted on the training trials (the paper)."""

    def __post_init__(self) -> None:
        parse_method(self.method, TrainConfigError)
        if self.target not in TARGETS:
            raise TrainConfigError(
                f"unknown target {self.target!r} (expected one of {', '.join(TARGETS)})"
            )
        if self.device not in DEVICES:
            raise TrainConfigError(
                f"unknown device {self.device!r} (expected one of {', '.join(DEVICES)})"
            )
        if self.normalization not in NORMALIZATIONS:
            raise TrainConfigError(f"unknown normalization {self.normalization!r}")
        _check_int("epochs", self.epochs, 1)
        _check_int("patience", self.patience, 0)
        if self.patience > 0 and self.val_fraction == 0:
            raise TrainConfigError("patience needs validation trials (val_fraction > 0)")
        _check_int("batch_size", self.batch_size, 1)
        _check_int("seed", self.seed, 0)
        _check_int("threads", self.threads, 0)
        if isinstance(self.lr, bool) or not isinstance(self.lr, int | float):
            raise TrainConfigError(f"lr must be a number, got {self.lr!r}")
        if not math.isfinite(self.lr) or self.lr <= 0:
            raise TrainConfigError(f"lr must be positive and finite, got {self.lr!r}")
        if isinstance(self.val_fraction, bool) or not isinstance(self.val_fraction, int | float):
            raise TrainConfigError(f"val_fraction must be a number, got {self.val_fraction!r}")
        if not 0 <= self.val_fraction < 1:
            raise TrainConfigError(f"val_fraction must be in [0, 1), got {self.val_fraction!r}")
        if isinstance(self.input_noise, bool) or not isinstance(self.input_noise, int | float):
            raise TrainConfigError(f"input_noise must be a number, got {self.input_noise!r}")
        if not math.isfinite(self.input_noise) or self.input_noise < 0:
            raise TrainConfigError(f"input_noise must be >= 0 and finite, got {self.input_noise!r}")
        if not isinstance(self.all_phases, bool):
            raise TrainConfigError(f"all_phases must be a bool, got {self.all_phases!r}")
        if not isinstance(self.init, str):
            raise TrainConfigError(f"init must be a model folder path, got {self.init!r}")
        try:
            self.dataset_config()
        except DatasetConfigError as exc:
            raise TrainConfigError(str(exc)) from None
        try:
            self.model_config()
        except ModelConfigError as exc:
            raise TrainConfigError(str(exc)) from None

    def dataset_config(self) -> DatasetConfig:
        """The dataset settings this run implies."""
        return DatasetConfig(
            method=self.method,
            target=self.target,
            target_mean_s=self.target_mean_s,
            all_phases=self.all_phases,
            normalization=self.normalization,
            val_fraction=self.val_fraction,
            seed=self.seed,
        )

    def model_config(self) -> ModelConfig:
        """The network this run trains."""
        return ModelConfig.for_method(
            self.method, self.hidden_size, self.num_layers, self.initial_state
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON-able form."""
        return asdict(self)
