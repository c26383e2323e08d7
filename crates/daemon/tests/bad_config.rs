//! Issue test 6: a bad config (unknown key, wrong type, period 0, …) makes `bilated run` and
//! `bilated check-config` exit 2 with one line naming the key, before anything starts (no
//! recording directory, no iceoryx2 service).

mod common;

use std::process::Command;
use std::time::Duration;

use ipc::ControlClient;

fn bilated(args: &[&std::ffi::OsStr]) -> (Option<i32>, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_bilated")).args(args).output().unwrap();
    (out.status.code(), String::from_utf8_lossy(&out.stderr).into_owned())
}

#[test]
fn bad_configs_exit_2_naming_the_key_before_anything_starts() {
    let cases = [
        ("[loop]\nperod_s = 0.001\n", "unknown field `perod_s` in [loop]"),
        (
            "[loop]\nperiod_s = \"fast\"\n",
            "`loop.period_s`: invalid type: string \"fast\", expected f64",
        ),
        ("[loop]\nperiod_s = 0.0\n", "`loop.period_s` must be within (0, 0.1], got 0"),
        ("[ipc]\npolicy_period_s = 0\n", "`ipc.policy_period_s`"),
        ("[rt]\npriority = \"high\"\n", "`rt.priority`: invalid type"),
        (
            "[recording.recorder]\nchunk_size = 1\n",
            "unknown field `chunk_size` in [recording.recorder]",
        ),
        ("[loop]\nmode = \"teleop\"\n", "`loop.mode`: unknown variant `teleop`"),
    ];
    for (i, (body, expected)) in cases.iter().enumerate() {
        let dir = tempfile::tempdir().unwrap();
        let prefix = common::unique_prefix(&format!("badcfg{i}"));
        let rec_dir = dir.path().join("rec");
        let text = format!(
            "[ipc]\nprefix = \"{prefix}\"\n\n[recording]\nstart = true\ndir = \"{}\"\n\n",
            rec_dir.display()
        );
        // Put the faulty table first unless it is [ipc]/[recording] (tables may not repeat).
        let text = if body.starts_with("[ipc]") {
            format!(
                "{}\nprefix = \"{prefix}\"\n[recording]\nstart = true\ndir = \"{}\"\n",
                body.trim_end(),
                rec_dir.display()
            )
        } else {
            format!("{body}\n{text}")
        };
        let path = dir.path().join("bad.toml");
        std::fs::write(&path, text).unwrap();
        for sub in ["run", "check-config"] {
            let args: Vec<&std::ffi::OsStr> = if sub == "run" {
                vec!["run".as_ref(), "--config".as_ref(), path.as_os_str()]
            } else {
                vec!["check-config".as_ref(), path.as_os_str()]
            };
            let (code, err) = bilated(&args);
            assert_eq!(code, Some(2), "{sub} {body:?}: {err}");
            assert_eq!(err.lines().count(), 1, "{sub} {body:?}: one line, got {err:?}");
            let want = format!("bilated: error: {}: {expected}", path.display());
            assert!(err.starts_with(&want), "{sub} {body:?}:\n got  {err}\n want {want}…");
        }
        assert!(!rec_dir.exists(), "{body:?}: nothing may start (recording dir created)");
        let ctl = ControlClient::open(&prefix, Duration::from_millis(100));
        assert!(ctl.is_err(), "{body:?}: no control service may exist");
    }
}

#[test]
fn a_missing_config_file_exits_2_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("nope.toml");
    let (code, err) = bilated(&["run".as_ref(), "--config".as_ref(), path.as_os_str()]);
    assert_eq!(code, Some(2));
    assert!(err.starts_with(&format!("bilated: error: {}: cannot read", path.display())), "{err}");
    assert_eq!(err.lines().count(), 1);
}

#[test]
fn the_example_configs_are_valid() {
    for name in ["sim-autonomous.toml", "sim-teleop-4ch.toml", "sim-hold.toml"] {
        let path = common::repo_root().join("configs").join(name);
        let (code, err) = bilated(&["check-config".as_ref(), path.as_os_str()]);
        assert_eq!(code, Some(0), "{name}: {err}");
    }
    // The sim-touch configs name their scenario relative to the working directory (the
    // repository root, as `make` and the systemd unit's WorkingDirectory have it).
    for name in ["sim-touch-teleop-4ch.toml", "sim-touch-autonomous.toml"] {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_bilated"))
            .arg("check-config")
            .arg(common::repo_root().join("configs").join(name))
            .current_dir(common::repo_root())
            .output()
            .unwrap();
        assert!(out.status.success(), "{name}: {}", String::from_utf8_lossy(&out.stderr));
    }
}
