//! Issue 15: every number of a scenario is checked against its documented range. Generated
//! from the schema, not listed by hand: a valid scenario with every optional key set is
//! serialised, and each numeric leaf (array elements included) in turn is replaced by NaN,
//! ±inf, 0, a negative number, 1e300, the type's maximum (f64::MAX; u32::MAX and i64::MAX for
//! integers) and a float where an integer belongs. Each is refused with one line naming the
//! key, or accepted only when `SCENARIO_RANGES` says the value is valid (and then a scene is
//! built or refused without a panic). The range table and the schema name the same keys,
//! and `docs/ranges.md` holds the table as rendered.

use sim_touch::ranges::{self, Row};
use sim_touch::scenario::SCENARIO_RANGES;
use sim_touch::{FoodParams, Scenario, Scene};

/// salad1 with every optional key given (the food's overrides at their catalogue values).
fn full_scenario() -> toml::Value {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/salad1.toml");
    let s = Scenario::load(&path).unwrap();
    let mut v: toml::Value = toml::from_str(&s.to_toml()).unwrap();
    let mut food = toml::Value::try_from(FoodParams::named(&s.food.name).unwrap()).unwrap();
    food.as_table_mut().unwrap().remove("trained");
    v.as_table_mut().unwrap().insert("food".into(), food);
    let text = toml::to_string(&v).unwrap();
    Scenario::from_toml(&text, "full.toml").expect("the full scenario is valid");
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
    let base = full_scenario();
    let all = ranges::numeric_leaves(&base);
    assert!(all.len() >= 50, "{} numeric leaves", all.len());
    let (mut refused, mut accepted) = (0, 0);
    for leaf in &all {
        let key = &leaf.key;
        let row: &Row = ranges::row(SCENARIO_RANGES, key)
            .unwrap_or_else(|| panic!("`{key}` has no row in SCENARIO_RANGES"));
        for (value, as_f64) in bad_values(leaf.integer) {
            let text = toml::to_string(&ranges::with_leaf(&base, leaf, value.clone())).unwrap();
            match Scenario::from_toml(&text, "leaf.toml") {
                Ok(s) => {
                    // A float in an integer field never parses; so `as_f64` is the value.
                    assert!(
                        row.range.contains(as_f64),
                        "`{key}` = {value} accepted but outside {}",
                        row.range
                    );
                    // A scene is built, or refused (e.g. a plate out of reach), without a panic.
                    let _ = Scene::new(&s, 0, true);
                    accepted += 1;
                }
                Err(e) => {
                    let e = e.to_string();
                    let leaf = key.rsplit('.').next().unwrap();
                    assert!(e.starts_with("leaf.toml: "), "{e}");
                    assert!(
                        e.contains(key.as_str())
                            || (e.contains(leaf) && !row.range.contains(as_f64)),
                        "`{key}` = {value}: the error must name the key: {e}"
                    );
                    assert_eq!(e.lines().count(), 1, "{e}");
                    assert!(e.len() < 300, "`{key}` = {value}: a short message: {e}");
                    refused += 1;
                }
            }
        }
    }
    eprintln!("scenario_ranges: {} leaves, {refused} refused, {accepted} accepted", all.len());
    assert!(refused > 5 * all.len(), "most of these values are out of every range");
}

#[test]
fn the_range_table_names_exactly_the_schemas_numbers() {
    let keys = ranges::numeric_keys(&full_scenario());
    for row in SCENARIO_RANGES {
        assert!(
            keys.iter().any(|k| k == row.key),
            "row `{}` is not a number of the schema",
            row.key
        );
        let n = SCENARIO_RANGES.iter().filter(|r| r.key == row.key).count();
        assert_eq!(n, 1, "`{}` has {n} rows", row.key);
    }
    assert_eq!(keys.len(), SCENARIO_RANGES.len());
}

#[test]
fn docs_ranges_md_holds_the_table_as_rendered() {
    let doc = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/ranges.md");
    let text = std::fs::read_to_string(&doc).unwrap();
    let table = ranges::markdown(SCENARIO_RANGES);
    assert!(
        text.contains(&table),
        "docs/ranges.md's scenario table differs from SCENARIO_RANGES; it should hold:\n{table}"
    );
}

#[test]
fn a_huge_pushback_count_is_refused_not_allocated() {
    // Issue 15, case 1: `pushbacks = 4000000000` aborted allocating 32 GB.
    let text = "name = \"x\"\n[food]\nname = \"salad1\"\n[partner]\npushbacks = 4000000000\n";
    let e = Scenario::from_toml(text, "s.toml").unwrap_err().to_string();
    assert_eq!(e, "s.toml: partner.pushbacks must be within [0, 16], got 4000000000");
}

#[test]
fn a_nan_operator_stiffness_is_refused() {
    // Issue 15, case 2: `[operator] stiffness_n_m_rad = [nan, 1, 1]` passed validation.
    let text =
        "name = \"x\"\n[food]\nname = \"salad1\"\n[operator]\nstiffness_n_m_rad = [nan, 1, 1]\n";
    let e = Scenario::from_toml(text, "s.toml").unwrap_err().to_string();
    assert_eq!(e, "s.toml: operator.stiffness_n_m_rad element 0 must be within [0, 1000], got NaN");
}

#[test]
fn fifos_and_directories_are_refused_without_blocking() {
    let dir = std::env::temp_dir().join(format!("bilate-fifo-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let fifo = dir.join("scenario.toml");
    let _ = std::fs::remove_file(&fifo);
    let made = std::process::Command::new("mkfifo").arg(&fifo).status().unwrap();
    assert!(made.success());
    let e = Scenario::load(&fifo).unwrap_err().to_string();
    assert_eq!(e, format!("{}: not a scenario file: a FIFO", fifo.display()));
    let e = Scenario::load(&dir).unwrap_err().to_string();
    assert_eq!(e, format!("{}: not a scenario file: a directory", dir.display()));
    std::fs::remove_dir_all(&dir).unwrap();
}
