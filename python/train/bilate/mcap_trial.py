"""Reading one demonstration trial from its MCAP file (docs/recording-spec.md).

The reader takes `/slave/joints` and `/master/joints` (`foxglove.JointStates`, protobuf — or
JSON in files recorded before protobuf; see `bilate.recording`) with the `mcap` library and
builds, per 1 kHz sample, the 9-vector θ1..3 [rad], θ̇1..3 [rad/s], τres1..3 [N m] of each
device (the order of `bilate.frames`). The two channels must carry the same sample times at a
steady `source_period_s`. A file cut off by a crash (no valid footer and summary) is refused
as corrupt: recover it into a valid file first (docs/recording-spec.md, DESIGN §7).
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from mcap.reader import make_reader

from bilate.dataset_errors import (
    BadRecordError,
    CorruptFileError,
    DatasetError,
    EmptyFolderError,
    LengthMismatchError,
    MissingChannelError,
)
from bilate.recording import ENCODINGS, MessageDecoder

SLAVE_TOPIC = "/slave/joints"
MASTER_TOPIC = "/master/joints"
JOINT_SCHEMA = "foxglove.JointStates"
JOINT_NAMES: tuple[str, ...] = ("joint1", "joint2", "joint3")
RUN_METADATA = "bilate.run"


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


def trial_files(folder: str | os.PathLike[str]) -> list[Path]:
    """The `*.mcap` files of a folder, sorted by name; `EmptyFolderError` if none."""
    folder = Path(folder)
    if not folder.is_dir():
        raise EmptyFolderError(f"{folder}: no such folder")
    files = sorted(p for p in folder.glob("*.mcap") if p.is_file())
    if not files:
        raise EmptyFolderError(f"{folder}: no *.mcap files")
    return files


def iter_trials(folder: str | os.PathLike[str], source_period_s: float = 0.001) -> Iterable[Trial]:
    """Read the trials of a folder one by one (for plots and checks)."""
    for path in trial_files(folder):
        yield read_trial(path, source_period_s)
