//! Fuzzing the scenario parser (issue 8, bad input): every shipped scenario, resolved to its
//! full TOML form, with random leaves replaced by hostile values (zero, negative, huge,
//! NaN/Inf, wrong types, empty or long strings, empty arrays), random keys added, and the
//! files damaged byte by byte. `Scenario::from_toml` never panics and never hangs; an error is
//! one line naming the origin; an accepted scenario builds a scene (`Scene::new`) without a
//! panic, so `bilated sim` / the sim-touch backend either run it or refuse it cleanly.
//!
//! Fixed seed and case count (`BILATE_FUZZ_CASES` overrides the count), no persistence files.

use std::cell::Cell;
use std::sync::mpsc;
use std::time::Duration;

use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed, TestRunner};
use sim_touch::{Scenario, Scene};

/// Case count of each property in CI; `BILATE_FUZZ_CASES` overrides it.
const CASES: u32 = 600;
/// A parse and a scene take milliseconds; this only catches a hang.
const HANG_BOUND: Duration = Duration::from_secs(30);

fn config() -> Config {
    let env = std::env::var("BILATE_FUZZ_CASES").ok().and_then(|v| v.parse().ok());
    let cases = env.unwrap_or(CASES);
    Config { cases, rng_seed: RngSeed::Fixed(6), failure_persistence: None, ..Config::default() }
}

/// The shipped scenarios, each resolved to every key (`Scenario::to_toml`).
fn resolved_scenarios() -> Vec<toml::Table> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios");
    let mut out = Vec::new();
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let s = Scenario::load(&path).unwrap();
            out.push(toml::from_str(&s.to_toml()).unwrap());
        }
    }
    assert!(out.len() >= 10, "the shipped scenarios");
    out
}

fn hostile() -> impl Strategy<Value = toml::Value> {
    use toml::Value as V;
    prop_oneof![
        prop_oneof![
            Just(0.0),
            Just(-1.0),
            Just(-1e-9),
            Just(1e300),
            Just(-1e300),
            Just(f64::NAN),
            Just(f64::INFINITY),
            Just(f64::NEG_INFINITY),
            Just(1e-300)
        ]
        .prop_map(V::Float),
        prop_oneof![Just(0i64), Just(-1), Just(i64::MAX), Just(i64::MIN), Just(1_000_000)]
            .prop_map(V::Integer),
        prop_oneof![Just(String::new()), Just("x".repeat(500)), Just("pasta".into())]
            .prop_map(V::String),
        Just(V::Boolean(true)),
        Just(V::Array(vec![])),
        Just(V::Array(vec![V::Float(f64::NAN); 3])),
        Just(V::Table(toml::Table::new())),
    ]
}

fn leaf_count(v: &toml::Value) -> usize {
    match v {
        toml::Value::Table(t) => t.values().map(leaf_count).sum(),
        toml::Value::Array(a) if !a.is_empty() => a.iter().map(leaf_count).sum(),
        _ => 1,
    }
}

/// One edit of a leaf: a hostile value, or a plausible one (a number scaled).
#[derive(Debug, Clone)]
enum Edit {
    Replace(toml::Value),
    Scale(f64),
}

/// Applies `edit` to the `index`-th leaf of a depth-first walk; `true` once done.
fn set_leaf(v: &mut toml::Value, index: &mut usize, edit: &Edit) -> bool {
    match v {
        toml::Value::Table(t) => t.iter_mut().any(|(_, x)| set_leaf(x, index, edit)),
        toml::Value::Array(a) if !a.is_empty() => a.iter_mut().any(|x| set_leaf(x, index, edit)),
        leaf if *index == 0 => {
            match (edit, &*leaf) {
                (Edit::Replace(new), _) => *leaf = new.clone(),
                (Edit::Scale(k), toml::Value::Float(x)) => *leaf = toml::Value::Float(x * k),
                (Edit::Scale(k), toml::Value::Integer(x)) => {
                    *leaf = toml::Value::Integer((*x as f64 * k) as i64)
                }
                _ => {}
            }
            true
        }
        _ => {
            *index -= 1;
            false
        }
    }
}

/// Applies `edit` to the `pick`-th leaf (modulo the leaf count) of `table`.
fn edit_leaf(table: &mut toml::Table, pick: usize, edit: &Edit) {
    let mut root = toml::Value::Table(std::mem::take(table));
    let mut index = pick % leaf_count(&root).max(1);
    set_leaf(&mut root, &mut index, edit);
    if let toml::Value::Table(t) = root {
        *table = t;
    }
}

fn mutated(bases: Vec<toml::Table>) -> impl Strategy<Value = String> {
    let edit = prop_oneof![
        hostile().prop_map(Edit::Replace),
        prop_oneof![0.0..0.9f64, 0.9..1.1f64, 1.1..3.0f64].prop_map(Edit::Scale),
    ];
    let edits = proptest::collection::vec((any::<usize>(), edit), 1..5);
    let extra = proptest::option::of("[a-z_]{1,10}");
    (0..bases.len(), edits, extra, any::<bool>(), 0.0..1.0f64).prop_map(
        move |(i, edits, extra, cut, at)| {
            let mut t = bases[i].clone();
            for (pick, edit) in &edits {
                edit_leaf(&mut t, *pick, edit);
            }
            if let Some(k) = extra {
                t.insert(k, toml::Value::Integer(1));
            }
            let text = toml::to_string(&t).unwrap_or_default();
            if cut {
                // A damaged file: cut at a character boundary.
                let mut n = (at * text.len() as f64) as usize;
                while !text.is_char_boundary(n) {
                    n -= 1;
                }
                text[..n].to_string()
            } else {
                text
            }
        },
    )
}

fn check(text: String) -> Result<bool, TestCaseError> {
    if let Ok(trace) = std::env::var("BILATE_FUZZ_TRACE") {
        // The input about to be tried, for a crash that no test harness can catch (abort).
        std::fs::write(trace, &text).unwrap();
    }
    let (tx, rx) = mpsc::channel();
    let input = text.clone();
    std::thread::spawn(move || {
        let outcome = match Scenario::from_toml(&input, "fuzz.toml") {
            Ok(s) => Ok(Scene::new(&s, 3, true).is_ok()),
            Err(e) => Err(e.to_string()),
        };
        let _ = tx.send(outcome);
    });
    match rx.recv_timeout(HANG_BOUND) {
        Ok(Ok(_built)) => Ok(true),
        Ok(Err(message)) => {
            prop_assert!(message.contains("fuzz.toml"), "{message}");
            prop_assert_eq!(message.lines().count(), 1, "{}", message);
            Ok(false)
        }
        Err(mpsc::RecvTimeoutError::Timeout) => Err(TestCaseError::fail(format!("hang:\n{text}"))),
        Err(mpsc::RecvTimeoutError::Disconnected) => {
            Err(TestCaseError::fail(format!("panic (parse or scene) on:\n{text}")))
        }
    }
}

#[test]
fn hostile_scenarios_never_panic_or_hang() {
    let mut runner = TestRunner::new(config());
    let (n, accepted) = (Cell::new(0u32), Cell::new(0u32));
    let result = runner.run(&mutated(resolved_scenarios()), |text| {
        n.set(n.get() + 1);
        accepted.set(accepted.get() + u32::from(check(text)?));
        Ok(())
    });
    eprintln!(
        "fuzz_scenario: {} hostile scenarios, {} accepted and built",
        n.get(),
        accepted.get()
    );
    if let Err(e) = result {
        panic!("{e}");
    }
}

#[test]
fn endless_and_huge_scenario_files_are_refused_not_read() {
    // A device is refused from its metadata, before it is opened.
    let err = Scenario::load(std::path::Path::new("/dev/zero")).expect_err("endless file");
    assert!(matches!(err, sim_touch::ScenarioError::NotRegular { .. }), "{err}");
    assert_eq!(err.to_string(), "/dev/zero: not a scenario file: a character device");
    // A regular file above the limit is read only up to it.
    let path = std::env::temp_dir().join(format!("bilate-huge-{}.toml", std::process::id()));
    let big = vec![b'#'; (sim_touch::scenario::MAX_SCENARIO_BYTES + 10) as usize];
    std::fs::write(&path, big).unwrap();
    let err = Scenario::load(&path).expect_err("huge file");
    std::fs::remove_file(&path).unwrap();
    assert!(matches!(err, sim_touch::ScenarioError::TooLarge { .. }), "{err}");
}
