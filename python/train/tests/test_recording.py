"""Both recording encodings, read by official decoders (docs/recording-spec.md).

`tests/data/recording/` holds the same 40 ms synthetic trial (every channel) written by the
Rust recorder twice: `protobuf-40ms.mcap` (the current encoding; a Rust test keeps it equal to
what the recorder writes today) and `legacy-json-40ms.mcap` (the JSON encoding of files recorded
before protobuf). JSON floats are shortest round-trip decimals, so `json` reads them bit-exactly:
the JSON file is the reference every protobuf value must equal bit for bit.
"""

from __future__ import annotations

import math
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

from bilate.dataset import read_trial
from bilate.recording import MessageDecoder, to_dict
from bilate.show import _read

DATA = Path(__file__).resolve().parents[3] / "tests" / "data" / "recording"
PROTOBUF_FILE = DATA / "protobuf-40ms.mcap"
JSON_FILE = DATA / "legacy-json-40ms.mcap"
COUNTS = {
    "/master/joints": 40,
    "/slave/joints": 40,
    "/master/torques": 40,
    "/slave/torques": 40,
    "/slave/command": 40,
    "/world": 40,
    "/frames/state": 2,
    "/frames/command": 2,
    "/events": 3,
    "/loop_stats": 2,
}
SCHEMAS = {
    "/master/joints": "foxglove.JointStates",
    "/slave/joints": "foxglove.JointStates",
    "/master/torques": "bilate.DeviceTorques",
    "/slave/torques": "bilate.DeviceTorques",
    "/slave/command": "bilate.AppliedCommand",
    "/world": "bilate.WorldState",
    "/frames/state": "bilate.StateFrame",
    "/frames/command": "bilate.CommandFrame",
    "/events": "bilate.Event",
    "/loop_stats": "bilate.LoopStats",
}


def _bits(value: Any) -> Any:
    """A comparison key in which floats compare by their bits (-0.0 differs from 0.0)."""
    if isinstance(value, float):
        return ("f", value.hex())
    if isinstance(value, dict):
        return {k: _bits(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_bits(v) for v in value]
    return value


def _messages(path: Path) -> dict[str, list[tuple[int, int, dict]]]:
    """Every message per topic: (log time, sequence, dict in the spec's JSON layout)."""
    out: dict[str, list[tuple[int, int, dict]]] = {}
    decoder = MessageDecoder()
    with path.open("rb") as stream:
        for schema, channel, message in make_reader(stream).iter_messages(log_time_order=False):
            out.setdefault(channel.topic, []).append(
                (message.log_time, message.sequence, decoder.as_dict(schema, channel, message))
            )
    return out


def test_official_protobuf_decoder_reads_every_message() -> None:
    """`mcap-protobuf-support` decodes every message of every channel with the schemas the
    file embeds; schema names are Foxglove's `foxglove.JointStates` and ours."""
    counts: Counter[str] = Counter()
    with PROTOBUF_FILE.open("rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for schema, channel, _message, proto in reader.iter_decoded_messages(log_time_order=False):
            assert (channel.message_encoding, schema.encoding) == ("protobuf", "protobuf")
            assert schema.name == SCHEMAS[channel.topic]
            assert proto.DESCRIPTOR.full_name == schema.name
            counts[channel.topic] += 1
    assert dict(counts) == COUNTS


def test_every_protobuf_value_equals_the_json_recording_bit_for_bit() -> None:
    """Every channel, every message: same log time, sequence and fields, floats bit-equal."""
    proto, legacy = _messages(PROTOBUF_FILE), _messages(JSON_FILE)
    assert set(proto) == set(legacy) == set(COUNTS)
    for topic, want in legacy.items():
        got = proto[topic]
        assert len(got) == len(want) == COUNTS[topic], topic
        for (t_a, seq_a, a), (t_b, seq_b, b) in zip(got, want, strict=True):
            assert (t_a, seq_a) == (t_b, seq_b), topic
            assert _bits(a) == _bits(b), f"{topic} at {t_a}: {a} != {b}"
    joints = proto["/slave/joints"][5][2]
    assert [j["name"] for j in joints["joints"]] == ["joint1", "joint2", "joint3"]
    assert "acceleration" not in joints["joints"][0]
    assert joints["timestamp"] == {"sec": 0, "nsec": 5_000_000}


def test_dataset_reads_both_encodings_identically() -> None:
    """`read_trial` gives the same 40 samples, bit for bit, from either file."""
    a, b = read_trial(PROTOBUF_FILE), read_trial(JSON_FILE)
    assert a.n_samples == b.n_samples == 40
    assert np.array_equal(a.t_ns, np.arange(40) * 1_000_000)
    for x, y in ((a.slave, b.slave), (a.master, b.master)):
        assert x.shape == (40, 9)
        assert np.array_equal(x.view(np.uint64), y.view(np.uint64))
    assert a.metadata == b.metadata and a.metadata["seed"] == "42"


def test_show_reads_world_and_events_of_both_encodings() -> None:
    """`bilate show`'s reader gets the same world and events from either file."""
    (world_a, events_a, meta_a, _), (world_b, events_b, meta_b, _) = (
        _read(PROTOBUF_FILE),
        _read(JSON_FILE),
    )
    assert len(world_a) == 40 and len(events_a) == 3
    assert _bits(world_a) == _bits(world_b)
    assert _bits(events_a) == _bits(events_b)
    assert events_a[-1][1] == {"t_ns": 39_000_000, "kind": "verdict", "detail": "success"}
    assert meta_a == meta_b


def test_to_dict_keeps_non_finite_and_negative_zero() -> None:
    """Protobuf doubles are raw IEEE 754: NaN, ±inf and -0.0 come through `to_dict`."""
    with PROTOBUF_FILE.open("rb") as stream:
        reader = make_reader(stream)
        schema, channel, message = next(reader.iter_messages(topics=["/slave/torques"]))
        proto = MessageDecoder().decode(schema, channel, message)
    proto.tau_ref[:] = [math.nan, -math.inf, -0.0]
    values = to_dict(type(proto).FromString(proto.SerializeToString()))["tau_ref"]
    assert math.isnan(values[0]) and values[1] == -math.inf
    assert math.copysign(1.0, values[2]) == -1.0


@pytest.mark.parametrize("encoding", ["cbor", "ros2msg"])
def test_an_unknown_encoding_is_refused_with_the_channel_named(encoding: str) -> None:
    """A channel in an encoding this reader does not know is a one-line error naming it."""
    from mcap.records import Channel, Message

    channel = Channel(id=1, topic="/x", message_encoding=encoding, metadata={}, schema_id=0)
    message = Message(channel_id=1, sequence=0, log_time=0, publish_time=0, data=b"")
    with pytest.raises(ValueError, match=rf"/x: unknown message encoding '{encoding}'"):
        MessageDecoder().decode(None, channel, message)
