"""`DatasetConfig`: how demonstration trials become training sequences (`bilate.dataset`).

The fields cover the method (`bilate.methods`), the target parameterisation, the resampling
(`bilate.sequencing`), the normalisation (`bilate.normalizer`) and the train/validation split.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

from bilate.dataset_errors import DatasetConfigError
from bilate.methods import input_dim, parse_method
from bilate.normalizer import NORMALIZATIONS

TARGETS: tuple[str, ...] = ("absolute", "residual")
"""Target parameterisations."""


@dataclass(frozen=True)
class DatasetConfig:
    """How demonstration trials become training sequences."""

    method: str
    """Model the data is for: "sm-4ch", "ss-4ch" or "sm-wo-force" (see `bilate.methods`)."""
    target: str = "absolute"
    """"absolute": the target state (paper); "residual": target minus `residual_base`."""
    period_s: float = 0.02
    """Model period [s]: spacing of the resampled steps; a multiple of `source_period_s`."""
    horizon_s: float = 0.02
    """Prediction horizon [s]: target time minus input time; a multiple of `source_period_s`."""
    target_mean_s: float = 0.0
    """0: the target is the sample `horizon_s` after the input (the paper). Otherwise the
    target's mean over [horizon_s, horizon_s + target_mean_s) after the input; with
    `target_mean_s` = `period_s` that is the command the output is held as over its period
    (beyond the paper, the `hold` remedies; issue 14, rung 2). A multiple of
    `source_period_s`."""
    source_period_s: float = 0.001
    """Sample period of the recordings [s]; every file's sample times must match it."""
    all_phases: bool = True
    """Use every phase offset 0..stride-1 as an extra sequence; False: offset 0 only."""
    normalization: str = "minmax"
    """"minmax": training data → [-1, 1] per channel; "zscore": zero mean, unit std."""
    val_fraction: float = 0.2
    """Fraction of whole trials held out for validation, in [0, 1)."""
    val_trials: tuple[str, ...] = ()
    """File names (e.g. "trial_007.mcap") forming the validation split; overrides val_fraction."""
    seed: int = 0
    """Seed of the permutation that picks the validation trials."""

    def __post_init__(self) -> None:
        parse_method(self.method)
        if self.target not in TARGETS:
            raise DatasetConfigError(
                f"unknown target {self.target!r} (expected one of {', '.join(TARGETS)})"
            )
        if self.normalization not in NORMALIZATIONS:
            raise DatasetConfigError(
                f"unknown normalization {self.normalization!r} "
                f"(expected one of {', '.join(NORMALIZATIONS)})"
            )
        for name in ("period_s", "horizon_s", "source_period_s"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise DatasetConfigError(f"{name} must be a number, got {value!r}")
            if not math.isfinite(value) or value <= 0:
                raise DatasetConfigError(f"{name} must be positive and finite, got {value!r}")
        mean = self.target_mean_s
        if isinstance(mean, bool) or not isinstance(mean, int | float):
            raise DatasetConfigError(f"target_mean_s must be a number, got {mean!r}")
        if not math.isfinite(mean) or mean < 0:
            raise DatasetConfigError(f"target_mean_s must be >= 0 and finite, got {mean!r}")
        names = (
            ("period_s", "horizon_s", "target_mean_s") if mean > 0 else ("period_s", "horizon_s")
        )
        for name in names:
            ratio = getattr(self, name) / self.source_period_s
            if abs(ratio - round(ratio)) > 1e-6 * max(1.0, ratio) or round(ratio) < 1:
                raise DatasetConfigError(
                    f"{name}={getattr(self, name)} is not a positive multiple of "
                    f"source_period_s={self.source_period_s}"
                )
        if not isinstance(self.all_phases, bool):
            raise DatasetConfigError(f"all_phases must be a bool, got {self.all_phases!r}")
        if not isinstance(self.val_fraction, int | float) or not 0 <= self.val_fraction < 1:
            raise DatasetConfigError(f"val_fraction must be in [0, 1), got {self.val_fraction!r}")
        if isinstance(self.val_trials, str) or not all(
            isinstance(n, str) and n for n in self.val_trials
        ):
            raise DatasetConfigError(
                f"val_trials must be a sequence of file names, got {self.val_trials!r}"
            )
        object.__setattr__(self, "val_trials", tuple(self.val_trials))
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise DatasetConfigError(f"seed must be a non-negative int, got {self.seed!r}")

    @property
    def stride(self) -> int:
        """Source samples per model step (20 by default)."""
        return round(self.period_s / self.source_period_s)

    @property
    def lead(self) -> int:
        """Source samples between an input and its target (20 by default)."""
        return round(self.horizon_s / self.source_period_s)

    @property
    def mean_samples(self) -> int:
        """Source samples averaged into one target (1: the paper's point target)."""
        return max(1, round(self.target_mean_s / self.source_period_s))

    @property
    def phases(self) -> range:
        """The phase offsets used (in source samples)."""
        return range(self.stride) if self.all_phases else range(1)

    @property
    def input_dim(self) -> int:
        """Input channels: 9, or 6 for sm-wo-force."""
        return input_dim(self.method)

    @property
    def target_dim(self) -> int:
        """Target channels (equal to input_dim)."""
        return input_dim(self.method)

    def to_dict(self) -> dict[str, Any]:
        """JSON-able form (for the model header)."""
        out = asdict(self)
        out["val_trials"] = list(self.val_trials)
        return out
