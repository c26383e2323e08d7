//! One 7 s teleoperated trial (4ch), both devices, all contacts, no recording.
//! Target ≥ 500× real time (≤ 14 ms per trial).

use bilateral::{ControllerConfig, Mode};
use criterion::{Criterion, criterion_group, criterion_main};
use sim_touch::{Drive, Scenario, run_trial};
use std::hint::black_box;

fn trial(c: &mut Criterion) {
    let scenario =
        Scenario::from_toml("name = \"salad1\"\n[food]\nname = \"salad1\"\n", "bench").unwrap();
    let cfg = ControllerConfig::default();
    let mut seed = 0;
    let mut group = c.benchmark_group("trial_7s");
    group.sample_size(20);
    group.bench_function("teleop_4ch_salad1", |b| {
        b.iter(|| {
            seed += 1;
            black_box(
                run_trial(&scenario, Drive::Teleop(Mode::Teleop4ch), seed, &cfg, None).unwrap(),
            )
        })
    });
    group.finish();
}

criterion_group!(benches, trial);
criterion_main!(benches);
