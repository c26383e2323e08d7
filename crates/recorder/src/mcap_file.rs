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

/// Little-endian field writers over a byte buffer (the MCAP primitive types).
trait Fields {
    fn u8(&mut self, v: u8);
    fn u16(&mut self, v: u16);
    fn u32(&mut self, v: u32);
    fn u64(&mut self, v: u64);
    fn string(&mut self, s: &str);
    fn string_map(&mut self, map: &BTreeMap<String, String>);
}

impl Fields for Vec<u8> {
    fn u8(&mut self, v: u8) {
        self.push(v);
    }
    fn u16(&mut self, v: u16) {
        self.extend_from_slice(&v.to_le_bytes());
    }
    fn u32(&mut self, v: u32) {
        self.extend_from_slice(&v.to_le_bytes());
    }
    fn u64(&mut self, v: u64) {
        self.extend_from_slice(&v.to_le_bytes());
    }
    fn string(&mut self, s: &str) {
        self.u32(len_u32(s.len()));
        self.extend_from_slice(s.as_bytes());
    }
    fn string_map(&mut self, map: &BTreeMap<String, String>) {
        let bytes: usize = map.iter().map(|(k, v)| 8 + k.len() + v.len()).sum();
        self.u32(len_u32(bytes));
        for (k, v) in map {
            self.string(k);
            self.string(v);
        }
    }
}

fn len_u32(n: usize) -> u32 {
    u32::try_from(n).expect("an MCAP string, map or schema is under 4 GiB")
}

/// Appends one record: opcode, length, then what `body` writes.
fn record(buf: &mut Vec<u8>, opcode: u8, body: impl FnOnce(&mut Vec<u8>)) {
    buf.u8(opcode);
    let len_at = buf.len();
    buf.u64(0);
    body(buf);
    let len = (buf.len() - len_at - 8) as u64;
    buf[len_at..len_at + 8].copy_from_slice(&len.to_le_bytes());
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
    messages_per_channel: BTreeMap<u16, u64>,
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
            messages_per_channel: BTreeMap::new(),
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
        let mut buf = std::mem::take(&mut self.scratch);
        buf.clear();
        record(&mut buf, op::METADATA, |b| {
            b.string(name);
            b.string_map(metadata);
        });
        let offset = self.position;
        let result = self.write_data(&buf);
        let length = buf.len() as u64;
        self.scratch = buf;
        result?;
        self.metadata_indexes.push(MetadataIndex { offset, length, name: name.to_owned() });
        Ok(())
    }

    /// An attachment record with its CRC (indexed in the summary); log and create time 0.
    pub(crate) fn attach(&mut self, name: &str, media_type: &str, data: &[u8]) -> io::Result<()> {
        let mut buf = std::mem::take(&mut self.scratch);
        buf.clear();
        record(&mut buf, op::ATTACHMENT, |b| {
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
        let offset = self.position;
        let result = self.write_data(&buf);
        let length = buf.len() as u64;
        self.scratch = buf;
        result?;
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
        *self.messages_per_channel.entry(channel_id).or_insert(0) += 1;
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
        match &mut self.compressor {
            Some(z) => {
                // `compress_to_buffer` fills a Vec from its start: compress aside, then append.
                self.compressed.clear();
                self.compressed.reserve(zstd::zstd_safe::compress_bound(self.chunk.len()));
                z.compress_to_buffer(&self.chunk, &mut self.compressed)?;
                buf.extend_from_slice(&self.compressed);
            }
            None => buf.extend_from_slice(&self.chunk),
        }
        let compressed_bytes = (buf.len() - data_at) as u64;
        buf[records_len_at..data_at].copy_from_slice(&compressed_bytes.to_le_bytes());
        let record_len = (buf.len() - 9) as u64;
        buf[1..9].copy_from_slice(&record_len.to_le_bytes());
        let offset = self.position;
        let result = self.write_data(&buf);
        let length = buf.len() as u64;
        self.scratch = buf;
        self.chunk.clear();
        result?;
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

    /// Closes the last chunk, writes data end, the summary section, the footer and the magic,
    /// and flushes.
    pub(crate) fn finish(&mut self) -> io::Result<()> {
        self.close_chunk()?;
        let mut data_end = Vec::new();
        let crc = self.data_crc.clone().finalize();
        record(&mut data_end, op::DATA_END, |b| b.u32(crc));
        self.write_raw(&data_end)?;

        let summary_start = self.position;
        let mut s = Vec::new();
        let mut offsets: Vec<(u8, u64, u64)> = Vec::new();
        let mut group = |s: &mut Vec<u8>, opcode: u8, write: &dyn Fn(&mut Vec<u8>)| {
            let start = s.len();
            write(s);
            if s.len() > start {
                offsets.push((opcode, summary_start + start as u64, (s.len() - start) as u64));
            }
        };
        group(&mut s, op::SCHEMA, &|s| self.schemas.iter().for_each(|x| schema_record(s, x)));
        group(&mut s, op::CHANNEL, &|s| self.channels.iter().for_each(|x| channel_record(s, x)));
        group(&mut s, op::STATISTICS, &|s| self.statistics_record(s));
        group(&mut s, op::CHUNK_INDEX, &|s| {
            for c in &self.chunk_indexes {
                record(s, op::CHUNK_INDEX, |b| {
                    b.u64(c.start_ns);
                    b.u64(c.end_ns);
                    b.u64(c.offset);
                    b.u64(c.length);
                    b.u32(0); // message index offsets: none written
                    b.u64(0); // message index length
                    b.string(if self.compressor.is_some() { "zstd" } else { "" });
                    b.u64(c.compressed_bytes);
                    b.u64(c.uncompressed_bytes);
                });
            }
        });
        group(&mut s, op::ATTACHMENT_INDEX, &|s| {
            for a in &self.attachment_indexes {
                record(s, op::ATTACHMENT_INDEX, |b| {
                    b.u64(a.offset);
                    b.u64(a.length);
                    b.u64(0);
                    b.u64(0);
                    b.u64(a.data_bytes);
                    b.string(&a.name);
                    b.string(&a.media_type);
                });
            }
        });
        group(&mut s, op::METADATA_INDEX, &|s| {
            for m in &self.metadata_indexes {
                record(s, op::METADATA_INDEX, |b| {
                    b.u64(m.offset);
                    b.u64(m.length);
                    b.string(&m.name);
                });
            }
        });
        let summary_offset_start = summary_start + s.len() as u64;
        for (opcode, start, length) in offsets {
            record(&mut s, op::SUMMARY_OFFSET, |b| {
                b.u8(opcode);
                b.u64(start);
                b.u64(length);
            });
        }
        // The footer's CRC covers the summary section and the footer up to the CRC itself.
        s.u8(op::FOOTER);
        s.u64(8 + 8 + 4);
        s.u64(summary_start);
        s.u64(summary_offset_start);
        let crc = crc32fast::hash(&s);
        s.u32(crc);
        s.extend_from_slice(MAGIC);
        self.write_raw(&s)?;
        self.out.flush()
    }

    fn statistics_record(&self, s: &mut Vec<u8>) {
        let (start_ns, end_ns) = self.bounds_ns.unwrap_or((0, 0));
        record(s, op::STATISTICS, |b| {
            b.u64(self.messages_per_channel.values().sum());
            b.u16(self.schemas.len() as u16);
            b.u32(self.channels.len() as u32);
            b.u32(self.attachment_indexes.len() as u32);
            b.u32(self.metadata_indexes.len() as u32);
            b.u32(self.chunk_indexes.len() as u32);
            b.u64(start_ns);
            b.u64(end_ns);
            b.u32(len_u32(self.messages_per_channel.len() * 10));
            for (&channel, &count) in &self.messages_per_channel {
                b.u16(channel);
                b.u64(count);
            }
        });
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
mod tests {
    use super::*;

    fn options(compress: bool, chunk_size_bytes: u64) -> ChunkOptions {
        ChunkOptions { chunk_size_bytes, compress, zstd_level: 1 }
    }

    fn write_file(compress: bool) -> Vec<u8> {
        let mut f = McapFile::create(Vec::new(), options(compress, 4096), "test").unwrap();
        let mut meta = BTreeMap::new();
        meta.insert("k".to_owned(), "v".to_owned());
        f.write_metadata("run", &meta).unwrap();
        f.attach("a.toml", "application/toml", b"x = 1\n").unwrap();
        let s = f.add_schema("S", "jsonschema", b"{}").unwrap();
        let c0 = f.add_channel(s, "/a", "json").unwrap();
        let c1 = f.add_channel(s, "/b", "json").unwrap();
        for i in 0..1000u32 {
            let body = format!("{{\"i\":{i}}}");
            f.write_message(
                if i % 3 == 0 { c1 } else { c0 },
                i,
                u64::from(i) * 1000,
                7,
                body.as_bytes(),
            )
            .unwrap();
        }
        let before = f.position();
        f.finish().unwrap();
        assert!(f.position() > before);
        f.into_inner()
    }

    /// The `mcap` crate's reader reads back every message, in order, with its channel,
    /// sequence, times and body, and the summary's statistics, chunk indexes and
    /// attachment/metadata indexes match what was written — compressed and not.
    #[test]
    fn mcap_crate_reads_every_record() {
        for compress in [true, false] {
            let bytes = write_file(compress);
            let messages: Vec<_> =
                mcap::MessageStream::new(&bytes).unwrap().map(|m| m.unwrap()).collect();
            assert_eq!(messages.len(), 1000);
            for (i, m) in messages.iter().enumerate() {
                assert_eq!(m.sequence, i as u32);
                assert_eq!(m.log_time, i as u64 * 1000);
                assert_eq!(m.publish_time, 7);
                assert_eq!(m.channel.topic, if i % 3 == 0 { "/b" } else { "/a" });
                assert_eq!(m.channel.schema.as_ref().unwrap().name, "S");
                assert_eq!(&*m.data, format!("{{\"i\":{i}}}").as_bytes());
            }
            let summary = mcap::Summary::read(&bytes).unwrap().expect("a summary section");
            let stats = summary.stats.as_ref().unwrap();
            assert_eq!(stats.message_count, 1000);
            assert_eq!(stats.channel_count, 2);
            assert_eq!(stats.schema_count, 1);
            assert_eq!(stats.attachment_count, 1);
            assert_eq!(stats.metadata_count, 1);
            assert_eq!(stats.message_start_time, 0);
            assert_eq!(stats.message_end_time, 999_000);
            assert_eq!(stats.channel_message_counts.values().sum::<u64>(), 1000);
            assert_eq!(stats.chunk_count as usize, summary.chunk_indexes.len());
            assert!(summary.chunk_indexes.len() > 1, "4 KiB chunks: several");
            // Reading through the chunk indexes gives the same messages.
            let mut n = 0;
            for index in &summary.chunk_indexes {
                n += summary.stream_chunk(&bytes, index).unwrap().count();
            }
            assert_eq!(n, 1000);
            let a = mcap::read::attachment(&bytes, &summary.attachment_indexes[0]).unwrap();
            assert_eq!((a.name.as_str(), &*a.data), ("a.toml", &b"x = 1\n"[..]));
            let m = mcap::read::metadata(&bytes, &summary.metadata_indexes[0]).unwrap();
            assert_eq!(m.metadata["k"], "v");
        }
    }

    /// Every CRC the format carries checks out: the `mcap` crate verifies chunk and attachment
    /// CRCs while reading; the data-section and summary CRCs are recomputed here.
    #[test]
    fn crcs_match_the_bytes() {
        let bytes = write_file(true);
        let footer_at = bytes.len() - 8 - (1 + 8 + 20);
        let summary_start =
            u64::from_le_bytes(bytes[footer_at + 9..footer_at + 17].try_into().unwrap()) as usize;
        let summary_crc =
            u32::from_le_bytes(bytes[bytes.len() - 12..bytes.len() - 8].try_into().unwrap());
        assert_eq!(crc32fast::hash(&bytes[summary_start..bytes.len() - 12]), summary_crc);
        let data_end_at = summary_start - (1 + 8 + 4);
        assert_eq!(bytes[data_end_at], op::DATA_END);
        let data_crc =
            u32::from_le_bytes(bytes[data_end_at + 9..summary_start].try_into().unwrap());
        assert_eq!(crc32fast::hash(&bytes[..data_end_at]), data_crc);
    }

    /// Without `finish` the output holds every completed record and no partial one: the
    /// chunk in progress is dropped, the records before it parse.
    #[test]
    fn into_inner_keeps_whole_records_only() {
        let mut f = McapFile::create(Vec::new(), options(true, 1 << 20), "test").unwrap();
        let s = f.add_schema("S", "jsonschema", b"{}").unwrap();
        let c = f.add_channel(s, "/a", "json").unwrap();
        let before = f.position();
        f.write_message(c, 0, 0, 0, b"{}").unwrap();
        let bytes = f.into_inner();
        assert_eq!(bytes.len() as u64, before, "the unfinished chunk never reached the output");
    }
}
