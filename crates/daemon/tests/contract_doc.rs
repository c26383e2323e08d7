//! Keeps `docs/ipc-contract.md` honest, part 1: the services, the frame and control payload
//! layouts, the mode codes, flag bits and request/error/state codes in its tables are compared
//! with the code, and the Python names with `python/train/bilate/frames.py`. A code or field
//! changed on one side only fails here. Part 2 (limits, rules, counters, lifecycle):
//! `contract_doc_rules.rs`.

#[path = "common/contract_doc.rs"]
mod doc;

use std::collections::BTreeSet;
use std::mem::{align_of, offset_of, size_of};

use bilateral::{CommandFrame, Flags, Method, Mode, StateFrame};
use daemon::config::{DaemonConfig, IpcConfig, ModeName};
use doc::{DOC, check_layout, code_rows, codes, int, name, section, spans, table};
use iceoryx2::prelude::ZeroCopySend;
use ipc::{
    CommandState, ControlError, ControlRequest, ControlResponse, LoopStatus, RequestKind,
    ServiceNames,
};

const FRAMES_PY: &str = include_str!("../../../python/train/bilate/frames.py");

macro_rules! offsets {
    ($ty:ty: $($field:ident),* $(,)?) => {
        |f: &str| -> Option<usize> {
            match f {
                $(stringify!($field) => Some(offset_of!($ty, $field)),)*
                _ => None,
            }
        }
    };
}

/// The body of `class <name>(` in frames.py.
fn py_class(class: &str) -> &'static str {
    let start = FRAMES_PY
        .find(&format!("\nclass {class}("))
        .unwrap_or_else(|| panic!("frames.py has no class {class}"));
    let body = &FRAMES_PY[start + 1..];
    let end = body[1..].find("\nclass ").map_or(body.len(), |e| e + 1);
    &body[..end]
}

// ---------------------------------------------------------------------------------------
// Frames and services

#[test]
fn the_frame_layouts_are_the_documented_ones_in_rust_and_python() {
    check_layout(
        "`StateFrame`",
        size_of::<StateFrame>(),
        align_of::<StateFrame>(),
        offsets!(StateFrame: seq, time_ns, episode, mode, flags, reserved, slave, master),
    );
    check_layout(
        "`CommandFrame`",
        size_of::<CommandFrame>(),
        align_of::<CommandFrame>(),
        offsets!(CommandFrame: seq, time_ns, episode, dims, cmd),
    );
    assert!(FRAMES_PY.contains("\nFULL_DIMS = 9\n") && FRAMES_PY.contains("\nPOSITION_DIMS = 6\n"));
    assert!(DOC.contains("`FULL_DIMS` = 9, `POSITION_DIMS` = 6."));
    assert_eq!(size_of::<StateFrame>(), bilateral::frames::STATE_FRAME_SIZE);
    assert_eq!(size_of::<CommandFrame>(), bilateral::frames::COMMAND_FRAME_SIZE);
    // The Python column: each field is a ctypes field of the mirror, each helper a method.
    for (heading, class) in [("`StateFrame`", "StateFrame"), ("`CommandFrame`", "CommandFrame")] {
        let body = py_class(class);
        for row in section(heading).rows {
            let py = spans(&row[5]);
            assert!(body.contains(&format!("(\"{}\", ", py[0])), "{class}.{}", py[0]);
            for helper in &py[1..] {
                let helper = helper.trim_end_matches("()");
                let found = body.contains(&format!("def {helper}("));
                assert!(found, "{class}.{helper} is not in frames.py");
            }
        }
        let type_name = format!("TYPE_NAME: ClassVar[str] = \"bilate::{class}\"");
        assert!(body.contains(&type_name), "{class}.TYPE_NAME");
    }
}

#[test]
fn the_services_have_the_documented_names_type_names_and_sizes() {
    let names = ServiceNames::new(&IpcConfig::default().prefix);
    // SAFETY (of the calls below): `type_name` only returns the derive's constant string.
    let types = unsafe {
        [
            (<StateFrame as ZeroCopySend>::type_name(), size_of::<StateFrame>()),
            (<CommandFrame as ZeroCopySend>::type_name(), size_of::<CommandFrame>()),
            (<ControlRequest as ZeroCopySend>::type_name(), size_of::<ControlRequest>()),
            (<ControlResponse as ZeroCopySend>::type_name(), size_of::<ControlResponse>()),
        ]
    };
    let rows = section("Services").rows;
    // The `command` event service: no payload, the command service's name.
    let (events, rows): (Vec<_>, Vec<_>) = rows.into_iter().partition(|r| name(&r[1]) == "event");
    assert_eq!(events.len(), 1, "one event service");
    assert_eq!((name(&events[0][0]), int(&events[0][3])), (names.command.as_str(), 0));
    assert_eq!(rows.len(), types.len());
    for (row, (type_name, size)) in rows.iter().zip(types) {
        assert_eq!(name(&row[2]), type_name);
        assert_eq!(int(&row[3]) as usize, size, "size of {type_name}");
        let service = name(&row[0]);
        let expected = match type_name {
            "bilate::StateFrame" => &names.state,
            "bilate::CommandFrame" => &names.command,
            _ => &names.control,
        };
        assert_eq!(service, expected);
    }
}

// ---------------------------------------------------------------------------------------
// Modes and flags

fn mode_name(mode: Mode) -> &'static str {
    // Exhaustive: a new mode does not compile until it is named here (and documented).
    match mode {
        Mode::Hold => "Mode::Hold",
        Mode::Teleop4ch => "Mode::Teleop4ch",
        Mode::TeleopPossym => "Mode::TeleopPossym",
        Mode::Autonomous(_) => "Mode::Autonomous(_)",
        Mode::SafeStop => "Mode::SafeStop",
    }
}

#[test]
fn the_mode_codes_are_the_documented_ones_in_rust_and_python() {
    let rows = section("Mode codes").rows;
    let modes = [
        Mode::Hold,
        Mode::Teleop4ch,
        Mode::TeleopPossym,
        Mode::Autonomous(Method::Sm4ch),
        Mode::Autonomous(Method::Ss4ch),
        Mode::Autonomous(Method::SmWoForce),
        Mode::SafeStop,
    ];
    for mode in modes {
        let row = rows.iter().find(|r| name(&r[1]) == mode_name(mode));
        let row = row.unwrap_or_else(|| panic!("{} is not documented", mode_name(mode)));
        assert_eq!(int(&row[0]), u64::from(mode.code()), "{}", mode_name(mode));
    }
    let documented: BTreeSet<_> = rows.iter().map(|r| name(&r[1]).to_string()).collect();
    let named: BTreeSet<_> = modes.iter().map(|m| mode_name(*m).to_string()).collect();
    assert_eq!(documented, named, "one row per mode");
    assert_eq!(rows.len(), named.len());
    let damping = DaemonConfig::default().controller.safe_stop_damping_n_m_s;
    let safe_stop = rows.iter().find(|r| name(&r[1]) == "Mode::SafeStop").unwrap();
    assert!(safe_stop[3].contains(&format!("({damping} N m s/rad by default)")), "damping");
    let py = py_class("Mode");
    for row in &rows {
        let member = name(&row[2]).strip_prefix("Mode.").expect("Python `Mode.NAME`");
        assert!(py.contains(&format!("    {member} = {}\n", row[0])), "Python Mode.{member}");
    }
}

#[test]
fn the_flag_bits_are_the_documented_ones_in_rust_and_python() {
    let flags = [
        ("Flags::STALE_COMMAND", Flags::STALE_COMMAND),
        ("Flags::SATURATED", Flags::SATURATED),
        ("Flags::JOINT_LIMIT", Flags::JOINT_LIMIT),
        ("Flags::RECORDING", Flags::RECORDING),
        ("Flags::ESTOP", Flags::ESTOP),
        ("Flags::SENSOR_FAULT", Flags::SENSOR_FAULT),
        ("Flags::COMMAND_REJECTED", Flags::COMMAND_REJECTED),
    ];
    let s = section("Flag bits");
    assert_eq!(s.rows.len(), flags.len());
    let py = py_class("Flags");
    let mut all = 0;
    for (row, (rust, value)) in s.rows.iter().zip(flags) {
        let bit = int(&row[0]);
        assert_eq!(name(&row[2]), rust);
        assert_eq!(u64::from(value), 1 << bit, "{rust}");
        assert_eq!(int(&row[1]), 1 << bit, "{rust}: value column");
        let member = name(&row[3]).strip_prefix("Flags.").expect("Python `Flags.NAME`");
        assert_eq!(Some(member), rust.strip_prefix("Flags::"));
        assert!(py.contains(&format!("    {member} = 1 << {bit}\n")), "Python Flags.{member}");
        all |= value;
    }
    let highest = 32 - all.leading_zeros();
    assert!(s.text.contains(&format!("Bits {highest} to 31 are zero")), "{}", s.text);
}

// ---------------------------------------------------------------------------------------
// Control payloads

fn request_kind_name(kind: RequestKind) -> &'static str {
    match kind {
        RequestKind::Status => "RequestKind::Status",
        RequestKind::SetMode => "RequestKind::SetMode",
        RequestKind::EStop => "RequestKind::EStop",
        RequestKind::ResetEstop => "RequestKind::ResetEstop",
        RequestKind::StartRecording => "RequestKind::StartRecording",
        RequestKind::StopRecording => "RequestKind::StopRecording",
    }
}

fn control_error_name(error: ControlError) -> &'static str {
    match error {
        ControlError::None => "ControlError::None",
        ControlError::UnknownRequest => "ControlError::UnknownRequest",
        ControlError::BadArgument => "ControlError::BadArgument",
        ControlError::EstopLatched => "ControlError::EstopLatched",
        ControlError::AlreadyRecording => "ControlError::AlreadyRecording",
        ControlError::NotRecording => "ControlError::NotRecording",
        ControlError::RecorderFailed => "ControlError::RecorderFailed",
        ControlError::LoopNotResponding => "ControlError::LoopNotResponding",
    }
}

fn command_state_name(state: CommandState) -> &'static str {
    match state {
        CommandState::Unused => "CommandState::Unused",
        CommandState::Fresh => "CommandState::Fresh",
        CommandState::Hold => "CommandState::Hold",
        CommandState::SafeStop => "CommandState::SafeStop",
    }
}

#[test]
fn the_control_payload_layouts_are_the_documented_ones() {
    check_layout(
        "`ControlRequest`",
        size_of::<ControlRequest>(),
        align_of::<ControlRequest>(),
        offsets!(ControlRequest: kind, arg, arg2, text_len, text),
    );
    check_layout(
        "`ControlResponse`",
        size_of::<ControlResponse>(),
        align_of::<ControlResponse>(),
        offsets!(ControlResponse: ok, error, text_len, reserved, status, text),
    );
    check_layout(
        "`LoopStatus`",
        size_of::<LoopStatus>(),
        align_of::<LoopStatus>(),
        offsets!(LoopStatus:
            iterations, time_ns, mode, selected_mode, method, flags, command_state, estop,
            recording, episode, states_published, state_publish_failures, last_state_seq,
            commands_received, commands_accepted, commands_superseded, commands_overflowed,
            dropped_invalid, dropped_unknown_seq, dropped_old_seq, dropped_episode,
            last_command_seq, stale_holds, stale_safe_stops, resumes, saturated_periods,
            joint_limit_periods, sensor_fault_periods, record_dropped, recording_failures,
            events_dropped, overruns, wakeup_p50_ns, wakeup_p99_ns, wakeup_max_ns, work_p50_ns,
            work_p99_ns, work_max_ns, slave_theta, master_theta),
    );
    // The documented LoopStatus fields are exactly its JSON keys.
    let status = serde_json::to_value(LoopStatus::default()).unwrap();
    let json: BTreeSet<String> = status.as_object().unwrap().keys().cloned().collect();
    let documented: BTreeSet<String> =
        section("`LoopStatus`").rows.iter().map(|r| name(&r[0]).to_string()).collect();
    assert_eq!(json, documented);
}

#[test]
fn the_request_error_state_mode_and_method_codes_are_the_documented_ones() {
    let kinds = codes("Request kinds");
    assert_eq!(kinds.len(), 6);
    for (code, rust) in &kinds {
        let kind = RequestKind::from_code(*code).unwrap_or_else(|| panic!("kind {code}"));
        assert_eq!((kind as u32, request_kind_name(kind)), (*code, rust.as_str()));
    }
    let max = kinds.iter().map(|(c, _)| *c).max().unwrap();
    assert_eq!((RequestKind::from_code(0), RequestKind::from_code(max + 1)), (None, None));

    let errors = [
        ControlError::None,
        ControlError::UnknownRequest,
        ControlError::BadArgument,
        ControlError::EstopLatched,
        ControlError::AlreadyRecording,
        ControlError::NotRecording,
        ControlError::RecorderFailed,
        ControlError::LoopNotResponding,
    ];
    let documented = codes("Control error codes");
    let code: Vec<_> = errors.iter().map(|e| (*e as u32, control_error_name(*e).into())).collect();
    assert_eq!(documented, code);

    let states =
        [CommandState::Unused, CommandState::Fresh, CommandState::Hold, CommandState::SafeStop];
    let documented = codes("Watchdog states");
    let code: Vec<_> = states.iter().map(|s| (*s as u32, command_state_name(*s).into())).collect();
    assert_eq!(documented, code);

    let modes = code_rows(&table("code | mode selection"));
    assert_eq!(modes.len(), ModeName::ALL.len());
    for (code, spelled) in &modes {
        let mode = ModeName::from_code(*code).unwrap();
        assert_eq!(mode.name(), spelled);
        assert_eq!(mode.code(), mode.to_mode(Method::Sm4ch).code(), "selection = Mode::code");
    }
    let methods = code_rows(&table("code | method"));
    assert_eq!(methods.len(), 3);
    for (code, spelled) in &methods {
        assert_eq!(Method::from_code(*code).unwrap().name(), spelled);
    }
    assert_eq!(Method::from_code(3), None);
}
