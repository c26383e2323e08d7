"""ctypes mirrors of the daemon's shared-memory frames (DESIGN §6).

The Rust side declares them `#[repr(C)]`; these `ctypes.Structure`s use natural C alignment
(no `_pack_`), so field offsets and sizes match byte for byte (a test asserts every offset).

Every 9-vector is ordered θ1, θ2, θ3 [rad], θ̇1, θ̇2, θ̇3 [rad/s], τ1, τ2, τ3 [N m]
(τ = the RFOB reaction torque τres for states; the force command for commands).

iceoryx2 (Python package `iceoryx2`, imported as `import iceoryx2 as iox2`) identifies a
payload type across languages by its type name, size and alignment. Its Python binding takes
the name from a static `type_name()` method on the ctypes class (`iceoryx2.get_type_name`),
which must equal the Rust side's `#[type_name("...")]` of `#[derive(ZeroCopySend)]`:

    service = node.service_builder(iox2.ServiceName.new("bilate/state")) \
        .publish_subscribe(StateFrame).open_or_create()

Without `type_name()` iceoryx2 would use the Python class name, which never matches Rust's
`core::any::type_name` default, and opening the service fails with incompatible types.
"""

from __future__ import annotations

import ctypes
import enum
import math
from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np

FULL_DIMS = 9
"""Length of every state/command vector: θ1..3, θ̇1..3, τ1..3."""
POSITION_DIMS = 6
"""Dimensions a position-only (SM-w/o-Force) command uses: θ1..3, θ̇1..3."""


class Mode(enum.IntEnum):
    """Operating mode codes of `StateFrame.mode`."""

    HOLD = 0
    TELEOP_4CH = 1
    TELEOP_POSSYM = 2
    AUTONOMOUS = 3
    SAFE_STOP = 4


class Flags(enum.IntFlag):
    """Bits of `StateFrame.flags`."""

    STALE_COMMAND = 1 << 0
    SATURATED = 1 << 1
    JOINT_LIMIT = 1 << 2
    RECORDING = 1 << 3
    ESTOP = 1 << 4
    SENSOR_FAULT = 1 << 5
    COMMAND_REJECTED = 1 << 6


class FrameError(ValueError):
    """A frame or command vector that the daemon would reject (wrong dims, NaN/Inf)."""


_Vec9 = ctypes.c_double * FULL_DIMS


class StateFrame(ctypes.Structure):
    """Daemon → clients, once per policy period (176 bytes, alignment 8)."""

    TYPE_NAME: ClassVar[str] = "bilate::StateFrame"

    _fields_ = [
        ("seq", ctypes.c_uint64),  # frame counter, +1 per published state
        ("time_ns", ctypes.c_uint64),  # sample time [ns] (daemon clock)
        ("episode", ctypes.c_uint32),  # episode/trial counter
        ("mode", ctypes.c_uint32),  # a `Mode` code
        ("flags", ctypes.c_uint32),  # `Flags` bits
        ("_reserved", ctypes.c_uint32),  # zero; keeps the f64 arrays 8-aligned explicitly
        ("slave", _Vec9),  # slave θ, θ̇, τres
        ("master", _Vec9),  # master θ, θ̇, τres
    ]

    @staticmethod
    def type_name() -> str:
        """The system-wide type name iceoryx2 matches against Rust's `#[type_name]`."""
        return StateFrame.TYPE_NAME

    def slave_array(self) -> np.ndarray:
        """The slave 9-vector as a float64 copy."""
        return np.array(self.slave[:], dtype=np.float64)

    def master_array(self) -> np.ndarray:
        """The master 9-vector as a float64 copy."""
        return np.array(self.master[:], dtype=np.float64)

    @property
    def mode_enum(self) -> Mode:
        """`mode` as a `Mode` (ValueError on an unknown code)."""
        return Mode(self.mode)

    @property
    def flags_enum(self) -> Flags:
        """`flags` as `Flags`."""
        return Flags(self.flags)

    def to_dict(self) -> dict[str, Any]:
        """The JSON form recorded on `/frames/state` (docs/recording-spec.md)."""
        return {
            "seq": int(self.seq),
            "time_ns": int(self.time_ns),
            "episode": int(self.episode),
            "mode": int(self.mode),
            "flags": int(self.flags),
            "slave": list(self.slave),
            "master": list(self.master),
        }


class CommandFrame(ctypes.Structure):
    """Client → daemon: the command answering one state (96 bytes, alignment 8)."""

    TYPE_NAME: ClassVar[str] = "bilate::CommandFrame"

    _fields_ = [
        ("seq", ctypes.c_uint64),  # the StateFrame.seq this command answers
        ("time_ns", ctypes.c_uint64),  # time [ns] of that state
        ("episode", ctypes.c_uint32),  # episode of that state
        ("dims", ctypes.c_uint32),  # 9 (θ, θ̇, τ) or 6 (θ, θ̇; cmd[6:9] are zero)
        ("cmd", _Vec9),  # θcmd, θ̇cmd, τcmd
    ]

    @staticmethod
    def type_name() -> str:
        """The system-wide type name iceoryx2 matches against Rust's `#[type_name]`."""
        return CommandFrame.TYPE_NAME

    @classmethod
    def from_vector(
        cls,
        cmd: Sequence[float] | np.ndarray,
        *,
        seq: int,
        time_ns: int,
        episode: int = 0,
    ) -> CommandFrame:
        """Build a validated command from a 9-vector (θ, θ̇, τ) or a 6-vector (θ, θ̇).

        `seq`, `time_ns` and `episode` are those of the state the command answers.
        Raises `FrameError` on a wrong length or a non-finite value.
        """
        vec = np.asarray(cmd, dtype=np.float64).reshape(-1)
        if vec.shape[0] not in (FULL_DIMS, POSITION_DIMS):
            raise FrameError(
                f"command has {vec.shape[0]} values, expected {FULL_DIMS} or {POSITION_DIMS}"
            )
        if not np.all(np.isfinite(vec)):
            bad = int(np.flatnonzero(~np.isfinite(vec))[0])
            raise FrameError(f"command value {bad} is not finite ({vec[bad]})")
        for name, value, bits in (
            ("seq", seq, 64),
            ("time_ns", time_ns, 64),
            ("episode", episode, 32),
        ):
            if not 0 <= int(value) < (1 << bits):
                raise FrameError(f"command {name} {value} does not fit u{bits}")
        padded = np.zeros(FULL_DIMS, dtype=np.float64)
        padded[: vec.shape[0]] = vec
        return cls(
            seq=int(seq),
            time_ns=int(time_ns),
            episode=int(episode),
            dims=int(vec.shape[0]),
            cmd=_Vec9(*padded.tolist()),
        )

    @classmethod
    def from_arrays(
        cls,
        theta: Sequence[float] | np.ndarray,
        dtheta: Sequence[float] | np.ndarray,
        tau: Sequence[float] | np.ndarray | None = None,
        *,
        seq: int,
        time_ns: int,
        episode: int = 0,
    ) -> CommandFrame:
        """Build a validated command from θ, θ̇ (and τ) 3-vectors; no τ gives dims = 6."""
        parts = [np.asarray(theta, dtype=np.float64), np.asarray(dtheta, dtype=np.float64)]
        if tau is not None:
            parts.append(np.asarray(tau, dtype=np.float64))
        for name, part in zip(("theta", "dtheta", "tau"), parts, strict=False):
            if part.shape != (3,):
                raise FrameError(f"command {name} has shape {part.shape}, expected (3,)")
        return cls.from_vector(np.concatenate(parts), seq=seq, time_ns=time_ns, episode=episode)

    def vector(self) -> np.ndarray:
        """The `dims` used values of `cmd` as a float64 copy."""
        return np.array(self.cmd[: self.dims], dtype=np.float64)

    def validate(self) -> None:
        """Raise `FrameError` if the daemon would drop this frame (dims, NaN/Inf)."""
        if self.dims not in (FULL_DIMS, POSITION_DIMS):
            raise FrameError(f"command dims {self.dims}, expected {FULL_DIMS} or {POSITION_DIMS}")
        for i, value in enumerate(self.cmd):
            if not math.isfinite(value):
                raise FrameError(f"command value {i} is not finite ({value})")

    def to_dict(self) -> dict[str, Any]:
        """The JSON form recorded on `/frames/command` (docs/recording-spec.md)."""
        return {
            "seq": int(self.seq),
            "time_ns": int(self.time_ns),
            "episode": int(self.episode),
            "dims": int(self.dims),
            "cmd": list(self.cmd),
        }
