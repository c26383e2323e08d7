//! Keeps `docs/ipc-contract.md` honest, part 2: the command limits, timeouts and settings in
//! its tables are the code's defaults (and every shipped config's), the accepted angle ranges
//! and the order of the acceptance checks are what `Command::validate` and `Arbiter` do,
//! each documented counter exists under its documented names, and an episode starts stale
//! (the lifecycle, on the fake clock). Facts only, no wall-clock time.

#[path = "common/contract_doc.rs"]
mod doc;
#[path = "common/rig.rs"]
mod rig;

use std::collections::BTreeSet;
use std::sync::atomic::AtomicBool;

use bilateral::arbiter::{Counters, DropCounter, MAX_SEQ_WINDOW};
use bilateral::{
    Arbiter, Command, CommandError, CommandFrame, Flags, Method, Mode, Rejection, SafetyLimits,
    StalenessAction,
};
use daemon::config::{DaemonConfig, ModeName};
use doc::{int, key_value, name, number, range, section, spans, table};
use dynamics::{JointLimits, Vector3};
use ipc::{CommandState, LoopStatus};

const CMD_RUN: &str = include_str!("../src/cmd_run.rs");

// ---------------------------------------------------------------------------------------
// Limits and timeouts

#[test]
fn the_command_limits_are_the_code_defaults_and_every_shipped_config_keeps_them() {
    let safety = DaemonConfig::default().controller.safety;
    assert_eq!(safety, SafetyLimits::default());
    assert_eq!(safety.joint_limits, JointLimits::TOUCH);
    let rows = key_value("Command limits");
    let keys: Vec<&str> = rows.iter().map(|(k, _)| k.as_str()).collect();
    assert_eq!(
        keys,
        [
            "controller.safety.joint_limits.theta1_rad",
            "controller.safety.joint_limits.theta2_rad",
            "controller.safety.joint_limits.theta32_rad",
            "controller.safety.command_theta_margin_rad",
            "controller.safety.command_max_velocity_rad_s",
            "controller.safety.command_max_torque_n_m",
            "controller.safety.tau_max_n_m",
        ]
    );
    let j = safety.joint_limits;
    for (key, value) in &rows {
        match key.strip_prefix("controller.safety.").unwrap() {
            "joint_limits.theta1_rad" => assert_eq!(range(value), j.theta1_rad),
            "joint_limits.theta2_rad" => assert_eq!(range(value), j.theta2_rad),
            "joint_limits.theta32_rad" => assert_eq!(range(value), j.theta32_rad),
            "command_theta_margin_rad" => {
                assert_eq!(number(value), safety.command_theta_margin_rad)
            }
            "command_max_velocity_rad_s" => {
                assert_eq!(number(value), safety.command_max_velocity_rad_s)
            }
            "command_max_torque_n_m" => assert_eq!(number(value), safety.command_max_torque_n_m),
            "tau_max_n_m" => assert_eq!(number(value), safety.tau_max_n_m),
            other => panic!("unknown key {other}"),
        }
    }
    let configs = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs");
    let mut n = 0;
    for entry in std::fs::read_dir(&configs).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            // Parsed, not validated: a scenario path is relative to the repository root.
            let text = std::fs::read_to_string(&path).unwrap();
            let config: DaemonConfig = toml::from_str(&text).unwrap();
            assert_eq!(config.controller.safety, safety, "{}", path.display());
            n += 1;
        }
    }
    assert!(n > 0, "no configs in {}", configs.display());
}

fn theta_command(theta: [f64; 3], dims: u32) -> Command {
    Command { dims, ..Command::new(Vector3::from(theta), Vector3::zeros(), Vector3::zeros()) }
}

#[test]
fn the_accepted_angle_ranges_follow_from_the_limits_and_are_what_validate_does() {
    let limits = SafetyLimits::default();
    let (j, margin) = (limits.joint_limits, limits.command_theta_margin_rad);
    let rows = table("angle | accepted");
    assert_eq!(rows.len(), 3);
    let ranges = [j.theta1_rad, j.theta2_rad, j.theta32_rad];
    // A pose well inside every limit; joint 3 is set relative to joint 2.
    let inside = [0.0, 0.8, 0.8];
    for (i, (row, used)) in rows.iter().zip(ranges).enumerate() {
        let accepted = range(&row[1]);
        assert_eq!(range(&row[2]), used, "row {}: the clamp range", row[0]);
        for (a, want) in accepted.iter().zip([used[0] - margin, used[1] + margin]) {
            assert!((a - want).abs() < 1e-12, "row {}: {a} vs {want}", row[0]);
        }
        for (bound, outward) in [(accepted[0], -1.0), (accepted[1], 1.0)] {
            let at = |v: f64| {
                let mut t = inside;
                t[i] = if i == 2 { inside[1] + v } else { v };
                theta_command(t, 9).validate(&limits)
            };
            let ok = at(bound - outward * 1e-9).unwrap_or_else(|e| panic!("row {}: {e}", row[0]));
            assert!(ok.was_clamped(), "row {}: clamped into the range", row[0]);
            assert!(
                matches!(at(bound + outward * 1e-9), Err(CommandError::OutOfRange { index, .. }) if index == i),
                "row {}: beyond {bound} is rejected",
                row[0]
            );
        }
    }
    // The relative limit moves with a clamped θ2: θ2 = −0.15 (clamped to 0) and
    // θ3 − θ2 = −0.75 (inside its range) still gives θ3 = −0.81 after the clamp.
    let c = theta_command([0.0, -0.15, -0.9], 9).validate(&limits).unwrap();
    assert!((c.theta()[2] - j.theta32_rad[0]).abs() < 1e-12);
}

#[test]
fn velocity_torque_dims_and_finiteness_are_checked_as_documented() {
    let limits = SafetyLimits::default();
    let (v, t) = (limits.command_max_velocity_rad_s, limits.command_max_torque_n_m);
    let base = [0.0, 0.8, 0.8];
    let with = |dims: u32, dtheta: f64, tau: f64| Command {
        dtheta: Vector3::new(0.0, dtheta, 0.0),
        tau: Vector3::new(0.0, 0.0, tau),
        ..theta_command(base, dims)
    };
    for dims in [6, 9] {
        assert!(with(dims, v, 0.0).validate(&limits).is_ok(), "|θ̇| = bound is accepted");
        assert!(with(dims, -v - 1e-9, 0.0).validate(&limits).is_err(), "dims {dims}");
        assert!(with(dims, f64::NAN, 0.0).validate(&limits).is_err(), "dims {dims}");
    }
    assert!(with(9, 0.0, -t).validate(&limits).is_ok(), "|τ| = bound is accepted");
    assert!(with(9, 0.0, t + 1e-9).validate(&limits).is_err());
    assert!(with(9, 0.0, f64::INFINITY).validate(&limits).is_err());
    // 6-dim commands: τ is neither checked nor used.
    let six = with(6, 0.0, f64::NAN).validate(&limits).unwrap();
    assert_eq!(*six.tau(), Vector3::zeros());
    assert!(with(6, 0.0, 1e9).validate(&limits).is_ok());
    for dims in [0, 1, 5, 7, 8, 10, u32::MAX] {
        assert_eq!(theta_command(base, dims).validate(&limits), Err(CommandError::WrongDims(dims)));
    }
}

#[test]
fn the_timing_and_acceptance_settings_are_the_config_defaults() {
    let c = DaemonConfig::default();
    assert_eq!(c.watchdog.hold_after_s, None, "unset: 3 policy periods");
    let rows = key_value("Timing and acceptance settings");
    let mut keys = BTreeSet::new();
    for (key, value) in &rows {
        let code = match key.as_str() {
            "loop.period_s" => c.control.period_s,
            "ipc.policy_period_s" => c.ipc.policy_period_s,
            "watchdog.hold_after_s" => {
                assert_eq!(c.staleness().hold_after_s, 3.0 * c.ipc.policy_period_s);
                c.staleness().hold_after_s
            }
            "watchdog.safe_stop_after_s" => c.staleness().safe_stop_after_s,
            "watchdog.seq_window" => c.watchdog.seq_window as f64,
            "MAX_SEQ_WINDOW" => MAX_SEQ_WINDOW as f64,
            "ipc.command_buffer" => c.ipc.command_buffer as f64,
            other => panic!("unknown key {other}"),
        };
        assert_eq!(number(value), code, "{key}");
        keys.insert(key.as_str());
    }
    assert_eq!(keys.len(), 7, "every setting once");
    // The staleness boundaries are inclusive; a broken clock means safe stop.
    let st = c.staleness();
    assert_eq!(st.action(st.hold_after_s), StalenessAction::Fresh);
    assert_eq!(st.action(st.hold_after_s + 1e-9), StalenessAction::Hold);
    assert_eq!(st.action(st.safe_stop_after_s), StalenessAction::Hold);
    assert_eq!(st.action(st.safe_stop_after_s + 1e-9), StalenessAction::SafeStop);
    assert_eq!(st.action(f64::NAN), StalenessAction::SafeStop);
}

// ---------------------------------------------------------------------------------------
// Acceptance checks and counters

fn gate_counter(c: &Counters, name: &str) -> u64 {
    match name {
        "dropped_invalid" => c.dropped_invalid,
        "dropped_episode" => c.dropped_episode,
        "dropped_unknown_seq" => c.dropped_unknown_seq,
        "dropped_old_seq" => c.dropped_old_seq,
        other => panic!("not a gate counter: {other}"),
    }
}

#[test]
fn the_acceptance_checks_run_in_the_documented_order_and_feed_the_documented_counters() {
    const MS: u64 = 1_000_000;
    let c = DaemonConfig::default();
    let mut gate = Arbiter::new(c.controller.safety, c.staleness(), c.watchdog.seq_window);
    gate.new_episode(0);
    assert_eq!(gate.episode(), 1, "the first episode is 1");
    let good = |seq: u64| {
        let mut cmd = [0.0; 9];
        cmd[..3].copy_from_slice(&[0.1, 0.6, 0.3]);
        CommandFrame { seq, time_ns: seq * 20 * MS, episode: 1, dims: 9, cmd }
    };
    for seq in 1..=3 {
        gate.note_state(seq, seq * 20 * MS);
    }
    gate.offer(&good(2)).unwrap();
    gate.offer(&good(3)).unwrap();
    assert_eq!(gate.counters().superseded, 1, "seq 2 was replaced before any period used it");
    // A frame that fails check k and every later one.
    let failing_from = |k: usize| {
        let mut f = good(1); // seq 1 < 3: fails check 4
        if k <= 3 {
            f.time_ns += 1; // (seq, time_ns) of no state
        }
        if k <= 2 {
            f.episode = 7;
        }
        if k == 1 {
            f.cmd[4] = f64::NAN;
        }
        f
    };
    let rows = section("Which frames are accepted").rows;
    assert_eq!(rows.len(), 4);
    for (k, row) in rows.iter().enumerate() {
        assert_eq!(int(&row[0]), k as u64 + 1);
        let counter = name(&row[2]);
        let before = *gate.counters();
        let why = gate.offer(&failing_from(k + 1)).unwrap_err();
        let after = *gate.counters();
        assert_eq!(gate_counter(&after, counter), gate_counter(&before, counter) + 1, "{counter}");
        let total = |c: &Counters| {
            c.dropped_invalid + c.dropped_episode + c.dropped_unknown_seq + c.dropped_old_seq
        };
        assert_eq!(total(&after), total(&before) + 1, "one counter per frame");
        assert_eq!(why.counter().name(), counter, "the rejection names its counter");
        let which: DropCounter = why.counter();
        assert_eq!(after.dropped(which), gate_counter(&after, counter));
        assert!(spans(&row[3]).contains(&why.name()), "check {}: reason {}", k + 1, why.name());
    }
    let invalid_reasons = [
        Rejection::Invalid(CommandError::WrongDims(7)).name(),
        Rejection::Invalid(CommandError::NonFinite { index: 0, value: f64::NAN }).name(),
        Rejection::Invalid(CommandError::OutOfRange { index: 0, value: 9.0, bound: 0.2 }).name(),
    ];
    assert_eq!(spans(&rows[0][3]), invalid_reasons);
    let c = gate.counters();
    assert_eq!((c.received, c.accepted), (6, 2));
}

#[test]
fn the_counters_are_status_fields_and_their_stderr_names_are_printed() {
    let status = serde_json::to_value(LoopStatus::default()).unwrap();
    let status = status.as_object().unwrap();
    for row in section("Counters").rows {
        let field = name(&row[0]);
        assert!(status.contains_key(field), "`{field}` is not a LoopStatus field");
        let stderr = row[1].trim();
        if stderr != "—" {
            let printed = format!(" {}={{}}", name(stderr));
            let printed_paren = format!("({}={{}}", name(stderr));
            assert!(
                CMD_RUN.contains(&printed) || CMD_RUN.contains(&printed_paren),
                "`{stderr}=` is not in the run summary"
            );
        }
    }
}

// ---------------------------------------------------------------------------------------
// The lifecycle, on the fake clock

#[test]
fn an_episode_starts_stale_and_a_silent_one_safe_stops_after_the_timeout() {
    let mut r = rig::rig(ModeName::Autonomous, [0.1, 0.6, 0.3], None, None);
    *r.silent.borrow_mut() = true;
    let out = r.rt.run(&mut r.clock, &AtomicBool::new(false), Some(1100));
    let published = r.published.borrow();
    let autonomous = Mode::Autonomous(Method::Sm4ch).code();
    let first = published[0];
    assert_eq!((first.seq, first.episode, first.mode), (1, 1, autonomous));
    let t0 = first.time_ns;
    for f in published.iter() {
        assert_ne!(f.flags & Flags::STALE_COMMAND, 0, "state {}: no command yet", f.seq);
        let age_s = (f.time_ns - t0) as f64 / 1e9;
        let expected = if age_s > 1.0 { Mode::SafeStop } else { Mode::Autonomous(Method::Sm4ch) };
        assert_eq!(f.mode, expected.code(), "state {} at {age_s} s", f.seq);
    }
    assert_eq!(published.last().unwrap().mode, Mode::SafeStop.code());
    let s = out.status;
    assert_eq!(s.command_state, CommandState::SafeStop as u32);
    assert_eq!((s.stale_holds, s.stale_safe_stops, s.resumes), (0, 1, 0));
    assert_eq!(s.commands_received, 0);
}

#[test]
fn the_first_state_of_an_episode_is_stale_and_an_answer_clears_the_flag() {
    let mut r = rig::rig(ModeName::Autonomous, [0.1, 0.6, 0.3], None, None);
    let out = r.rt.run(&mut r.clock, &AtomicBool::new(false), Some(100));
    let published = r.published.borrow();
    assert_ne!(published[0].flags & Flags::STALE_COMMAND, 0, "before the first command");
    for f in &published[1..] {
        assert_eq!(f.flags & Flags::STALE_COMMAND, 0, "state {}: answered", f.seq);
    }
    let s = out.status;
    assert_eq!(s.command_state, CommandState::Fresh as u32);
    assert_eq!((s.stale_holds, s.resumes), (0, 0), "the initial hold is not counted");
}
