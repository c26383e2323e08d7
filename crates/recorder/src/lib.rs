//! MCAP recording for bilate: every 1 ms sample of both devices, the applied commands, the IPC
//! frames, the simulated world, events and loop statistics, as protobuf messages with their
//! `FileDescriptorSet` schemas embedded (`foxglove.JointStates` for joints) in zstd-chunked MCAP
//! files that Python's `mcap` + `mcap-protobuf-support` and Foxglove read. Files of the older
//! JSON encoding are read too. The channel contract is `docs/recording-spec.md`.
//!
//! - Types: [`Record`] over [`DeviceSample`], [`CommandSample`], [`StateFrameRecord`],
//!   [`CommandFrameRecord`], [`WorldSample`], [`EventRecord`], [`LoopStatsRecord`].
//! - Writing: [`McapSink`] (synchronous; rotation by size or duration) and [`Recorder`] +
//!   [`RecordSink`] (the sink on its own thread behind a wait-free SPSC queue, for the 1 kHz
//!   loop).
//! - Reading: [`read_file`] (strict), [`read_file_tolerant`] (cut files: every complete chunk),
//!   [`read_files`] (rotated sets); [`recover`] rewrites a cut file as a valid one.

pub mod channel;
pub mod config;
pub mod decode;
pub mod descriptor;
pub mod encode;
mod from_control;
mod json;
mod mcap_file;
pub mod output;
pub mod packed_world;
pub mod proto;
pub mod proto_decode;
pub mod proto_encode;
pub mod read;
pub mod recover;
pub mod scan;
pub mod schema;
pub mod sink;
pub mod synthetic;
pub mod thread;
pub mod types;

pub use channel::Topic;
pub use config::{ConfigError, Encoding, RecorderConfig, RunMetadata};
/// The `mcap` crate's error, carried inside this crate's error enums.
pub use mcap::McapError;
pub use output::{Opener, file_opener, rotated_path};
pub use packed_world::{PACKED_WORLD_VALUES, PackedWorldSample, WorldLayout};
pub use read::{
    ChannelLog, Inspection, MetadataRecord, ReadError, ReadMode, ReadReport, Recording,
    inspect_file, read_file, read_file_tolerant, read_files,
};
pub use recover::{RecoverError, RecoverReport, recover};
pub use scan::AttachmentData;
pub use sink::{FileSummary, FinishError, McapSink, OpenError, Summary, WriteError};
pub use thread::{
    RecordSink, Recorder, RecorderFailure, RecorderReport, StartError, StopError, WriterStatus,
};
pub use types::{
    BodyPose, CommandFrameRecord, CommandSample, CommandSource, ContactForce, Device, DeviceSample,
    EventKind, EventRecord, LoopStatsRecord, Percentiles, Record, StateFrameRecord, WorldSample,
};
