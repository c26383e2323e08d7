//! The end of an MCAP file: data end, the summary section (schemas, channels, statistics,
//! chunk, attachment and metadata indexes, summary offsets) and the footer with its CRC.

use std::io::{self, Write};

use super::{Fields, MAGIC, McapFile, channel_record, len_u32, op, record, schema_record};

impl<W: Write> McapFile<W> {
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
            b.u64(self.messages_per_channel.iter().sum());
            b.u16(self.schemas.len() as u16);
            b.u32(self.channels.len() as u32);
            b.u32(self.attachment_indexes.len() as u32);
            b.u32(self.metadata_indexes.len() as u32);
            b.u32(self.chunk_indexes.len() as u32);
            b.u64(start_ns);
            b.u64(end_ns);
            // Channels without messages are left out, as the `mcap` crate writes it.
            let counted =
                || (0u16..).zip(self.messages_per_channel.iter().copied()).filter(|&(_, n)| n > 0);
            b.u32(len_u32(counted().count() * 10));
            for (channel, count) in counted() {
                b.u16(channel);
                b.u64(count);
            }
        });
    }
}
