"""Demonstration dataset: MCAP trials → resampled, normalised sequences (DESIGN §5).

Source. One MCAP file per demonstration trial, written per docs/recording-spec.md. The loader
reads `/slave/joints` and `/master/joints` (`foxglove.JointStates`, protobuf — or JSON in files
recorded before protobuf; see `bilate.recording`) with the `mcap` library and builds, per 1 kHz
sample, the 9-vector θ1..3 [rad], θ̇1..3 [rad/s], τres1..3 [N m] of each device (the order of
`bilate.frames`). The two channels must carry the same sample times at a steady
`source_period_s`. A file cut off by a crash (no valid footer and summary) is refused as
corrupt: recover it into a valid file first (docs/recording-spec.md, DESIGN §7).

Methods (input → target, the target `horizon_s` after the input):

    sm-4ch       slave (θ, θ̇, τ)  9  →  master (θ, θ̇, τ)  9
    ss-4ch       slave (θ, θ̇, τ)  9  →  slave  (θ, θ̇, τ)  9
    sm-wo-force  slave (θ, θ̇)     6  →  master (θ, θ̇)     6

Resampling. With stride s = period_s / source_period_s and lead h = horizon_s /
source_period_s (20 and 20 by default), the sequence of phase offset φ ∈ 0..s-1 takes its
input at samples φ, φ+s, φ+2s, … and its target h samples after each input, so for
period = horizon the target of step i is the input sample of step i+1. A trial of N samples
gives T_φ = ⌊(N - 1 - h - φ) / s⌋ + 1 steps for phase φ: a 7 s trial (N = 7000) gives
T = 349 for every φ. With `all_phases` every offset is an extra sequence (s sequences per
trial), otherwise only φ = 0. Sequences shorter than the longest of their split (trials of
different length) are zero-padded; `Split.lengths` and `Split.mask` say which steps are real.

Targets. "absolute" (the paper): the target state itself. "residual" (DESIGN §5, a departure
from the paper): target(t + h) - base(t) with base = `residual_base(method, input(t))`, i.e.
(θs, θ̇s, -τs) for sm-4ch (under 4ch θm ≈ θs and τm ≈ -τs), (θs, θ̇s, τs) for ss-4ch and
(θs, θ̇s) for sm-wo-force; a model's absolute prediction is its denormalised output plus that
base.

Normalisation. Per channel, fitted on the training split only (every real step of every
training sequence), separately for inputs and targets (so a residual target is normalised on
its own). Default "minmax", as the paper (after Adachi et al.) normalises to a fixed range: the
training data's [min, max] of each channel maps onto [-1, 1] exactly. "zscore" gives zero mean
and unit standard deviation on the training data instead. A constant channel maps to 0.

Split. By whole trial: files sorted by name, then a permutation seeded by `seed` holds out
round(val_fraction · n_trials) trials (at least 1 and at most n-1 when val_fraction > 0 and
there are two or more trials), or exactly the files named in `val_trials`.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
import torch
from mcap.reader import make_reader

from bilate.recording import ENCODINGS, MessageDecoder

METHODS: tuple[str, ...] = ("sm-4ch", "ss-4ch", "sm-wo-force")
"""Learning methods of the paper (Table III)."""
TARGETS: tuple[str, ...] = ("absolute", "residual")
"""Target parameterisations."""
NORMALIZATIONS: tuple[str, ...] = ("minmax", "zscore")
"""Normalisation kinds."""

SLAVE_TOPIC = "/slave/joints"
MASTER_TOPIC = "/master/joints"
JOINT_SCHEMA = "foxglove.JointStates"
JOINT_NAMES: tuple[str, ...] = ("joint1", "joint2", "joint3")
RUN_METADATA = "bilate.run"

_ArrayT = TypeVar("_ArrayT", np.ndarray, torch.Tensor)


# --------------------------------------------------------------------------------------------
# Errors


class DatasetError(Exception):
    """Any problem loading a dataset; the message is one line and names the file."""

    def __init__(self, message: str) -> None:
        super().__init__(_one_line(message))


class DatasetConfigError(DatasetError, ValueError):
    """An invalid `DatasetConfig` (unknown method, bad period, ...)."""


class EmptyFolderError(DatasetError):
    """The folder is missing or holds no `*.mcap` file."""


class CorruptFileError(DatasetError):
    """A file that cannot be read or is not a valid (complete) MCAP file."""


class MissingChannelError(DatasetError):
    """A required channel is absent or has no messages."""


class BadRecordError(DatasetError):
    """A message that does not follow the recording spec (schema, joints, non-finite, times)."""


class LengthMismatchError(DatasetError):
    """Slave and master channels differ in sample count or sample times."""


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


# --------------------------------------------------------------------------------------------
# Configuration


@dataclass(frozen=True)
class DatasetConfig:
    """How demonstration trials become training sequences."""

    method: str
    """Model the data is for: "sm-4ch", "ss-4ch" or "sm-wo-force" (see module docstring)."""
    target: str = "absolute"
    """"absolute": the target state (paper); "residual": target minus `residual_base`."""
    period_s: float = 0.02
    """Model period [s]: spacing of the resampled steps; a multiple of `source_period_s`."""
    horizon_s: float = 0.02
    """Prediction horizon [s]: target time minus input time; a multiple of `source_period_s`."""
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
        if self.method not in METHODS:
            raise DatasetConfigError(
                f"unknown method {self.method!r} (expected one of {', '.join(METHODS)})"
            )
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
        for name in ("period_s", "horizon_s"):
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


def input_dim(method: str) -> int:
    """Input (= target) dimension of a method: 9, or 6 for sm-wo-force."""
    if method not in METHODS:
        raise DatasetConfigError(
            f"unknown method {method!r} (expected one of {', '.join(METHODS)})"
        )
    return 6 if method == "sm-wo-force" else 9


def _residual_sign(method: str) -> np.ndarray:
    if method == "sm-4ch":
        return np.array([1.0] * 6 + [-1.0] * 3)
    return np.ones(input_dim(method))


def input_from_state(method: str, slave: _ArrayT) -> _ArrayT:
    """The model input from slave 9-vectors [..., 9] (θ, θ̇, τ): all 9, or θ, θ̇ for sm-wo-force."""
    return slave[..., : input_dim(method)]


def residual_base(method: str, x: _ArrayT) -> _ArrayT:
    """What a residual target is relative to, from raw (unnormalised) inputs [..., D].

    sm-4ch: (θs, θ̇s, -τs); ss-4ch: (θs, θ̇s, τs); sm-wo-force: (θs, θ̇s).
    The absolute prediction is `denormalised model output + residual_base(method, x)`.
    """
    sign = _residual_sign(method)
    if isinstance(x, torch.Tensor):
        return x * torch.as_tensor(sign, dtype=x.dtype, device=x.device)
    return x * sign


# --------------------------------------------------------------------------------------------
# Normalisation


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


# --------------------------------------------------------------------------------------------
# Reading trials


@dataclass(frozen=True)
class Trial:
    """One demonstration trial as read from its MCAP file."""

    path: Path
    """The file."""
    t_ns: np.ndarray
    """Sample times [ns], int64 [N]."""
    slave: np.ndarray
    """Slave θ1..3, θ̇1..3, τres1..3 per sample, float64 [N, 9]."""
    master: np.ndarray
    """Master θ1..3, θ̇1..3, τres1..3 per sample, float64 [N, 9]."""
    metadata: dict[str, str]
    """The `bilate.run` metadata record (empty if absent)."""

    @property
    def n_samples(self) -> int:
        """Number of 1 kHz samples."""
        return int(self.t_ns.shape[0])


_JOINT_KEYS = ("position", "velocity", "effort")


def _joint_values(msg: Any) -> list[float]:
    """θ, θ̇, τres of a decoded JointStates (a protobuf message or the JSON dict); absent = NaN."""
    if isinstance(msg, dict):
        joints = msg["joints"]
        names = [j["name"] for j in joints]
        values = [float(j[key]) for key in _JOINT_KEYS for j in joints]
    else:
        joints = msg.joints
        names = [j.name for j in joints]
        values = [getattr(j, k) if j.HasField(k) else math.nan for k in _JOINT_KEYS for j in joints]
    if names != list(JOINT_NAMES):
        raise ValueError(f"joint names {names}, expected joint1..3")
    return values


def _joint_vector(path: Path, topic: str, log_time: int, msg: Any) -> list[float]:
    try:
        vec = _joint_values(msg)
    except (ValueError, KeyError, TypeError) as exc:
        raise BadRecordError(f"{path}: bad {topic} message at t_ns={log_time}: {exc}") from None
    if not all(math.isfinite(v) for v in vec):
        raise BadRecordError(f"{path}: non-finite value in {topic} at t_ns={log_time}")
    return vec


def read_trial(path: str | os.PathLike[str], source_period_s: float = 0.001) -> Trial:
    """Read and check one trial file; raises a `DatasetError` naming the file."""
    path = Path(path)
    topics = (SLAVE_TOPIC, MASTER_TOPIC)
    values: dict[str, list[list[float]]] = {t: [] for t in topics}
    times: dict[str, list[int]] = {t: [] for t in topics}
    seen: set[str] = set()
    metadata: dict[str, str] = {}
    try:
        stream = path.open("rb")
    except OSError as exc:
        raise CorruptFileError(f"{path}: cannot open file ({exc.strerror or exc})") from None
    try:
        with stream:
            reader = make_reader(stream)
            decoder = MessageDecoder()
            for schema, channel, message in reader.iter_messages(
                topics=list(topics), log_time_order=False
            ):
                topic = channel.topic
                if topic not in seen:
                    seen.add(topic)
                    schema_name = schema.name if schema is not None else None
                    if schema_name != JOINT_SCHEMA or channel.message_encoding not in ENCODINGS:
                        raise BadRecordError(
                            f"{path}: channel {topic} has schema {schema_name!r} / encoding "
                            f"{channel.message_encoding!r}, expected {JOINT_SCHEMA!r} / "
                            f"{' or '.join(map(repr, ENCODINGS))}"
                        )
                try:
                    msg = decoder.decode(schema, channel, message)
                except Exception as exc:  # protobuf and json raise their own types
                    raise BadRecordError(
                        f"{path}: bad {topic} message at t_ns={message.log_time}: {exc}"
                    ) from None
                times[topic].append(message.log_time)
                values[topic].append(_joint_vector(path, topic, message.log_time, msg))
            for record in reader.iter_metadata():
                if record.name == RUN_METADATA:
                    metadata = dict(record.metadata)
    except DatasetError:
        raise
    except Exception as exc:  # the mcap library raises many types on damaged input
        detail = type(exc).__name__ + (f": {exc}" if str(exc) else "")
        raise CorruptFileError(f"{path}: corrupt or truncated MCAP ({detail})") from None

    for topic in topics:
        if not values[topic]:
            raise MissingChannelError(f"{path}: missing channel {topic} (no messages)")
    n_slave, n_master = len(times[SLAVE_TOPIC]), len(times[MASTER_TOPIC])
    if n_slave != n_master:
        raise LengthMismatchError(
            f"{path}: {SLAVE_TOPIC} has {n_slave} samples but {MASTER_TOPIC} has {n_master}"
        )
    # File order is the writer's order; sort by log_time (stable) rather than trust it.
    order = {t: np.argsort(np.asarray(times[t], dtype=np.int64), kind="stable") for t in topics}
    t_slave = np.asarray(times[SLAVE_TOPIC], dtype=np.int64)[order[SLAVE_TOPIC]]
    t_master = np.asarray(times[MASTER_TOPIC], dtype=np.int64)[order[MASTER_TOPIC]]
    differ = np.flatnonzero(t_slave != t_master)
    if differ.size:
        i = int(differ[0])
        raise LengthMismatchError(
            f"{path}: sample {i} is at t_ns={t_slave[i]} on {SLAVE_TOPIC} but "
            f"t_ns={t_master[i]} on {MASTER_TOPIC}"
        )
    period_ns = source_period_s * 1e9
    bad = np.flatnonzero(np.abs(np.diff(t_slave) - period_ns) > 0.01 * period_ns)
    if bad.size:
        i = int(bad[0])
        raise BadRecordError(
            f"{path}: samples {i} and {i + 1} are {t_slave[i + 1] - t_slave[i]} ns apart, "
            f"expected a steady {period_ns:.0f} ns (dropped or repeated samples?)"
        )
    return Trial(
        path=path,
        t_ns=t_slave,
        slave=np.asarray(values[SLAVE_TOPIC], dtype=np.float64)[order[SLAVE_TOPIC]],
        master=np.asarray(values[MASTER_TOPIC], dtype=np.float64)[order[MASTER_TOPIC]],
        metadata=metadata,
    )


def trial_pairs(trial: Trial, config: DatasetConfig) -> tuple[np.ndarray, np.ndarray]:
    """Raw (unnormalised) per-sample inputs [N, D] and targets at the same time [N, D].

    The target row k belongs to time k; `sequences` pairs input k with target k + lead.
    """
    dims = config.input_dim
    source = trial.slave if config.method == "ss-4ch" else trial.master
    return trial.slave[:, :dims], source[:, :dims]


def sequences(trial: Trial, config: DatasetConfig) -> list[tuple[int, np.ndarray, np.ndarray]]:
    """(phase, raw inputs [T_φ, D], raw targets [T_φ, D]) for each phase offset of a trial."""
    inputs, targets = trial_pairs(trial, config)
    n, s, h = trial.n_samples, config.stride, config.lead
    out = []
    for phase in config.phases:
        idx = np.arange(phase, n - h, s)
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


# --------------------------------------------------------------------------------------------
# The dataset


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


def trial_files(folder: str | os.PathLike[str]) -> list[Path]:
    """The `*.mcap` files of a folder, sorted by name; `EmptyFolderError` if none."""
    folder = Path(folder)
    if not folder.is_dir():
        raise EmptyFolderError(f"{folder}: no such folder")
    files = sorted(p for p in folder.glob("*.mcap") if p.is_file())
    if not files:
        raise EmptyFolderError(f"{folder}: no *.mcap files")
    return files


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


def iter_trials(folder: str | os.PathLike[str], source_period_s: float = 0.001) -> Iterable[Trial]:
    """Read the trials of a folder one by one (for plots and checks)."""
    for path in trial_files(folder):
        yield read_trial(path, source_period_s)
