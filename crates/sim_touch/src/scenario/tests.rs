use super::*;

#[test]
fn a_minimal_scenario_takes_the_defaults() {
    let s = Scenario::from_toml("name = \"x\"\n[food]\nname = \"pasta\"\n", "x.toml").unwrap();
    assert_eq!(s.duration_s, 7.0);
    assert_eq!(s.food_params().name, "pasta");
    assert!(s.plant.encoder_counts_per_rev > 0, "realistic plant by default");
    let back = Scenario::from_toml(&s.to_toml(), "round-trip").unwrap();
    assert_eq!(back, s);
}

#[test]
fn errors_name_the_key() {
    let unknown = "name = \"x\"\n[food]\nname = \"pasta\"\n[world]\nplate_rasie_m = 0.02\n";
    let e = Scenario::from_toml(unknown, "s.toml").unwrap_err().to_string();
    assert!(e.contains("plate_rasie_m") && e.contains("s.toml") && !e.contains('\n'), "{e}");

    let negative = "name = \"x\"\n[food]\nname = \"pasta\"\nmass_kg = -0.1\n";
    let e = Scenario::from_toml(negative, "s.toml").unwrap_err().to_string();
    assert!(e.contains("food.mass_kg"), "{e}");

    let missing = "name = \"x\"\n[food]\nname = \"cheesecake\"\n";
    let e = Scenario::from_toml(missing, "s.toml").unwrap_err().to_string();
    assert!(e.contains("food.name") && e.contains("cheesecake"), "{e}");

    let no_food = "name = \"x\"\n";
    let e = Scenario::from_toml(no_food, "s.toml").unwrap_err().to_string();
    assert!(e.contains("food"), "{e}");
}
