//! [`McapFile`]: the MCAP records of one recording file, written by us (issue 17).
//!
//! The `mcap` crate's writer feeds each message to zstd's streaming API in about seven small
//! writes (opcode, length, each header field, body), so at 6 messages per ms its per-call
//! overhead cost as much as the compression itself (BENCHMARKS.md, "Recording"). Here each
//! chunk's records are appended to one pre-sized buffer and compressed with one zstd call
//! when the chunk is full; the chunk record then reaches the output in one `write_all`, so a
//! file only ever ends on a record boundary or inside the chunk being written.
//!
//! The layout is the MCAP specification's (<https://mcap.dev/spec>), as the `mcap` crate
//! writes it with `disable_seeking` and no message indexes: magic, header, then (unchunked)
//! metadata, attachments, schemas and channels, then chunks, data end, and a summary section
//! (schemas, channels, statistics, chunk, attachment and metadata indexes, summary offsets)
//! with its footer and CRCs. Reading stays the `mcap` crate's (an official reader reads every
//! file in the tests).

use std::collections::BTreeMap;
use std::io::{self, Write};

use fields::{Fields, len_u32, record};

mod fields;
mod summary;

/// The file's first and last eight bytes.
const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

/// Record opcodes (MCAP specification).
mod op {
    pub const HEADER: u8 = 0x01;
    pub const FOOTER: u8 = 0x02;
    pub const SCHEMA: u8 = 0x03;
    pub const CHANNEL: u8 = 0x04;
    pub const MESSAGE: u8 = 0x05;
    pub const CHUNK: u8 = 0x06;
    pub const CHUNK_INDEX: u8 = 0x08;
    pub const ATTACHMENT: u8 = 0x09;
    pub const ATTACHMENT_INDEX: u8 = 0x0A;
    pub const STATISTICS: u8 = 0x0B;
    pub const METADATA: u8 = 0x0C;
    pub const METADATA_INDEX: u8 = 0x0D;
    pub const SUMMARY_OFFSET: u8 = 0x0E;
    pub const DATA_END: u8 = 0x0F;
}

/// Opcode, length prefix and fixed message header fields: the bytes a message record adds to
/// its body.
const MESSAGE_OVERHEAD: usize = 1 + 8 + 2 + 4 + 8 + 8;

/// How chunks are cut and compressed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct ChunkOptions {
    /// Uncompressed bytes after which a chunk is closed [bytes].
    pub chunk_size_bytes: u64,
    /// zstd compression of every chunk (`false`: chunks stored uncompressed).
    pub compress: bool,
    /// zstd level.
    pub zstd_level: i32,
}

struct SchemaRecord {
    id: u16,
    name: String,
    encoding: String,
    data: Vec<u8>,
}

struct ChannelRecord {
    id: u16,
    schema_id: u16,
    topic: String,
    message_encoding: String,
}

/// A chunk index entry (the summary lists one per chunk).
struct ChunkIndex {
    start_ns: u64,
    end_ns: u64,
    offset: u64,
    length: u64,
    compressed_bytes: u64,
    uncompressed_bytes: u64,
}

struct AttachmentIndex {
    offset: u64,
    length: u64,
    data_bytes: u64,
    name: String,
    media_type: String,
}

struct MetadataIndex {
    offset: u64,
    length: u64,
    name: String,
}

/// One MCAP file being written to `W`. Metadata, attachments, schemas and channels go before
/// the first message; messages go into chunks; [`finish`](Self::finish) writes the summary
/// and footer. [`into_inner`](Self::into_inner) hands the output back without them (the
/// chunk in progress is lost, every completed record stays).
pub(crate) struct McapFile<W: Write> {
    out: W,
    /// Bytes accepted by `out`: the offset of the next record.
    position: u64,
    /// CRC-32 of the data section so far (magic included, as the `mcap` crate computes it).
    data_crc: crc32fast::Hasher,
    options: ChunkOptions,
    compressor: Option<zstd::bulk::Compressor<'static>>,
    /// The chunk in progress: its records, uncompressed.
    chunk: Vec<u8>,
    chunk_bounds_ns: Option<(u64, u64)>,
    /// Scratch for small records and the chunk record (reused).
    scratch: Vec<u8>,
    /// The chunk's compressed records (reused).
    compressed: Vec<u8>,
    schemas: Vec<SchemaRecord>,
    channels: Vec<ChannelRecord>,
    chunk_indexes: Vec<ChunkIndex>,
    attachment_indexes: Vec<AttachmentIndex>,
    metadata_indexes: Vec<MetadataIndex>,
    /// Messages written per channel, indexed by channel id (ids are dense from 0).
    messages_per_channel: Vec<u64>,
    bounds_ns: Option<(u64, u64)>,
}

impl<W: Write> McapFile<W> {
    /// Writes the magic and the header record (profile "", library `library`).
    pub(crate) fn create(out: W, options: ChunkOptions, library: &str) -> io::Result<Self> {
        let compressor = if options.compress {
            Some(zstd::bulk::Compressor::new(options.zstd_level)?)
        } else {
            None
        };
        let chunk_bytes = usize::try_from(options.chunk_size_bytes).unwrap_or(usize::MAX);
        let mut file = Self {
            out,
            position: 0,
            data_crc: crc32fast::Hasher::new(),
            options,
            compressor,
            // A chunk closes once it reaches its size, so it holds at most one message more.
            chunk: Vec::with_capacity(chunk_bytes.saturating_add(64 * 1024).min(1 << 26)),
            chunk_bounds_ns: None,
            scratch: Vec::new(),
            compressed: Vec::new(),
            schemas: Vec::new(),
            channels: Vec::new(),
            chunk_indexes: Vec::new(),
            attachment_indexes: Vec::new(),
            metadata_indexes: Vec::new(),
            messages_per_channel: Vec::new(),
            bounds_ns: None,
        };
        let mut buf = MAGIC.to_vec();
        record(&mut buf, op::HEADER, |b| {
            b.string("");
            b.string(library);
        });
        file.write_data(&buf)?;
        Ok(file)
    }

    /// Bytes handed to the output so far.
    #[cfg(test)]
    pub(crate) fn position(&self) -> u64 {
        self.position
    }

    /// A metadata record (indexed in the summary).
    pub(crate) fn write_metadata(
        &mut self,
        name: &str,
        metadata: &BTreeMap<String, String>,
    ) -> io::Result<()> {
        let (offset, length) = self.write_scratch(|buf| {
            record(buf, op::METADATA, |b| {
                b.string(name);
                b.string_map(metadata);
            });
        })?;
        self.metadata_indexes.push(MetadataIndex { offset, length, name: name.to_owned() });
        Ok(())
    }

    /// An attachment record with its CRC (indexed in the summary); log and create time 0.
    pub(crate) fn attach(&mut self, name: &str, media_type: &str, data: &[u8]) -> io::Result<()> {
        let (offset, length) = self.write_scratch(|buf| {
            record(buf, op::ATTACHMENT, |b| {
                let fields_at = b.len();
                b.u64(0);
                b.u64(0);
                b.string(name);
                b.string(media_type);
                b.u64(data.len() as u64);
                b.extend_from_slice(data);
                let crc = crc32fast::hash(&b[fields_at..]);
                b.u32(crc);
            });
        })?;
        self.attachment_indexes.push(AttachmentIndex {
            offset,
            length,
            data_bytes: data.len() as u64,
            name: name.to_owned(),
            media_type: media_type.to_owned(),
        });
        Ok(())
    }

    /// A schema record; returns its id (from 1: 0 means "no schema").
    pub(crate) fn add_schema(
        &mut self,
        name: &str,
        encoding: &str,
        data: &[u8],
    ) -> io::Result<u16> {
        let id = u16::try_from(self.schemas.len() + 1).expect("fewer than 65 535 schemas");
        let schema = SchemaRecord {
            id,
            name: name.to_owned(),
            encoding: encoding.to_owned(),
            data: data.to_vec(),
        };
        let mut buf = Vec::new();
        schema_record(&mut buf, &schema);
        self.write_data(&buf)?;
        self.schemas.push(schema);
        Ok(id)
    }

    /// A channel record without metadata; returns its id (from 0).
    pub(crate) fn add_channel(
        &mut self,
        schema_id: u16,
        topic: &str,
        message_encoding: &str,
    ) -> io::Result<u16> {
        let id = u16::try_from(self.channels.len()).expect("fewer than 65 536 channels");
        let channel = ChannelRecord {
            id,
            schema_id,
            topic: topic.to_owned(),
            message_encoding: message_encoding.to_owned(),
        };
        let mut buf = Vec::new();
        channel_record(&mut buf, &channel);
        self.write_data(&buf)?;
        self.channels.push(channel);
        self.messages_per_channel.push(0);
        Ok(id)
    }

    /// Appends a message to the chunk in progress; closes the chunk (compress, write) once it
    /// reaches [`ChunkOptions::chunk_size_bytes`].
    pub(crate) fn write_message(
        &mut self,
        channel_id: u16,
        sequence: u32,
        log_time_ns: u64,
        publish_time_ns: u64,
        body: &[u8],
    ) -> io::Result<()> {
        let c = &mut self.chunk;
        c.u8(op::MESSAGE);
        c.u64((MESSAGE_OVERHEAD - 9 + body.len()) as u64);
        c.u16(channel_id);
        c.u32(sequence);
        c.u64(log_time_ns);
        c.u64(publish_time_ns);
        c.extend_from_slice(body);
        self.chunk_bounds_ns = Some(match self.chunk_bounds_ns {
            None => (log_time_ns, log_time_ns),
            Some((a, b)) => (a.min(log_time_ns), b.max(log_time_ns)),
        });
        if let Some(count) = self.messages_per_channel.get_mut(usize::from(channel_id)) {
            *count += 1;
        }
        if self.chunk.len() as u64 >= self.options.chunk_size_bytes {
            self.close_chunk()?;
        }
        Ok(())
    }

    /// Compresses the chunk in progress and writes its record in one call.
    fn close_chunk(&mut self) -> io::Result<()> {
        let Some((start_ns, end_ns)) = self.chunk_bounds_ns.take() else {
            return Ok(());
        };
        self.bounds_ns = Some(match self.bounds_ns {
            None => (start_ns, end_ns),
            Some((a, b)) => (a.min(start_ns), b.max(end_ns)),
        });
        let uncompressed_crc = crc32fast::hash(&self.chunk);
        let uncompressed_bytes = self.chunk.len() as u64;
        let mut buf = std::mem::take(&mut self.scratch);
        buf.clear();
        let compression = if self.compressor.is_some() { "zstd" } else { "" };
        let (chunk, compressor, compressed) =
            (&self.chunk, &mut self.compressor, &mut self.compressed);
        // Header fields, then the compressed records straight into the same buffer.
        buf.u8(op::CHUNK);
        buf.u64(0);
        buf.u64(start_ns);
        buf.u64(end_ns);
        buf.u64(uncompressed_bytes);
        buf.u32(uncompressed_crc);
        buf.string(compression);
        let records_len_at = buf.len();
        buf.u64(0);
        let data_at = buf.len();
        let filled = match compressor {
            Some(z) => {
                // `compress_to_buffer` fills a Vec from its start: compress aside, then append.
                compressed.clear();
                compressed.reserve(zstd::zstd_safe::compress_bound(chunk.len()));
                z.compress_to_buffer(chunk, compressed).map(|_| buf.extend_from_slice(compressed))
            }
            None => {
                buf.extend_from_slice(chunk);
                Ok(())
            }
        };
        if let Err(e) = filled {
            buf.clear();
            self.scratch = buf;
            return Err(e);
        }
        let compressed_bytes = (buf.len() - data_at) as u64;
        buf[records_len_at..data_at].copy_from_slice(&compressed_bytes.to_le_bytes());
        let record_len = (buf.len() - 9) as u64;
        buf[1..9].copy_from_slice(&record_len.to_le_bytes());
        self.scratch = buf;
        let result = self.write_scratch(|_| {});
        self.chunk.clear();
        let (offset, length) = result?;
        self.chunk_indexes.push(ChunkIndex {
            start_ns,
            end_ns,
            offset,
            length,
            compressed_bytes,
            uncompressed_bytes,
        });
        Ok(())
    }

    /// Appends a record to the scratch buffer with `build` (a no-op where the caller filled
    /// it already), writes it and empties the buffer for the next record; returns the
    /// record's (offset, length).
    fn write_scratch(&mut self, build: impl FnOnce(&mut Vec<u8>)) -> io::Result<(u64, u64)> {
        let mut buf = std::mem::take(&mut self.scratch);
        build(&mut buf);
        let offset = self.position;
        let result = self.write_data(&buf);
        let length = buf.len() as u64;
        buf.clear();
        self.scratch = buf;
        result.map(|()| (offset, length))
    }

    /// The output, without a summary (the chunk in progress is dropped).
    pub(crate) fn into_inner(self) -> W {
        self.out
    }

    fn write_data(&mut self, bytes: &[u8]) -> io::Result<()> {
        self.write_raw(bytes)?;
        self.data_crc.update(bytes);
        Ok(())
    }

    fn write_raw(&mut self, bytes: &[u8]) -> io::Result<()> {
        self.out.write_all(bytes)?;
        self.position += bytes.len() as u64;
        Ok(())
    }
}

fn schema_record(buf: &mut Vec<u8>, s: &SchemaRecord) {
    record(buf, op::SCHEMA, |b| {
        b.u16(s.id);
        b.string(&s.name);
        b.string(&s.encoding);
        b.u32(len_u32(s.data.len()));
        b.extend_from_slice(&s.data);
    });
}

fn channel_record(buf: &mut Vec<u8>, c: &ChannelRecord) {
    record(buf, op::CHANNEL, |b| {
        b.u16(c.id);
        b.u16(c.schema_id);
        b.string(&c.topic);
        b.string(&c.message_encoding);
        b.string_map(&BTreeMap::new());
    });
}

#[cfg(test)]
mod tests;
