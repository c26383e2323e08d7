//! What a sink reports: the summary of each file and of the whole recording, and one error
//! enum per operation (open, write, finish).

use std::collections::BTreeMap;
use std::path::PathBuf;

use mcap::McapError;
use serde::Serialize;
use thiserror::Error;

use crate::channel::Topic;
use crate::config::ConfigError;

/// What one written file holds.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct FileSummary {
    /// The file.
    pub path: PathBuf,
    /// Bytes handed to the output [bytes].
    pub bytes: u64,
    /// Messages handed to the MCAP writer for this file.
    pub messages: u64,
    /// Whether the file was closed with its summary section and footer. `false` after a write
    /// failure: the file then holds every chunk completed before it; read it with
    /// [`crate::read_file_tolerant`] or [`crate::recover`] it.
    pub complete: bool,
}

/// What a sink wrote over its life (all files of a rotated recording).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Default)]
pub struct Summary {
    /// Files in write order.
    pub files: Vec<FileSummary>,
    /// Messages per topic name, all files together (every topic listed, zero or not).
    pub messages_per_topic: BTreeMap<&'static str, u64>,
    /// Messages, all files together.
    pub messages: u64,
    /// Records accepted by [`McapSink::write`] (a device sample is one record, two messages).
    pub records: u64,
    /// Bytes, all files together [bytes].
    pub bytes: u64,
}

impl Summary {
    /// Messages written on `topic`.
    pub fn messages_on(&self, topic: Topic) -> u64 {
        self.messages_per_topic.get(topic.name()).copied().unwrap_or(0)
    }
}

/// Why a sink could not open (or, when rotating, open the next) file.
#[derive(Debug, Error)]
pub enum OpenError {
    /// The configuration or the run metadata is invalid.
    #[error("invalid recorder configuration: {0}")]
    Config(#[from] ConfigError),
    /// The opener could not create the file.
    #[error("{}: cannot create: {source}", path.display())]
    Create {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// Writing the header, metadata, attachments or channels failed.
    #[error("{}: cannot write the file header: {source}", path.display())]
    Header {
        /// The file.
        path: PathBuf,
        /// The MCAP (usually I/O) error.
        source: McapError,
    },
}

/// Why [`McapSink::write`] failed. After any write error the sink is failed for good: later
/// writes return [`WriteError::AlreadyFailed`], nothing more reaches the file.
#[derive(Debug, Error)]
pub enum WriteError {
    /// Writing a message failed (e.g. ENOSPC while a chunk was flushed).
    #[error("{}: write failed: {source}", path.display())]
    Mcap {
        /// The file.
        path: PathBuf,
        /// The MCAP error; I/O errors are `McapError::Io`.
        source: McapError,
    },
    /// Closing the current file for rotation failed.
    #[error("{}: closing for rotation failed: {source}", path.display())]
    RotateClose {
        /// The file being closed.
        path: PathBuf,
        /// The MCAP error.
        source: McapError,
    },
    /// Opening the next rotated file failed.
    #[error("rotation failed: {0}")]
    RotateOpen(#[source] Box<OpenError>),
    /// An earlier write failed.
    #[error("{}: an earlier write failed ({cause}); nothing more is written", path.display())]
    AlreadyFailed {
        /// The file that failed.
        path: PathBuf,
        /// The first error, as text.
        cause: String,
    },
}

/// Why [`McapSink::finish`] failed. Each variant carries the summary of what was written;
/// files before the failing one are complete.
#[derive(Debug, Error)]
pub enum FinishError {
    /// Writing the summary section failed.
    #[error("{}: writing the summary section failed: {source}", path.display())]
    Summary {
        /// The file.
        path: PathBuf,
        /// The MCAP error.
        source: McapError,
        /// What was written.
        partial: Box<Summary>,
    },
    /// Flushing the output failed.
    #[error("{}: flushing failed: {source}", path.display())]
    Flush {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
        /// What was written.
        partial: Box<Summary>,
    },
    /// An earlier write failed; the last file has no summary section.
    #[error("{}: an earlier write failed ({cause}); the file has no summary, recover it", path.display())]
    EarlierWriteFailed {
        /// The file.
        path: PathBuf,
        /// The first error, as text.
        cause: String,
        /// What was written.
        partial: Box<Summary>,
    },
}

impl FinishError {
    /// The summary of what was written despite the error.
    pub fn partial_summary(&self) -> &Summary {
        match self {
            FinishError::Summary { partial, .. }
            | FinishError::Flush { partial, .. }
            | FinishError::EarlierWriteFailed { partial, .. } => partial,
        }
    }
}
