//! Fixed-size frames exchanged with policy clients over shared memory. `#[repr(C)]`, no
//! pointers, mirrored field by field by `python/train/bilate/frames.py` (ctypes).
//! Mode codes (4 = safe stop), flags, command limits, acceptance: `docs/ipc-contract.md`.
//! Nine-vectors are ordered θ1..3, θ̇1..3, τ1..3; [`nine`] and [`nine_of`] are the one place
//! that packs them (state frames, replayed demonstrations, recordings' frame records).
//!
//! With the `iceoryx2` feature both frames derive iceoryx2's `ZeroCopySend` with the stable
//! type names `bilate::StateFrame` / `bilate::CommandFrame` (the names the Python mirror's
//! `type_name()` returns), so Rust and Python clients open the same services.

use dynamics::Estimates;

// The derive expands to `unsafe impl ZeroCopySend for …`: the trait must be in scope.
#[cfg(feature = "iceoryx2")]
use iceoryx2::prelude::ZeroCopySend;

/// One device's 9-vector from its three joint triples: θ1..3 [rad], θ̇1..3 [rad/s], τ1..3
/// [N m] — the layout of `StateFrame::slave`/`master`, `CommandFrame::cmd` and a policy's
/// input and output.
pub fn nine(theta: [f64; 3], dtheta: [f64; 3], tau: [f64; 3]) -> [f64; 9] {
    let mut v = [0.0; 9];
    v[..3].copy_from_slice(&theta);
    v[3..6].copy_from_slice(&dtheta);
    v[6..].copy_from_slice(&tau);
    v
}

/// One device's 9-vector from its observer estimates: θ, θ̇ (pseudo-derivative), τres (RFOB).
pub fn nine_of(e: &Estimates) -> [f64; 9] {
    nine(e.theta.into(), e.dtheta.into(), e.tau_res.into())
}

/// Flag bits of `StateFrame::flags`.
pub struct Flags;

impl Flags {
    /// The last command is older than the staleness timeout: the slave holds.
    pub const STALE_COMMAND: u32 = 1 << 0;
    /// A torque was clipped to the saturation limit this period.
    pub const SATURATED: u32 = 1 << 1;
    /// A joint is at (or a command was clamped to) a joint limit.
    pub const JOINT_LIMIT: u32 = 1 << 2;
    /// The daemon is recording.
    pub const RECORDING: u32 = 1 << 3;
    /// Emergency stop is latched.
    pub const ESTOP: u32 = 1 << 4;
    /// A sensor reading was not finite: torque zeroed.
    pub const SENSOR_FAULT: u32 = 1 << 5;
    /// A command was rejected (non-finite, out of range, wrong dims) this period.
    pub const COMMAND_REJECTED: u32 = 1 << 6;
}

/// Daemon → client, once per policy period.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "iceoryx2", derive(ZeroCopySend), type_name("bilate::StateFrame"))]
pub struct StateFrame {
    /// Frame sequence number, +1 per policy period.
    pub seq: u64,
    /// Sample time [ns] (daemon monotonic clock, or simulated time).
    pub time_ns: u64,
    /// Episode number; a client resets its recurrent state when it changes.
    pub episode: u32,
    /// `Mode::code()`.
    pub mode: u32,
    /// `Flags` bits.
    pub flags: u32,
    /// Reserved, zero.
    pub reserved: u32,
    /// Slave θ [rad], θ̇ [rad/s], τres [N m].
    pub slave: [f64; 9],
    /// Master θ [rad], θ̇ [rad/s], τres [N m].
    pub master: [f64; 9],
}

impl StateFrame {
    /// The frame of one policy period: both devices' estimates packed by [`nine_of`].
    pub fn from_estimates(
        seq: u64,
        time_ns: u64,
        episode: u32,
        mode: u32,
        flags: u32,
        slave: &Estimates,
        master: &Estimates,
    ) -> Self {
        Self {
            seq,
            time_ns,
            episode,
            mode,
            flags,
            reserved: 0,
            slave: nine_of(slave),
            master: nine_of(master),
        }
    }
}

/// Client → daemon: the command answering one state frame.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "iceoryx2", derive(ZeroCopySend), type_name("bilate::CommandFrame"))]
pub struct CommandFrame {
    /// `StateFrame::seq` this command answers.
    pub seq: u64,
    /// `StateFrame::time_ns` of the state it answers [ns].
    pub time_ns: u64,
    /// Episode of the state it answers.
    pub episode: u32,
    /// 9 (θ, θ̇, τ) or 6 (θ, θ̇; τ entries ignored).
    pub dims: u32,
    /// θcmd [rad], θ̇cmd [rad/s], τcmd [N m] (for SS-4CH: the predicted slave τ).
    pub cmd: [f64; 9],
}

/// Size of `StateFrame` in bytes (checked by a test and by the Python mirror).
pub const STATE_FRAME_SIZE: usize = 176;
/// Size of `CommandFrame` in bytes.
pub const COMMAND_FRAME_SIZE: usize = 96;

const _: () = assert!(std::mem::size_of::<StateFrame>() == STATE_FRAME_SIZE);
const _: () = assert!(std::mem::size_of::<CommandFrame>() == COMMAND_FRAME_SIZE);
