//! Write a synthetic 7 s trial, read it back: every sample, bit for bit, in order.

mod common;

use common::{assert_same_content, metadata, per_channel, write_all};
use recorder::synthetic::{Trial, TrialSpec};
use recorder::{
    DeviceSample, Encoding, EventKind, Record, RecorderConfig, Topic,
    config::{CONFIG_ATTACHMENT, SCENARIO_ATTACHMENT, TOML_MEDIA_TYPE},
    read_file,
};

/// A 7 s trial plus a few samples with awkward floats.
fn trial() -> Vec<Record> {
    let mut records = Trial::records(TrialSpec::default());
    // Awkward values must survive too: negative zero, subnormals, extremes, 17-digit values.
    let awkward = [-0.0, 5e-324, f64::MAX, -f64::MIN_POSITIVE, 0.1 + 0.2, 1e-300];
    let mut n = 0;
    for r in records.iter_mut() {
        if let Record::Device(s) = r {
            if s.t_ns % 997_000_000 == 0 {
                s.tau_dis = [awkward[n % 6], awkward[(n + 1) % 6], awkward[(n + 2) % 6]];
                s.theta[2] = awkward[(n + 3) % 6];
                n += 1;
            }
        }
    }
    assert!(n >= 14);
    records
}

/// 7000 samples per device come back (protobuf, the default), values bit-identical and in
/// order, every channel's log times strictly increase, sequence numbers count 0.., and the
/// metadata record and both attachments come back verbatim. The sink's summary agrees with
/// what is read.
#[test]
fn seven_second_trial_round_trips_bit_for_bit() {
    round_trip(Encoding::Protobuf, "protobuf");
}

/// The same in the legacy JSON encoding (still written on request, always read).
#[test]
fn seven_second_json_trial_round_trips_bit_for_bit() {
    round_trip(Encoding::Json, "json");
}

fn round_trip(encoding: Encoding, message_encoding: &str) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("trial.mcap");
    let records = trial();
    let want = per_channel(&records);
    let summary = write_all(&path, RecorderConfig { encoding, ..Default::default() }, &records);

    let rec = read_file(&path).expect("strict read");
    assert_eq!(rec.master.len(), 7000);
    assert_eq!(rec.slave.len(), 7000);
    assert_eq!(rec.commands.len(), 7000);
    assert_eq!(rec.world.len(), 7000);
    assert_eq!(rec.state_frames.len(), 350);
    assert_eq!(rec.command_frames.len(), 350);
    assert_eq!(rec.events.len(), 7);
    assert_eq!(rec.loop_stats.len(), 7);
    assert_same_content(&rec, &want);
    for (k, s) in rec.master.iter().enumerate() {
        assert_eq!(s.t_ns, k as u64 * 1_000_000, "master sample {k} out of order");
    }

    // Every channel: log times strictly increasing, sequences 0..n, schema as specified.
    for topic in Topic::ALL {
        let log = &rec.channels[topic.name()];
        assert!(
            log.log_times_ns.windows(2).all(|w| w[0] < w[1]),
            "{} log times not strictly increasing",
            topic.name()
        );
        assert!(
            log.sequences.iter().enumerate().all(|(i, &s)| s == i as u32),
            "{} sequences",
            topic.name()
        );
        assert_eq!(log.schema_name, topic.schema_name());
        assert_eq!(log.message_encoding, message_encoding);
        assert_eq!(summary.messages_on(topic), log.log_times_ns.len() as u64, "{}", topic.name());
    }
    assert_eq!(rec.channels["/master/joints"].schema_name, "foxglove.JointStates");
    assert_eq!(summary.messages, rec.total_messages());
    assert_eq!(summary.records, records.len() as u64);
    assert_eq!(summary.files.len(), 1);
    assert_eq!(summary.files[0].path, path);
    assert!(summary.files[0].complete);
    assert_eq!(summary.files[0].bytes, std::fs::metadata(&path).unwrap().len());

    // Self-description, verbatim.
    assert_eq!(rec.run, Some(metadata()));
    assert_eq!(rec.metadata.len(), 1);
    assert_eq!(rec.metadata[0].name, "bilate.run");
    assert_eq!(rec.metadata[0].entries["period_s"], "0.001");
    assert_eq!(rec.metadata[0].entries["seed"], "42");
    for (name, text) in [
        (SCENARIO_ATTACHMENT, metadata().scenario_toml),
        (CONFIG_ATTACHMENT, metadata().config_toml),
    ] {
        let a = rec.attachment(name).expect(name);
        assert_eq!(a.data, text.as_bytes());
        assert_eq!(a.media_type, TOML_MEDIA_TYPE);
    }
    assert_eq!(rec.reports.len(), 1);
    assert!(rec.reports[0].complete);
    assert_eq!(rec.reports[0].truncated_at, None);
}

/// The same records give the same file, byte for byte (no wall clock in the file).
#[test]
fn files_are_deterministic() {
    let dir = tempfile::tempdir().unwrap();
    let records = Trial::records(TrialSpec { duration_ms: 500, ..Default::default() });
    let a = dir.path().join("a.mcap");
    let b = dir.path().join("b.mcap");
    write_all(&a, RecorderConfig::default(), &records);
    write_all(&b, RecorderConfig::default(), &records);
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
}

/// Protobuf keeps NaN (its payload too) and ±Inf bit for bit; the legacy JSON encoding writes
/// them as null (the file stays valid JSON) and reads back NaN. An uncompressed file reads back
/// the same as a compressed one.
#[test]
fn non_finite_values_read_back() {
    let dir = tempfile::tempdir().unwrap();
    let odd_nan = f64::from_bits(0x7ff8_0000_dead_beef);
    let s = DeviceSample {
        t_ns: 5,
        device: recorder::Device::Slave,
        theta: [odd_nan, 1.0, 2.0],
        dtheta: [f64::INFINITY, -0.0, 0.0],
        tau_res: [0.0; 3],
        tau_ref: [f64::NEG_INFINITY, 0.0, 0.0],
        tau_dis: [0.0; 3],
        tau_motor: [0.0; 3],
    };
    let path = dir.path().join("nan.mcap");
    let config = RecorderConfig { compress: false, ..Default::default() };
    write_all(&path, config, &[Record::Device(s)]);
    let back = read_file(&path).unwrap().slave[0];
    assert_eq!(back.theta[0].to_bits(), odd_nan.to_bits());
    assert_eq!(back.dtheta[0], f64::INFINITY);
    assert_eq!(back.dtheta[1].to_bits(), (-0.0f64).to_bits());
    assert_eq!(back.tau_ref[0], f64::NEG_INFINITY);

    let path = dir.path().join("nan-json.mcap");
    let config = RecorderConfig { compress: false, encoding: Encoding::Json, ..Default::default() };
    write_all(&path, config, &[Record::Device(s)]);
    let rec = read_file(&path).unwrap();
    let back = rec.slave[0];
    assert!(back.theta[0].is_nan() && back.dtheta[0].is_nan() && back.tau_ref[0].is_nan());
    assert_eq!(back.theta[1], 1.0);
}

/// Event kinds and free text (quotes, newlines, unicode) survive.
#[test]
fn events_round_trip() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("ev.mcap");
    let events: Vec<Record> = EventKind::ALL
        .iter()
        .enumerate()
        .map(|(i, &kind)| {
            Record::Event(recorder::EventRecord {
                t_ns: i as u64,
                kind,
                detail: format!("{kind:?} \"x\"\nline ✓ {i}"),
            })
        })
        .collect();
    write_all(&path, RecorderConfig::default(), &events);
    let rec = read_file(&path).unwrap();
    assert_eq!(per_channel(&events).events, rec.events);
}

/// The synthetic 40 ms trial the committed sample files hold (every channel).
fn sample_records() -> Vec<Record> {
    let spec = TrialSpec { duration_ms: 40, stats_every_ms: 20, ..Default::default() };
    let mut records = Trial::records(spec);
    records.push(Record::Event(recorder::EventRecord {
        t_ns: 39_000_000,
        kind: EventKind::Verdict,
        detail: "success".into(),
    }));
    records
}

fn data_dir() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/data/recording")
}

/// A file written in the JSON encoding before the switch to protobuf (committed, written by the
/// recorder as of cb9253c) still reads strictly, bit for bit, and `recover` copies it.
#[test]
fn legacy_json_file_reads_bit_for_bit() {
    let path = data_dir().join("legacy-json-40ms.mcap");
    let rec = read_file(&path).expect("legacy file reads strictly");
    assert_eq!(rec.channels["/slave/joints"].message_encoding, "json");
    assert_eq!(rec.master.len(), 40);
    assert_same_content(&rec, &per_channel(&sample_records()));
    assert_eq!(rec.run, Some(metadata()));
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("copy.mcap");
    let report = recorder::recover(&path, &out).unwrap();
    assert_eq!(report.messages_kept, rec.total_messages());
    assert_same_content(&read_file(&out).unwrap(), &per_channel(&sample_records()));
}

/// The committed protobuf sample (read by the Python tests with the official
/// `mcap-protobuf-support` decoder) is exactly what the recorder writes today, byte for byte;
/// `BILATE_REGENERATE=1` rewrites it.
#[test]
fn committed_protobuf_sample_is_what_the_recorder_writes() {
    let dir = tempfile::tempdir().unwrap();
    let fresh = dir.path().join("fresh.mcap");
    write_all(&fresh, RecorderConfig::default(), &sample_records());
    let committed = data_dir().join("protobuf-40ms.mcap");
    if std::env::var_os("BILATE_REGENERATE").is_some() {
        std::fs::copy(&fresh, &committed).unwrap();
    }
    let want = std::fs::read(&fresh).unwrap();
    assert!(std::fs::read(&committed).unwrap() == want, "regenerate with BILATE_REGENERATE=1");
    let rec = read_file(&committed).unwrap();
    assert_eq!(rec.channels["/slave/joints"].message_encoding, "protobuf");
    assert_same_content(&rec, &per_channel(&sample_records()));
}
