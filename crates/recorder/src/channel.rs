//! The channel table of `docs/recording-spec.md`: every topic, its schema name and its schema
//! (a protobuf `FileDescriptorSet`, or the JSON schema of the legacy JSON encoding). Every file
//! registers all of them up front, so a reader sees the same channel set in every file (an
//! empty channel simply has no messages).

use crate::config::Encoding;
use crate::schema;
use crate::types::Device;

/// Message encoding of every channel (the default encoding).
pub const MESSAGE_ENCODING: &str = "protobuf";
/// Schema encoding of every channel (data: an encoded `google.protobuf.FileDescriptorSet`).
pub const SCHEMA_ENCODING: &str = "protobuf";
/// Message encoding of the legacy JSON files.
pub const JSON_MESSAGE_ENCODING: &str = "json";
/// Schema encoding of the legacy JSON files.
pub const JSON_SCHEMA_ENCODING: &str = "jsonschema";

/// One recorded channel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Topic {
    /// `/master/joints` (`foxglove.JointStates`).
    MasterJoints,
    /// `/slave/joints` (`foxglove.JointStates`).
    SlaveJoints,
    /// `/master/torques` (`bilate.DeviceTorques`).
    MasterTorques,
    /// `/slave/torques` (`bilate.DeviceTorques`).
    SlaveTorques,
    /// `/slave/command` (`bilate.AppliedCommand`).
    SlaveCommand,
    /// `/frames/state` (`bilate.StateFrame`).
    StateFrames,
    /// `/frames/command` (`bilate.CommandFrame`).
    CommandFrames,
    /// `/world` (`bilate.WorldState`).
    World,
    /// `/events` (`bilate.Event`).
    Events,
    /// `/loop_stats` (`bilate.LoopStats`).
    LoopStats,
}

impl Topic {
    /// Every topic, in channel-id order (channel id = index + 1 in every file this crate writes).
    pub const ALL: [Topic; 10] = [
        Topic::MasterJoints,
        Topic::SlaveJoints,
        Topic::MasterTorques,
        Topic::SlaveTorques,
        Topic::SlaveCommand,
        Topic::StateFrames,
        Topic::CommandFrames,
        Topic::World,
        Topic::Events,
        Topic::LoopStats,
    ];

    /// Number of topics.
    pub const COUNT: usize = Self::ALL.len();

    /// Position in [`Topic::ALL`].
    pub fn index(self) -> usize {
        self as usize
    }

    /// The MCAP topic name.
    pub fn name(self) -> &'static str {
        match self {
            Topic::MasterJoints => "/master/joints",
            Topic::SlaveJoints => "/slave/joints",
            Topic::MasterTorques => "/master/torques",
            Topic::SlaveTorques => "/slave/torques",
            Topic::SlaveCommand => "/slave/command",
            Topic::StateFrames => "/frames/state",
            Topic::CommandFrames => "/frames/command",
            Topic::World => "/world",
            Topic::Events => "/events",
            Topic::LoopStats => "/loop_stats",
        }
    }

    /// The schema name (Foxglove's well-known `foxglove.JointStates` for joints).
    pub fn schema_name(self) -> &'static str {
        match self {
            Topic::MasterJoints | Topic::SlaveJoints => "foxglove.JointStates",
            Topic::MasterTorques | Topic::SlaveTorques => "bilate.DeviceTorques",
            Topic::SlaveCommand => "bilate.AppliedCommand",
            Topic::StateFrames => "bilate.StateFrame",
            Topic::CommandFrames => "bilate.CommandFrame",
            Topic::World => "bilate.WorldState",
            Topic::Events => "bilate.Event",
            Topic::LoopStats => "bilate.LoopStats",
        }
    }

    /// (message encoding, schema encoding, schema data) of this topic in `encoding`.
    pub fn schema(self, encoding: Encoding) -> (&'static str, &'static str, &'static [u8]) {
        match encoding {
            Encoding::Protobuf => {
                (MESSAGE_ENCODING, SCHEMA_ENCODING, crate::descriptor::schema_data(self))
            }
            Encoding::Json => {
                (JSON_MESSAGE_ENCODING, JSON_SCHEMA_ENCODING, self.schema_json().as_bytes())
            }
        }
    }

    /// The JSON schema text (encoding `jsonschema`).
    pub fn schema_json(self) -> &'static str {
        match self {
            Topic::MasterJoints | Topic::SlaveJoints => schema::JOINT_STATES,
            Topic::MasterTorques | Topic::SlaveTorques => schema::DEVICE_TORQUES,
            Topic::SlaveCommand => schema::APPLIED_COMMAND,
            Topic::StateFrames => schema::STATE_FRAME,
            Topic::CommandFrames => schema::COMMAND_FRAME,
            Topic::World => schema::WORLD_STATE,
            Topic::Events => schema::EVENT,
            Topic::LoopStats => schema::LOOP_STATS,
        }
    }

    /// Looks a topic up by its MCAP topic name.
    pub fn from_name(name: &str) -> Option<Topic> {
        Self::ALL.into_iter().find(|t| t.name() == name)
    }

    /// The joints topic of a device.
    pub fn joints(device: Device) -> Topic {
        match device {
            Device::Master => Topic::MasterJoints,
            Device::Slave => Topic::SlaveJoints,
        }
    }

    /// The torques topic of a device.
    pub fn torques(device: Device) -> Topic {
        match device {
            Device::Master => Topic::MasterTorques,
            Device::Slave => Topic::SlaveTorques,
        }
    }
}
