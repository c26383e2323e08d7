//! JSON schemas (schema encoding `jsonschema`) of every channel. `title` equals the MCAP schema
//! name. Non-finite floats are written as `null` (JSON has no NaN/Inf), so the `bilate.*`
//! schemas allow `null` wherever a number goes; `foxglove.JointStates` follows Foxglove's
//! published schema as is.

/// `foxglove.JointStates` (Foxglove's well-known schema; `acceleration` is never written).
pub const JOINT_STATES: &str = r##"{
  "title": "foxglove.JointStates",
  "description": "The state of a set of joints at a given time",
  "type": "object",
  "properties": {
    "timestamp": {
      "type": "object",
      "title": "time",
      "properties": {
        "sec": {"type": "integer", "minimum": 0},
        "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999}
      },
      "description": "Timestamp of the joint states"
    },
    "joints": {
      "type": "array",
      "items": {
        "title": "foxglove.JointState",
        "description": "The state of a single joint (revolute or prismatic)",
        "type": "object",
        "properties": {
          "name": {"type": "string", "description": "Joint name"},
          "position": {"type": "number", "description": "Joint position [rad]"},
          "velocity": {"type": "number", "description": "Joint velocity [rad/s]"},
          "acceleration": {"type": "number", "description": "Joint acceleration [rad/s^2]"},
          "effort": {"type": "number", "description": "Joint effort [N m]"}
        }
      },
      "description": "Joint states"
    }
  }
}"##;

/// `bilate.DeviceTorques`.
pub const DEVICE_TORQUES: &str = r##"{
  "title": "bilate.DeviceTorques",
  "description": "Torques of one device in one 1 ms sample [N m], joint order joint1..joint3",
  "type": "object",
  "properties": {
    "t_ns": {"type": "integer", "minimum": 0, "description": "Sample time [ns]"},
    "tau_ref": {"$ref": "#/$defs/vec3", "description": "Torque reference before saturation"},
    "tau_dis": {"$ref": "#/$defs/vec3", "description": "DOB disturbance estimate"},
    "tau_res": {"$ref": "#/$defs/vec3", "description": "RFOB reaction torque estimate"},
    "tau_motor": {"$ref": "#/$defs/vec3", "description": "Motor torque (tau_ref after saturation)"}
  },
  "required": ["t_ns", "tau_ref", "tau_dis", "tau_res", "tau_motor"],
  "$defs": {
    "vec3": {"type": "array", "items": {"type": ["number", "null"]}, "minItems": 3, "maxItems": 3}
  }
}"##;

/// `bilate.AppliedCommand`.
pub const APPLIED_COMMAND: &str = r##"{
  "title": "bilate.AppliedCommand",
  "description": "The command the slave law actually used in one sample",
  "type": "object",
  "properties": {
    "t_ns": {"type": "integer", "minimum": 0, "description": "Sample time [ns]"},
    "source": {"type": "string", "enum": ["master", "policy", "hold", "safe_stop", "none"]},
    "theta": {"$ref": "#/$defs/vec3", "description": "Commanded joint angles [rad]"},
    "dtheta": {"$ref": "#/$defs/vec3", "description": "Commanded joint velocities [rad/s]"},
    "tau": {"$ref": "#/$defs/vec3", "description": "Commanded joint torques [N m]"}
  },
  "required": ["t_ns", "source", "theta", "dtheta", "tau"],
  "$defs": {
    "vec3": {"type": "array", "items": {"type": ["number", "null"]}, "minItems": 3, "maxItems": 3}
  }
}"##;

/// `bilate.StateFrame`.
pub const STATE_FRAME: &str = r##"{
  "title": "bilate.StateFrame",
  "description": "State frame published to clients: theta [rad], dtheta [rad/s], tau [N m] per device",
  "type": "object",
  "properties": {
    "seq": {"type": "integer", "minimum": 0},
    "time_ns": {"type": "integer", "minimum": 0, "description": "Frame time [ns]"},
    "episode": {"type": "integer", "minimum": 0},
    "mode": {"type": "integer", "minimum": 0},
    "flags": {"type": "integer", "minimum": 0},
    "slave": {"$ref": "#/$defs/vec9"},
    "master": {"$ref": "#/$defs/vec9"}
  },
  "required": ["seq", "time_ns", "episode", "mode", "flags", "slave", "master"],
  "$defs": {
    "vec9": {"type": "array", "items": {"type": ["number", "null"]}, "minItems": 9, "maxItems": 9}
  }
}"##;

/// `bilate.CommandFrame`.
pub const COMMAND_FRAME: &str = r##"{
  "title": "bilate.CommandFrame",
  "description": "Command frame received from a client: theta [rad], dtheta [rad/s], tau [N m]",
  "type": "object",
  "properties": {
    "seq": {"type": "integer", "minimum": 0, "description": "State frame sequence this answers"},
    "time_ns": {"type": "integer", "minimum": 0, "description": "Frame time [ns]"},
    "episode": {"type": "integer", "minimum": 0},
    "dims": {"type": "integer", "minimum": 0, "maximum": 9},
    "cmd": {"type": "array", "items": {"type": ["number", "null"]}, "minItems": 9, "maxItems": 9}
  },
  "required": ["seq", "time_ns", "episode", "dims", "cmd"]
}"##;

/// `bilate.WorldState`.
pub const WORLD_STATE: &str = r##"{
  "title": "bilate.WorldState",
  "description": "Simulated bodies (world frame, positions [m], velocities [m/s]) and contacts",
  "type": "object",
  "properties": {
    "t_ns": {"type": "integer", "minimum": 0, "description": "Sample time [ns]"},
    "bodies": {
      "type": "array",
      "items": {
        "type": "object",
        "properties": {
          "name": {"type": "string"},
          "p": {"$ref": "#/$defs/vec3", "description": "Position [m]"},
          "v": {"$ref": "#/$defs/vec3", "description": "Linear velocity [m/s]"}
        },
        "required": ["name", "p", "v"]
      }
    },
    "contacts": {
      "type": "array",
      "items": {
        "type": "object",
        "properties": {
          "a": {"type": "string"},
          "b": {"type": "string"},
          "normal_force_n": {"type": ["number", "null"], "description": "Normal force [N]"}
        },
        "required": ["a", "b", "normal_force_n"]
      }
    }
  },
  "required": ["t_ns", "bodies", "contacts"],
  "$defs": {
    "vec3": {"type": "array", "items": {"type": ["number", "null"]}, "minItems": 3, "maxItems": 3}
  }
}"##;

/// `bilate.Event`.
pub const EVENT: &str = r##"{
  "title": "bilate.Event",
  "description": "A discrete event",
  "type": "object",
  "properties": {
    "t_ns": {"type": "integer", "minimum": 0, "description": "Event time [ns]"},
    "kind": {
      "type": "string",
      "enum": ["phase", "verdict", "stale", "hold", "safe_stop", "saturation", "joint_limit",
               "frame_dropped", "queue_overflow", "recording"]
    },
    "detail": {"type": "string"}
  },
  "required": ["t_ns", "kind", "detail"]
}"##;

/// `bilate.LoopStats`.
pub const LOOP_STATS: &str = r##"{
  "title": "bilate.LoopStats",
  "description": "Real-time loop statistics over a window (latencies in microseconds)",
  "type": "object",
  "properties": {
    "t_ns": {"type": "integer", "minimum": 0, "description": "End of the window [ns]"},
    "wakeup_latency_us": {"$ref": "#/$defs/percentiles"},
    "loop_duration_us": {"$ref": "#/$defs/percentiles"},
    "overruns": {"type": "integer", "minimum": 0},
    "samples": {"type": "integer", "minimum": 0}
  },
  "required": ["t_ns", "wakeup_latency_us", "loop_duration_us", "overruns", "samples"],
  "$defs": {
    "percentiles": {
      "type": "object",
      "properties": {
        "p50": {"type": ["number", "null"]},
        "p99": {"type": ["number", "null"]},
        "max": {"type": ["number", "null"]}
      },
      "required": ["p50", "p99", "max"]
    }
  }
}"##;

#[cfg(test)]
mod tests {
    use crate::channel::Topic;

    /// Every schema is valid JSON whose `title` is the channel's schema name, and every
    /// required property is declared.
    #[test]
    fn schemas_parse_and_are_titled_by_their_schema_name() {
        for topic in Topic::ALL {
            let v: serde_json::Value = serde_json::from_str(topic.schema_json())
                .unwrap_or_else(|e| panic!("{}: {e}", topic.name()));
            assert_eq!(v["title"], topic.schema_name(), "{}", topic.name());
            assert_eq!(v["type"], "object");
            let props = v["properties"].as_object().expect("properties");
            if let Some(req) = v["required"].as_array() {
                for r in req {
                    assert!(props.contains_key(r.as_str().unwrap()), "{}: {r}", topic.name());
                }
            }
        }
    }
}
