//! Message bodies → typed values: [`decode`] picks the decoder by the channel's message
//! encoding, `protobuf` ([`crate::proto_decode`]) or `json` ([`decode_json`], the inverse of
//! `encode`, for files written before the recorder switched to protobuf). JSON `null` numbers
//! (non-finite values at write time) come back as NaN.

use std::borrow::Cow;

use serde::Deserialize;
use thiserror::Error;

use crate::channel::Topic;
use crate::types::{
    BodyPose, CommandFrameRecord, CommandSample, CommandSource, ContactForce, Device, EventKind,
    EventRecord, LoopStatsRecord, Percentiles, StateFrameRecord, WorldSample,
};

/// Why one message body could not be decoded.
#[derive(Debug, Error)]
pub enum DecodeError {
    /// The body is not the JSON the schema describes.
    #[error("invalid JSON for the schema: {0}")]
    Json(#[from] serde_json::Error),
    /// The body is not the protobuf message the schema describes.
    #[error("invalid protobuf for the schema: {0}")]
    Protobuf(#[from] prost::DecodeError),
    /// A fixed-length array field had another length.
    #[error("field `{field}` has {got} values, expected {expected}")]
    BadLength {
        /// The field.
        field: &'static str,
        /// Its length in the spec.
        expected: usize,
        /// Its length in the message.
        got: usize,
    },
    /// The channel's message encoding is neither `protobuf` nor `json`.
    #[error("unknown message encoding `{0}`")]
    UnknownEncoding(String),
    /// `/events` carried a kind this version does not know.
    #[error("unknown event kind `{0}`")]
    UnknownEventKind(String),
    /// `/slave/command` carried a source this version does not know.
    #[error("unknown command source `{0}`")]
    UnknownCommandSource(String),
    /// A joints message did not carry exactly joint1, joint2, joint3.
    #[error("expected joints joint1, joint2, joint3 in order, got {0:?}")]
    BadJoints(Vec<String>),
}

/// The `/<device>/joints` half of a device sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointsHalf {
    /// Device.
    pub device: Device,
    /// `timestamp` as [ns].
    pub t_ns: u64,
    /// Positions θ [rad].
    pub theta: [f64; 3],
    /// Velocities θ̇ [rad/s].
    pub dtheta: [f64; 3],
    /// Efforts τres [N m].
    pub effort: [f64; 3],
}

/// The `/<device>/torques` half of a device sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TorquesHalf {
    /// Device.
    pub device: Device,
    /// Sample time [ns].
    pub t_ns: u64,
    /// τref [N m].
    pub tau_ref: [f64; 3],
    /// τ̂dis [N m].
    pub tau_dis: [f64; 3],
    /// τres [N m].
    pub tau_res: [f64; 3],
    /// τmotor [N m].
    pub tau_motor: [f64; 3],
}

/// One decoded message.
#[derive(Debug, Clone, PartialEq)]
pub enum Decoded {
    /// `/<device>/joints`.
    Joints(JointsHalf),
    /// `/<device>/torques`.
    Torques(TorquesHalf),
    /// `/slave/command`.
    Command(CommandSample),
    /// `/frames/state`.
    StateFrame(StateFrameRecord),
    /// `/frames/command`.
    CommandFrame(CommandFrameRecord),
    /// `/world`.
    World(WorldSample),
    /// `/events`.
    Event(EventRecord),
    /// `/loop_stats`.
    LoopStats(LoopStatsRecord),
}

/// Decodes one message body of `topic` written in `message_encoding` (`protobuf` or `json`).
pub fn decode(message_encoding: &str, topic: Topic, body: &[u8]) -> Result<Decoded, DecodeError> {
    match message_encoding {
        crate::channel::MESSAGE_ENCODING => crate::proto_decode::decode_protobuf(topic, body),
        crate::channel::JSON_MESSAGE_ENCODING => decode_json(topic, body),
        other => Err(DecodeError::UnknownEncoding(other.to_owned())),
    }
}

/// Decodes one JSON message body of `topic` (the encoding of files written before protobuf).
pub fn decode_json(topic: Topic, body: &[u8]) -> Result<Decoded, DecodeError> {
    Ok(match topic {
        Topic::MasterJoints => Decoded::Joints(joints(Device::Master, body)?),
        Topic::SlaveJoints => Decoded::Joints(joints(Device::Slave, body)?),
        Topic::MasterTorques => Decoded::Torques(torques(Device::Master, body)?),
        Topic::SlaveTorques => Decoded::Torques(torques(Device::Slave, body)?),
        Topic::SlaveCommand => {
            let w: CommandWire = serde_json::from_slice(body)?;
            Decoded::Command(CommandSample {
                t_ns: w.t_ns,
                source: CommandSource::parse(&w.source)
                    .ok_or(DecodeError::UnknownCommandSource(w.source))?,
                theta: nan(w.theta),
                dtheta: nan(w.dtheta),
                tau: nan(w.tau),
            })
        }
        Topic::StateFrames => {
            let w: StateFrameWire = serde_json::from_slice(body)?;
            Decoded::StateFrame(StateFrameRecord {
                seq: w.seq,
                time_ns: w.time_ns,
                episode: w.episode,
                mode: w.mode,
                flags: w.flags,
                slave: nan(w.slave),
                master: nan(w.master),
            })
        }
        Topic::CommandFrames => {
            let w: CommandFrameWire = serde_json::from_slice(body)?;
            Decoded::CommandFrame(CommandFrameRecord {
                seq: w.seq,
                time_ns: w.time_ns,
                episode: w.episode,
                dims: w.dims,
                cmd: nan(w.cmd),
            })
        }
        Topic::World => {
            let w: WorldWire = serde_json::from_slice(body)?;
            Decoded::World(WorldSample {
                t_ns: w.t_ns,
                bodies: w
                    .bodies
                    .into_iter()
                    .map(|b| BodyPose { name: Cow::Owned(b.name), p: nan(b.p), v: nan(b.v) })
                    .collect(),
                contacts: w
                    .contacts
                    .into_iter()
                    .map(|c| ContactForce {
                        a: Cow::Owned(c.a),
                        b: Cow::Owned(c.b),
                        normal_force_n: c.normal_force_n.unwrap_or(f64::NAN),
                    })
                    .collect(),
            })
        }
        Topic::Events => {
            let w: EventWire = serde_json::from_slice(body)?;
            Decoded::Event(EventRecord {
                t_ns: w.t_ns,
                kind: EventKind::parse(&w.kind).ok_or(DecodeError::UnknownEventKind(w.kind))?,
                detail: w.detail,
            })
        }
        Topic::LoopStats => {
            let w: LoopStatsWire = serde_json::from_slice(body)?;
            Decoded::LoopStats(LoopStatsRecord {
                t_ns: w.t_ns,
                wakeup_latency_us: w.wakeup_latency_us.into(),
                loop_duration_us: w.loop_duration_us.into(),
                overruns: w.overruns,
                samples: w.samples,
            })
        }
    })
}

fn nan<const N: usize>(v: [Option<f64>; N]) -> [f64; N] {
    v.map(|x| x.unwrap_or(f64::NAN))
}

fn joints(device: Device, body: &[u8]) -> Result<JointsHalf, DecodeError> {
    let w: JointStatesWire = serde_json::from_slice(body)?;
    let names_ok = w.joints.len() == 3
        && w.joints.iter().zip(crate::encode::JOINT_NAMES).all(|(j, n)| j.name == n);
    if !names_ok {
        return Err(DecodeError::BadJoints(w.joints.into_iter().map(|j| j.name).collect()));
    }
    let get = |f: fn(&JointWire) -> Option<f64>| -> [f64; 3] {
        [0, 1, 2].map(|i| f(&w.joints[i]).unwrap_or(f64::NAN))
    };
    Ok(JointsHalf {
        device,
        t_ns: w.timestamp.sec.saturating_mul(1_000_000_000).saturating_add(w.timestamp.nsec),
        theta: get(|j| j.position),
        dtheta: get(|j| j.velocity),
        effort: get(|j| j.effort),
    })
}

fn torques(device: Device, body: &[u8]) -> Result<TorquesHalf, DecodeError> {
    let w: TorquesWire = serde_json::from_slice(body)?;
    Ok(TorquesHalf {
        device,
        t_ns: w.t_ns,
        tau_ref: nan(w.tau_ref),
        tau_dis: nan(w.tau_dis),
        tau_res: nan(w.tau_res),
        tau_motor: nan(w.tau_motor),
    })
}

#[derive(Deserialize)]
struct TimeWire {
    sec: u64,
    nsec: u64,
}

#[derive(Deserialize)]
struct JointWire {
    name: String,
    #[serde(default)]
    position: Option<f64>,
    #[serde(default)]
    velocity: Option<f64>,
    #[serde(default)]
    effort: Option<f64>,
}

#[derive(Deserialize)]
struct JointStatesWire {
    timestamp: TimeWire,
    joints: Vec<JointWire>,
}

#[derive(Deserialize)]
struct TorquesWire {
    t_ns: u64,
    tau_ref: [Option<f64>; 3],
    tau_dis: [Option<f64>; 3],
    tau_res: [Option<f64>; 3],
    tau_motor: [Option<f64>; 3],
}

#[derive(Deserialize)]
struct CommandWire {
    t_ns: u64,
    source: String,
    theta: [Option<f64>; 3],
    dtheta: [Option<f64>; 3],
    tau: [Option<f64>; 3],
}

#[derive(Deserialize)]
struct StateFrameWire {
    seq: u64,
    time_ns: u64,
    episode: u32,
    mode: u32,
    flags: u32,
    slave: [Option<f64>; 9],
    master: [Option<f64>; 9],
}

#[derive(Deserialize)]
struct CommandFrameWire {
    seq: u64,
    time_ns: u64,
    episode: u32,
    dims: u32,
    cmd: [Option<f64>; 9],
}

#[derive(Deserialize)]
struct BodyWire {
    name: String,
    p: [Option<f64>; 3],
    v: [Option<f64>; 3],
}

#[derive(Deserialize)]
struct ContactWire {
    a: String,
    b: String,
    normal_force_n: Option<f64>,
}

#[derive(Deserialize)]
struct WorldWire {
    t_ns: u64,
    bodies: Vec<BodyWire>,
    contacts: Vec<ContactWire>,
}

#[derive(Deserialize)]
struct EventWire {
    t_ns: u64,
    kind: String,
    detail: String,
}

#[derive(Deserialize)]
struct PercentilesWire {
    p50: Option<f64>,
    p99: Option<f64>,
    max: Option<f64>,
}

impl From<PercentilesWire> for Percentiles {
    fn from(w: PercentilesWire) -> Self {
        Percentiles {
            p50: w.p50.unwrap_or(f64::NAN),
            p99: w.p99.unwrap_or(f64::NAN),
            max: w.max.unwrap_or(f64::NAN),
        }
    }
}

#[derive(Deserialize)]
struct LoopStatsWire {
    t_ns: u64,
    wakeup_latency_us: PercentilesWire,
    loop_duration_us: PercentilesWire,
    overruns: u64,
    samples: u64,
}

#[cfg(test)]
mod tests;
