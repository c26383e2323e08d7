"""Decoding recorded messages of either encoding (docs/recording-spec.md).

Recordings carry protobuf messages whose schemas (`google.protobuf.FileDescriptorSet`s) are
embedded in the file: `foxglove.JointStates` for the joint channels, `bilate.*` for the rest.
They are decoded with the official decoder of `mcap-protobuf-support`
(`mcap_protobuf.decoder.DecoderFactory`), never a private parser. Files recorded before the
switch to protobuf carry JSON messages (`json` / `jsonschema`); they are read with `json`.

`MessageDecoder.decode` gives a protobuf message object or, for JSON, the parsed dict;
`MessageDecoder.as_dict` gives the same plain dict for both, in the JSON layout of the spec
(`timestamp` as `{"sec", "nsec"}`, absent optional fields left out, repeated fields as lists,
uint64 as int). Floats are bit-exact either way: protobuf doubles are raw IEEE 754 and the JSON
writer used the shortest round-trip decimal.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from typing import Any

from mcap.records import Channel, Message, Schema
from mcap_protobuf.decoder import DecoderFactory

PROTOBUF = "protobuf"
"""Message and schema encoding of current recordings."""
JSON = "json"
"""Message encoding of recordings made before protobuf (schema encoding `jsonschema`)."""
ENCODINGS: tuple[str, ...] = (PROTOBUF, JSON)
"""Message encodings this reader understands."""
_TIMESTAMP = "google.protobuf.Timestamp"


class UnknownEncodingError(ValueError):
    """A channel whose message encoding is neither protobuf nor JSON."""


class MessageDecoder:
    """Decodes the messages of one file (decoders are cached per channel id)."""

    def __init__(self) -> None:
        self._factory = DecoderFactory()
        self._decoders: dict[int, Callable[[bytes], Any]] = {}

    def decode(self, schema: Schema | None, channel: Channel, message: Message) -> Any:
        """The message as a protobuf object (protobuf channels) or a dict (JSON channels)."""
        encoding = channel.message_encoding
        if encoding == JSON:
            return json.loads(message.data)
        if encoding != PROTOBUF:
            raise UnknownEncodingError(
                f"channel {channel.topic}: unknown message encoding {encoding!r} "
                f"(expected one of {', '.join(ENCODINGS)})"
            )
        decoder = self._decoders.get(channel.id)
        if decoder is None:
            decoder = self._factory.decoder_for(encoding, schema)
            if decoder is None:
                name = schema.encoding if schema is not None else None
                raise UnknownEncodingError(
                    f"channel {channel.topic}: protobuf messages need a protobuf schema, "
                    f"got schema encoding {name!r}"
                )
            self._decoders[channel.id] = decoder
        return decoder(message.data)

    def as_dict(self, schema: Schema | None, channel: Channel, message: Message) -> dict:
        """The message as a plain dict in the spec's JSON layout, whatever its encoding."""
        decoded = self.decode(schema, channel, message)
        return decoded if isinstance(decoded, dict) else to_dict(decoded)


def to_dict(message: Any) -> dict:
    """A protobuf message as the JSON layout of the spec (see the module docstring)."""
    if message.DESCRIPTOR.full_name == _TIMESTAMP:
        return {"sec": message.seconds, "nsec": message.nanos}
    out: dict[str, Any] = {}
    for field in message.DESCRIPTOR.fields:
        value = getattr(message, field.name)
        nested = field.message_type is not None
        if field.is_repeated:
            out[field.name] = [to_dict(v) for v in value] if nested else list(value)
        elif field.has_presence and not message.HasField(field.name):
            continue
        else:
            out[field.name] = to_dict(value) if nested else value
    return out
