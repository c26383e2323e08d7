//! Fuzzing the config parser (issue 8, bad input): `DaemonConfig::parse` on (a) configs
//! assembled from the real keys (and a few wrong ones) with values of every type — zero,
//! negative, huge, NaN/Inf, empty and very long strings, arrays, tables, device paths such as
//! `/dev/zero` for the scenario file — and (b) the shipped example configs damaged byte by
//! byte. It never panics and never hangs; an error is one line; an accepted config is valid
//! (its `validate` passes again, it round-trips through its TOML form unchanged, the
//! controller accepts its settings and a recorder starts with them), so `check-config` OK
//! means `run` gets past its set-up.
//!
//! Fixed seed and case count (`BILATE_FUZZ_CASES` overrides the count), no persistence files.

mod common;

use std::cell::Cell;
use std::collections::BTreeMap;
use std::path::Path;
use std::sync::mpsc;
use std::time::Duration;

use bilateral::BilateralController;
use daemon::config::DaemonConfig;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed, TestRunner};

/// Case count of each property in CI; `BILATE_FUZZ_CASES` overrides it.
const CASES: u32 = 1500;
/// A parse takes microseconds (a sim-touch scenario file milliseconds); this only catches a
/// hang (e.g. reading an endless file).
const HANG_BOUND: Duration = Duration::from_secs(30);

fn config() -> Config {
    let env = std::env::var("BILATE_FUZZ_CASES").ok().and_then(|v| v.parse().ok());
    let cases = env.unwrap_or(CASES);
    Config { cases, rng_seed: RngSeed::Fixed(5), failure_persistence: None, ..Config::default() }
}

const KEYS: &[(&str, &str)] = &[
    ("loop", "period_s"),
    ("loop", "mode"),
    ("loop", "method"),
    ("loop", "stats_window_s"),
    ("loop", "perod_s"),
    ("ipc", "prefix"),
    ("ipc", "policy_period_s"),
    ("ipc", "command_buffer"),
    ("ipc", "max_clients"),
    ("ipc", "io_thread"),
    ("ipc", "io_poll_us"),
    ("watchdog", "hold_after_s"),
    ("watchdog", "safe_stop_after_s"),
    ("watchdog", "seq_window"),
    ("rt", "sched_fifo"),
    ("rt", "priority"),
    ("rt", "lock_memory"),
    ("rt", "cpu_affinity"),
    ("recording", "start"),
    ("recording", "dir"),
    ("recording", "file_prefix"),
    ("recording", "world_every_n"),
    ("recording.recorder", "chunk_size_bytes"),
    ("recording.recorder", "queue_capacity"),
    ("recording.recorder", "zstd_level"),
    ("recording.recorder", "rotate_max_bytes"),
    ("controller", "safe_stop_damping_n_m_s"),
    ("controller.safety", "tau_max_n_m"),
    ("controller.safety", "command_theta_margin_rad"),
    ("controller.safety", "command_max_velocity_rad_s"),
    ("controller.observer", "period_s"),
    ("backend", "kind"),
    ("backend.sim", "environment"),
    ("backend.sim", "master_theta0_rad"),
    ("backend.sim", "slave_theta0_rad"),
    ("backend.sim.plant", "substeps"),
    ("backend.sim.operator", "path_period_s"),
    ("backend.sim.operator", "stiffness_n_m_rad"),
    ("backend.sim_touch", "scenario"),
    ("backend.sim_touch", "seed"),
    ("zzz", "a"),
];

/// A TOML value literal of any type.
fn value() -> impl Strategy<Value = String> {
    let floats = prop_oneof![
        Just("0.0"),
        Just("-0.001"),
        Just("1e-9"),
        Just("0.001"),
        Just("0.02"),
        Just("0.06"),
        Just("1.0"),
        Just("1e300"),
        Just("nan"),
        Just("inf"),
        Just("-inf")
    ]
    .prop_map(str::to_string);
    let ints = prop_oneof![
        Just("0"),
        Just("1"),
        Just("-1"),
        Just("8"),
        Just("64"),
        Just("65"),
        Just("99"),
        Just("100"),
        Just("9223372036854775807"),
        Just("-9223372036854775808")
    ]
    .prop_map(str::to_string);
    let strings = prop_oneof![
        Just("\"hold\"".to_string()),
        Just("\"autonomous\"".to_string()),
        Just("\"teleop-4ch\"".to_string()),
        Just("\"sm-wo-force\"".to_string()),
        Just("\"sim-touch\"".to_string()),
        Just("\"free-space\"".to_string()),
        Just("\"\"".to_string()),
        Just("\"a b\"".to_string()),
        Just("\"/dev/zero\"".to_string()),
        Just("\"/nonexistent/s.toml\"".to_string()),
        Just(format!("\"{}\"", "x".repeat(300))),
        "[a-z/._-]{0,12}".prop_map(|s| format!("\"{s}\"")),
    ];
    let arrays = prop_oneof![
        Just("[]".to_string()),
        Just("[0.1, 0.6, 0.3]".to_string()),
        Just("[5.0, 0.6, 0.3]".to_string()),
        Just("[nan, 0.6, 0.3]".to_string()),
        Just("[0.1, 0.6]".to_string()),
        Just("[1, 100000]".to_string()),
        Just("[\"a\"]".to_string()),
    ];
    prop_oneof![
        3 => floats,
        3 => ints,
        3 => strings,
        1 => arrays,
        1 => prop_oneof![Just("true".to_string()), Just("false".to_string()), Just("{}".to_string())],
    ]
}

/// A config text from up to 12 (key, value) pairs, each table written once.
fn assembled() -> impl Strategy<Value = String> {
    proptest::collection::vec((0..KEYS.len(), value()), 0..12).prop_map(|pairs| {
        let mut tables: BTreeMap<&str, Vec<(&str, String)>> = BTreeMap::new();
        for (i, v) in pairs {
            let (t, k) = KEYS[i];
            tables.entry(t).or_default().push((k, v));
        }
        let mut text = String::new();
        for (t, kvs) in tables {
            text.push_str(&format!("[{t}]\n"));
            for (k, v) in kvs {
                text.push_str(&format!("{k} = {v}\n"));
            }
        }
        text
    })
}

/// One of the example configs with a few bytes deleted, inserted or replaced.
fn damaged() -> impl Strategy<Value = String> {
    let names = ["sim-autonomous.toml", "sim-hold.toml", "sim-teleop-4ch.toml"];
    let texts: Vec<String> = names
        .iter()
        .map(|n| std::fs::read_to_string(common::repo_root().join("configs").join(n)).unwrap())
        .collect();
    let edit = (0.0..1.0f64, 0u8..3, proptest::collection::vec(any::<u8>(), 1..8));
    (0..texts.len(), proptest::collection::vec(edit, 1..6)).prop_map(move |(i, edits)| {
        let mut bytes = texts[i].clone().into_bytes();
        for (at, kind, b) in edits {
            let pos = ((at * bytes.len() as f64) as usize).min(bytes.len());
            match kind {
                0 => {
                    bytes.drain(pos..(pos + b.len()).min(bytes.len()));
                }
                1 => {
                    bytes.splice(pos..pos, b);
                }
                _ => {
                    for (j, v) in b.iter().enumerate() {
                        if let Some(x) = bytes.get_mut(pos + j) {
                            *x = *v;
                        }
                    }
                }
            }
        }
        String::from_utf8_lossy(&bytes).into_owned()
    })
}

/// Parses `text` on a thread of its own (a hang fails instead of stalling CI) and checks the
/// outcome.
fn check(text: String) -> Result<bool, TestCaseError> {
    let (tx, rx) = mpsc::channel();
    let input = text.clone();
    std::thread::spawn(move || {
        let _ =
            tx.send(DaemonConfig::parse(&input, Path::new("fuzz.toml")).map_err(|e| e.to_string()));
    });
    let parsed = match rx.recv_timeout(HANG_BOUND) {
        Ok(p) => p,
        Err(mpsc::RecvTimeoutError::Timeout) => {
            return Err(TestCaseError::fail(format!("parse hung on:\n{text}")));
        }
        Err(mpsc::RecvTimeoutError::Disconnected) => {
            return Err(TestCaseError::fail(format!("parse panicked on:\n{text}")));
        }
    };
    match parsed {
        Err(message) => {
            prop_assert!(!message.is_empty() && message.starts_with("fuzz.toml"), "{message}");
            Ok(false)
        }
        Ok(config) => {
            prop_assert!(config.validate().is_ok());
            let again = DaemonConfig::parse(&config.to_toml(), Path::new("again.toml"));
            prop_assert!(again.is_ok(), "round trip refused: {:?}\n{text}", again.err());
            prop_assert_eq!(again.unwrap().to_toml(), config.to_toml());
            let l = &config.control;
            let controller = BilateralController::new(
                config.controller,
                l.mode.to_mode(l.method),
                config.backend.sim.theta_m0(),
                config.backend.sim.theta_s0(),
            );
            prop_assert!(controller.is_ok(), "controller refused an accepted config:\n{text}");
            // The recorder starts with its settings (its queue and chunk buffer allocate).
            let dir = tempfile::tempdir().unwrap();
            let started = recorder::Recorder::start(
                dir.path().join("r.mcap"),
                config.recording.recorder.clone(),
                daemon::supervisor::run_metadata(&config),
            );
            prop_assert!(started.is_ok(), "recorder refused an accepted config:\n{text}");
            prop_assert!(started.unwrap().0.finish().is_ok());
            prop_assert!(config.policy_every_n() >= 1);
            Ok(true)
        }
    }
}

#[test]
fn assembled_configs_never_panic_or_hang_and_accepted_ones_are_valid() {
    let mut runner = TestRunner::new(config());
    let (n, accepted) = (Cell::new(0u32), Cell::new(0u32));
    let result = runner.run(&assembled(), |text| {
        n.set(n.get() + 1);
        accepted.set(accepted.get() + u32::from(check(text)?));
        Ok(())
    });
    eprintln!("fuzz_config: {} assembled configs, {} accepted", n.get(), accepted.get());
    if let Err(e) = result {
        panic!("{e}");
    }
    assert!(accepted.get() > 0, "some assembled configs are valid");
}

#[test]
fn damaged_example_configs_never_panic_or_hang() {
    let mut runner = TestRunner::new(config());
    let n = Cell::new(0u32);
    let result = runner.run(&damaged(), |text| {
        n.set(n.get() + 1);
        check(text).map(|_| ())
    });
    eprintln!("fuzz_config: {} damaged example configs", n.get());
    if let Err(e) = result {
        panic!("{e}");
    }
}

#[test]
fn endless_config_and_scenario_files_are_refused_not_read() {
    let err = DaemonConfig::load(Path::new("/dev/zero")).expect_err("endless file");
    assert!(matches!(err, daemon::config::ConfigError::NotRegular { .. }), "{err}");
    assert_eq!(err.to_string(), "/dev/zero: not a config file: a character device");
    let dir = tempfile::tempdir().unwrap();
    let huge = dir.path().join("huge.toml");
    std::fs::write(&huge, vec![b'#'; (daemon::config::MAX_CONFIG_BYTES + 10) as usize]).unwrap();
    let err = DaemonConfig::load(&huge).expect_err("huge file");
    assert!(matches!(err, daemon::config::ConfigError::TooLarge { .. }), "{err}");
    let text = "[backend]\nkind = \"sim-touch\"\n\n[backend.sim_touch]\nscenario = \"/dev/zero\"\n";
    let err = check(text.to_string()).expect("refused within the bound");
    assert!(!err, "a config naming an endless scenario file is refused");
}
