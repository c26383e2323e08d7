//! Prints a trial's events and a trace of spoon, food and fork every 100 ms (debugging aid;
//! `TRACE_MS=10` for another period, `TRACE_FROM_S`/`TRACE_TO_S` for a window, `SCN_EXTRA` for
//! scenario keys, `FOOD_EXTRA` for keys of its `[food]` table, e.g. `stiffness_n_m = 9000`;
//! `REPLAY=mean` or `REPLAY=point` traces the 4ch trial's recorded master replayed as 20 ms
//! SM-4CH frames on the same partner and seed instead, as `replay_rate` does).
//! `cargo run -p sim_touch --example trial_trace -- FOOD MODE SEED`

use bilateral::{ControllerConfig, Method, Mode};
use sim_touch::replay::{MasterRecorder, ReplayPolicy, hold_means};
use sim_touch::{Drive, PolicyTiming, Sample, Scenario, TrialSink, run_trial};

struct Trace {
    every_ms: u64,
    from_s: f64,
    to_s: f64,
}

impl TrialSink for Trace {
    fn sample(&mut self, s: &Sample<'_>) {
        let k = (s.t_s * 1000.0).round() as u64;
        if k % self.every_ms == 0 && (self.from_s..=self.to_s).contains(&s.t_s) {
            let (spoon, up) = s.world.spoon();
            let c = &s.report.contacts;
            println!(
                "t={:.2} spoon=({:+.3},{:+.3},{:+.3}) food=({:+.3},{:+.3},{:+.3}) fork=({:+.3},{:+.3},{:+.3}) Fs={:.2} Ff={:.2} Fpa={:.2} Fpb={:.2} Fsp={:.2} tau_s={:+.3?} up=({:+.3},{:+.3},{:+.3})",
                s.t_s,
                spoon.x,
                spoon.y,
                spoon.z,
                s.world.food.p.x,
                s.world.food.p.y,
                s.world.food.p.z,
                s.world.fork.p.x,
                s.world.fork.p.y,
                s.world.fork.p.z,
                c.food_spoon_n,
                c.food_fork_n,
                c.food_plate_a_n,
                c.food_plate_b_n,
                c.spoon_plate_n,
                s.step.est_s.tau_res.as_slice(),
                up.x,
                up.y,
                up.z
            );
            if std::env::var("TRACE_THETA").is_ok() {
                let h = s.world.master_hand.map(|h| h.target).unwrap_or_default();
                println!(
                    "    th_m={:+.3?} th_s={:+.3?} target={:+.3?}",
                    s.world.master.theta.as_slice(),
                    s.world.slave.theta.as_slice(),
                    h.as_slice()
                );
            }
        }
    }
    fn event(&mut self, t_s: f64, kind: &str, detail: &str) {
        println!("  [{t_s:.3}] {kind}: {detail}");
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let food = args.get(1).map_or("salad1", String::as_str);
    let mode = match args.get(2).map_or("4ch", String::as_str) {
        "possym" => Mode::TeleopPossym,
        _ => Mode::Teleop4ch,
    };
    let seed: u64 = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(1);
    let env_f = |k: &str, d: f64| std::env::var(k).ok().and_then(|v| v.parse().ok()).unwrap_or(d);
    let mut trace = Trace {
        every_ms: env_f("TRACE_MS", 100.0).max(1.0) as u64,
        from_s: env_f("TRACE_FROM_S", 0.0),
        to_s: env_f("TRACE_TO_S", f64::INFINITY),
    };
    let extra = std::env::var("SCN_EXTRA").unwrap_or_default().replace("\\n", "\n");
    let food_extra = std::env::var("FOOD_EXTRA").unwrap_or_default().replace("\\n", "\n");
    let text = format!("name = \"{food}\"\n{extra}\n[food]\nname = \"{food}\"\n{food_extra}\n");
    let scenario = Scenario::from_toml(&text, "inline").unwrap();
    let cfg = ControllerConfig::default();
    let s = match std::env::var("REPLAY").as_deref() {
        Ok(how) => {
            let mut rec = MasterRecorder::new(if how == "mean" { 0.001 } else { 0.02 });
            run_trial(&scenario, Drive::Teleop(Mode::Teleop4ch), seed, &cfg, Some(&mut rec))
                .unwrap();
            let frames = if how == "mean" { hold_means(&rec.frames, 20) } else { rec.frames };
            let mut policy = ReplayPolicy::new(frames, 1.0, 9);
            let timing = PolicyTiming { period_s: 0.02, latency_s: 0.02 };
            let drive = Drive::Autonomous { method: Method::Sm4ch, policy: &mut policy, timing };
            run_trial(&scenario, drive, seed, &cfg, Some(&mut trace)).unwrap()
        }
        Err(_) => run_trial(&scenario, Drive::Teleop(mode), seed, &cfg, Some(&mut trace)).unwrap(),
    };
    println!("{}", serde_json::to_string(&s).unwrap());
}
