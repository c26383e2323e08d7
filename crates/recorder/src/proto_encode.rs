//! Record → protobuf message bodies (the writer thread's encoder). Every message struct and the
//! output buffer are kept and refilled in place, so once they have grown to the largest message
//! no message allocates (names are copied into `String`s that keep their capacity).

use prost::Message;
use prost_types::Timestamp;

use crate::channel::Topic;
use crate::encode::JOINT_NAMES;
use crate::proto;
use crate::types::{
    CommandFrameRecord, CommandSample, DeviceSample, EventRecord, LoopStatsRecord, Percentiles,
    Record, StateFrameRecord, WorldSample,
};

/// Reused protobuf messages and output buffer.
#[derive(Debug)]
pub(crate) struct ProtoEncoder {
    buf: Vec<u8>,
    joints: proto::JointStates,
    torques: proto::DeviceTorques,
    command: proto::AppliedCommand,
    state: proto::StateFrame,
    command_frame: proto::CommandFrame,
    world: proto::WorldState,
    /// A packed world sample is written as the `WorldSample` it unpacks to, here.
    unpacked_world: WorldSample,
    event: proto::Event,
    stats: proto::LoopStats,
}

impl Default for ProtoEncoder {
    fn default() -> Self {
        let joint = |name: &str| proto::JointState { name: name.to_owned(), ..Default::default() };
        let vec = |n| Vec::<f64>::with_capacity(n);
        Self {
            buf: Vec::with_capacity(4096),
            joints: proto::JointStates {
                timestamp: Some(Timestamp::default()),
                joints: JOINT_NAMES.iter().map(|n| joint(n)).collect(),
            },
            torques: proto::DeviceTorques {
                t_ns: 0,
                tau_ref: vec(3),
                tau_dis: vec(3),
                tau_res: vec(3),
                tau_motor: vec(3),
            },
            command: proto::AppliedCommand {
                t_ns: 0,
                source: String::with_capacity(16),
                theta: vec(3),
                dtheta: vec(3),
                tau: vec(3),
            },
            state: proto::StateFrame { slave: vec(9), master: vec(9), ..Default::default() },
            command_frame: proto::CommandFrame { cmd: vec(9), ..Default::default() },
            world: proto::WorldState {
                t_ns: 0,
                bodies: Vec::with_capacity(8),
                contacts: Vec::with_capacity(8),
            },
            unpacked_world: WorldSample::with_capacity(8, 8),
            event: proto::Event::default(),
            stats: proto::LoopStats {
                wakeup_latency_us: Some(proto::Percentiles::default()),
                loop_duration_us: Some(proto::Percentiles::default()),
                ..Default::default()
            },
        }
    }
}

fn fill(dst: &mut Vec<f64>, src: &[f64]) {
    dst.clear();
    dst.extend_from_slice(src);
}

fn fill_str(dst: &mut String, src: &str) {
    dst.clear();
    dst.push_str(src);
}

fn percentiles(dst: &mut Option<proto::Percentiles>, p: &Percentiles) {
    let d = dst.get_or_insert_with(Default::default);
    d.p50 = Some(p.p50);
    d.p99 = Some(p.p99);
    d.max = Some(p.max);
}

impl ProtoEncoder {
    /// Encodes every message of `record` and hands each body to `emit` with its topic, in
    /// write order (joints before torques for a device sample).
    pub(crate) fn for_each_message<E>(
        &mut self,
        record: &Record,
        mut emit: impl FnMut(Topic, &[u8]) -> Result<(), E>,
    ) -> Result<(), E> {
        match record {
            Record::Device(s) => {
                self.joints(s);
                emit(Topic::joints(s.device), &self.buf)?;
                self.torques(s);
                emit(Topic::torques(s.device), &self.buf)
            }
            Record::Command(c) => {
                self.command(c);
                emit(Topic::SlaveCommand, &self.buf)
            }
            Record::StateFrame(f) => {
                self.state_frame(f);
                emit(Topic::StateFrames, &self.buf)
            }
            Record::CommandFrame(f) => {
                self.command_frame(f);
                emit(Topic::CommandFrames, &self.buf)
            }
            Record::World(w) => {
                self.world(w);
                emit(Topic::World, &self.buf)
            }
            Record::PackedWorld(w) => {
                let mut unpacked = std::mem::take(&mut self.unpacked_world);
                w.unpack_into(&mut unpacked);
                self.world(&unpacked);
                self.unpacked_world = unpacked;
                emit(Topic::World, &self.buf)
            }
            Record::Event(e) => {
                self.event(e);
                emit(Topic::Events, &self.buf)
            }
            Record::LoopStats(l) => {
                self.loop_stats(l);
                emit(Topic::LoopStats, &self.buf)
            }
        }
    }

    fn put(buf: &mut Vec<u8>, m: &impl Message) {
        buf.clear();
        m.encode(buf).expect("a Vec grows as needed");
    }

    fn joints(&mut self, s: &DeviceSample) {
        let ts = self.joints.timestamp.get_or_insert_with(Default::default);
        ts.seconds = (s.t_ns / 1_000_000_000) as i64;
        ts.nanos = (s.t_ns % 1_000_000_000) as i32;
        for (j, joint) in self.joints.joints.iter_mut().enumerate() {
            joint.position = Some(s.theta[j]);
            joint.velocity = Some(s.dtheta[j]);
            joint.effort = Some(s.tau_res[j]);
        }
        Self::put(&mut self.buf, &self.joints);
    }

    fn torques(&mut self, s: &DeviceSample) {
        let m = &mut self.torques;
        m.t_ns = s.t_ns;
        fill(&mut m.tau_ref, &s.tau_ref);
        fill(&mut m.tau_dis, &s.tau_dis);
        fill(&mut m.tau_res, &s.tau_res);
        fill(&mut m.tau_motor, &s.tau_motor);
        Self::put(&mut self.buf, &self.torques);
    }

    fn command(&mut self, c: &CommandSample) {
        let m = &mut self.command;
        m.t_ns = c.t_ns;
        fill_str(&mut m.source, c.source.name());
        fill(&mut m.theta, &c.theta);
        fill(&mut m.dtheta, &c.dtheta);
        fill(&mut m.tau, &c.tau);
        Self::put(&mut self.buf, &self.command);
    }

    fn state_frame(&mut self, f: &StateFrameRecord) {
        let m = &mut self.state;
        (m.seq, m.time_ns, m.episode, m.mode, m.flags) =
            (f.seq, f.time_ns, f.episode, f.mode, f.flags);
        fill(&mut m.slave, &f.slave);
        fill(&mut m.master, &f.master);
        Self::put(&mut self.buf, &self.state);
    }

    fn command_frame(&mut self, f: &CommandFrameRecord) {
        let m = &mut self.command_frame;
        (m.seq, m.time_ns, m.episode, m.dims) = (f.seq, f.time_ns, f.episode, f.dims);
        fill(&mut m.cmd, &f.cmd);
        Self::put(&mut self.buf, &self.command_frame);
    }

    fn world(&mut self, w: &WorldSample) {
        let m = &mut self.world;
        m.t_ns = w.t_ns;
        m.bodies.resize_with(w.bodies.len(), Default::default);
        for (dst, src) in m.bodies.iter_mut().zip(&w.bodies) {
            fill_str(&mut dst.name, &src.name);
            fill(&mut dst.p, &src.p);
            fill(&mut dst.v, &src.v);
        }
        m.contacts.resize_with(w.contacts.len(), Default::default);
        for (dst, src) in m.contacts.iter_mut().zip(&w.contacts) {
            fill_str(&mut dst.a, &src.a);
            fill_str(&mut dst.b, &src.b);
            dst.normal_force_n = Some(src.normal_force_n);
        }
        Self::put(&mut self.buf, &self.world);
    }

    fn event(&mut self, e: &EventRecord) {
        let m = &mut self.event;
        m.t_ns = e.t_ns;
        fill_str(&mut m.kind, e.kind.as_str());
        fill_str(&mut m.detail, &e.detail);
        Self::put(&mut self.buf, &self.event);
    }

    fn loop_stats(&mut self, l: &LoopStatsRecord) {
        let m = &mut self.stats;
        (m.t_ns, m.overruns, m.samples) = (l.t_ns, l.overruns, l.samples);
        percentiles(&mut m.wakeup_latency_us, &l.wakeup_latency_us);
        percentiles(&mut m.loop_duration_us, &l.loop_duration_us);
        Self::put(&mut self.buf, &self.stats);
    }
}

/// The topics and protobuf bodies a record is written as (allocating convenience for tools and
/// tests; the writer reuses one encoder instead).
pub fn message_bodies(record: &Record) -> Vec<(Topic, Vec<u8>)> {
    let mut out = Vec::with_capacity(2);
    let _ = ProtoEncoder::default().for_each_message::<()>(record, |topic, body| {
        out.push((topic, body.to_vec()));
        Ok(())
    });
    out
}
