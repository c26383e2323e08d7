use super::*;

fn parse(text: &str) -> Result<DaemonConfig, String> {
    DaemonConfig::parse(text, Path::new("x.toml")).map_err(|e| e.to_string())
}

#[test]
fn an_empty_file_is_the_default_configuration() {
    let c = parse("").unwrap();
    assert_eq!(c, DaemonConfig::default());
    assert_eq!(c.policy_every_n(), 20);
    assert_eq!(c.staleness().hold_after_s, 0.060);
}

#[test]
fn an_unknown_key_is_named_with_its_table() {
    let e = parse("[loop]\nperod_s = 0.001\n").unwrap_err();
    assert_eq!(e, "x.toml: unknown field `perod_s` in [loop]");
    let e = parse("[backend.sim.operator]\nstiff = 1\n").unwrap_err();
    assert_eq!(e, "x.toml: unknown field `stiff` in [backend.sim.operator]");
    let e = parse("bogus = 1\n").unwrap_err();
    assert_eq!(e, "x.toml: unknown field `bogus` at the top level");
}

#[test]
fn a_wrong_type_names_the_dotted_key() {
    let e = parse("[ipc]\npolicy_period_s = \"fast\"\n").unwrap_err();
    assert!(e.starts_with("x.toml: `ipc.policy_period_s`: invalid type"), "{e}");
}

#[test]
fn out_of_range_values_name_their_key() {
    let cases = [
        ("[loop]\nperiod_s = 0.0\n", "`loop.period_s`"),
        ("[ipc]\npolicy_period_s = 0.0105\n", "`ipc.policy_period_s`"),
        ("[ipc]\nprefix = \"\"\n", "`ipc.prefix`"),
        ("[watchdog]\nsafe_stop_after_s = 0.01\n", "`watchdog.safe_stop_after_s`"),
        ("[rt]\npriority = 0\n", "`rt.priority`"),
        ("[controller.gains]\nkp_1_s2 = -1.0\n", "`controller.gains.kp_1_s2`"),
        ("[controller.observer]\ng_dob_rad_s = 900.0\n", "`controller.observer.g_dob_rad_s`"),
        ("[loop]\nperiod_s = 0.002\n", "`controller.observer.period_s`"),
        ("[backend.sim]\nslave_theta0_rad = [2.0, 0.5, 0.5]\n", "`backend.sim.slave_theta0_rad`"),
        ("[recording.recorder]\nqueue_capacity = 1\n", "`recording.recorder.queue_capacity`"),
    ];
    for (text, key) in cases {
        let e = parse(text).unwrap_err();
        assert!(e.starts_with(&format!("x.toml: {key}")), "{text:?} → {e}");
    }
}

#[test]
fn modes_and_methods_use_their_command_line_spelling() {
    let c = parse("[loop]\nmode = \"teleop-4ch\"\nmethod = \"ss-4ch\"\n").unwrap();
    assert_eq!((c.control.mode, c.control.method), (ModeName::Teleop4ch, Method::Ss4ch));
    let text = c.to_toml();
    assert!(
        text.contains("mode = \"teleop-4ch\"") && text.contains("method = \"ss-4ch\""),
        "{text}"
    );
    let e = parse("[loop]\nmethod = \"sm4ch\"\n").unwrap_err();
    assert!(e.starts_with("x.toml: `loop.method`: unknown method `sm4ch`"), "{e}");
    for m in ModeName::ALL {
        assert_eq!(ModeName::parse(m.name()), Some(m));
        assert_eq!(ModeName::from_code(m.code()), Some(m));
        assert_eq!(m.to_mode(Method::Sm4ch).code(), m.code(), "codes match Mode::code()");
    }
}

#[test]
fn policy_periods_down_to_one_loop_period_are_accepted() {
    let c = parse("[ipc]\npolicy_period_s = 0.001\n").unwrap();
    assert_eq!(c.policy_every_n(), 1);
    assert_eq!(c.staleness().hold_after_s, 0.003);
}

#[test]
fn the_resolved_config_round_trips_through_toml() {
    let mut c = DaemonConfig::default();
    c.control.mode = ModeName::Autonomous;
    c.backend.sim.plant = PlantOptions::realistic();
    let back = parse(&c.to_toml()).unwrap();
    assert_eq!(back, c);
}
