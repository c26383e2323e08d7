"""Demonstration dataset: MCAP trials → resampled, normalised sequences (DESIGN §5).

`load_dataset` / `load_trials` read every trial of a folder and give a `TrialSet`: the
training and validation `Split`s as padded tensors and the normalisation fitted on training.
The steps, one module each:

    bilate.mcap_trial       one MCAP file → `Trial` (docs/recording-spec.md)
    bilate.methods          the methods: input → target, dimensions, residual base
    bilate.dataset_config   `DatasetConfig`: method, target, period, horizon, split
    bilate.sequencing       a trial → (input, target) sequences per phase; the split
    bilate.normalizer       `Normalizer`, fitted per channel on the training split
    bilate.dataset_errors   `DatasetError` and its kinds (one line, naming the file)

Sequences shorter than the longest of their split (trials of different length) are
zero-padded; `Split.lengths` and `Split.mask` say which steps are real. The names other
modules import from here (errors, config, `Normalizer`, `read_trial`, ...) are re-exported.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np
import torch

from bilate.dataset_config import TARGETS, DatasetConfig
from bilate.dataset_errors import (
    BadRecordError,
    CorruptFileError,
    DatasetConfigError,
    DatasetError,
    EmptyFolderError,
    LengthMismatchError,
    MissingChannelError,
)
from bilate.mcap_trial import (
    JOINT_NAMES,
    JOINT_SCHEMA,
    MASTER_TOPIC,
    RUN_METADATA,
    SLAVE_TOPIC,
    Trial,
    iter_trials,
    read_trial,
    trial_files,
)
from bilate.methods import METHODS, input_dim, input_from_state, residual_base
from bilate.normalizer import NORMALIZATIONS, Normalizer
from bilate.sequencing import sequences, split_trials, trial_pairs

__all__ = [
    "JOINT_NAMES",
    "JOINT_SCHEMA",
    "MASTER_TOPIC",
    "METHODS",
    "NORMALIZATIONS",
    "RUN_METADATA",
    "SLAVE_TOPIC",
    "TARGETS",
    "BadRecordError",
    "CorruptFileError",
    "DatasetConfig",
    "DatasetConfigError",
    "DatasetError",
    "EmptyFolderError",
    "LengthMismatchError",
    "MissingChannelError",
    "Normalizer",
    "Split",
    "Trial",
    "TrialInfo",
    "TrialSet",
    "input_dim",
    "input_from_state",
    "iter_trials",
    "load_dataset",
    "load_trials",
    "read_trial",
    "residual_base",
    "sequences",
    "split_trials",
    "trial_files",
    "trial_pairs",
]


@dataclass
class Split:
    """One split (train or validation) as padded, normalised tensors."""

    x: torch.Tensor
    """Normalised inputs, float32 [N_seq, T, D_in]; zero past `lengths`."""
    y: torch.Tensor
    """Normalised targets, float32 [N_seq, T, D_out]; y[:, i] is `horizon_s` after x[:, i]."""
    lengths: torch.Tensor
    """Real steps of each sequence, int64 [N_seq] (all T when the trials are equally long)."""
    sources: list[tuple[str, int]]
    """(file name, phase offset in source samples) of each sequence."""

    @property
    def mask(self) -> torch.Tensor:
        """True at real (unpadded) steps, bool [N_seq, T]."""
        steps = torch.arange(self.x.shape[1])
        return steps[None, :] < self.lengths[:, None]

    @property
    def trials(self) -> list[str]:
        """File names of the trials in this split, sorted."""
        return sorted({name for name, _ in self.sources})

    def __len__(self) -> int:
        return int(self.x.shape[0])


@dataclass(frozen=True)
class TrialInfo:
    """Summary of one trial file."""

    file: str
    """File name within the folder."""
    split: str
    """"train" or "val"."""
    n_samples: int
    """Number of source samples."""
    duration_s: float
    """Time from the first to the last sample plus one period [s]."""
    metadata: dict[str, str]
    """The `bilate.run` metadata record (seed, method, mode, scenario_name, ...)."""


@dataclass
class TrialSet:
    """A loaded dataset: train/validation splits and the normalisation fitted on train."""

    folder: Path
    """The folder the trials came from."""
    config: DatasetConfig
    """How they were processed."""
    train: Split
    """Training sequences."""
    val: Split
    """Validation sequences (may be empty)."""
    input_norm: Normalizer
    """Normalisation of the inputs (fitted on train)."""
    target_norm: Normalizer
    """Normalisation of the targets (fitted on train; a residual target on its own)."""
    trials: list[TrialInfo]
    """Every trial, in file-name order."""

    def normalization(self) -> dict[str, Any]:
        """Statistics to store with a model: {"input": ..., "target": ...} as plain lists."""
        return {"input": self.input_norm.to_dict(), "target": self.target_norm.to_dict()}

    def info(self) -> dict[str, Any]:
        """A JSON-able summary: config, shapes, trials and statistics."""

        def shape(split: Split) -> dict[str, Any]:
            return {
                "sequences": len(split),
                "x": list(split.x.shape),
                "y": list(split.y.shape),
                "steps_min": int(split.lengths.min()) if len(split) else 0,
                "steps_max": int(split.lengths.max()) if len(split) else 0,
                "trials": split.trials,
            }

        return {
            "folder": str(self.folder),
            "config": self.config.to_dict(),
            "input_dim": self.config.input_dim,
            "target_dim": self.config.target_dim,
            "trials": len(self.trials),
            "train": shape(self.train),
            "val": shape(self.val),
            "normalization": self.normalization(),
        }


def _stack(
    seqs: list[tuple[str, int, np.ndarray, np.ndarray]],
    input_norm: Normalizer,
    target_norm: Normalizer,
    d_in: int,
    d_out: int,
) -> Split:
    t_max = max((x.shape[0] for _, _, x, _ in seqs), default=0)
    x_out = np.zeros((len(seqs), t_max, d_in), dtype=np.float32)
    y_out = np.zeros((len(seqs), t_max, d_out), dtype=np.float32)
    lengths = np.zeros(len(seqs), dtype=np.int64)
    for k, (_, _, x, y) in enumerate(seqs):
        lengths[k] = x.shape[0]
        x_out[k, : x.shape[0]] = input_norm.normalize(x)
        y_out[k, : y.shape[0]] = target_norm.normalize(y)
    return Split(
        x=torch.from_numpy(x_out),
        y=torch.from_numpy(y_out),
        lengths=torch.from_numpy(lengths),
        sources=[(name, phase) for name, phase, _, _ in seqs],
    )


def load_dataset(
    folder: str | os.PathLike[str],
    config: DatasetConfig,
    norms: tuple[Normalizer, Normalizer] | None = None,
) -> TrialSet:
    """Read every `*.mcap` trial of `folder` and build a `TrialSet` per `config`.

    `norms` = (input, target) normalisers to use instead of fitting them on the training
    trials (fine-tuning a model on new data keeps the model's own)."""
    files = trial_files(folder)
    trials = [read_trial(path, config.source_period_s) for path in files]
    names = [path.name for path in files]
    val_names = split_trials(names, config)

    train_seqs: list[tuple[str, int, np.ndarray, np.ndarray]] = []
    val_seqs: list[tuple[str, int, np.ndarray, np.ndarray]] = []
    infos = []
    for trial in trials:
        name = trial.path.name
        bucket = val_seqs if name in val_names else train_seqs
        bucket.extend((name, phase, x, y) for phase, x, y in sequences(trial, config))
        infos.append(
            TrialInfo(
                file=name,
                split="val" if name in val_names else "train",
                n_samples=trial.n_samples,
                duration_s=trial.n_samples * config.source_period_s,
                metadata=trial.metadata,
            )
        )

    if norms is not None:
        input_norm, target_norm = norms
    else:
        input_norm = Normalizer.fit(
            np.concatenate([x for _, _, x, _ in train_seqs]), config.normalization
        )
        target_norm = Normalizer.fit(
            np.concatenate([y for _, _, _, y in train_seqs]), config.normalization
        )
    d_in, d_out = config.input_dim, config.target_dim
    return TrialSet(
        folder=Path(folder),
        config=config,
        train=_stack(train_seqs, input_norm, target_norm, d_in, d_out),
        val=_stack(val_seqs, input_norm, target_norm, d_in, d_out),
        input_norm=input_norm,
        target_norm=target_norm,
        trials=infos,
    )


def load_trials(folder: str | os.PathLike[str], method: str, **options: Any) -> TrialSet:
    """Load the trials of `folder` for `method`; `options` are other `DatasetConfig` fields.

    Example: `load_trials("demos/4ch", "sm-4ch", target="residual", val_fraction=0.1)`.
    Raises `DatasetError` (one line, naming the file) on any bad input.
    """
    known = {f.name for f in fields(DatasetConfig)} - {"method"}
    unknown = sorted(set(options) - known)
    if unknown:
        raise DatasetConfigError(f"unknown dataset option {unknown[0]!r}")
    return load_dataset(folder, DatasetConfig(method=method, **options))
