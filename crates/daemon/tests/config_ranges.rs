//! Issue 15: every number of a daemon config is checked against its documented range.
//! Generated from the schema, not listed by hand: the default config with every optional key
//! set is serialised, and each numeric leaf (array elements included) in turn is replaced by
//! NaN, ±inf, 0, −1, ±1e300, `f64::MAX` and, for integers, −1, `u32::MAX`, `i64::MAX` and
//! `i64::MIN` (floats in integer fields too). Each is refused with one line naming the key,
//! or accepted only when `CONFIG_RANGES` says the value is valid (and then the controller
//! accepts the config). The range table and the schema name the same keys, and
//! `docs/ranges.md` holds the table as rendered.

use std::path::Path;

use bilateral::BilateralController;
use daemon::config::{CONFIG_RANGES, DaemonConfig};
use sim_touch::ranges;

/// The default config with every optional key given.
fn full_config() -> toml::Value {
    let mut c = DaemonConfig::default();
    c.watchdog.hold_after_s = Some(0.06);
    c.recording.recorder.rotate_max_bytes = Some(1 << 30);
    c.recording.recorder.rotate_max_duration_s = Some(600.0);
    c.recording.recorder.spare_world_buffers = Some(64);
    c.rt.cpu_affinity = vec![0];
    let v = toml::Value::try_from(&c).unwrap();
    DaemonConfig::parse(&toml::to_string(&v).unwrap(), Path::new("full.toml"))
        .expect("the full config is valid");
    v
}

fn bad_values(integer: bool) -> Vec<(toml::Value, f64)> {
    use toml::Value as V;
    let floats = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 0.0, -1.0, -1e300, 1e300, f64::MAX];
    let mut out: Vec<_> = floats.iter().map(|&f| (V::Float(f), f)).collect();
    if integer {
        for i in [0, -1, i64::from(u32::MAX), i64::MAX, i64::MIN] {
            out.push((V::Integer(i), i as f64));
        }
    }
    out
}

#[test]
fn every_number_outside_its_documented_range_is_refused_naming_its_key() {
    let base = full_config();
    let all = ranges::numeric_leaves(&base);
    assert!(all.len() >= 70, "{} numeric leaves", all.len());
    let (mut refused, mut accepted) = (0, 0);
    for leaf in &all {
        let key = &leaf.key;
        let row = ranges::row(CONFIG_RANGES, key)
            .unwrap_or_else(|| panic!("`{key}` has no row in CONFIG_RANGES"));
        for (value, as_f64) in bad_values(leaf.integer) {
            let text = toml::to_string(&ranges::with_leaf(&base, leaf, value.clone())).unwrap();
            match DaemonConfig::parse(&text, Path::new("leaf.toml")) {
                Ok(c) => {
                    assert!(
                        row.range.contains(as_f64),
                        "`{key}` = {value} accepted but outside {}",
                        row.range
                    );
                    let sim = &c.backend.sim;
                    let mode = c.control.mode.to_mode(c.control.method);
                    let made = BilateralController::new(
                        c.controller,
                        mode,
                        sim.theta_m0(),
                        sim.theta_s0(),
                    );
                    assert!(made.is_ok(), "`{key}` = {value}: the controller refuses it");
                    accepted += 1;
                }
                Err(e) => {
                    let e = e.to_string();
                    assert!(e.starts_with("leaf.toml: "), "{e}");
                    assert!(
                        e.contains(key.as_str()) || row.range.contains(as_f64),
                        "`{key}` = {value}: the error must name the key: {e}"
                    );
                    assert_eq!(e.lines().count(), 1, "{e}");
                    assert!(e.len() < 300, "`{key}` = {value}: a short message: {e}");
                    refused += 1;
                }
            }
        }
    }
    eprintln!("config_ranges: {} leaves, {refused} refused, {accepted} accepted", all.len());
    assert!(refused > 5 * all.len(), "most of these values are out of every range");
}

#[test]
fn the_range_table_names_exactly_the_schemas_numbers() {
    let keys = ranges::numeric_keys(&full_config());
    for row in CONFIG_RANGES {
        assert!(
            keys.iter().any(|k| k == row.key),
            "row `{}` is not a number of the schema",
            row.key
        );
        let n = CONFIG_RANGES.iter().filter(|r| r.key == row.key).count();
        assert_eq!(n, 1, "`{}` has {n} rows", row.key);
    }
    assert_eq!(keys.len(), CONFIG_RANGES.len());
}

#[test]
fn docs_ranges_md_holds_the_table_as_rendered() {
    let doc = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/ranges.md");
    let text = std::fs::read_to_string(&doc).unwrap();
    let table = ranges::markdown(CONFIG_RANGES);
    assert!(
        text.contains(&table),
        "docs/ranges.md's config table differs from CONFIG_RANGES; it should hold:\n{table}"
    );
}

#[test]
fn a_huge_policy_period_is_named_once_and_short() {
    // Issue 15, case 5: `policy_period_s = 1e300` was reported as a 300-digit number in
    // `watchdog.safe_stop_after_s`'s message.
    let e = DaemonConfig::parse("[ipc]\npolicy_period_s = 1e300\n", Path::new("x.toml"))
        .unwrap_err()
        .to_string();
    assert_eq!(e, "x.toml: `ipc.policy_period_s` must be within (0, 1], got 1e300");
    let e = DaemonConfig::parse("[loop]\nstats_window_s = 1e300\n", Path::new("x.toml"))
        .unwrap_err()
        .to_string();
    assert_eq!(e, "x.toml: `loop.stats_window_s` must be within (0, 3600], got 1e300");
}

#[test]
fn a_nul_in_the_service_prefix_is_refused() {
    // Issue 15, case 5: passed check-config, failed only at run.
    let e = DaemonConfig::parse("[ipc]\nprefix = \"bi\\u0000late/\"\n", Path::new("x.toml"))
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("x.toml: `ipc.prefix` must be"), "{e}");
}
