//! The schemas of the protobuf channels: a `google.protobuf.FileDescriptorSet` per schema name
//! (MCAP schema encoding `protobuf`), built in code from `prost-types` so that no `.proto`
//! compiler is needed. What protoc would emit for these files:
//!
//! - `foxglove.JointStates`: `google/protobuf/timestamp.proto`, `foxglove/JointState.proto`,
//!   `foxglove/JointStates.proto`, as Foxglove publishes them (foxglove-sdk
//!   `schemas/proto/foxglove/`; proto3, `optional double` position/velocity/acceleration/effort).
//! - `bilate.*`: one file `bilate/recording.proto` (proto3) with every bilate message; its text
//!   is in `docs/recording-spec.md`.
//!
//! Proto3 `optional` fields carry `proto3_optional` and their synthetic oneof `_name`, as protoc
//! writes them (Python's protobuf and Foxglove rely on it).

use std::sync::OnceLock;

use prost::Message;
use prost_types::field_descriptor_proto::{Label, Type};
use prost_types::{
    DescriptorProto, FieldDescriptorProto, FileDescriptorProto, FileDescriptorSet,
    OneofDescriptorProto,
};

use crate::channel::Topic;

/// How a field is declared.
#[derive(Clone, Copy)]
enum Kind {
    /// Singular, implicit presence.
    Plain,
    /// `optional` (explicit presence, synthetic oneof).
    Optional,
    /// `repeated` (packed for numbers, proto3's default).
    Repeated,
}

/// One field: name, number, kind, type, message type name (`.pkg.Msg`) for message fields.
type FieldSpec = (&'static str, i32, Kind, Type, &'static str);

fn json_name(name: &str) -> String {
    let mut out = String::with_capacity(name.len());
    let mut upper = false;
    for c in name.chars() {
        if c == '_' {
            upper = true;
        } else if upper {
            out.extend(c.to_uppercase());
            upper = false;
        } else {
            out.push(c);
        }
    }
    out
}

fn message(name: &str, fields: &[FieldSpec]) -> DescriptorProto {
    let mut oneofs = Vec::new();
    let field = fields
        .iter()
        .map(|&(fname, number, kind, ty, type_name)| {
            let mut f = FieldDescriptorProto {
                name: Some(fname.to_owned()),
                number: Some(number),
                label: Some(match kind {
                    Kind::Repeated => Label::Repeated,
                    _ => Label::Optional,
                } as i32),
                r#type: Some(ty as i32),
                type_name: (!type_name.is_empty()).then(|| type_name.to_owned()),
                json_name: Some(json_name(fname)),
                ..Default::default()
            };
            if let Kind::Optional = kind {
                f.oneof_index = Some(oneofs.len() as i32);
                f.proto3_optional = Some(true);
                oneofs
                    .push(OneofDescriptorProto { name: Some(format!("_{fname}")), options: None });
            }
            f
        })
        .collect();
    DescriptorProto { name: Some(name.to_owned()), field, oneof_decl: oneofs, ..Default::default() }
}

fn file(
    name: &str,
    package: &str,
    dependency: &[&str],
    message_type: Vec<DescriptorProto>,
) -> FileDescriptorProto {
    FileDescriptorProto {
        name: Some(name.to_owned()),
        package: Some(package.to_owned()),
        dependency: dependency.iter().map(|d| (*d).to_owned()).collect(),
        message_type,
        syntax: Some("proto3".to_owned()),
        ..Default::default()
    }
}

use Kind::{Optional, Plain, Repeated};
use Type::{Double, Int32, Int64, String as Str, Uint32, Uint64};

/// The descriptor set of `foxglove.JointStates` (three files, dependencies first).
pub fn joint_states_set() -> FileDescriptorSet {
    let timestamp = file(
        "google/protobuf/timestamp.proto",
        "google.protobuf",
        &[],
        vec![message(
            "Timestamp",
            &[("seconds", 1, Plain, Int64, ""), ("nanos", 2, Plain, Int32, "")],
        )],
    );
    let joint = file(
        "foxglove/JointState.proto",
        "foxglove",
        &[],
        vec![message(
            "JointState",
            &[
                ("name", 1, Plain, Str, ""),
                ("position", 2, Optional, Double, ""),
                ("velocity", 3, Optional, Double, ""),
                ("acceleration", 4, Optional, Double, ""),
                ("effort", 5, Optional, Double, ""),
            ],
        )],
    );
    let joints = file(
        "foxglove/JointStates.proto",
        "foxglove",
        &["foxglove/JointState.proto", "google/protobuf/timestamp.proto"],
        vec![message(
            "JointStates",
            &[
                ("timestamp", 1, Plain, Type::Message, ".google.protobuf.Timestamp"),
                ("joints", 2, Repeated, Type::Message, ".foxglove.JointState"),
            ],
        )],
    );
    FileDescriptorSet { file: vec![timestamp, joint, joints] }
}

/// The descriptor set of every `bilate.*` schema (one file, `bilate/recording.proto`).
pub fn bilate_set() -> FileDescriptorSet {
    let msg = Type::Message;
    let messages = vec![
        message(
            "DeviceTorques",
            &[
                ("t_ns", 1, Plain, Uint64, ""),
                ("tau_ref", 2, Repeated, Double, ""),
                ("tau_dis", 3, Repeated, Double, ""),
                ("tau_res", 4, Repeated, Double, ""),
                ("tau_motor", 5, Repeated, Double, ""),
            ],
        ),
        message(
            "AppliedCommand",
            &[
                ("t_ns", 1, Plain, Uint64, ""),
                ("source", 2, Plain, Str, ""),
                ("theta", 3, Repeated, Double, ""),
                ("dtheta", 4, Repeated, Double, ""),
                ("tau", 5, Repeated, Double, ""),
            ],
        ),
        message(
            "StateFrame",
            &[
                ("seq", 1, Plain, Uint64, ""),
                ("time_ns", 2, Plain, Uint64, ""),
                ("episode", 3, Plain, Uint32, ""),
                ("mode", 4, Plain, Uint32, ""),
                ("flags", 5, Plain, Uint32, ""),
                ("slave", 6, Repeated, Double, ""),
                ("master", 7, Repeated, Double, ""),
            ],
        ),
        message(
            "CommandFrame",
            &[
                ("seq", 1, Plain, Uint64, ""),
                ("time_ns", 2, Plain, Uint64, ""),
                ("episode", 3, Plain, Uint32, ""),
                ("dims", 4, Plain, Uint32, ""),
                ("cmd", 5, Repeated, Double, ""),
            ],
        ),
        message(
            "Body",
            &[
                ("name", 1, Plain, Str, ""),
                ("p", 2, Repeated, Double, ""),
                ("v", 3, Repeated, Double, ""),
            ],
        ),
        message(
            "Contact",
            &[
                ("a", 1, Plain, Str, ""),
                ("b", 2, Plain, Str, ""),
                ("normal_force_n", 3, Optional, Double, ""),
            ],
        ),
        message(
            "WorldState",
            &[
                ("t_ns", 1, Plain, Uint64, ""),
                ("bodies", 2, Repeated, msg, ".bilate.Body"),
                ("contacts", 3, Repeated, msg, ".bilate.Contact"),
            ],
        ),
        message(
            "Event",
            &[
                ("t_ns", 1, Plain, Uint64, ""),
                ("kind", 2, Plain, Str, ""),
                ("detail", 3, Plain, Str, ""),
            ],
        ),
        message(
            "Percentiles",
            &[
                ("p50", 1, Optional, Double, ""),
                ("p99", 2, Optional, Double, ""),
                ("max", 3, Optional, Double, ""),
            ],
        ),
        message(
            "LoopStats",
            &[
                ("t_ns", 1, Plain, Uint64, ""),
                ("wakeup_latency_us", 2, Plain, msg, ".bilate.Percentiles"),
                ("loop_duration_us", 3, Plain, msg, ".bilate.Percentiles"),
                ("overruns", 4, Plain, Uint64, ""),
                ("samples", 5, Plain, Uint64, ""),
            ],
        ),
    ];
    FileDescriptorSet { file: vec![file("bilate/recording.proto", "bilate", &[], messages)] }
}

/// The encoded descriptor set (MCAP schema data) of a topic's schema, built once.
pub fn schema_data(topic: Topic) -> &'static [u8] {
    static JOINTS: OnceLock<Vec<u8>> = OnceLock::new();
    static BILATE: OnceLock<Vec<u8>> = OnceLock::new();
    match topic {
        Topic::MasterJoints | Topic::SlaveJoints => {
            JOINTS.get_or_init(|| joint_states_set().encode_to_vec())
        }
        _ => BILATE.get_or_init(|| bilate_set().encode_to_vec()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn find<'a>(set: &'a FileDescriptorSet, full: &str) -> Option<&'a DescriptorProto> {
        set.file.iter().find_map(|f| {
            let pkg = f.package();
            f.message_type.iter().find(|m| format!("{pkg}.{}", m.name()) == full)
        })
    }

    /// Every topic's schema set holds the message its schema name names, the set decodes back,
    /// and every message-typed field names a message that the same set defines.
    #[test]
    fn every_schema_name_is_defined_in_its_set() {
        for topic in Topic::ALL {
            let set = FileDescriptorSet::decode(schema_data(topic)).unwrap();
            assert!(find(&set, topic.schema_name()).is_some(), "{}", topic.schema_name());
            for f in &set.file {
                for m in &f.message_type {
                    for field in &m.field {
                        if let Some(t) = &field.type_name {
                            assert!(find(&set, &t[1..]).is_some(), "{t} undefined");
                        }
                    }
                }
            }
        }
    }

    /// Foxglove's JointState declares position/velocity/acceleration/effort as proto3
    /// `optional double` 2..5 with synthetic oneofs `_position`, …, as its published .proto.
    #[test]
    fn joint_state_matches_foxglove() {
        let set = joint_states_set();
        let js = find(&set, "foxglove.JointState").unwrap();
        let names: Vec<_> = js.field.iter().map(|f| (f.name(), f.number())).collect();
        assert_eq!(
            names,
            [("name", 1), ("position", 2), ("velocity", 3), ("acceleration", 4), ("effort", 5)]
        );
        assert!(js.field[1..].iter().all(|f| f.proto3_optional() && f.r#type() == Double));
        let oneofs: Vec<_> = js.oneof_decl.iter().map(|o| o.name()).collect();
        assert_eq!(oneofs, ["_position", "_velocity", "_acceleration", "_effort"]);
        assert_eq!(json_name("normal_force_n"), "normalForceN");
    }
}
