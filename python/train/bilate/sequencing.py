"""Sequencing: one trial's 1 kHz samples → (input, target) sequences at the model period, and
the split of a folder's trials into training and validation.

Resampling. With stride s = period_s / source_period_s and lead h = horizon_s /
source_period_s (20 and 20 by default), the sequence of phase offset φ ∈ 0..s-1 takes its
input at samples φ, φ+s, φ+2s, … and its target h samples after each input, so for
period = horizon the target of step i is the input sample of step i+1. A trial of N samples
gives T_φ = ⌊(N - 1 - h - φ) / s⌋ + 1 steps for phase φ: a 7 s trial (N = 7000) gives
T = 349 for every φ. With `all_phases` every offset is an extra sequence (s sequences per
trial), otherwise only φ = 0.

With `target_mean_s` > 0 the target of an input at sample k is the mean of the target
samples k + h … k + h + w - 1 (w = target_mean_s / source_period_s), and a phase then gives
⌊(N - h - w - φ) / s⌋ + 1 steps.

Targets. "absolute" (the paper): the target state itself. "residual" (DESIGN §5, a departure
from the paper): target(t + h) - base(t) with base = `residual_base(method, input(t))`
(`bilate.methods`); a model's absolute prediction is its denormalised output plus that base.

Split. By whole trial: files sorted by name, then a permutation seeded by `seed` holds out
round(val_fraction · n_trials) trials (at least 1 and at most n-1 when val_fraction > 0 and
there are two or more trials), or exactly the files named in `val_trials`.
"""

from __future__ import annotations

import numpy as np

from bilate.dataset_config import DatasetConfig
from bilate.dataset_errors import BadRecordError, DatasetConfigError
from bilate.mcap_trial import Trial
from bilate.methods import residual_base, target_is_slave


def trial_pairs(trial: Trial, config: DatasetConfig) -> tuple[np.ndarray, np.ndarray]:
    """Raw (unnormalised) per-sample inputs [N, D] and targets at the same time [N, D].

    The target row k belongs to time k; `sequences` pairs input k with target k + lead.
    """
    dims = config.input_dim
    source = trial.slave if target_is_slave(config.method) else trial.master
    return trial.slave[:, :dims], source[:, :dims]


def sequences(trial: Trial, config: DatasetConfig) -> list[tuple[int, np.ndarray, np.ndarray]]:
    """(phase, raw inputs [T_φ, D], raw targets [T_φ, D]) for each phase offset of a trial."""
    inputs, targets = trial_pairs(trial, config)
    n, s, h, w = trial.n_samples, config.stride, config.lead, config.mean_samples
    if w > 1:
        # Window means by a cumulative sum: row j is the mean of targets[j : j + w].
        c = np.concatenate([np.zeros((1, targets.shape[1])), np.cumsum(targets, axis=0)])
        targets = (c[w:] - c[:-w]) / w
    out = []
    for phase in config.phases:
        idx = np.arange(phase, n - h - w + 1, s)
        if idx.size == 0:
            continue
        y = targets[idx + h]
        if config.target == "residual":
            y = y - residual_base(config.method, inputs[idx])
        out.append((phase, inputs[idx], y))
    if not out:
        raise BadRecordError(
            f"{trial.path}: trial too short ({n} samples) for a {h}-sample horizon"
        )
    return out


def split_trials(names: list[str], config: DatasetConfig) -> set[str]:
    """The names of the validation trials (see the module docstring)."""
    if config.val_trials:
        missing = sorted(set(config.val_trials) - set(names))
        if missing:
            raise DatasetConfigError(f"validation trial {missing[0]!r} is not in the folder")
        val = set(config.val_trials)
    else:
        n = len(names)
        n_val = 0
        if config.val_fraction > 0 and n >= 2:
            n_val = min(n - 1, max(1, round(config.val_fraction * n)))
        perm = np.random.default_rng(config.seed).permutation(n)
        val = {names[i] for i in perm[:n_val]}
    if len(val) == len(names):
        raise DatasetConfigError("every trial is in the validation split; none left to train on")
    return val
