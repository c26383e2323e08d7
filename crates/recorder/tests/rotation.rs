//! Rotation by size and by duration: numbered files, each self-describing, whose messages
//! concatenated equal the input.

mod common;

use common::{assert_same_content, metadata, per_channel, write_all};
use recorder::synthetic::{Trial, TrialSpec};
use recorder::{RecorderConfig, Topic, read_file, read_files, rotated_path};

/// Rotation at 300 kB gives several files `trial-0000.mcap`, `trial-0001.mcap`, …; each is a
/// complete MCAP with the run metadata and both attachments; read in order they hold exactly
/// the input, value bits included; no file exceeds the limit by more than one chunk + summary;
/// per-channel sequence numbers continue across files.
#[test]
fn size_rotation_splits_without_losing_or_duplicating() {
    let dir = tempfile::tempdir().unwrap();
    let base = dir.path().join("trial.mcap");
    let records = Trial::records(TrialSpec::default());
    let config = RecorderConfig {
        chunk_size_bytes: 128 * 1024,
        rotate_max_bytes: Some(300_000),
        ..Default::default()
    };
    let summary = write_all(&base, config, &records);

    assert!(summary.files.len() >= 3, "{} files", summary.files.len());
    assert!(!base.exists(), "with rotation on, the plain name is not used");
    for (i, f) in summary.files.iter().enumerate() {
        assert_eq!(f.path, rotated_path(&base, i as u32));
        assert!(f.complete);
        assert_eq!(f.bytes, std::fs::metadata(&f.path).unwrap().len());
        // A file rotates once it reaches the limit; at most one chunk (compressed, well under
        // its 128 KiB uncompressed size) plus the summary lands past it.
        assert!(f.bytes < 300_000 + 128 * 1024, "{} bytes", f.bytes);
        let one = read_file(&f.path).expect("each rotated file is complete");
        assert_eq!(one.run, Some(metadata()), "file {i} carries the metadata");
        assert!(one.total_messages() > 0);
    }
    let paths: Vec<_> = summary.files.iter().map(|f| f.path.clone()).collect();
    let rec = read_files(&paths).unwrap();
    assert_same_content(&rec, &per_channel(&records));
    for topic in Topic::ALL {
        let seq = &rec.channels[topic.name()].sequences;
        assert!(seq.iter().enumerate().all(|(i, &s)| s == i as u32), "{}", topic.name());
    }
    assert_eq!(rec.metadata.len(), summary.files.len());
    assert_eq!(rec.attachments.len(), 2 * summary.files.len());
    assert_eq!(summary.messages, rec.total_messages());
}

/// Rotation every 2 s of log time splits a 7 s trial into exactly 4 files covering
/// [0,2), [2,4), [4,6), [6,7) s, together equal to the input.
#[test]
fn duration_rotation_splits_on_log_time() {
    let dir = tempfile::tempdir().unwrap();
    let base = dir.path().join("timed.mcap");
    let records = Trial::records(TrialSpec::default());
    let config = RecorderConfig { rotate_max_duration_s: Some(2.0), ..Default::default() };
    let summary = write_all(&base, config, &records);
    assert_eq!(summary.files.len(), 4);
    for (i, f) in summary.files.iter().enumerate() {
        let one = read_file(&f.path).unwrap();
        let t: Vec<u64> = one.master.iter().map(|s| s.t_ns).collect();
        let lo = i as u64 * 2_000_000_000;
        assert_eq!(*t.first().unwrap(), lo);
        assert_eq!(*t.last().unwrap(), (lo + 2_000_000_000).min(7_000_000_000) - 1_000_000);
    }
    let paths: Vec<_> = summary.files.iter().map(|f| f.path.clone()).collect();
    assert_same_content(&read_files(&paths).unwrap(), &per_channel(&records));
}

/// Without rotation the file keeps its plain name.
#[test]
fn no_rotation_keeps_the_plain_name() {
    let dir = tempfile::tempdir().unwrap();
    let base = dir.path().join("plain.mcap");
    let records = Trial::records(TrialSpec { duration_ms: 200, ..Default::default() });
    let summary = write_all(&base, RecorderConfig::default(), &records);
    assert_eq!(summary.files.len(), 1);
    assert_eq!(summary.files[0].path, base);
}
