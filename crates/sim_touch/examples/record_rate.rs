//! What recording costs a lock-step trial, part by part, in one process: the same trial
//! (salad 1, teleoperated 4ch, seed 0) without a recording (A) and with one (B), alternated
//! PAIRS times; for B the time to start the recorder, to run the trial, and to finish the file
//! (drain the writer's backlog, last chunk, summary, rename).
//! `cargo run --release -p sim_touch --features record --example record_rate -- [PAIRS] [SCENARIO.toml]`
//! (BENCHMARKS.md, Recording; `bench/record_overhead.sh` measures whole `bilated` processes).

use std::path::PathBuf;
use std::time::{Duration, Instant};

use bilateral::{ControllerConfig, Mode};
use recorder::RunMetadata;
use sim_touch::recording::TrialRecording;
use sim_touch::{Drive, Scenario, TrialSink, run_trial};

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1000.0
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 { v[n / 2] } else { (v[n / 2 - 1] + v[n / 2]) / 2.0 }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let pairs: usize = args.get(1).map_or(Ok(7), |s| s.parse())?;
    let path = args.get(2).map_or("scenarios/salad1.toml", String::as_str);
    let scenario = Scenario::from_toml(&std::fs::read_to_string(path)?, path)?;
    let drive = || Drive::Teleop(Mode::Teleop4ch);
    let controller = ControllerConfig::default();
    let dir = std::env::temp_dir().join(format!("bilate-record-rate-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let out: PathBuf = dir.join("trial.mcap");
    let (mut a, mut start, mut trial, mut finish, mut ratio) =
        (vec![], vec![], vec![], vec![], vec![]);
    for i in 0..pairs {
        let t0 = Instant::now();
        run_trial(&scenario, drive(), 0, &controller, None)?;
        let plain = t0.elapsed();

        let _ = std::fs::remove_file(&out);
        let t0 = Instant::now();
        let mut recording = TrialRecording::create(&out, RunMetadata::default())?;
        let t1 = Instant::now();
        run_trial(
            &scenario,
            drive(),
            0,
            &controller,
            Some(recording.sink() as &mut dyn TrialSink),
        )?;
        let t2 = Instant::now();
        recording.finish()?;
        let t3 = Instant::now();
        let recorded = t3 - t0;
        println!(
            "pair {}: without {:6.2} ms  with {:6.2} ms (start {:.2}, trial {:.2}, finish {:.2})  ratio {:.3}",
            i + 1,
            ms(plain),
            ms(recorded),
            ms(t1 - t0),
            ms(t2 - t1),
            ms(t3 - t2),
            ms(recorded) / ms(plain)
        );
        a.push(ms(plain));
        start.push(ms(t1 - t0));
        trial.push(ms(t2 - t1));
        finish.push(ms(t3 - t2));
        ratio.push(ms(recorded) / ms(plain));
    }
    let bytes = std::fs::metadata(&out)?.len();
    std::fs::remove_dir_all(&dir)?;
    println!(
        "median: without {:.2} ms; with: start {:.2} + trial {:.2} + finish {:.2} ms; ratio (median of pairs) {:.3}; file {bytes} bytes",
        median(a),
        median(start),
        median(trial),
        median(finish),
        median(ratio)
    );
    Ok(())
}
