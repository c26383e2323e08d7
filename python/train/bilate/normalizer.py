"""Per-channel normalisation of model inputs and targets, fitted on the training split.

Fitted on the training split only (every real step of every training sequence), separately
for inputs and targets (so a residual target is normalised on its own). Default "minmax", as
the paper (after Adachi et al.) normalises to a fixed range: the training data's [min, max]
of each channel maps onto [-1, 1] exactly. "zscore" gives zero mean and unit standard
deviation on the training data instead. A constant channel maps to 0.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields
from typing import Any, TypeVar

import numpy as np
import torch

from bilate.dataset_errors import DatasetConfigError, DatasetError

NORMALIZATIONS: tuple[str, ...] = ("minmax", "zscore")
"""Normalisation kinds."""

_ArrayT = TypeVar("_ArrayT", np.ndarray, torch.Tensor)


@dataclass(frozen=True)
class Normalizer:
    """Per-channel affine normalisation z = (x - offset) / scale, fitted on training data.

    "minmax": offset = (max + min)/2, scale = (max - min)/2, so the fitted data spans [-1, 1];
    "zscore": offset = mean, scale = std (population), so it has zero mean and unit std.
    A channel whose spread is below 1e-12 gets scale 1 (it normalises to 0).
    """

    kind: str
    """"minmax" or "zscore"."""
    offset: list[float]
    """Subtracted per channel (raw units)."""
    scale: list[float]
    """Divided per channel after the offset (raw units, > 0)."""
    mean: list[float] = field(default_factory=list)
    """Raw per-channel mean of the fitted data (for reports)."""
    std: list[float] = field(default_factory=list)
    """Raw per-channel standard deviation of the fitted data."""
    min: list[float] = field(default_factory=list)
    """Raw per-channel minimum of the fitted data."""
    max: list[float] = field(default_factory=list)
    """Raw per-channel maximum of the fitted data."""
    count: int = 0
    """Number of samples (time steps) the statistics came from."""

    def __post_init__(self) -> None:
        if self.kind not in NORMALIZATIONS:
            raise DatasetConfigError(f"unknown normalization {self.kind!r}")
        dims = len(self.offset)
        if dims == 0 or len(self.scale) != dims:
            raise DatasetConfigError("normalizer offset and scale must be equal, non-empty lists")
        for name in ("mean", "std", "min", "max"):
            if getattr(self, name) and len(getattr(self, name)) != dims:
                raise DatasetConfigError(f"normalizer {name} has the wrong length")
        if not all(math.isfinite(v) for v in self.offset) or not all(
            math.isfinite(v) and v > 0 for v in self.scale
        ):
            raise DatasetConfigError("normalizer offset must be finite and scale finite, > 0")

    @property
    def dims(self) -> int:
        """Number of channels."""
        return len(self.offset)

    @classmethod
    def fit(cls, data: np.ndarray, kind: str = "minmax") -> Normalizer:
        """Fit on samples [M, D] (float64 statistics)."""
        data = np.asarray(data, dtype=np.float64)
        if data.ndim != 2 or data.shape[0] == 0:
            raise DatasetError(f"cannot fit a normalizer on data of shape {data.shape}")
        mean, std = data.mean(axis=0), data.std(axis=0)
        lo, hi = data.min(axis=0), data.max(axis=0)
        if kind == "minmax":
            offset, scale = (hi + lo) / 2, (hi - lo) / 2
        elif kind == "zscore":
            offset, scale = mean, std.copy()
        else:
            raise DatasetConfigError(f"unknown normalization {kind!r}")
        scale = np.where(scale < 1e-12, 1.0, scale)
        return cls(
            kind=kind,
            offset=offset.tolist(),
            scale=scale.tolist(),
            mean=mean.tolist(),
            std=std.tolist(),
            min=lo.tolist(),
            max=hi.tolist(),
            count=int(data.shape[0]),
        )

    def _params(self, like: _ArrayT) -> tuple[Any, Any]:
        if isinstance(like, torch.Tensor):
            opts = {"dtype": like.dtype, "device": like.device}
            return torch.tensor(self.offset, **opts), torch.tensor(self.scale, **opts)
        return np.asarray(self.offset), np.asarray(self.scale)

    def normalize(self, x: _ArrayT) -> _ArrayT:
        """Raw [..., D] → normalised (numpy or torch, same type and dtype)."""
        offset, scale = self._params(x)
        return (x - offset) / scale

    def denormalize(self, z: _ArrayT) -> _ArrayT:
        """Normalised [..., D] → raw (numpy or torch, same type and dtype)."""
        offset, scale = self._params(z)
        return z * scale + offset

    def to_dict(self) -> dict[str, Any]:
        """JSON-able form (plain lists)."""
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Normalizer:
        """Inverse of `to_dict`; unknown keys are an error."""
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise DatasetConfigError(f"unknown normalizer key {unknown[0]!r}")
        return cls(**data)
