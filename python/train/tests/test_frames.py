"""The ctypes frames match the Rust #[repr(C)] layout byte for byte."""

from __future__ import annotations

import ctypes
import math
import os
import uuid

import numpy as np
import pytest

from bilate.frames import (
    CommandFrame,
    Flags,
    FrameError,
    Mode,
    StateFrame,
)

STATE_LAYOUT = [
    ("seq", 0, 8),
    ("time_ns", 8, 8),
    ("episode", 16, 4),
    ("mode", 20, 4),
    ("flags", 24, 4),
    ("_reserved", 28, 4),
    ("slave", 32, 72),
    ("master", 104, 72),
]
COMMAND_LAYOUT = [
    ("seq", 0, 8),
    ("time_ns", 8, 8),
    ("episode", 16, 4),
    ("dims", 20, 4),
    ("cmd", 24, 72),
]


@pytest.mark.parametrize(
    ("frame", "layout", "size"),
    [(StateFrame, STATE_LAYOUT, 176), (CommandFrame, COMMAND_LAYOUT, 96)],
)
def test_layout_matches_repr_c(frame: type[ctypes.Structure], layout: list, size: int) -> None:
    assert ctypes.sizeof(frame) == size
    assert ctypes.alignment(frame) == 8
    assert [name for name, *_ in frame._fields_] == [name for name, *_ in layout]
    for name, offset, nbytes in layout:
        descriptor = getattr(frame, name)
        assert (descriptor.offset, descriptor.size) == (offset, nbytes), name
    assert not hasattr(frame, "_pack_")


def test_type_names_follow_iceoryx2_convention() -> None:
    iceoryx2 = pytest.importorskip("iceoryx2")
    assert iceoryx2.get_type_name(StateFrame) == "bilate::StateFrame"
    assert iceoryx2.get_type_name(CommandFrame) == "bilate::CommandFrame"
    assert StateFrame.type_name() == StateFrame.TYPE_NAME


def test_mode_and_flag_codes() -> None:
    assert [m.value for m in Mode] == [0, 1, 2, 3, 4]
    assert Mode(2) is Mode.TELEOP_POSSYM
    # The bits of bilateral::frames::Flags, in order.
    assert [f.value for f in Flags] == [1, 2, 4, 8, 16, 32, 64]
    state = StateFrame(mode=Mode.AUTONOMOUS, flags=Flags.RECORDING | Flags.SATURATED)
    assert state.mode_enum is Mode.AUTONOMOUS
    assert Flags.RECORDING in state.flags_enum and Flags.ESTOP not in state.flags_enum


def test_state_round_trips_through_bytes() -> None:
    state = StateFrame(seq=7, time_ns=140_000_000, episode=3, mode=1, flags=8)
    state.slave[:] = [float(i) for i in range(9)]
    state.master[:] = [-float(i) for i in range(9)]
    raw = bytes(state)
    assert len(raw) == 176
    # little-endian u64 seq at 0, first slave f64 at 32, first master f64 at 104
    assert int.from_bytes(raw[0:8], "little") == 7
    copy = StateFrame.from_buffer_copy(raw)
    np.testing.assert_array_equal(copy.slave_array(), np.arange(9.0))
    np.testing.assert_array_equal(copy.master_array(), -np.arange(9.0))
    assert copy.to_dict()["episode"] == 3


def test_command_from_arrays_full_and_position_only() -> None:
    full = CommandFrame.from_arrays(
        [0.1, 0.2, 0.3], [1.0, 2.0, 3.0], [-0.01, -0.02, -0.03], seq=11, time_ns=5, episode=2
    )
    assert (full.seq, full.time_ns, full.episode, full.dims) == (11, 5, 2, 9)
    np.testing.assert_array_equal(full.vector(), [0.1, 0.2, 0.3, 1, 2, 3, -0.01, -0.02, -0.03])
    full.validate()

    pos = CommandFrame.from_vector(np.arange(6.0), seq=1, time_ns=2)
    assert pos.dims == 6
    assert list(pos.cmd)[6:] == [0.0, 0.0, 0.0]
    np.testing.assert_array_equal(pos.vector(), np.arange(6.0))


@pytest.mark.parametrize(
    ("vector", "message"),
    [
        (np.zeros(7), "7 values"),
        (np.array([0.0] * 8 + [math.nan]), "not finite"),
        (np.array([math.inf] + [0.0] * 5), "not finite"),
    ],
)
def test_command_rejects_bad_vectors(vector: np.ndarray, message: str) -> None:
    with pytest.raises(FrameError, match=message):
        CommandFrame.from_vector(vector, seq=0, time_ns=0)


def test_validate_catches_frames_built_by_hand() -> None:
    frame = CommandFrame(dims=5)
    with pytest.raises(FrameError, match="dims 5"):
        frame.validate()
    frame = CommandFrame(dims=9)
    frame.cmd[4] = math.nan
    with pytest.raises(FrameError, match="value 4"):
        frame.validate()
    with pytest.raises(FrameError, match="seq"):
        CommandFrame.from_vector(np.zeros(9), seq=-1, time_ns=0)


def test_frames_travel_through_iceoryx2_and_a_foreign_type_name_is_refused() -> None:
    iox2 = pytest.importorskip("iceoryx2")
    node = iox2.NodeBuilder.new().create(iox2.ServiceType.Ipc)
    name = iox2.ServiceName.new(f"bilate-test/{os.getpid()}-{uuid.uuid4().hex[:8]}/state")
    service = node.service_builder(name).publish_subscribe(StateFrame).open_or_create()
    publisher = service.publisher_builder().create()
    subscriber = service.subscriber_builder().create()
    state = StateFrame(seq=42, time_ns=20_000_000, mode=Mode.AUTONOMOUS, flags=Flags.RECORDING)
    state.slave[8] = -0.125
    publisher.send_copy(state)
    sample = subscriber.receive()
    assert sample is not None
    got = sample.payload().contents
    assert (got.seq, got.mode, got.flags, got.slave[8]) == (42, 3, 8, -0.125)

    class SameLayoutOtherName(ctypes.Structure):
        _fields_ = StateFrame._fields_

    # iceoryx2 matches payloads by type name, size and alignment: a mirror without the
    # `type_name()` of the Rust side is incompatible even with an identical layout.
    with pytest.raises(iox2.PublishSubscribeOpenError):
        node.service_builder(name).publish_subscribe(SameLayoutOtherName).open()
