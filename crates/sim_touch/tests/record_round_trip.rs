//! A recorded 7 s trial reads back with 7000 samples per device channel, bit-equal to what
//! the simulation produced, in order, with monotonic log times; the file describes its run. Its
//! `/world` (moved to the writer packed) equals the heap `WorldSample` of each sample.
#![cfg(feature = "record")]

use bilateral::{ControllerConfig, Mode};
use recorder::{RunMetadata, WorldSample, read_file};
use sim_touch::{
    Drive, Sample, Scenario, TrialSink,
    record::{McapTrialSink, world_sample},
    run_trial,
};

/// Records into MCAP and keeps the slave/master angles as produced.
struct Tee {
    mcap: McapTrialSink,
    slave: Vec<[f64; 3]>,
    master_tau_res: Vec<[f64; 3]>,
    world: Vec<WorldSample>,
}

impl TrialSink for Tee {
    fn sample(&mut self, s: &Sample<'_>) {
        let e = &s.step.est_s;
        self.slave.push([e.theta[0], e.theta[1], e.theta[2]]);
        let m = &s.step.est_m;
        self.master_tau_res.push([m.tau_res[0], m.tau_res[1], m.tau_res[2]]);
        let t_ns = self.world.len() as u64 * 1_000_000;
        self.world.push(world_sample(s.world, &s.report.contacts, t_ns));
        self.mcap.sample(s);
    }
    fn event(&mut self, t_s: f64, kind: &str, detail: &str) {
        self.mcap.event(t_s, kind, detail);
    }
}

#[test]
fn a_recorded_trial_reads_back_sample_for_sample() {
    let dir = std::env::temp_dir().join(format!("bilate-rt-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("trial.mcap");
    let _ = std::fs::remove_file(&path);
    let scenario =
        Scenario::from_toml("name = \"pasta\"\n[food]\nname = \"pasta\"\n", "t").unwrap();
    let meta = RunMetadata {
        seed: 5,
        method: "teleop-4ch".into(),
        mode: "teleop-4ch".into(),
        scenario_name: scenario.name.clone(),
        code_version: "test".into(),
        period_s: 1e-3,
        scenario_toml: scenario.to_toml(),
        config_toml: String::new(),
        extra: Default::default(),
    };
    let mut tee = Tee {
        mcap: McapTrialSink::create(&path, meta).unwrap(),
        slave: vec![],
        master_tau_res: vec![],
        world: vec![],
    };
    let summary = run_trial(
        &scenario,
        Drive::Teleop(Mode::Teleop4ch),
        5,
        &ControllerConfig::default(),
        Some(&mut tee),
    )
    .unwrap();
    let Tee { mcap, slave, master_tau_res, world } = tee;
    let (report, lost) = mcap.finish().unwrap();
    assert_eq!(lost, 0);
    assert_eq!(report.dropped_records, 0);

    let rec = read_file(&path).unwrap();
    assert_eq!(rec.slave.len(), 7000);
    assert_eq!(rec.master.len(), 7000);
    assert_eq!(rec.world.len(), 7000);
    assert_eq!(rec.commands.len(), 7000);
    for (k, s) in rec.slave.iter().enumerate() {
        assert_eq!(s.theta, slave[k], "slave sample {k}");
        assert_eq!(s.t_ns, k as u64 * 1_000_000, "log time of sample {k}");
    }
    for (k, m) in rec.master.iter().enumerate() {
        assert_eq!(m.tau_res, master_tau_res[k], "master τres sample {k}");
    }
    for (k, w) in rec.world.iter().enumerate() {
        assert_eq!(w, &world[k], "world sample {k}");
    }
    assert!(rec.events.iter().any(|e| e.detail == "success" || e.detail.contains(" at ")));
    // The file explains itself: the scenario and seed in it reproduce the trajectory.
    let run = rec.run.expect("bilate.run metadata");
    let again = Scenario::from_toml(&run.scenario_toml, "recorded").unwrap();
    let replay = run_trial(
        &again,
        Drive::Teleop(Mode::Teleop4ch),
        run.seed,
        &ControllerConfig::default(),
        None,
    )
    .unwrap();
    assert_eq!(replay.hash, summary.hash);
    std::fs::remove_dir_all(&dir).ok();
}
