//! One `NativePolicy::step` of the paper-size model (2 LSTM layers × 50, 9 → 9, residual).
//!
//! `cargo bench -p policy --bench step` — criterion's estimate, then p50/p99 of 100 000 steps
//! timed one by one (target p50 ≤ 5 µs).

use std::hint::black_box;
use std::time::Instant;

use criterion::{Criterion, criterion_group, criterion_main};
use policy::synthetic::{SplitMix64, SyntheticModel};
use policy::{Method, NativePolicy};

fn load(method: Method) -> (tempfile::TempDir, NativePolicy) {
    let dir = tempfile::tempdir().expect("temp dir");
    SyntheticModel::paper(method, "residual", 7).write(dir.path()).expect("write model");
    let policy = NativePolicy::load(dir.path()).expect("load model");
    (dir, policy)
}

fn inputs(n: usize) -> Vec<[f64; 9]> {
    let mut rng = SplitMix64::new(3);
    (0..n).map(|_| std::array::from_fn(|_| 0.5 * rng.symmetric())).collect()
}

fn percentiles(method: Method) {
    let (_dir, mut policy) = load(method);
    let xs = inputs(1024);
    let mut times = Vec::with_capacity(100_000);
    for i in 0..100_000 {
        let x = &xs[i % xs.len()];
        let t0 = Instant::now();
        black_box(policy.step(black_box(x)));
        times.push(t0.elapsed().as_nanos() as u64);
    }
    times.sort_unstable();
    let p = |q: f64| times[((times.len() - 1) as f64 * q) as usize] as f64 / 1000.0;
    println!(
        "policy step {}: p50 {:.2} µs, p90 {:.2} µs, p99 {:.2} µs (100000 steps)",
        method.name(),
        p(0.5),
        p(0.9),
        p(0.99)
    );
}

fn bench(c: &mut Criterion) {
    for method in [Method::Sm4ch, Method::SmWoForce] {
        let (_dir, mut policy) = load(method);
        let xs = inputs(1024);
        let mut i = 0;
        c.bench_function(&format!("policy_step_{}", method.name()), |b| {
            b.iter(|| {
                i = (i + 1) % xs.len();
                black_box(policy.step(black_box(&xs[i])))
            })
        });
        percentiles(method);
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
