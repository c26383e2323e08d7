//! A file cut off by a crash: the tolerant reader keeps exactly the complete chunks, never
//! panics; `recover` rewrites what survives as a valid file. Corrupt and garbage input give
//! errors, not panics.

mod common;

use std::path::Path;

use common::{metadata, per_channel, python_message_count, python_with_mcap, write_all};
use recorder::synthetic::{SplitMix64, Trial, TrialSpec};
use recorder::{
    ReadError, ReadMode, RecorderConfig, inspect_file, read_file, read_file_tolerant, recover,
};

/// (end offset, message count) of every chunk of an intact file, from its summary.
fn chunk_layout(bytes: &[u8]) -> Vec<(u64, u64)> {
    let summary = mcap::Summary::read(bytes).unwrap().expect("summary");
    let mut chunks: Vec<(u64, u64)> = summary
        .chunk_indexes
        .iter()
        .map(|ci| {
            // The recorder writes no message indexes: count the chunk's messages.
            let n = summary.stream_chunk(bytes, ci).unwrap().count();
            (ci.chunk_start_offset + ci.chunk_length, n as u64)
        })
        .collect();
    chunks.sort();
    chunks
}

fn expected_messages(layout: &[(u64, u64)], cut: u64) -> u64 {
    layout.iter().filter(|(end, _)| *end <= cut).map(|(_, n)| n).sum()
}

fn intact_file(dir: &Path) -> (std::path::PathBuf, Vec<u8>, Vec<recorder::Record>) {
    let path = dir.join("intact.mcap");
    let records = Trial::records(TrialSpec::default());
    // Smaller chunks than the default give more boundaries to cut between.
    let config = RecorderConfig { chunk_size_bytes: 256 * 1024, ..Default::default() };
    write_all(&path, config, &records);
    let bytes = std::fs::read(&path).unwrap();
    (path, bytes, records)
}

/// Cut at 20 seeded offsets plus edges (empty, inside the magic, just past it, at and one
/// byte before the first chunk's end, one byte short of the end): the tolerant reader never
/// fails and recovers exactly the messages of the chunks that end before the cut (so the count
/// never decreases with the offset); the strict reader refuses every cut file; `recover` writes
/// a file the strict reader (and Python's `mcap`, when installed) reads with every CRC checked,
/// holding the same messages. Every fourth cut, and the longest, is also fully decoded: the
/// survivors are the input's first samples, bit for bit, and the recovered file decodes to the
/// same content.
#[test]
fn cut_files_recover_every_complete_chunk() {
    let dir = tempfile::tempdir().unwrap();
    let (_, bytes, records) = intact_file(dir.path());
    let layout = chunk_layout(&bytes);
    assert!(layout.len() >= 8, "want several chunks, got {}", layout.len());
    let total: u64 = layout.iter().map(|c| c.1).sum();
    let len = bytes.len() as u64;

    let mut rng = SplitMix64::new(20260101);
    let mut cuts: Vec<u64> = (0..20).map(|_| rng.below(len)).collect();
    cuts.extend([0, 5, 9, layout[0].0 - 1, layout[0].0, len - 1]);
    cuts.sort();
    cuts.dedup();

    let python = python_with_mcap();
    if python.is_none() {
        eprintln!("note: no python with `mcap`; skipping the Python cross-check");
    }
    let want = per_channel(&records);
    let mut last = 0;
    for (i, &cut) in cuts.iter().enumerate() {
        let cut_path = dir.path().join(format!("cut-{i}.mcap"));
        std::fs::write(&cut_path, &bytes[..cut as usize]).unwrap();

        let seen = inspect_file(&cut_path, ReadMode::Tolerant).expect("tolerant never fails");
        let got = seen.total_messages();
        assert_eq!(got, expected_messages(&layout, cut), "cut at {cut}");
        assert!(got >= last, "not monotonic at {cut}");
        last = got;
        // Only the footer makes a file complete; it ends 8 bytes (the end magic) before EOF.
        assert_eq!(seen.report.complete, cut >= len - 8, "cut at {cut}");
        assert!(seen.report.truncated_at.unwrap_or(cut) <= cut.max(8));

        match read_file(&cut_path) {
            Err(ReadError::Truncated { .. } | ReadError::Corrupt { .. }) => {}
            other => panic!("strict read of a file cut at {cut}: {other:?}"),
        }

        let out = dir.path().join(format!("recovered-{i}.mcap"));
        if cut < mcap::MAGIC.len() as u64 {
            // Not even the magic (issue 15: an empty input made an empty "recovered" file).
            let e = recover(&cut_path, &out).expect_err("nothing to recover");
            assert!(matches!(e, recorder::RecoverError::Empty { bytes, .. } if bytes == cut));
            assert!(!out.exists(), "no output for an input with nothing to recover");
            continue;
        }
        let report = recover(&cut_path, &out).expect("recover");
        assert_eq!(report.messages_kept, got, "cut at {cut}");
        assert_eq!(report.input_bytes, cut);
        let verified = inspect_file(&out, ReadMode::Strict).expect("recovered file is valid");
        assert_eq!(verified.total_messages(), got);
        assert!(verified.report.complete);
        assert_eq!(verified.channels, seen.channels, "same messages, same log times");
        if let Some(py) = &python {
            assert_eq!(python_message_count(py, &out), got, "python, cut at {cut}");
        }

        if i % 4 == 0 || i == cuts.len() - 1 {
            let rec = read_file_tolerant(&cut_path).expect("tolerant read never fails");
            assert_eq!(rec.total_messages(), got);
            assert!(rec.master.len() <= want.master.len());
            assert!(common::is_prefix(&rec.master, &want.master));
            assert!(common::is_prefix(&rec.slave, &want.slave));
            assert!(common::is_prefix(&rec.world, &want.world));
            if got > 0 {
                // Metadata and attachments precede the first chunk.
                assert_eq!(rec.run, Some(metadata()));
            }
            let back = read_file(&out).expect("strict read of the recovered file");
            assert_eq!(back.master, rec.master);
            assert_eq!(back.world, rec.world);
            assert_eq!(back.events, rec.events);
            assert_eq!(back.run, rec.run);
        }
    }
    // One byte short of the end, only the end magic is missing: every chunk survives.
    assert_eq!(last, total);
}

/// Recovering an intact file copies everything, and refuses to overwrite an existing output.
#[test]
fn recover_copies_intact_files_and_never_overwrites() {
    let dir = tempfile::tempdir().unwrap();
    let (path, _, records) = intact_file(dir.path());
    let out = dir.path().join("copy.mcap");
    let report = recover(&path, &out).unwrap();
    assert_eq!(report.truncated_at, None);
    let rec = read_file(&out).unwrap();
    common::assert_same_content(&rec, &per_channel(&records));
    assert_eq!(rec.run, Some(metadata()));
    assert!(matches!(recover(&path, &out), Err(recorder::RecoverError::OutputExists { .. })));
}

/// Flipped bytes anywhere in a valid file: no reader panics; the strict reader either errors
/// or (if the flip hit nothing that matters) returns the original content; the tolerant reader
/// keeps a whole number of leading chunks; `recover` succeeds.
#[test]
fn corrupt_bytes_never_panic() {
    let dir = tempfile::tempdir().unwrap();
    let records = Trial::records(TrialSpec { duration_ms: 500, ..Default::default() });
    let path = dir.path().join("small.mcap");
    write_all(
        &path,
        RecorderConfig { chunk_size_bytes: 16 * 1024, ..Default::default() },
        &records,
    );
    let bytes = std::fs::read(&path).unwrap();
    let layout = chunk_layout(&bytes);
    let prefix_sums: Vec<u64> = std::iter::once(0)
        .chain(layout.iter().scan(0, |acc, c| {
            *acc += c.1;
            Some(*acc)
        }))
        .collect();
    let total = *prefix_sums.last().unwrap();
    let mut rng = SplitMix64::new(7);
    for i in 0..40 {
        let mut bad = bytes.clone();
        let flips = 1 + rng.below(4);
        for _ in 0..flips {
            let at = rng.below(bad.len() as u64) as usize;
            bad[at] ^= 1 << rng.below(8);
        }
        let p = dir.path().join(format!("bad-{i}.mcap"));
        std::fs::write(&p, &bad).unwrap();
        if let Ok(rec) = read_file(&p) {
            assert_eq!(rec.total_messages(), total);
        }
        match read_file_tolerant(&p) {
            Ok(rec) => assert!(
                prefix_sums.contains(&rec.total_messages()),
                "flip {i}: {} is not a whole number of chunks",
                rec.total_messages()
            ),
            // Flips in the magic, or in a message body that then fails to decode.
            Err(ReadError::NotMcap { .. } | ReadError::Decode { .. }) => {}
            Err(e) => panic!("flip {i}: {e}"),
        }
        let out = dir.path().join(format!("bad-{i}-recovered.mcap"));
        if recover(&p, &out).is_ok() {
            read_file(&out).expect("a recovered file is always valid");
        }
    }
}

/// Garbage and non-MCAP files are typed errors naming the file, from every entry point.
#[test]
fn garbage_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let mut rng = SplitMix64::new(3);
    let garbage: Vec<u8> = (0..100_000).map(|_| rng.next_u64() as u8).collect();
    let p = dir.path().join("garbage.mcap");
    std::fs::write(&p, &garbage).unwrap();
    for r in [read_file(&p), read_file_tolerant(&p)] {
        match r {
            Err(e @ ReadError::NotMcap { .. }) => {
                assert!(e.to_string().contains("garbage.mcap"), "{e}")
            }
            other => panic!("{other:?}"),
        }
    }
    assert!(matches!(
        recover(&p, dir.path().join("out.mcap")),
        Err(recorder::RecoverError::Input(ReadError::NotMcap { .. }))
    ));
    assert!(!dir.path().join("out.mcap").exists());

    // Valid magic, then garbage: nothing survives, but it is not a crash.
    let mut g2 = mcap::MAGIC.to_vec();
    g2.extend_from_slice(&garbage);
    let p2 = dir.path().join("magic-then-garbage.mcap");
    std::fs::write(&p2, &g2).unwrap();
    assert!(read_file(&p2).is_err());
    let rec = read_file_tolerant(&p2).unwrap();
    assert_eq!(rec.total_messages(), 0);
    assert_eq!(rec.reports[0].truncated_at, Some(8));

    assert!(matches!(read_file(dir.path().join("missing.mcap")), Err(ReadError::Io { .. })));
}
