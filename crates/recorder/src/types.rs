//! The recorder's own message types: plain structs. Only `CommandSource` is bilateral's (the
//! controller's enum, re-exported); `from_control` builds records from bilateral's values.
//!
//! Every fixed-size record ([`DeviceSample`], [`CommandSample`], [`StateFrameRecord`],
//! [`CommandFrameRecord`], [`LoopStatsRecord`], and a world of fixed layout as a
//! [`PackedWorldSample`]) owns no heap memory, so moving one through the
//! recorder's queue neither allocates nor frees. [`WorldSample`] (two `Vec`s) and
//! [`EventRecord`] (a `String`) own heap memory: the producer allocates when it builds them and
//! the writer thread frees them. Body and contact names are `Cow<'static, str>`, so a producer
//! that names bodies with string literals allocates only the two `Vec`s.

use std::borrow::Cow;

pub use crate::packed_world::PackedWorldSample;

/// Which haptic device a [`DeviceSample`] comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Device {
    /// The device the human operator holds.
    Master,
    /// The device that touches the environment.
    Slave,
}

impl Device {
    /// Both devices, master first.
    pub const ALL: [Device; 2] = [Device::Master, Device::Slave];

    /// Lower-case name as used in topic names (`master`, `slave`).
    pub fn as_str(self) -> &'static str {
        match self {
            Device::Master => "master",
            Device::Slave => "slave",
        }
    }
}

/// One 1 ms sample of one device. Joint order is joint1, joint2, joint3 (θ3 is the absolute
/// lower-arm angle). Written as two messages: `/<device>/joints` (`foxglove.JointStates`:
/// position = θ, velocity = θ̇, effort = τres) and `/<device>/torques`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DeviceSample {
    /// Sample time [ns] (lock-step sim: from 0; daemon: CLOCK_MONOTONIC).
    pub t_ns: u64,
    /// Which device.
    pub device: Device,
    /// Joint angles θ [rad].
    pub theta: [f64; 3],
    /// Joint velocities θ̇ (pseudo-derivative) [rad/s].
    pub dtheta: [f64; 3],
    /// Reaction torque estimate τres from the RFOB [N m].
    pub tau_res: [f64; 3],
    /// Torque reference τref from the control law, before saturation [N m].
    pub tau_ref: [f64; 3],
    /// Disturbance torque estimate τ̂dis from the DOB [N m].
    pub tau_dis: [f64; 3],
    /// Motor torque = τref after saturation [N m].
    pub tau_motor: [f64; 3],
}

/// Where the slave's command came from in a sample: bilateral's own enum (one definition; its
/// `name()` is the recorded spelling, `parse()` reads it back).
pub use bilateral::CommandSource;

/// The command the slave law actually used in one sample (`/slave/command`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CommandSample {
    /// Sample time [ns].
    pub t_ns: u64,
    /// Where the command came from.
    pub source: CommandSource,
    /// Commanded joint angles [rad].
    pub theta: [f64; 3],
    /// Commanded joint velocities [rad/s].
    pub dtheta: [f64; 3],
    /// Commanded joint torques [N m].
    pub tau: [f64; 3],
}

/// A state frame as published to clients (`/frames/state`), one per policy period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StateFrameRecord {
    /// Frame sequence number.
    pub seq: u64,
    /// Frame time [ns]; also the message log time.
    pub time_ns: u64,
    /// Episode counter.
    pub episode: u32,
    /// Control mode code.
    pub mode: u32,
    /// Status flag bits.
    pub flags: u32,
    /// Slave θ [rad], θ̇ [rad/s], τ [N m] (3 each, in that order).
    pub slave: [f64; 9],
    /// Master θ [rad], θ̇ [rad/s], τ [N m] (3 each, in that order).
    pub master: [f64; 9],
}

/// A command frame as received from a client (`/frames/command`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CommandFrameRecord {
    /// Sequence number of the state frame this command answers.
    pub seq: u64,
    /// Frame time [ns]; also the message log time.
    pub time_ns: u64,
    /// Episode counter.
    pub episode: u32,
    /// How many of `cmd`'s entries are meaningful (9, or 6 without force).
    pub dims: u32,
    /// θ [rad], θ̇ [rad/s], τ [N m] command (3 each, in that order).
    pub cmd: [f64; 9],
}

/// Pose and velocity of one simulated rigid body.
#[derive(Debug, Clone, PartialEq)]
pub struct BodyPose {
    /// Body name (`fork`, `object`, …).
    pub name: Cow<'static, str>,
    /// Position in the world frame [m].
    pub p: [f64; 3],
    /// Linear velocity in the world frame [m/s].
    pub v: [f64; 3],
}

/// One active contact between two simulated bodies.
#[derive(Debug, Clone, PartialEq)]
pub struct ContactForce {
    /// First body's name.
    pub a: Cow<'static, str>,
    /// Second body's name.
    pub b: Cow<'static, str>,
    /// Normal force magnitude [N].
    pub normal_force_n: f64,
}

/// The simulated world in one sample (`/world`).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct WorldSample {
    /// Sample time [ns].
    pub t_ns: u64,
    /// Body poses.
    pub bodies: Vec<BodyPose>,
    /// Active contacts.
    pub contacts: Vec<ContactForce>,
}

impl WorldSample {
    /// An empty sample with room for `bodies` poses and `contacts` contacts.
    pub fn with_capacity(bodies: usize, contacts: usize) -> Self {
        Self { t_ns: 0, bodies: Vec::with_capacity(bodies), contacts: Vec::with_capacity(contacts) }
    }

    /// Empties the sample, keeping its capacity (a recycled buffer, see
    /// [`RecordSink::spare_world`](crate::RecordSink::spare_world)).
    pub fn clear(&mut self) {
        self.t_ns = 0;
        self.bodies.clear();
        self.contacts.clear();
    }
}

/// What an [`EventRecord`] reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum EventKind {
    /// Task phase change.
    Phase,
    /// Success judge verdict.
    Verdict,
    /// Command went stale.
    Stale,
    /// Slave entered position hold.
    Hold,
    /// Safe stop.
    SafeStop,
    /// Torque saturation.
    Saturation,
    /// Joint limit reached.
    JointLimit,
    /// A malformed frame was dropped.
    FrameDropped,
    /// The recorder's queue overflowed and records were dropped (written by the recorder).
    QueueOverflow,
    /// Recording start/stop/notes.
    Recording,
}

impl EventKind {
    /// Every kind, in declaration order.
    pub const ALL: [EventKind; 10] = [
        EventKind::Phase,
        EventKind::Verdict,
        EventKind::Stale,
        EventKind::Hold,
        EventKind::SafeStop,
        EventKind::Saturation,
        EventKind::JointLimit,
        EventKind::FrameDropped,
        EventKind::QueueOverflow,
        EventKind::Recording,
    ];

    /// The JSON spelling (`phase`, `verdict`, …, `queue_overflow`, `recording`).
    pub fn as_str(self) -> &'static str {
        match self {
            EventKind::Phase => "phase",
            EventKind::Verdict => "verdict",
            EventKind::Stale => "stale",
            EventKind::Hold => "hold",
            EventKind::SafeStop => "safe_stop",
            EventKind::Saturation => "saturation",
            EventKind::JointLimit => "joint_limit",
            EventKind::FrameDropped => "frame_dropped",
            EventKind::QueueOverflow => "queue_overflow",
            EventKind::Recording => "recording",
        }
    }

    /// Parses the JSON spelling.
    pub fn parse(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|k| k.as_str() == s)
    }
}

/// A discrete event (`/events`).
#[derive(Debug, Clone, PartialEq)]
pub struct EventRecord {
    /// Event time [ns].
    pub t_ns: u64,
    /// What happened.
    pub kind: EventKind,
    /// Free-form detail for a person.
    pub detail: String,
}

/// p50 / p99 / max of a latency distribution [µs].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Percentiles {
    /// Median [µs].
    pub p50: f64,
    /// 99th percentile [µs].
    pub p99: f64,
    /// Maximum [µs].
    pub max: f64,
}

/// Real-time loop statistics over a window (`/loop_stats`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoopStatsRecord {
    /// End of the window [ns].
    pub t_ns: u64,
    /// Wake-up latency (actual − scheduled wake time) [µs].
    pub wakeup_latency_us: Percentiles,
    /// Loop body duration [µs].
    pub loop_duration_us: Percentiles,
    /// Periods overrun in the window.
    pub overruns: u64,
    /// Samples in the window.
    pub samples: u64,
}

/// Anything the recorder writes. One record becomes one message, except [`Record::Device`],
/// which becomes two (joints and torques).
#[derive(Debug, Clone, PartialEq)]
pub enum Record {
    /// `/<device>/joints` + `/<device>/torques`.
    Device(DeviceSample),
    /// `/slave/command`.
    Command(CommandSample),
    /// `/frames/state`.
    StateFrame(StateFrameRecord),
    /// `/frames/command`.
    CommandFrame(CommandFrameRecord),
    /// `/world`.
    World(WorldSample),
    /// `/world`, from a world of fixed layout, inline (no heap).
    PackedWorld(PackedWorldSample),
    /// `/events`.
    Event(EventRecord),
    /// `/loop_stats`.
    LoopStats(LoopStatsRecord),
}

impl Record {
    /// The record's time [ns], used as the message log and publish time.
    pub fn log_time_ns(&self) -> u64 {
        match self {
            Record::Device(r) => r.t_ns,
            Record::Command(r) => r.t_ns,
            Record::StateFrame(r) => r.time_ns,
            Record::CommandFrame(r) => r.time_ns,
            Record::World(r) => r.t_ns,
            Record::PackedWorld(r) => r.t_ns,
            Record::Event(r) => r.t_ns,
            Record::LoopStats(r) => r.t_ns,
        }
    }

    /// Whether moving or dropping this record touches the heap (only `World` and `Event`, and
    /// those only when their `Vec`/`String` has capacity).
    pub fn owns_heap(&self) -> bool {
        match self {
            Record::World(w) => w.bodies.capacity() > 0 || w.contacts.capacity() > 0,
            Record::Event(e) => e.detail.capacity() > 0,
            _ => false,
        }
    }
}

impl From<DeviceSample> for Record {
    fn from(r: DeviceSample) -> Self {
        Record::Device(r)
    }
}
impl From<CommandSample> for Record {
    fn from(r: CommandSample) -> Self {
        Record::Command(r)
    }
}
impl From<StateFrameRecord> for Record {
    fn from(r: StateFrameRecord) -> Self {
        Record::StateFrame(r)
    }
}
impl From<CommandFrameRecord> for Record {
    fn from(r: CommandFrameRecord) -> Self {
        Record::CommandFrame(r)
    }
}
impl From<WorldSample> for Record {
    fn from(r: WorldSample) -> Self {
        Record::World(r)
    }
}
impl From<EventRecord> for Record {
    fn from(r: EventRecord) -> Self {
        Record::Event(r)
    }
}
impl From<LoopStatsRecord> for Record {
    fn from(r: LoopStatsRecord) -> Self {
        Record::LoopStats(r)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A record moves through the queue inline: it is `Send` and stays within 192 bytes (the
    /// largest variant is the state frame), and fixed-size records own no heap memory.
    #[test]
    fn records_are_small_sendable_and_mostly_heap_free() {
        fn is_send<T: Send>() {}
        is_send::<Record>();
        assert!(std::mem::size_of::<Record>() <= 192, "{}", std::mem::size_of::<Record>());
        let s = DeviceSample {
            t_ns: 0,
            device: Device::Master,
            theta: [0.0; 3],
            dtheta: [0.0; 3],
            tau_res: [0.0; 3],
            tau_ref: [0.0; 3],
            tau_dis: [0.0; 3],
            tau_motor: [0.0; 3],
        };
        assert!(!Record::Device(s).owns_heap());
        let e = EventRecord { t_ns: 0, kind: EventKind::Phase, detail: String::new() };
        assert!(!Record::Event(e).owns_heap(), "an empty String does not allocate");
    }

    /// Every enum spelling parses back to itself.
    #[test]
    fn spellings_round_trip() {
        for k in EventKind::ALL {
            assert_eq!(EventKind::parse(k.as_str()), Some(k));
        }
        for c in CommandSource::ALL {
            assert_eq!(CommandSource::parse(c.name()), Some(c));
        }
        assert_eq!(EventKind::parse("nope"), None);
    }
}
