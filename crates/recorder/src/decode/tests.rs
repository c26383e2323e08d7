use super::*;
use crate::encode::message_bodies;
use crate::types::{DeviceSample, Record};

/// Every record the synthetic trial produces decodes back to the same values.
#[test]
fn encode_then_decode_is_identity() {
    let trial = crate::synthetic::Trial::new(crate::synthetic::TrialSpec {
        duration_ms: 60,
        ..Default::default()
    });
    for r in trial {
        let bodies = message_bodies(&r);
        let decoded: Vec<Decoded> =
            bodies.iter().map(|(t, b)| decode_json(*t, b.as_bytes()).unwrap()).collect();
        match (&r, decoded.as_slice()) {
            (Record::Device(s), [Decoded::Joints(j), Decoded::Torques(t)]) => {
                let back = DeviceSample {
                    t_ns: t.t_ns,
                    device: t.device,
                    theta: j.theta,
                    dtheta: j.dtheta,
                    tau_res: t.tau_res,
                    tau_ref: t.tau_ref,
                    tau_dis: t.tau_dis,
                    tau_motor: t.tau_motor,
                };
                assert_eq!(&back, s);
                assert_eq!(j.effort, s.tau_res);
                assert_eq!(j.t_ns, s.t_ns);
            }
            (Record::Command(c), [Decoded::Command(d)]) => assert_eq!(c, d),
            (Record::StateFrame(c), [Decoded::StateFrame(d)]) => assert_eq!(c, d),
            (Record::CommandFrame(c), [Decoded::CommandFrame(d)]) => assert_eq!(c, d),
            (Record::World(c), [Decoded::World(d)]) => assert_eq!(c, d),
            (Record::Event(c), [Decoded::Event(d)]) => assert_eq!(c, d),
            (Record::LoopStats(c), [Decoded::LoopStats(d)]) => assert_eq!(c, d),
            other => panic!("unexpected pairing {other:?}"),
        }
    }
}

/// A `null` number decodes to NaN; an unknown event kind is a typed error.
#[test]
fn null_is_nan_and_unknown_kind_is_an_error() {
    let body = br#"{"t_ns":1,"tau_ref":[null,1.0,2.0],"tau_dis":[0,0,0],"tau_res":[0,0,0],"tau_motor":[0,0,0]}"#;
    match decode_json(Topic::SlaveTorques, body).unwrap() {
        Decoded::Torques(t) => {
            assert!(t.tau_ref[0].is_nan());
            assert_eq!(t.tau_ref[1], 1.0);
        }
        other => panic!("{other:?}"),
    }
    let ev = br#"{"t_ns":1,"kind":"teleport","detail":""}"#;
    assert!(matches!(
        decode_json(Topic::Events, ev),
        Err(DecodeError::UnknownEventKind(k)) if k == "teleport"
    ));
    assert!(matches!(decode_json(Topic::Events, b"{not json"), Err(DecodeError::Json(_))));
}
