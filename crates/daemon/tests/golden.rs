//! Golden trials: hashes computed once and committed (`tests/data/golden/golden.json`), which
//! must hold on every machine (x86-64 with or without AVX-512, aarch64). A trial's hash covers
//! both devices' angles and the food's position every 1 ms, so one last-bit difference of the
//! world's arithmetic (a libm that dispatches on the CPU) or of the policy's (a kernel whose
//! summation order depends on the CPU) anywhere in 7 s changes it.
//!
//! - `bilated sim --method teleop-4ch`: the world, both humans and the 4ch law;
//! - autonomous SM-4CH trials with the shipped model (`tests/data/golden/model`) through the
//!   native LSTM, as `bilate eval` runs them.
//!
//! `tests/data/golden/regenerate.py` rewrites the file after a deliberate change of the world
//! or the policy arithmetic (say so in the commit).

use std::path::{Path, PathBuf};
use std::process::Command;

use bilateral::{CommandFrame, ControllerConfig, Method, StateFrame};
use policy::NativePolicy;
use sim_touch::{Drive, PolicyTiming, Scenario, run_trial};

#[derive(serde::Deserialize)]
struct Golden {
    teleop_4ch: Vec<GoldenTrial>,
    autonomous_native: Vec<GoldenTrial>,
}

#[derive(serde::Deserialize)]
struct GoldenTrial {
    scenario: String,
    seed: u64,
    success: bool,
    reason: Option<String>,
    hash: String,
}

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn golden() -> Golden {
    let path = root().join("tests/data/golden/golden.json");
    let text = std::fs::read_to_string(&path).expect("tests/data/golden/golden.json");
    serde_json::from_str(&text).expect("golden.json parses")
}

fn scenario_file(name: &str) -> PathBuf {
    root().join("scenarios").join(format!("{name}.toml"))
}

#[test]
fn bilated_sim_teleop_4ch_gives_the_golden_hashes() {
    let cases = golden().teleop_4ch;
    assert_eq!(cases.len(), 6, "3 scenarios x 2 seeds");
    for case in cases {
        let out = Command::new(env!("CARGO_BIN_EXE_bilated"))
            .args(["sim", "--method", "teleop-4ch", "--json", "--seed", &case.seed.to_string()])
            .arg("--scenario")
            .arg(scenario_file(&case.scenario))
            .output()
            .expect("run bilated sim");
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let summary: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON line");
        let what = format!("teleop-4ch {} seed {}", case.scenario, case.seed);
        assert_eq!(summary["hash"].as_str(), Some(case.hash.as_str()), "{what}");
        assert_eq!(summary["success"].as_bool(), Some(case.success), "{what}");
        assert_eq!(summary["reason"].as_str(), case.reason.as_deref(), "{what}");
    }
}

/// The native LSTM as the lock-step trial's policy (what `bilate_sim.run_batch` does with a
/// `NativePolicy`).
struct Native(NativePolicy);

impl sim_touch::Policy for Native {
    fn reset(&mut self) {
        self.0.reset();
    }

    fn command(&mut self, state: &StateFrame) -> CommandFrame {
        CommandFrame {
            seq: state.seq,
            time_ns: state.time_ns,
            episode: state.episode,
            dims: self.0.header().output_dim as u32,
            cmd: self.0.step(&state.slave),
        }
    }
}

#[test]
fn autonomous_trials_of_the_shipped_model_through_the_native_lstm_give_the_golden_hashes() {
    let model = NativePolicy::load(root().join("tests/data/golden/model")).expect("golden model");
    assert_eq!(model.header().method, policy::Method::Sm4ch);
    let cases = golden().autonomous_native;
    assert_eq!(cases.len(), 6, "3 scenarios x 2 seeds");
    for case in cases {
        let scenario = Scenario::load(&scenario_file(&case.scenario)).expect("scenario");
        let mut policy = Native(model.clone());
        let drive = Drive::Autonomous {
            method: Method::Sm4ch,
            policy: &mut policy,
            timing: PolicyTiming::default(),
        };
        let r = run_trial(&scenario, drive, case.seed, &ControllerConfig::default(), None)
            .expect("trial runs");
        let what = format!("autonomous {} seed {}", case.scenario, case.seed);
        assert_eq!(format!("{:016x}", r.hash), case.hash, "{what}");
        assert_eq!(r.verdict.success, case.success, "{what}");
        assert_eq!(r.verdict.reason.map(|x| x.name()), case.reason.as_deref(), "{what}");
    }
}
