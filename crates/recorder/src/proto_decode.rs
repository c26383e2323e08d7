//! Protobuf message bodies → typed values (the inverse of `proto_encode`). An absent optional
//! double comes back as NaN (as a JSON `null` does); arrays must have their exact length.

use std::borrow::Cow;

use prost::Message;

use crate::channel::Topic;
use crate::decode::{DecodeError, Decoded, JointsHalf, TorquesHalf};
use crate::proto;
use crate::types::{
    BodyPose, CommandFrameRecord, CommandSample, CommandSource, ContactForce, Device, EventKind,
    EventRecord, LoopStatsRecord, Percentiles, StateFrameRecord, WorldSample,
};

fn arr<const N: usize>(field: &'static str, v: &[f64]) -> Result<[f64; N], DecodeError> {
    v.try_into().map_err(|_| DecodeError::BadLength { field, expected: N, got: v.len() })
}

fn opt(v: Option<f64>) -> f64 {
    v.unwrap_or(f64::NAN)
}

fn percentiles(p: Option<proto::Percentiles>) -> Percentiles {
    let p = p.unwrap_or_default();
    Percentiles { p50: opt(p.p50), p99: opt(p.p99), max: opt(p.max) }
}

/// Decodes one protobuf message body of `topic`.
pub fn decode_protobuf(topic: Topic, body: &[u8]) -> Result<Decoded, DecodeError> {
    Ok(match topic {
        Topic::MasterJoints => Decoded::Joints(joints(Device::Master, body)?),
        Topic::SlaveJoints => Decoded::Joints(joints(Device::Slave, body)?),
        Topic::MasterTorques => Decoded::Torques(torques(Device::Master, body)?),
        Topic::SlaveTorques => Decoded::Torques(torques(Device::Slave, body)?),
        Topic::SlaveCommand => {
            let m = proto::AppliedCommand::decode(body)?;
            Decoded::Command(CommandSample {
                t_ns: m.t_ns,
                source: CommandSource::parse(&m.source)
                    .ok_or(DecodeError::UnknownCommandSource(m.source.clone()))?,
                theta: arr("theta", &m.theta)?,
                dtheta: arr("dtheta", &m.dtheta)?,
                tau: arr("tau", &m.tau)?,
            })
        }
        Topic::StateFrames => {
            let m = proto::StateFrame::decode(body)?;
            Decoded::StateFrame(StateFrameRecord {
                seq: m.seq,
                time_ns: m.time_ns,
                episode: m.episode,
                mode: m.mode,
                flags: m.flags,
                slave: arr("slave", &m.slave)?,
                master: arr("master", &m.master)?,
            })
        }
        Topic::CommandFrames => {
            let m = proto::CommandFrame::decode(body)?;
            Decoded::CommandFrame(CommandFrameRecord {
                seq: m.seq,
                time_ns: m.time_ns,
                episode: m.episode,
                dims: m.dims,
                cmd: arr("cmd", &m.cmd)?,
            })
        }
        Topic::World => {
            let m = proto::WorldState::decode(body)?;
            let mut bodies = Vec::with_capacity(m.bodies.len());
            for b in m.bodies {
                let (p, v) = (arr("p", &b.p)?, arr("v", &b.v)?);
                bodies.push(BodyPose { name: Cow::Owned(b.name), p, v });
            }
            Decoded::World(WorldSample {
                t_ns: m.t_ns,
                bodies,
                contacts: m
                    .contacts
                    .into_iter()
                    .map(|c| ContactForce {
                        a: Cow::Owned(c.a),
                        b: Cow::Owned(c.b),
                        normal_force_n: opt(c.normal_force_n),
                    })
                    .collect(),
            })
        }
        Topic::Events => {
            let m = proto::Event::decode(body)?;
            Decoded::Event(EventRecord {
                t_ns: m.t_ns,
                kind: EventKind::parse(&m.kind).ok_or(DecodeError::UnknownEventKind(m.kind))?,
                detail: m.detail,
            })
        }
        Topic::LoopStats => {
            let m = proto::LoopStats::decode(body)?;
            Decoded::LoopStats(LoopStatsRecord {
                t_ns: m.t_ns,
                wakeup_latency_us: percentiles(m.wakeup_latency_us),
                loop_duration_us: percentiles(m.loop_duration_us),
                overruns: m.overruns,
                samples: m.samples,
            })
        }
    })
}

fn joints(device: Device, body: &[u8]) -> Result<JointsHalf, DecodeError> {
    let m = proto::JointStates::decode(body)?;
    let names_ok = m.joints.len() == 3
        && m.joints.iter().zip(crate::encode::JOINT_NAMES).all(|(j, n)| j.name == n);
    if !names_ok {
        return Err(DecodeError::BadJoints(m.joints.into_iter().map(|j| j.name).collect()));
    }
    let ts = m.timestamp.unwrap_or_default();
    let get = |f: fn(&proto::JointState) -> Option<f64>| [0, 1, 2].map(|i| opt(f(&m.joints[i])));
    Ok(JointsHalf {
        device,
        t_ns: (ts.seconds.max(0) as u64)
            .saturating_mul(1_000_000_000)
            .saturating_add(ts.nanos.max(0) as u64),
        theta: get(|j| j.position),
        dtheta: get(|j| j.velocity),
        effort: get(|j| j.effort),
    })
}

fn torques(device: Device, body: &[u8]) -> Result<TorquesHalf, DecodeError> {
    let m = proto::DeviceTorques::decode(body)?;
    Ok(TorquesHalf {
        device,
        t_ns: m.t_ns,
        tau_ref: arr("tau_ref", &m.tau_ref)?,
        tau_dis: arr("tau_dis", &m.tau_dis)?,
        tau_res: arr("tau_res", &m.tau_res)?,
        tau_motor: arr("tau_motor", &m.tau_motor)?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::proto_encode::message_bodies;
    use crate::types::Record;

    /// What a record decodes to, message by message (joints before torques): the reference a
    /// round-trip test compares with.
    fn split(record: &crate::types::Record) -> Vec<Decoded> {
        use crate::types::Record;
        match record {
            Record::Device(s) => vec![
                Decoded::Joints(JointsHalf {
                    device: s.device,
                    t_ns: s.t_ns,
                    theta: s.theta,
                    dtheta: s.dtheta,
                    effort: s.tau_res,
                }),
                Decoded::Torques(TorquesHalf {
                    device: s.device,
                    t_ns: s.t_ns,
                    tau_ref: s.tau_ref,
                    tau_dis: s.tau_dis,
                    tau_res: s.tau_res,
                    tau_motor: s.tau_motor,
                }),
            ],
            Record::Command(c) => vec![Decoded::Command(*c)],
            Record::StateFrame(f) => vec![Decoded::StateFrame(*f)],
            Record::CommandFrame(f) => vec![Decoded::CommandFrame(*f)],
            Record::World(w) => vec![Decoded::World(w.clone())],
            Record::PackedWorld(w) => vec![Decoded::World(w.unpack())],
            Record::Event(e) => vec![Decoded::Event(e.clone())],
            Record::LoopStats(l) => vec![Decoded::LoopStats(*l)],
        }
    }

    /// Every record of the synthetic trial (with NaN, ±inf, -0.0 and subnormals planted)
    /// decodes back to the same bits.
    #[test]
    fn encode_then_decode_is_bit_identical() {
        let mut records = crate::synthetic::Trial::records(crate::synthetic::TrialSpec {
            duration_ms: 60,
            stats_every_ms: 20,
            ..Default::default()
        });
        let odd = [f64::NAN, f64::INFINITY, -0.0, 5e-324, f64::NEG_INFINITY, -f64::MAX];
        for (i, r) in records.iter_mut().enumerate() {
            match r {
                Record::Device(s) => s.tau_dis[i % 3] = odd[i % odd.len()],
                Record::World(w) => w.contacts[0].normal_force_n = odd[i % odd.len()],
                _ => {}
            }
        }
        for r in &records {
            let decoded: Vec<Decoded> =
                message_bodies(r).iter().map(|(t, b)| decode_protobuf(*t, b).unwrap()).collect();
            let text = |d: &Decoded| format!("{d:?}");
            let want: Vec<String> = split(r).iter().map(text).collect();
            assert_eq!(decoded.iter().map(text).collect::<Vec<_>>(), want);
        }
    }

    /// A packed world sample is written, in both encodings, as exactly the message of the
    /// `WorldSample` it unpacks to, and reads back bit for bit (NaN, ±inf, -0.0 included).
    #[test]
    fn a_packed_world_is_the_message_of_its_unpacked_sample() {
        static LAYOUT: crate::WorldLayout = crate::WorldLayout {
            bodies: &[("food", true), ("fork", true), ("spoon", false)],
            contacts: &[("food", "spoon"), ("food", "fork"), ("spoon", "plate")],
        };
        let mut packed = crate::PackedWorldSample::new(&LAYOUT);
        packed.t_ns = 1_234_000;
        let odd = [f64::NAN, f64::INFINITY, -0.0, 5e-324, f64::NEG_INFINITY, -f64::MAX, 0.1];
        for (i, v) in packed.values.iter_mut().enumerate() {
            *v = odd[i % odd.len()] * (i as f64 + 1.0);
        }
        let record = Record::PackedWorld(packed.clone());
        let unpacked = Record::World(packed.unpack());
        assert_eq!(message_bodies(&record), message_bodies(&unpacked));
        assert_eq!(
            crate::encode::message_bodies(&record),
            crate::encode::message_bodies(&unpacked)
        );
        let bodies = message_bodies(&record);
        assert_eq!(bodies.len(), 1);
        let decoded = decode_protobuf(bodies[0].0, &bodies[0].1).unwrap();
        assert_eq!(format!("{decoded:?}"), format!("{:?}", Decoded::World(packed.unpack())));
    }

    /// A short array is a typed error naming the field; garbage is a protobuf error.
    #[test]
    fn wrong_lengths_and_garbage_are_errors() {
        let m = proto::DeviceTorques { t_ns: 1, tau_ref: vec![1.0], ..Default::default() };
        let err = decode_protobuf(Topic::SlaveTorques, &m.encode_to_vec()).unwrap_err();
        assert!(
            matches!(err, DecodeError::BadLength { field: "tau_ref", expected: 3, got: 1 }),
            "{err}"
        );
        assert!(matches!(
            decode_protobuf(Topic::World, &[0xff, 0xff, 0xff]),
            Err(DecodeError::Protobuf(_))
        ));
    }
}
