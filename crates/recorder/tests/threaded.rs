//! The threaded recorder: lossless lock-step use, counted and logged overflow, and a writer
//! failure that neither blocks the producer nor loses what was already written.

mod common;

use common::{Gate, assert_same_content, failing_opener, gated_opener, metadata, per_channel};
use recorder::synthetic::{Trial, TrialSpec};
use recorder::{
    EventKind, McapError, McapSink, Record, Recorder, RecorderConfig, RecorderFailure, WriteError,
    WriterStatus, read_file, read_file_tolerant, recover,
};

/// Lock-step use: `push_blocking` through a small ring loses nothing; the file equals the
/// input; no overflow is counted or logged.
#[test]
fn push_blocking_is_lossless() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("lockstep.mcap");
    let records = Trial::records(TrialSpec::default());
    let config = RecorderConfig { queue_capacity: 64, ..Default::default() };
    let (recorder, mut sink) = Recorder::start(&path, config, metadata()).unwrap();
    for r in records.iter().cloned() {
        assert!(sink.push_blocking(r));
    }
    let report = recorder.finish().unwrap();
    assert!(report.failure.is_none(), "{:?}", report.failure);
    assert_eq!(report.dropped_records, 0);
    assert_eq!(report.overflow_events, 0);
    assert_eq!(report.summary.records, records.len() as u64);
    assert_eq!(sink.status(), WriterStatus::Finished);
    assert!(!sink.try_push(records[0].clone()), "pushes after finish are refused");
    let rec = read_file(&path).unwrap();
    assert_same_content(&rec, &per_channel(&records));
    assert_eq!(rec.run, Some(metadata()));
}

/// With the writer stuck (its output blocked) and a ring of 8, pushing 200 records accepts at
/// most ring + 1 of them; every refusal is counted (return value, counter handle, report
/// agree), and once the writer moves again it writes a `queue_overflow` event into the file
/// whose counts add up to the drops. The accepted records are all in the file.
#[test]
fn overflow_is_counted_and_logged() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("overflow.mcap");
    let gate = Gate::default();
    let config = RecorderConfig {
        queue_capacity: 8,
        // Every message completes the previous chunk, so the writer touches its output (and
        // blocks at the gate) on the first record.
        chunk_size_bytes: 1,
        ..Default::default()
    };
    let (recorder, mut sink) =
        Recorder::start_with_opener(&path, config, metadata(), gated_opener(gate.clone())).unwrap();
    let counter = sink.dropped_counter();
    gate.close();
    let records = Trial::records(TrialSpec { duration_ms: 60, ..Default::default() });
    let records = &records[..200];
    let mut accepted = Vec::new();
    let mut refused = 0u64;
    for r in records {
        if sink.try_push(r.clone()) {
            accepted.push(r.clone());
        } else {
            refused += 1;
        }
    }
    assert!(accepted.len() <= 8 + 1, "{} accepted", accepted.len());
    assert!(refused >= 191);
    assert_eq!(sink.dropped_records(), refused);
    assert_eq!(counter.load(std::sync::atomic::Ordering::Relaxed), refused);
    gate.open();
    let report = recorder.finish().unwrap();
    assert!(report.failure.is_none(), "{:?}", report.failure);
    assert_eq!(report.dropped_records, refused);
    assert!(report.overflow_events >= 1);

    let rec = read_file(&path).unwrap();
    let overflow: Vec<_> =
        rec.events.iter().filter(|e| e.kind == EventKind::QueueOverflow).collect();
    assert_eq!(overflow.len() as u64, report.overflow_events);
    let logged: u64 = overflow
        .iter()
        .map(|e| {
            let n = e.detail.split("full: ").nth(1).unwrap();
            n.split(' ').next().unwrap().parse::<u64>().unwrap()
        })
        .sum();
    assert_eq!(logged, refused, "overflow events account for every drop");
    // Everything accepted was written (the overflow events come on top).
    let mut want = per_channel(&accepted);
    want.events.extend(overflow.iter().map(|e| (*e).clone()));
    assert_same_content(&rec, &want);
}

/// The output fails like a full disk after 150 kB: the producer is never stuck (pushes
/// return `false` once the writer has failed), the failure is visible on the producer side and
/// in the report as the ENOSPC I/O error, and the bytes already written are a readable prefix
/// that `recover` turns into a valid file.
#[test]
fn writer_failure_keeps_producer_free_and_data_readable() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("full-disk.mcap");
    let limit = 150_000;
    let config =
        RecorderConfig { queue_capacity: 256, chunk_size_bytes: 32 * 1024, ..Default::default() };
    let (recorder, mut sink) =
        Recorder::start_with_opener(&path, config, metadata(), failing_opener(limit)).unwrap();
    let records = Trial::records(TrialSpec::default());
    let mut refused_after_failure = 0;
    for r in records.iter().cloned() {
        if !sink.push_blocking(r) {
            assert!(sink.writer_failed(), "push_blocking only refuses for a dead writer");
            refused_after_failure += 1;
        }
    }
    assert!(sink.writer_failed());
    assert_eq!(sink.status(), WriterStatus::Failed);
    assert!(refused_after_failure > 0);
    assert!(!sink.try_push(records[0].clone()));
    let report = recorder.finish().unwrap();
    match &report.failure {
        Some(RecorderFailure::Write(WriteError::Mcap { source: McapError::Io(e), .. })) => {
            assert_eq!(e.raw_os_error(), Some(28))
        }
        other => panic!("expected ENOSPC, got {other:?}"),
    }
    assert!(!report.summary.files[0].complete);
    let on_disk = std::fs::metadata(&path).unwrap().len();
    assert_eq!(on_disk, limit as u64);

    assert!(read_file(&path).is_err(), "no summary: the strict reader refuses");
    let rec = read_file_tolerant(&path).unwrap();
    assert!(rec.master.len() > 100, "{} master samples survive", rec.master.len());
    let want = per_channel(&records);
    assert!(
        common::is_prefix(&rec.master, &want.master),
        "the survivors are the first samples, unchanged"
    );
    assert_eq!(rec.run, Some(metadata()));
    let out = dir.path().join("recovered.mcap");
    let rep = recover(&path, &out).unwrap();
    assert_eq!(rep.messages_kept, rec.total_messages());
    assert_eq!(read_file(&out).unwrap().master, rec.master);
}

/// The synchronous sink after a write error: that write reports the I/O error, later writes
/// report `AlreadyFailed`, `finish` reports the earlier failure with a partial summary.
#[test]
fn sink_failure_is_sticky_and_typed() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("sink-fail.mcap");
    let config = RecorderConfig { chunk_size_bytes: 16 * 1024, ..Default::default() };
    let mut sink =
        McapSink::create_with_opener(&path, config, metadata(), failing_opener(40_000)).unwrap();
    let mut first_error = None;
    for r in Trial::new(TrialSpec::default()) {
        if let Err(e) = sink.write(&r) {
            first_error = Some(e);
            break;
        }
    }
    assert!(matches!(first_error, Some(WriteError::Mcap { .. })));
    assert!(sink.failed());
    let again = sink.write(&Record::Event(recorder::EventRecord {
        t_ns: 0,
        kind: EventKind::Recording,
        detail: String::new(),
    }));
    assert!(matches!(again, Err(WriteError::AlreadyFailed { .. })));
    match sink.finish() {
        Err(e @ recorder::FinishError::EarlierWriteFailed { .. }) => {
            assert!(e.partial_summary().messages > 0);
            assert!(e.to_string().contains("sink-fail.mcap"));
        }
        other => panic!("{other:?}"),
    }
    assert!(read_file_tolerant(&path).unwrap().total_messages() > 0);
}

/// World buffers go round: the recorder starts with a quarter of its queue capacity of spare
/// world buffers, every world the writer has written comes back emptied with its capacity,
/// and a producer that takes its buffers from there never runs short; the file holds every
/// world as pushed.
#[test]
fn written_world_buffers_come_back_to_the_producer() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("worlds.mcap");
    let worlds: Vec<_> = Trial::records(TrialSpec::default())
        .into_iter()
        .filter_map(|r| match r {
            Record::World(w) => Some(w),
            _ => None,
        })
        .collect();
    assert!(worlds.len() > 100, "the synthetic trial records its world");
    let config = RecorderConfig { queue_capacity: 64, ..Default::default() };
    let (recorder, mut sink) = Recorder::start(&path, config, metadata()).unwrap();
    let mut spares = Vec::new();
    while let Some(w) = sink.spare_world() {
        assert!(w.bodies.is_empty() && w.contacts.is_empty(), "a spare is empty");
        spares.push(w);
    }
    assert_eq!(spares.len(), 16, "a quarter of the queue's 64 records");
    assert!(worlds.len() > spares.len(), "more worlds than spares: buffers must come back");
    let mut pushed = Vec::new();
    for w in &worlds {
        // Waits for the writer to hand a buffer back instead of allocating one.
        let deadline = std::time::Instant::now() + std::time::Duration::from_secs(30);
        let mut buffer = loop {
            if let Some(b) = spares.pop().or_else(|| sink.spare_world()) {
                break b;
            }
            assert!(std::time::Instant::now() < deadline, "no written world came back");
            std::thread::sleep(std::time::Duration::from_micros(100));
        };
        assert!(buffer.bodies.is_empty() && buffer.contacts.is_empty(), "it came back emptied");
        buffer.t_ns = w.t_ns;
        buffer.bodies.extend(w.bodies.iter().cloned());
        buffer.contacts.extend(w.contacts.iter().cloned());
        pushed.push(Record::World(buffer.clone()));
        assert!(sink.push_blocking(Record::World(buffer)));
    }
    let report = recorder.finish().unwrap();
    assert!(report.failure.is_none(), "{:?}", report.failure);
    assert_eq!(report.dropped_records, 0);
    assert_same_content(&read_file(&path).unwrap(), &per_channel(&pushed));
}
