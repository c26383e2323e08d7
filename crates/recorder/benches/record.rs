//! Encode + write a synthetic 7 s trial (7000 samples × every channel) to an MCAP file, and the
//! producer-side cost of handing records to the threaded recorder.
//!
//! `cargo bench -p recorder --bench record -- --quick`; the file size of each variant is
//! printed before the timings.

use std::path::Path;
use std::time::{Duration, Instant};

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use recorder::synthetic::{Trial, TrialSpec};
use recorder::{McapSink, Record, Recorder, RecorderConfig, RunMetadata, Summary};

fn metadata() -> RunMetadata {
    RunMetadata {
        seed: 1,
        method: "4ch".into(),
        mode: "teleop".into(),
        scenario_name: "bench".into(),
        code_version: env!("CARGO_PKG_VERSION").into(),
        period_s: 0.001,
        scenario_toml: "[scenario]\nname = \"bench\"\n".into(),
        config_toml: "[recorder]\n".into(),
        extra: Default::default(),
    }
}

fn write(path: &Path, config: &RecorderConfig, records: &[Record]) -> Summary {
    let mut sink = McapSink::create(path, config.clone(), metadata()).unwrap();
    for r in records {
        sink.write(r).unwrap();
    }
    sink.finish().unwrap()
}

fn bench(c: &mut Criterion) {
    let records = Trial::records(TrialSpec::default());
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bench.mcap");
    let variants = [
        ("sink_7s_trial_zstd3", RecorderConfig::default()),
        ("sink_7s_trial_zstd9", RecorderConfig { zstd_level: 9, ..Default::default() }),
    ];
    for (name, config) in &variants {
        let s = write(&path, config, &records);
        eprintln!(
            "{name}: {} records, {} messages, {} file(s), {} bytes ({:.2} MB)",
            s.records,
            s.messages,
            s.files.len(),
            s.bytes,
            s.bytes as f64 / 1e6
        );
    }

    let mut g = c.benchmark_group("record");
    g.sample_size(10);
    g.measurement_time(Duration::from_secs(5));
    g.throughput(Throughput::Elements(records.len() as u64));
    for (name, config) in &variants {
        g.bench_function(*name, |b| b.iter(|| write(&path, config, &records)));
    }
    // The real-time side: push a whole trial into a ring big enough to hold it (the writer
    // drains concurrently; only the pushes are timed).
    g.bench_function("try_push_7s_trial", |b| {
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            for _ in 0..iters {
                let config = RecorderConfig { queue_capacity: records.len(), ..Default::default() };
                let (rec, mut sink) = Recorder::start(&path, config, metadata()).unwrap();
                let batch = records.clone();
                let t = Instant::now();
                for r in batch {
                    assert!(sink.try_push(r));
                }
                total += t.elapsed();
                rec.finish().unwrap();
            }
            total
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
