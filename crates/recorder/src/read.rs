//! Reading recordings back into typed samples: [`read_file`] (strict: a complete, CRC-valid
//! file), [`read_file_tolerant`] (a file cut off by a crash: every complete chunk) and
//! [`read_files`] (a rotated set).

use std::collections::{BTreeMap, VecDeque};
use std::fs::File;
use std::io::BufReader;
use std::path::{Path, PathBuf};

use mcap::{McapError, Message};
use thiserror::Error;

use crate::channel::Topic;
use crate::config::{CONFIG_ATTACHMENT, RUN_METADATA_NAME, RunMetadata, SCENARIO_ATTACHMENT};
use crate::decode::{self, DecodeError, Decoded, JointsHalf, TorquesHalf};
use crate::scan::{AttachmentData, Item, ScanError, Scanner};
use crate::types::{Device, DeviceSample};
use regular_file::OpenRegularError;

mod recording;
pub use recording::{ChannelLog, MetadataRecord, ReadReport, Recording};

/// Why a recording could not be read.
#[derive(Debug, Error)]
pub enum ReadError {
    /// The file could not be opened or read.
    #[error("{}: cannot read: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The path is a FIFO, socket, device or directory (refused before opening it).
    #[error("{}: not a recording: {what}", path.display())]
    NotRegular {
        /// The file.
        path: PathBuf,
        /// What it is instead ("a FIFO", …).
        what: &'static str,
    },
    /// The file does not start with the MCAP magic.
    #[error("{}: not an MCAP file (bad magic)", path.display())]
    NotMcap {
        /// The file.
        path: PathBuf,
    },
    /// The file ends before its footer and end magic (strict reading only).
    #[error("{}: truncated at byte {offset} (no footer/end magic); read it tolerantly or recover it", path.display())]
    Truncated {
        /// Where the readable data ends [bytes]: the file size when the end magic is missing,
        /// else the end of the last complete record.
        offset: u64,
        /// The file.
        path: PathBuf,
    },
    /// A record is malformed or fails its CRC.
    #[error("{}: corrupt at byte {offset}: {source}", path.display())]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// Start of the bad record [bytes].
        offset: u64,
        /// What the MCAP reader found.
        source: McapError,
    },
    /// The statistics record disagrees with the messages found (strict reading only).
    #[error("{}: statistics say {expected} messages, the file holds {found}", path.display())]
    CountMismatch {
        /// The file.
        path: PathBuf,
        /// Messages the statistics record claims.
        expected: u64,
        /// Messages read.
        found: u64,
    },
    /// A message body does not match its schema.
    #[error("{}: message {sequence} on {topic}: {source}", path.display())]
    Decode {
        /// The file.
        path: PathBuf,
        /// The topic.
        topic: String,
        /// The message's sequence number.
        sequence: u32,
        /// What was wrong.
        source: DecodeError,
    },
}

/// Reads a complete recording: magic, every chunk (CRC-checked), summary section (CRC-checked),
/// footer and end magic, statistics matching the messages found. Anything else is an error.
pub fn read_file(path: impl AsRef<Path>) -> Result<Recording, ReadError> {
    let mut b = Builder::default();
    b.read(path.as_ref(), true)?;
    Ok(b.finish())
}

/// Reads a rotated set (or any list of files) strictly, concatenated in the given order.
pub fn read_files<P: AsRef<Path>>(paths: &[P]) -> Result<Recording, ReadError> {
    let mut b = Builder::default();
    for p in paths {
        b.read(p.as_ref(), true)?;
    }
    Ok(b.finish())
}

/// Reads what a cut or damaged file still holds: records up to the first one that is
/// incomplete or corrupt, and of the chunks exactly those that are complete and CRC-valid.
/// Stops there without error; [`ReadReport::truncated_at`] says where and why. Errors only when
/// the file cannot be read, is not MCAP, or a surviving message does not decode.
pub fn read_file_tolerant(path: impl AsRef<Path>) -> Result<Recording, ReadError> {
    let mut b = Builder::default();
    b.read(path.as_ref(), false)?;
    Ok(b.finish())
}

/// Strict reading fails fast on a file that does not end with the MCAP magic (a cut file),
/// without scanning it first.
fn check_end_magic(path: &Path) -> Result<(), ReadError> {
    use std::io::{Read, Seek, SeekFrom};
    let io = |source| ReadError::Io { path: path.to_path_buf(), source };
    let mut f = open_input(path)?;
    let len = f.metadata().map_err(io)?.len();
    let magic = mcap::MAGIC.len() as u64;
    if len < 2 * magic {
        // Too short for start and end magic; let the scan say precisely what is wrong.
        return Ok(());
    }
    let mut tail = [0u8; 8];
    f.seek(SeekFrom::End(-(magic as i64))).map_err(io)?;
    f.read_exact(&mut tail).map_err(io)?;
    if tail[..] == *mcap::MAGIC {
        return Ok(());
    }
    let mut head = [0u8; 8];
    f.seek(SeekFrom::Start(0)).map_err(io)?;
    f.read_exact(&mut head).map_err(io)?;
    if head[..] != *mcap::MAGIC {
        return Err(ReadError::NotMcap { path: path.to_path_buf() });
    }
    Err(ReadError::Truncated { path: path.to_path_buf(), offset: len })
}

/// How strictly to read.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReadMode {
    /// A complete, CRC-valid file or an error (as [`read_file`]).
    Strict,
    /// Whatever survives (as [`read_file_tolerant`]).
    Tolerant,
}

/// A structure-only pass over a file (no JSON decoding): what [`inspect_file`] returns.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Inspection {
    /// How far the read got.
    pub report: ReadReport,
    /// Every topic with its message log times and sequences.
    pub channels: BTreeMap<String, ChannelLog>,
    /// Metadata records.
    pub metadata: Vec<MetadataRecord>,
    /// Attachments.
    pub attachments: Vec<AttachmentData>,
}

impl Inspection {
    /// Messages read, all topics.
    pub fn total_messages(&self) -> u64 {
        self.report.messages
    }
}

/// Checks a file's structure (chunk decompression and CRCs; in strict mode also the data and
/// summary CRCs, footer, end magic and statistics) and counts its messages per topic, without
/// decoding message bodies: a fast `verify`.
pub fn inspect_file(path: impl AsRef<Path>, mode: ReadMode) -> Result<Inspection, ReadError> {
    let mut b = Builder { skip_decode: true, ..Default::default() };
    b.read(path.as_ref(), mode == ReadMode::Strict)?;
    let rec = b.finish();
    Ok(Inspection {
        report: rec.reports.into_iter().next().unwrap_or_default(),
        channels: rec.channels,
        metadata: rec.metadata,
        attachments: rec.attachments,
    })
}

/// Opens a scan of `path`.
pub(crate) fn open_scan(
    path: &Path,
    strict: bool,
) -> Result<(Scanner<BufReader<File>>, u64), ReadError> {
    let io = |source| ReadError::Io { path: path.to_path_buf(), source };
    let file = open_input(path)?;
    let len = file.metadata().map_err(io)?.len();
    Ok((Scanner::new(BufReader::with_capacity(256 * 1024, file), len, strict), len))
}

/// Opens a recording if it is a regular file (a FIFO, socket, device or directory is refused
/// without blocking).
fn open_input(path: &Path) -> Result<File, ReadError> {
    regular_file::open_regular(path).map_err(|e| match e {
        OpenRegularError::Io(source) => ReadError::Io { path: path.to_path_buf(), source },
        OpenRegularError::NotRegular(what) => {
            ReadError::NotRegular { path: path.to_path_buf(), what }
        }
    })
}

/// Maps a scan error to a read error; `Ok(cause)` when the tolerant reader just stops there.
pub(crate) fn classify(path: &Path, err: ScanError, strict: bool) -> Result<String, ReadError> {
    match err {
        ScanError::Io(source) => Err(ReadError::Io { path: path.to_path_buf(), source }),
        ScanError::Mcap { offset: 0, source: McapError::BadMagic } => {
            Err(ReadError::NotMcap { path: path.to_path_buf() })
        }
        ScanError::Mcap { offset, source } if strict => Err(match source {
            McapError::UnexpectedEof => ReadError::Truncated { path: path.to_path_buf(), offset },
            source => ReadError::Corrupt { path: path.to_path_buf(), offset, source },
        }),
        ScanError::Mcap { source, .. } => Ok(source.to_string()),
        ScanError::Unchecked { what } => Ok(format!("{what} (no CRC protects it)")),
    }
}

/// Accumulates typed samples from one or more files.
#[derive(Default)]
struct Builder {
    /// Skip JSON decoding (structure and counts only).
    skip_decode: bool,
    rec: Recording,
    run_map: Option<BTreeMap<String, String>>,
    pending_joints: [VecDeque<JointsHalf>; 2],
    pending_torques: [VecDeque<TorquesHalf>; 2],
}

impl Builder {
    fn read(&mut self, path: &Path, strict: bool) -> Result<(), ReadError> {
        if strict {
            check_end_magic(path)?;
        }
        let (mut scan, len) = open_scan(path, strict)?;
        let mut report =
            ReadReport { path: path.to_path_buf(), file_bytes: len, ..Default::default() };
        let mut stats_count = None;
        loop {
            match scan.next_item() {
                Ok(None) => break,
                Ok(Some(Item::Metadata(m))) => {
                    if m.name == RUN_METADATA_NAME && self.run_map.is_none() {
                        self.run_map = Some(m.metadata.clone());
                    }
                    self.rec.metadata.push(MetadataRecord { name: m.name, entries: m.metadata });
                }
                Ok(Some(Item::Attachment(a))) => self.rec.attachments.push(a),
                Ok(Some(Item::Statistics(s))) => stats_count = Some(s.message_count),
                Ok(Some(Item::Messages { in_chunk, messages })) => {
                    report.chunks += u64::from(in_chunk);
                    report.messages += messages.len() as u64;
                    for m in &messages {
                        self.message(path, m)?;
                    }
                }
                Err(e) => {
                    let cause = classify(path, e, strict)?;
                    report.truncated_at = Some(scan.good_end().max(mcap::MAGIC.len() as u64));
                    report.stop_cause = Some(cause);
                    break;
                }
            }
        }
        report.complete = scan.saw_footer();
        report.good_end = scan.good_end();
        if !report.complete && report.truncated_at.is_none() {
            report.truncated_at = Some(report.good_end.max(mcap::MAGIC.len() as u64));
            report.stop_cause = Some("file ends without a footer".into());
        }
        report.bytes_read = scan.bytes_read();
        if strict {
            if let Some(expected) = stats_count {
                if expected != report.messages {
                    return Err(ReadError::CountMismatch {
                        path: path.to_path_buf(),
                        expected,
                        found: report.messages,
                    });
                }
            }
        }
        self.rec.reports.push(report);
        Ok(())
    }

    fn message(&mut self, path: &Path, m: &Message<'static>) -> Result<(), ReadError> {
        if !self.rec.channels.contains_key(&m.channel.topic) {
            self.rec.channels.insert(m.channel.topic.clone(), ChannelLog::default());
        }
        let log = self.rec.channels.get_mut(&m.channel.topic).expect("inserted above");
        if log.log_times_ns.is_empty() {
            log.schema_name = m.channel.schema.as_ref().map(|s| s.name.clone()).unwrap_or_default();
            log.message_encoding = m.channel.message_encoding.clone();
        }
        log.log_times_ns.push(m.log_time);
        log.sequences.push(m.sequence);
        let Some(topic) = Topic::from_name(&m.channel.topic) else {
            return Ok(());
        };
        if self.skip_decode {
            return Ok(());
        }
        let decoded =
            decode::decode(&m.channel.message_encoding, topic, &m.data).map_err(|source| {
                ReadError::Decode {
                    path: path.to_path_buf(),
                    topic: m.channel.topic.clone(),
                    sequence: m.sequence,
                    source,
                }
            })?;
        match decoded {
            Decoded::Joints(j) => {
                self.pending_joints[j.device as usize].push_back(j);
                self.pair(j.device);
            }
            Decoded::Torques(t) => {
                self.pending_torques[t.device as usize].push_back(t);
                self.pair(t.device);
            }
            Decoded::Command(c) => self.rec.commands.push(c),
            Decoded::StateFrame(f) => self.rec.state_frames.push(f),
            Decoded::CommandFrame(f) => self.rec.command_frames.push(f),
            Decoded::World(w) => self.rec.world.push(w),
            Decoded::Event(e) => self.rec.events.push(e),
            Decoded::LoopStats(l) => self.rec.loop_stats.push(l),
        }
        Ok(())
    }

    /// Joins the joints and torques halves of a device's samples by t_ns, in order; a half
    /// whose partner never comes is counted in `unpaired_device_messages`.
    fn pair(&mut self, device: Device) {
        let d = device as usize;
        while let (Some(j), Some(t)) =
            (self.pending_joints[d].front().copied(), self.pending_torques[d].front().copied())
        {
            if j.t_ns == t.t_ns {
                self.pending_joints[d].pop_front();
                self.pending_torques[d].pop_front();
                let sample = DeviceSample {
                    t_ns: t.t_ns,
                    device,
                    theta: j.theta,
                    dtheta: j.dtheta,
                    tau_res: t.tau_res,
                    tau_ref: t.tau_ref,
                    tau_dis: t.tau_dis,
                    tau_motor: t.tau_motor,
                };
                match device {
                    Device::Master => self.rec.master.push(sample),
                    Device::Slave => self.rec.slave.push(sample),
                }
            } else if j.t_ns < t.t_ns {
                self.pending_joints[d].pop_front();
                self.rec.unpaired_device_messages += 1;
            } else {
                self.pending_torques[d].pop_front();
                self.rec.unpaired_device_messages += 1;
            }
        }
    }

    fn finish(mut self) -> Recording {
        for d in 0..2 {
            self.rec.unpaired_device_messages +=
                (self.pending_joints[d].len() + self.pending_torques[d].len()) as u64;
        }
        if let Some(map) = &self.run_map {
            let text = |name: &str| {
                self.rec
                    .attachment(name)
                    .map(|a| String::from_utf8_lossy(&a.data).into_owned())
                    .unwrap_or_default()
            };
            self.rec.run =
                RunMetadata::from_parts(map, text(SCENARIO_ATTACHMENT), text(CONFIG_ATTACHMENT));
        }
        self.rec
    }
}
