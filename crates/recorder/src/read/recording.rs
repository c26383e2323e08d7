//! What a read returns: the typed samples of a recording ([`Recording`]), per-topic
//! bookkeeping and how far the read got.

use std::collections::BTreeMap;
use std::path::PathBuf;

use crate::config::RunMetadata;
use crate::scan::AttachmentData;
use crate::types::{
    CommandFrameRecord, CommandSample, Device, DeviceSample, EventRecord, LoopStatsRecord,
    StateFrameRecord, WorldSample,
};

/// How far a read got in one file.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct ReadReport {
    /// The file.
    pub path: PathBuf,
    /// File size [bytes].
    pub file_bytes: u64,
    /// Whether the file was read to its footer and end magic.
    pub complete: bool,
    /// End of the last complete record [bytes]; everything before it was used.
    pub good_end: u64,
    /// Bytes read from the file [bytes].
    pub bytes_read: u64,
    /// Where the tolerant reader stopped (start of the first record it could not use, or the
    /// end of a file that ends without a footer); `None` exactly when `complete`.
    pub truncated_at: Option<u64>,
    /// Why it stopped there.
    pub stop_cause: Option<String>,
    /// Complete chunks read.
    pub chunks: u64,
    /// Messages read.
    pub messages: u64,
}

/// Per-topic bookkeeping of every message read.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct ChannelLog {
    /// Schema name (`foxglove.JointStates`, `bilate.Event`, …).
    pub schema_name: String,
    /// Message encoding (`protobuf`, or `json` in files written before it).
    pub message_encoding: String,
    /// Log time of every message, in file order [ns].
    pub log_times_ns: Vec<u64>,
    /// Sequence number of every message, in file order.
    pub sequences: Vec<u32>,
}

/// A metadata record as read.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MetadataRecord {
    /// Record name (`bilate.run`).
    pub name: String,
    /// Entries.
    pub entries: BTreeMap<String, String>,
}

/// Everything read from one file or a rotated set, typed per channel, in file order.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Recording {
    /// One report per file read.
    pub reports: Vec<ReadReport>,
    /// Metadata records (every file's, in order).
    pub metadata: Vec<MetadataRecord>,
    /// Attachments (every file's, in order).
    pub attachments: Vec<AttachmentData>,
    /// The run description: the first `bilate.run` record with the first `scenario.toml` and
    /// `config.toml` attachments (empty text if an attachment is missing).
    pub run: Option<RunMetadata>,
    /// Master samples (`/master/joints` joined with `/master/torques` by t_ns).
    pub master: Vec<DeviceSample>,
    /// Slave samples (`/slave/joints` joined with `/slave/torques` by t_ns).
    pub slave: Vec<DeviceSample>,
    /// `/slave/command`.
    pub commands: Vec<CommandSample>,
    /// `/frames/state`.
    pub state_frames: Vec<StateFrameRecord>,
    /// `/frames/command`.
    pub command_frames: Vec<CommandFrameRecord>,
    /// `/world`.
    pub world: Vec<WorldSample>,
    /// `/events`.
    pub events: Vec<EventRecord>,
    /// `/loop_stats`.
    pub loop_stats: Vec<LoopStatsRecord>,
    /// Every topic seen (including ones this version does not decode), by topic name.
    pub channels: BTreeMap<String, ChannelLog>,
    /// Joints or torques messages whose other half was missing (only at a cut, normally 0).
    pub unpaired_device_messages: u64,
}

impl Recording {
    /// Samples of one device.
    pub fn device(&self, device: Device) -> &[DeviceSample] {
        match device {
            Device::Master => &self.master,
            Device::Slave => &self.slave,
        }
    }

    /// An attachment by name (the first one).
    pub fn attachment(&self, name: &str) -> Option<&AttachmentData> {
        self.attachments.iter().find(|a| a.name == name)
    }

    /// Messages read on a topic.
    pub fn message_count(&self, topic: &str) -> usize {
        self.channels.get(topic).map(|c| c.log_times_ns.len()).unwrap_or(0)
    }

    /// Messages read, all topics.
    pub fn total_messages(&self) -> u64 {
        self.channels.values().map(|c| c.log_times_ns.len() as u64).sum()
    }
}
