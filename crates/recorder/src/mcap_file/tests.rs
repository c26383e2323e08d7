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
    let data_crc = u32::from_le_bytes(bytes[data_end_at + 9..summary_start].try_into().unwrap());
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
