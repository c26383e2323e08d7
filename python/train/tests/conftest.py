"""Fixtures: MCAP trials written in the recording-spec format (docs/recording-spec.md).

`write_trial` writes files in the spec's JSON encoding (the format recorded before protobuf,
which the loader still reads; the protobuf path is tested on the recorder's own files in
test_recording.py and on trials the simulation records): jsonschema schemas, JSON messages,
one message per 1 ms sample per channel, log_time = publish_time = t_ns, the `bilate.run`
metadata record and the two TOML attachments. The joint values follow `formula`, so tests can
check what the loader returns sample for sample.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from mcap.writer import Writer

SOURCE_PERIOD_NS = 1_000_000
TRIAL_SAMPLES = 7000  # a 7 s trial at 1 kHz

JOINT_STATES_SCHEMA = {
    "title": "foxglove.JointStates",
    "type": "object",
    "properties": {
        "timestamp": {
            "type": "object",
            "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}},
        },
        "joints": {
            "type": "array",
            "items": {
                "type": "object",
                "properties": {
                    "name": {"type": "string"},
                    "position": {"type": "number"},
                    "velocity": {"type": "number"},
                    "effort": {"type": "number"},
                },
            },
        },
    },
}
TORQUES_SCHEMA = {
    "title": "bilate.DeviceTorques",
    "type": "object",
    "properties": {
        "t_ns": {"type": "integer"},
        **{k: {"type": "array", "items": {"type": "number"}} for k in ("tau_ref", "tau_dis")},
    },
}
EVENT_SCHEMA = {
    "title": "bilate.Event",
    "type": "object",
    "properties": {
        "t_ns": {"type": "integer"},
        "kind": {"type": "string"},
        "detail": {"type": "string"},
    },
}


def formula(trial: int, k: np.ndarray, offset: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Slave and master 9-vectors (θ1..3, θ̇1..3, τ1..3) at sample indices k, [len(k), 9]."""
    t = np.asarray(k, dtype=np.float64)[:, None] * 1e-3
    j = np.arange(3, dtype=np.float64)[None, :]
    omega = 2 * np.pi * 0.4
    amp = np.array([[0.3, 0.2, 0.1]])
    phase = omega * t + 0.7 * trial + j
    slave = np.concatenate(
        [
            amp * np.sin(phase) + 0.1 * j,
            amp * omega * np.cos(phase),
            0.05 * (j + 1) * np.sin(3.0 * t + trial),
        ],
        axis=1,
    )
    master = np.concatenate(
        [
            slave[:, 0:3] + 0.01 * (j + 1) * np.sin(5.0 * t),
            slave[:, 3:6] + 0.05 * (j + 1) * np.cos(5.0 * t),
            -slave[:, 6:9] + 0.02 * np.cos(2.0 * t + j),
        ],
        axis=1,
    )
    return slave + offset, master + offset


def _joint_states(t_ns: int, vec: list[float]) -> bytes:
    return json.dumps(
        {
            "timestamp": {"sec": t_ns // 1_000_000_000, "nsec": t_ns % 1_000_000_000},
            "joints": [
                {
                    "name": f"joint{i + 1}",
                    "position": vec[i],
                    "velocity": vec[3 + i],
                    "effort": vec[6 + i],
                }
                for i in range(3)
            ],
        }
    ).encode()


def _schema(writer: Writer, schema: dict) -> int:
    return writer.register_schema(
        name=schema["title"], encoding="jsonschema", data=json.dumps(schema).encode()
    )


def write_trial(
    path: Path,
    trial: int = 0,
    *,
    samples: int = TRIAL_SAMPLES,
    master_samples: int | None = None,
    offset: float = 0.0,
    with_master: bool = True,
    extra_channels: bool = True,
    drop_sample: int | None = None,
) -> Path:
    """Write one trial in the recording-spec format; returns `path`.

    `master_samples` lets the master channel stop early (length mismatch); `with_master=False`
    leaves `/master/joints` out; `offset` is added to every joint value; `drop_sample` leaves
    that sample out of both joint channels (a gap in time).
    """
    master_samples = samples if master_samples is None else master_samples
    k = np.arange(samples)
    slave, master = formula(trial, k, offset)
    slave_rows, master_rows = slave.tolist(), master.tolist()
    with path.open("wb") as stream:
        writer = Writer(stream)
        writer.start(profile="", library="bilate-tests")
        joint_schema = _schema(writer, JOINT_STATES_SCHEMA)
        topics = ["/slave/joints"] + (["/master/joints"] if with_master else [])
        channels = {
            topic: writer.register_channel(topic, message_encoding="json", schema_id=joint_schema)
            for topic in topics
        }
        torques = None
        if extra_channels:
            torques = writer.register_channel(
                "/slave/torques", message_encoding="json", schema_id=_schema(writer, TORQUES_SCHEMA)
            )
            events = writer.register_channel(
                "/events", message_encoding="json", schema_id=_schema(writer, EVENT_SCHEMA)
            )
            event = {"t_ns": 0, "kind": "recording", "detail": "start"}
            writer.add_message(events, 0, json.dumps(event).encode(), 0)
        for i in range(samples):
            if i == drop_sample:
                continue
            t_ns = i * SOURCE_PERIOD_NS
            writer.add_message(
                channels["/slave/joints"], t_ns, _joint_states(t_ns, slave_rows[i]), t_ns
            )
            if with_master and i < master_samples:
                writer.add_message(
                    channels["/master/joints"], t_ns, _joint_states(t_ns, master_rows[i]), t_ns
                )
            if torques is not None:
                data = {"t_ns": t_ns, "tau_ref": [0.0] * 3, "tau_dis": [0.0] * 3}
                writer.add_message(torques, t_ns, json.dumps(data).encode(), t_ns)
        writer.add_metadata(
            "bilate.run",
            {
                "seed": str(trial),
                "method": "4ch",
                "mode": "teleop_4ch",
                "scenario_name": "test-formula",
                "code_version": "test",
                "period_s": "0.001",
            },
        )
        for name in ("scenario.toml", "config.toml"):
            writer.add_attachment(0, 0, name, "application/toml", b"# test\n")
        writer.finish()
    return path


@pytest.fixture
def trial_writer() -> Callable[..., Path]:
    """The `write_trial` function (see its docstring)."""
    return write_trial


@pytest.fixture(scope="session")
def three_trials(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A folder with trial_000..002.mcap, 7000 samples each (shared, read-only)."""
    folder = tmp_path_factory.mktemp("three_trials")
    for r in range(3):
        write_trial(folder / f"trial_{r:03d}.mcap", r)
    return folder


@pytest.fixture
def trial_formula() -> Callable[..., tuple[np.ndarray, np.ndarray]]:
    """The `formula` function the written trials follow."""
    return formula
