//! The protobuf messages of every channel (prost derive; field numbers and types exactly as the
//! descriptors of [`crate::descriptor`] declare them; the Python test decoding every message
//! with those descriptors checks that they agree).
//!
//! `foxglove.JointStates` / `foxglove.JointState` follow Foxglove's published schema
//! (foxglove-sdk `schemas/proto/foxglove/JointStates.proto`, `JointState.proto`). The `bilate.*`
//! messages are ours (`bilate/recording.proto`, spelled out in `docs/recording-spec.md`).
//!
//! Bit-exact doubles: repeated doubles are packed (8 raw little-endian bytes each, NaN payloads
//! and -0.0 included). A *singular* double is declared `optional` (explicit presence) and always
//! set, because proto3's implicit presence would drop -0.0 (it compares equal to the default).

use prost_types::Timestamp;

/// `foxglove.JointState`: one joint (position [rad], velocity [rad/s], effort [N m]).
#[derive(Clone, PartialEq, prost::Message)]
pub struct JointState {
    /// Joint name (`joint1`..`joint3`).
    #[prost(string, tag = "1")]
    pub name: String,
    /// θ [rad].
    #[prost(double, optional, tag = "2")]
    pub position: Option<f64>,
    /// θ̇ [rad/s].
    #[prost(double, optional, tag = "3")]
    pub velocity: Option<f64>,
    /// Never written.
    #[prost(double, optional, tag = "4")]
    pub acceleration: Option<f64>,
    /// τres [N m].
    #[prost(double, optional, tag = "5")]
    pub effort: Option<f64>,
}

/// `foxglove.JointStates`: the joints of one device at one time.
#[derive(Clone, PartialEq, prost::Message)]
pub struct JointStates {
    /// The sample time (= log time).
    #[prost(message, optional, tag = "1")]
    pub timestamp: Option<Timestamp>,
    /// joint1, joint2, joint3.
    #[prost(message, repeated, tag = "2")]
    pub joints: Vec<JointState>,
}

/// `bilate.DeviceTorques` [N m], 3 values per field.
#[derive(Clone, PartialEq, prost::Message)]
pub struct DeviceTorques {
    /// Sample time [ns].
    #[prost(uint64, tag = "1")]
    pub t_ns: u64,
    /// τref.
    #[prost(double, repeated, tag = "2")]
    pub tau_ref: Vec<f64>,
    /// τ̂dis.
    #[prost(double, repeated, tag = "3")]
    pub tau_dis: Vec<f64>,
    /// τres.
    #[prost(double, repeated, tag = "4")]
    pub tau_res: Vec<f64>,
    /// τmotor.
    #[prost(double, repeated, tag = "5")]
    pub tau_motor: Vec<f64>,
}

/// `bilate.AppliedCommand`.
#[derive(Clone, PartialEq, prost::Message)]
pub struct AppliedCommand {
    /// Sample time [ns].
    #[prost(uint64, tag = "1")]
    pub t_ns: u64,
    /// `master`, `policy`, `hold`, `safe_stop` or `none`.
    #[prost(string, tag = "2")]
    pub source: String,
    /// θ [rad].
    #[prost(double, repeated, tag = "3")]
    pub theta: Vec<f64>,
    /// θ̇ [rad/s].
    #[prost(double, repeated, tag = "4")]
    pub dtheta: Vec<f64>,
    /// τ [N m].
    #[prost(double, repeated, tag = "5")]
    pub tau: Vec<f64>,
}

/// `bilate.StateFrame`.
#[derive(Clone, PartialEq, prost::Message)]
pub struct StateFrame {
    /// Frame sequence number.
    #[prost(uint64, tag = "1")]
    pub seq: u64,
    /// Frame time [ns].
    #[prost(uint64, tag = "2")]
    pub time_ns: u64,
    /// Episode.
    #[prost(uint32, tag = "3")]
    pub episode: u32,
    /// Mode code.
    #[prost(uint32, tag = "4")]
    pub mode: u32,
    /// Flag bits.
    #[prost(uint32, tag = "5")]
    pub flags: u32,
    /// Slave θ, θ̇, τ (9).
    #[prost(double, repeated, tag = "6")]
    pub slave: Vec<f64>,
    /// Master θ, θ̇, τ (9).
    #[prost(double, repeated, tag = "7")]
    pub master: Vec<f64>,
}

/// `bilate.CommandFrame`.
#[derive(Clone, PartialEq, prost::Message)]
pub struct CommandFrame {
    /// State frame sequence this answers.
    #[prost(uint64, tag = "1")]
    pub seq: u64,
    /// Frame time [ns].
    #[prost(uint64, tag = "2")]
    pub time_ns: u64,
    /// Episode.
    #[prost(uint32, tag = "3")]
    pub episode: u32,
    /// Meaningful entries of `cmd`.
    #[prost(uint32, tag = "4")]
    pub dims: u32,
    /// θ, θ̇, τ command (9).
    #[prost(double, repeated, tag = "5")]
    pub cmd: Vec<f64>,
}

/// `bilate.Body`: one simulated body, world frame.
#[derive(Clone, PartialEq, prost::Message)]
pub struct Body {
    /// Body name.
    #[prost(string, tag = "1")]
    pub name: String,
    /// Position [m] (3).
    #[prost(double, repeated, tag = "2")]
    pub p: Vec<f64>,
    /// Linear velocity [m/s] (3).
    #[prost(double, repeated, tag = "3")]
    pub v: Vec<f64>,
}

/// `bilate.Contact`.
#[derive(Clone, PartialEq, prost::Message)]
pub struct Contact {
    /// First body.
    #[prost(string, tag = "1")]
    pub a: String,
    /// Second body.
    #[prost(string, tag = "2")]
    pub b: String,
    /// Normal force [N].
    #[prost(double, optional, tag = "3")]
    pub normal_force_n: Option<f64>,
}

/// `bilate.WorldState`.
#[derive(Clone, PartialEq, prost::Message)]
pub struct WorldState {
    /// Sample time [ns].
    #[prost(uint64, tag = "1")]
    pub t_ns: u64,
    /// Bodies.
    #[prost(message, repeated, tag = "2")]
    pub bodies: Vec<Body>,
    /// Active contacts.
    #[prost(message, repeated, tag = "3")]
    pub contacts: Vec<Contact>,
}

/// `bilate.Event`.
#[derive(Clone, PartialEq, prost::Message)]
pub struct Event {
    /// Event time [ns].
    #[prost(uint64, tag = "1")]
    pub t_ns: u64,
    /// `phase`, `verdict`, … (the spellings of `docs/recording-spec.md`).
    #[prost(string, tag = "2")]
    pub kind: String,
    /// Free text.
    #[prost(string, tag = "3")]
    pub detail: String,
}

/// `bilate.Percentiles` [µs].
#[derive(Clone, PartialEq, prost::Message)]
pub struct Percentiles {
    /// Median.
    #[prost(double, optional, tag = "1")]
    pub p50: Option<f64>,
    /// 99th percentile.
    #[prost(double, optional, tag = "2")]
    pub p99: Option<f64>,
    /// Maximum.
    #[prost(double, optional, tag = "3")]
    pub max: Option<f64>,
}

/// `bilate.LoopStats`.
#[derive(Clone, PartialEq, prost::Message)]
pub struct LoopStats {
    /// End of the window [ns].
    #[prost(uint64, tag = "1")]
    pub t_ns: u64,
    /// Wake-up latency [µs].
    #[prost(message, optional, tag = "2")]
    pub wakeup_latency_us: Option<Percentiles>,
    /// Loop body duration [µs].
    #[prost(message, optional, tag = "3")]
    pub loop_duration_us: Option<Percentiles>,
    /// Overruns in the window.
    #[prost(uint64, tag = "4")]
    pub overruns: u64,
    /// Samples in the window.
    #[prost(uint64, tag = "5")]
    pub samples: u64,
}
