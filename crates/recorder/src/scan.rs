//! Record-by-record scan of an MCAP stream with the `mcap` crate's streaming (sans-io) linear
//! reader, shared by the strict reader, the tolerant reader and recovery.
//!
//! Chunks are taken whole: a chunk's messages are handed out only after the entire chunk
//! record was read, decompressed and its CRC checked, so a scan of a cut file yields exactly
//! the messages of the chunks that lie completely before the cut. Every length read from the
//! file is bounded (records by the file's size, chunk contents by
//! [`CHUNK_UNCOMPRESSED_LIMIT_BYTES`]), so garbage input ends in an error, not in a huge
//! allocation, a panic or a hang.

use std::borrow::Cow;
use std::io::{self, Read};

use mcap::read::ChannelAccumulator;
use mcap::records::{self, Metadata, Statistics, op};
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
use mcap::{McapError, Message, parse_record};

/// Largest uncompressed chunk a scan accepts [bytes].
pub const CHUNK_UNCOMPRESSED_LIMIT_BYTES: u64 = 256 * 1024 * 1024;
/// Largest single read handed to the reader [bytes].
const MAX_READ_BYTES: usize = 1024 * 1024;
/// Opcode + length prefix of every record [bytes].
const RECORD_PREFIX_BYTES: u64 = 9;

/// An attachment as read.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct AttachmentData {
    /// Attachment name (`scenario.toml`, `config.toml`, …).
    pub name: String,
    /// Media type.
    pub media_type: String,
    /// Log time [ns].
    pub log_time_ns: u64,
    /// Creation time [ns].
    pub create_time_ns: u64,
    /// Contents.
    pub data: Vec<u8>,
}

impl AttachmentData {
    /// The contents as UTF-8 text, if they are.
    pub fn text(&self) -> Option<&str> {
        std::str::from_utf8(&self.data).ok()
    }
}

/// One unit a scan hands out.
pub(crate) enum Item {
    /// A metadata record.
    Metadata(Metadata),
    /// An attachment record (its CRC checked).
    Attachment(AttachmentData),
    /// All messages of one complete, CRC-checked chunk (`in_chunk`), or one message found
    /// outside any chunk.
    Messages { in_chunk: bool, messages: Vec<Message<'static>> },
    /// The statistics record of the summary section.
    Statistics(Statistics),
}

/// Why a scan stopped early.
#[derive(Debug)]
pub(crate) enum ScanError {
    /// Reading the source failed.
    Io(io::Error),
    /// The stream is malformed (or cut) at `offset`.
    Mcap { offset: u64, source: McapError },
    /// Tolerant scans only: a record whose contents no CRC protects — a message
    /// outside any chunk, or a chunk without a CRC. bilate writes neither, so it is damage
    /// (a flipped opcode turns a message index into a "message"): the scan stops there
    /// rather than hand out bytes it cannot check.
    /// (The scan's `good_end` is where it starts.)
    Unchecked { what: &'static str },
}

/// A scan in progress.
pub(crate) struct Scanner<R> {
    src: R,
    reader: LinearReader,
    channels: ChannelAccumulator<'static>,
    /// End of the last complete record [bytes from file start].
    good_end: u64,
    /// Bytes read from the source [bytes].
    bytes_read: u64,
    saw_footer: bool,
    done: bool,
    strict: bool,
}

impl<R: Read> Scanner<R> {
    /// A scan of a stream of `len_bytes` bytes. `strict` checks the data and summary section
    /// CRCs, requires the footer and end magic and nothing after them; otherwise the scan stops
    /// quietly at the end of the data and ignores a missing end.
    pub(crate) fn new(src: R, len_bytes: u64, strict: bool) -> Self {
        let limit = usize::try_from(len_bytes.max(64)).unwrap_or(usize::MAX);
        let mut options =
            LinearReaderOptions::default().with_emit_chunks(true).with_record_length_limit(limit);
        if strict {
            options = options
                .with_validate_data_section_crc(true)
                .with_validate_summary_section_crc(true)
                .with_check_finishes_after_end_magic(true);
        } else {
            options = options.with_skip_end_magic(true);
        }
        Self {
            src,
            reader: LinearReader::new_with_options(options),
            channels: ChannelAccumulator::default(),
            good_end: 0,
            bytes_read: 0,
            saw_footer: false,
            done: false,
            strict,
        }
    }

    /// End of the last complete record [bytes]: everything before it was read successfully.
    pub(crate) fn good_end(&self) -> u64 {
        self.good_end
    }

    /// Bytes read from the source so far [bytes].
    pub(crate) fn bytes_read(&self) -> u64 {
        self.bytes_read
    }

    /// Whether the footer was read (the file is complete).
    pub(crate) fn saw_footer(&self) -> bool {
        self.saw_footer
    }

    /// Every channel seen so far, by id.
    pub(crate) fn channels(&self) -> Vec<std::sync::Arc<mcap::Channel<'static>>> {
        (0..=u16::MAX).filter_map(|id| self.channels.get(id)).collect()
    }

    /// The next unit, `Ok(None)` at the (proper) end.
    pub(crate) fn next_item(&mut self) -> Result<Option<Item>, ScanError> {
        if self.done {
            return Ok(None);
        }
        let Self { src, reader, channels, good_end, bytes_read, saw_footer, done, strict } = self;
        loop {
            let offset = (*good_end).max(mcap::MAGIC.len() as u64);
            let event = match reader.next_event() {
                None => {
                    *done = true;
                    if *saw_footer {
                        *good_end = *bytes_read;
                    }
                    return Ok(None);
                }
                Some(Err(source)) => {
                    *done = true;
                    let at_start = *good_end == 0 && matches!(source, McapError::BadMagic);
                    let offset = if at_start { 0 } else { offset };
                    return Err(ScanError::Mcap { offset, source });
                }
                Some(Ok(event)) => event,
            };
            match event {
                LinearReadEvent::ReadRequest(need) => {
                    let n = need.clamp(1, MAX_READ_BYTES);
                    let buf = reader.insert(n);
                    let got = loop {
                        match src.read(buf) {
                            Ok(got) => break got,
                            Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
                            Err(e) => {
                                *done = true;
                                return Err(ScanError::Io(e));
                            }
                        }
                    };
                    *bytes_read += got as u64;
                    reader.notify_read(got);
                }
                LinearReadEvent::Record { opcode, data } => {
                    let record_end = offset + RECORD_PREFIX_BYTES + data.len() as u64;
                    if !*strict {
                        if let Some(what) = unchecked(opcode, data) {
                            *done = true;
                            return Err(ScanError::Unchecked { what });
                        }
                    }
                    let item = match record_item(opcode, data, channels) {
                        Ok(item) => item,
                        Err(source) => {
                            *done = true;
                            return Err(ScanError::Mcap { offset, source });
                        }
                    };
                    *good_end = record_end;
                    if opcode == op::FOOTER {
                        *saw_footer = true;
                    }
                    if let Some(item) = item {
                        return Ok(Some(item));
                    }
                }
            }
        }
    }
}

/// What makes a top-level record unchecked (see [`ScanError::Unchecked`]), if anything.
fn unchecked(opcode: u8, data: &[u8]) -> Option<&'static str> {
    if opcode == op::MESSAGE {
        return Some("a message outside any chunk");
    }
    if opcode == op::CHUNK {
        // Chunk body: message_start_time u64, message_end_time u64, uncompressed_size u64,
        // uncompressed_crc u32, …; a CRC of 0 means "not computed".
        let crc = data.get(24..28)?;
        if crc == [0, 0, 0, 0] {
            return Some("a chunk without a CRC");
        }
    }
    None
}

/// Interprets one top-level record; `Ok(None)` for records that carry nothing to hand out.
fn record_item(
    opcode: u8,
    data: &[u8],
    channels: &mut ChannelAccumulator<'static>,
) -> Result<Option<Item>, McapError> {
    if opcode == op::ATTACHMENT && !attachment_body_is_sane(data) {
        return Err(McapError::BadAttachmentLength {
            header: data.len() as u64,
            available: data.len() as u64,
        });
    }
    if opcode == op::CHUNK {
        return read_chunk(data, channels)
            .map(|messages| Some(Item::Messages { in_chunk: true, messages }));
    }
    Ok(match parse_record(opcode, data)? {
        records::Record::Schema { header, data } => {
            channels.add_schema_from_slice(header, &data)?;
            None
        }
        records::Record::Channel(c) => {
            channels.add_channel(c)?;
            None
        }
        records::Record::Message { header, data } => Some(Item::Messages {
            in_chunk: false,
            messages: vec![message(channels, header, &data)?],
        }),
        records::Record::Metadata(m) => Some(Item::Metadata(m)),
        records::Record::Attachment { header, data, .. } => {
            Some(Item::Attachment(AttachmentData {
                name: header.name,
                media_type: header.media_type,
                log_time_ns: header.log_time,
                create_time_ns: header.create_time,
                data: data.into_owned(),
            }))
        }
        records::Record::Statistics(s) => Some(Item::Statistics(s)),
        _ => None,
    })
}

fn message(
    channels: &ChannelAccumulator<'static>,
    header: records::MessageHeader,
    data: &[u8],
) -> Result<Message<'static>, McapError> {
    let channel = channels
        .get(header.channel_id)
        .ok_or(McapError::UnknownChannel(header.sequence, header.channel_id))?;
    Ok(Message {
        channel,
        sequence: header.sequence,
        log_time: header.log_time,
        publish_time: header.publish_time,
        data: Cow::Owned(data.to_vec()),
    })
}

/// Decompresses one whole chunk record (body `data`), checks its CRC before looking at any
/// record inside, and returns its messages. Schemas and channels inside are registered.
fn read_chunk(
    data: &[u8],
    channels: &mut ChannelAccumulator<'static>,
) -> Result<Vec<Message<'static>>, McapError> {
    let records::Record::Chunk { header, .. } = parse_record(op::CHUNK, data)? else {
        unreachable!("parse_record(CHUNK) yields a chunk");
    };
    if header.uncompressed_size > CHUNK_UNCOMPRESSED_LIMIT_BYTES {
        return Err(McapError::ChunkTooLarge(header.uncompressed_size));
    }
    let limit = CHUNK_UNCOMPRESSED_LIMIT_BYTES as usize;
    let mut inner = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_skip_start_magic(true)
            .with_skip_end_magic(true)
            .with_prevalidate_chunk_crcs(true)
            .with_record_length_limit(limit),
    );
    let mut prefix = [0u8; RECORD_PREFIX_BYTES as usize];
    prefix[0] = op::CHUNK;
    prefix[1..].copy_from_slice(&(data.len() as u64).to_le_bytes());
    let mut src = (&prefix[..]).chain(data);
    let mut messages = Vec::new();
    while let Some(event) = inner.next_event() {
        match event? {
            LinearReadEvent::ReadRequest(need) => {
                let buf = inner.insert(need.clamp(1, MAX_READ_BYTES));
                let got = src.read(buf)?;
                inner.notify_read(got);
            }
            LinearReadEvent::Record { opcode, data } => match parse_record(opcode, data)? {
                records::Record::Schema { header, data } => {
                    channels.add_schema_from_slice(header, &data)?;
                }
                records::Record::Channel(c) => channels.add_channel(c)?,
                records::Record::Message { header, data } => {
                    messages.push(message(channels, header, &data)?);
                }
                _ => {}
            },
        }
    }
    Ok(messages)
}

/// Whether an attachment record body is long enough for the slicing `parse_record` does
/// (header, data length, CRC), so a corrupt one is an error rather than a panic.
fn attachment_body_is_sane(body: &[u8]) -> bool {
    let u32_at = |at: usize| -> Option<usize> {
        let b = body.get(at..at.checked_add(4)?)?;
        Some(u32::from_le_bytes(b.try_into().ok()?) as usize)
    };
    let check = || -> Option<bool> {
        let mut at: usize = 16; // log_time, create_time
        at = at.checked_add(4)?.checked_add(u32_at(at)?)?; // name
        at = at.checked_add(4)?.checked_add(u32_at(at)?)?; // media_type
        at = at.checked_add(8)?; // data length
        Some(body.len() >= at.checked_add(4)?)
    };
    check().unwrap_or(false)
}
