//! Record → message bodies: [`BodyEncoder`] over the protobuf encoder (`proto_encode`) and the
//! legacy JSON encoder here, exactly as `docs/recording-spec.md` lays them out.

use crate::channel::Topic;
use crate::config::Encoding;
use crate::json::JsonBuf;
use crate::proto_encode::ProtoEncoder;
use crate::types::{
    CommandFrameRecord, CommandSample, DeviceSample, EventRecord, LoopStatsRecord, Percentiles,
    Record, StateFrameRecord, WorldSample,
};

/// Joint names, in joint order.
pub const JOINT_NAMES: [&str; 3] = ["joint1", "joint2", "joint3"];

/// The writer's encoder for one [`Encoding`], its buffers reused from message to message.
#[derive(Debug)]
pub(crate) enum BodyEncoder {
    /// Protobuf (default).
    Protobuf(Box<ProtoEncoder>),
    /// Legacy JSON.
    Json(JsonBuf),
}

impl BodyEncoder {
    /// An encoder for `encoding` with pre-sized buffers.
    pub(crate) fn new(encoding: Encoding) -> Self {
        match encoding {
            Encoding::Protobuf => BodyEncoder::Protobuf(Box::default()),
            Encoding::Json => BodyEncoder::Json(JsonBuf::with_capacity(4096)),
        }
    }

    /// Encodes every message of `record` and hands each body to `emit` with its topic.
    pub(crate) fn for_each_message<E>(
        &mut self,
        record: &Record,
        emit: impl FnMut(Topic, &[u8]) -> Result<(), E>,
    ) -> Result<(), E> {
        match self {
            BodyEncoder::Protobuf(p) => p.for_each_message(record, emit),
            BodyEncoder::Json(buf) => for_each_message(record, buf, emit),
        }
    }
}

/// Encodes every message of `record` into `buf` (cleared before each) and hands each body to
/// `emit` with its topic, in write order (joints before torques for a device sample).
pub(crate) fn for_each_message<E>(
    record: &Record,
    buf: &mut JsonBuf,
    mut emit: impl FnMut(Topic, &[u8]) -> Result<(), E>,
) -> Result<(), E> {
    buf.clear();
    match record {
        Record::Device(s) => {
            joints(s, buf);
            emit(Topic::joints(s.device), buf.as_bytes())?;
            buf.clear();
            torques(s, buf);
            emit(Topic::torques(s.device), buf.as_bytes())
        }
        Record::Command(c) => {
            command(c, buf);
            emit(Topic::SlaveCommand, buf.as_bytes())
        }
        Record::StateFrame(f) => {
            state_frame(f, buf);
            emit(Topic::StateFrames, buf.as_bytes())
        }
        Record::CommandFrame(f) => {
            command_frame(f, buf);
            emit(Topic::CommandFrames, buf.as_bytes())
        }
        Record::World(w) => {
            world(w, buf);
            emit(Topic::World, buf.as_bytes())
        }
        Record::PackedWorld(w) => {
            world(&w.unpack(), buf);
            emit(Topic::World, buf.as_bytes())
        }
        Record::Event(e) => {
            event(e, buf);
            emit(Topic::Events, buf.as_bytes())
        }
        Record::LoopStats(l) => {
            loop_stats(l, buf);
            emit(Topic::LoopStats, buf.as_bytes())
        }
    }
}

/// The topics and JSON bodies a record is written as in the legacy JSON encoding (allocating convenience for tools and
/// tests; the writer uses a reused buffer instead).
pub fn message_bodies(record: &Record) -> Vec<(Topic, String)> {
    let mut out = Vec::with_capacity(2);
    let mut buf = JsonBuf::with_capacity(512);
    let _ = for_each_message::<()>(record, &mut buf, |topic, body| {
        out.push((topic, String::from_utf8_lossy(body).into_owned()));
        Ok(())
    });
    out
}

/// `foxglove.JointStates`: position = θ, velocity = θ̇, effort = τres.
fn joints(s: &DeviceSample, b: &mut JsonBuf) {
    b.raw("{\"timestamp\":{\"sec\":");
    b.u64(s.t_ns / 1_000_000_000);
    b.raw(",\"nsec\":");
    b.u64(s.t_ns % 1_000_000_000);
    b.raw("},\"joints\":[");
    for (j, name) in JOINT_NAMES.iter().enumerate() {
        if j > 0 {
            b.raw(",");
        }
        b.raw("{\"name\":\"");
        b.raw(name);
        b.raw("\",\"position\":");
        b.f64(s.theta[j]);
        b.raw(",\"velocity\":");
        b.f64(s.dtheta[j]);
        b.raw(",\"effort\":");
        b.f64(s.tau_res[j]);
        b.raw("}");
    }
    b.raw("]}");
}

/// `bilate.DeviceTorques`.
fn torques(s: &DeviceSample, b: &mut JsonBuf) {
    b.raw("{\"t_ns\":");
    b.u64(s.t_ns);
    b.raw(",\"tau_ref\":");
    b.f64_array(&s.tau_ref);
    b.raw(",\"tau_dis\":");
    b.f64_array(&s.tau_dis);
    b.raw(",\"tau_res\":");
    b.f64_array(&s.tau_res);
    b.raw(",\"tau_motor\":");
    b.f64_array(&s.tau_motor);
    b.raw("}");
}

/// `bilate.AppliedCommand`.
fn command(c: &CommandSample, b: &mut JsonBuf) {
    b.raw("{\"t_ns\":");
    b.u64(c.t_ns);
    b.raw(",\"source\":\"");
    b.raw(c.source.name());
    b.raw("\",\"theta\":");
    b.f64_array(&c.theta);
    b.raw(",\"dtheta\":");
    b.f64_array(&c.dtheta);
    b.raw(",\"tau\":");
    b.f64_array(&c.tau);
    b.raw("}");
}

/// `bilate.StateFrame`.
fn state_frame(f: &StateFrameRecord, b: &mut JsonBuf) {
    b.raw("{\"seq\":");
    b.u64(f.seq);
    b.raw(",\"time_ns\":");
    b.u64(f.time_ns);
    b.raw(",\"episode\":");
    b.u64(f.episode.into());
    b.raw(",\"mode\":");
    b.u64(f.mode.into());
    b.raw(",\"flags\":");
    b.u64(f.flags.into());
    b.raw(",\"slave\":");
    b.f64_array(&f.slave);
    b.raw(",\"master\":");
    b.f64_array(&f.master);
    b.raw("}");
}

/// `bilate.CommandFrame`.
fn command_frame(f: &CommandFrameRecord, b: &mut JsonBuf) {
    b.raw("{\"seq\":");
    b.u64(f.seq);
    b.raw(",\"time_ns\":");
    b.u64(f.time_ns);
    b.raw(",\"episode\":");
    b.u64(f.episode.into());
    b.raw(",\"dims\":");
    b.u64(f.dims.into());
    b.raw(",\"cmd\":");
    b.f64_array(&f.cmd);
    b.raw("}");
}

/// `bilate.WorldState`.
fn world(w: &WorldSample, b: &mut JsonBuf) {
    b.raw("{\"t_ns\":");
    b.u64(w.t_ns);
    b.raw(",\"bodies\":[");
    for (i, body) in w.bodies.iter().enumerate() {
        if i > 0 {
            b.raw(",");
        }
        b.raw("{\"name\":");
        b.string(&body.name);
        b.raw(",\"p\":");
        b.f64_array(&body.p);
        b.raw(",\"v\":");
        b.f64_array(&body.v);
        b.raw("}");
    }
    b.raw("],\"contacts\":[");
    for (i, c) in w.contacts.iter().enumerate() {
        if i > 0 {
            b.raw(",");
        }
        b.raw("{\"a\":");
        b.string(&c.a);
        b.raw(",\"b\":");
        b.string(&c.b);
        b.raw(",\"normal_force_n\":");
        b.f64(c.normal_force_n);
        b.raw("}");
    }
    b.raw("]}");
}

/// `bilate.Event`.
fn event(e: &EventRecord, b: &mut JsonBuf) {
    b.raw("{\"t_ns\":");
    b.u64(e.t_ns);
    b.raw(",\"kind\":\"");
    b.raw(e.kind.as_str());
    b.raw("\",\"detail\":");
    b.string(&e.detail);
    b.raw("}");
}

fn percentiles(p: &Percentiles, b: &mut JsonBuf) {
    b.raw("{\"p50\":");
    b.f64(p.p50);
    b.raw(",\"p99\":");
    b.f64(p.p99);
    b.raw(",\"max\":");
    b.f64(p.max);
    b.raw("}");
}

/// `bilate.LoopStats`.
fn loop_stats(l: &LoopStatsRecord, b: &mut JsonBuf) {
    b.raw("{\"t_ns\":");
    b.u64(l.t_ns);
    b.raw(",\"wakeup_latency_us\":");
    percentiles(&l.wakeup_latency_us, b);
    b.raw(",\"loop_duration_us\":");
    percentiles(&l.loop_duration_us, b);
    b.raw(",\"overruns\":");
    b.u64(l.overruns);
    b.raw(",\"samples\":");
    b.u64(l.samples);
    b.raw("}");
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::types::{Device, EventKind};

    fn sample() -> DeviceSample {
        DeviceSample {
            t_ns: 1_234_567_890,
            device: Device::Slave,
            theta: [0.1, -0.2, 0.3],
            dtheta: [1.0, 2.0, 3.0],
            tau_res: [0.5, 0.25, -0.125],
            tau_ref: [1.5, 0.0, -0.0],
            tau_dis: [0.01, 0.02, 0.03],
            tau_motor: [1.5, 0.0, -0.0],
        }
    }

    /// The joints message is the Foxglove JointStates layout: sec/nsec split of t_ns and
    /// three named joints with position/velocity/effort = θ/θ̇/τres.
    #[test]
    fn joints_message_has_the_foxglove_layout() {
        let bodies = message_bodies(&Record::Device(sample()));
        assert_eq!(bodies[0].0, Topic::SlaveJoints);
        assert_eq!(bodies[1].0, Topic::SlaveTorques);
        let v: serde_json::Value = serde_json::from_str(&bodies[0].1).unwrap();
        assert_eq!(v["timestamp"]["sec"], 1);
        assert_eq!(v["timestamp"]["nsec"], 234_567_890);
        let joints = v["joints"].as_array().unwrap();
        assert_eq!(joints.len(), 3);
        assert_eq!(joints[2]["name"], "joint3");
        assert_eq!(joints[1]["position"], -0.2);
        assert_eq!(joints[0]["velocity"], 1.0);
        assert_eq!(joints[2]["effort"], -0.125);
    }

    /// Every bilate.* body is valid JSON carrying the keys its schema requires.
    #[test]
    fn every_body_has_its_schema_required_keys() {
        let records = crate::synthetic::Trial::new(crate::synthetic::TrialSpec {
            duration_ms: 40,
            ..Default::default()
        })
        .collect::<Vec<_>>();
        let mut seen = std::collections::BTreeSet::new();
        for r in records.iter().chain([&Record::Event(EventRecord {
            t_ns: 3,
            kind: EventKind::QueueOverflow,
            detail: "x \"quoted\"".into(),
        })]) {
            for (topic, body) in message_bodies(r) {
                seen.insert(topic);
                let v: serde_json::Value = serde_json::from_str(&body).unwrap();
                let schema: serde_json::Value = serde_json::from_str(topic.schema_json()).unwrap();
                for key in schema["required"].as_array().into_iter().flatten() {
                    assert!(v.get(key.as_str().unwrap()).is_some(), "{topic:?} lacks {key}");
                }
            }
        }
        assert_eq!(seen.len(), Topic::COUNT, "the synthetic trial covers every topic");
    }
}
