//! Issue 15: the bad inputs an outside test found, through the real `bilated`: every
//! subcommand exits 2 with one short line naming the input, never 0, never a panic, never
//! a hang (FIFOs without a writer are refused, not opened).

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Only catches a hang (the commands here return in milliseconds).
const HANG_BOUND: Duration = Duration::from_secs(30);

/// Runs `bilated args…`; (exit code, stderr). Fails the test on a hang.
fn bilated(args: &[&std::ffi::OsStr]) -> (Option<i32>, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_bilated"))
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed() > HANG_BOUND {
            child.kill().unwrap();
            panic!("bilated {args:?} hangs");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let out = child.wait_with_output().unwrap();
    (out.status.code(), String::from_utf8_lossy(&out.stderr).into_owned())
}

/// Exit 2, one short line starting `bilated: error: ` and containing `want`.
fn assert_bad_input(args: &[&std::ffi::OsStr], want: &str) {
    let (code, err) = bilated(args);
    assert_eq!(code, Some(2), "{args:?}: {err}");
    assert_eq!(err.lines().count(), 1, "{args:?}: one line, got {err:?}");
    assert!(err.starts_with("bilated: error: ") && err.contains(want), "{args:?}: {err}");
    assert!(err.len() < 400 && !err.contains("panicked"), "{args:?}: {err}");
}

fn os<P: AsRef<std::ffi::OsStr> + ?Sized>(p: &P) -> &std::ffi::OsStr {
    p.as_ref()
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

fn mkfifo(path: &Path) {
    assert!(Command::new("mkfifo").arg(path).status().unwrap().success());
}

#[test]
fn a_huge_pushback_count_or_a_nan_stiffness_is_refused_by_bilated_sim() {
    let dir = tempfile::tempdir().unwrap();
    let base = "name = \"x\"\n[food]\nname = \"salad1\"\n";
    let cases = [
        ("[partner]\npushbacks = 4000000000\n", "partner.pushbacks must be within [0, 16]"),
        ("[operator]\nstiffness_n_m_rad = [nan, 1, 1]\n", "operator.stiffness_n_m_rad element 0"),
    ];
    for (i, (table, want)) in cases.iter().enumerate() {
        let s = write(dir.path(), &format!("s{i}.toml"), &format!("{base}{table}"));
        let args = [os("sim"), os("--scenario"), s.as_os_str(), os("--method"), os("teleop-4ch")];
        assert_bad_input(&args, want);
    }
}

#[test]
fn fifos_and_directories_are_refused_without_blocking() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("fifo");
    mkfifo(&fifo);
    let f = fifo.as_os_str();
    let out = dir.path().join("out.mcap");
    assert_bad_input(&[os("check-config"), f], "not a config file: a FIFO");
    assert_bad_input(&[os("run"), os("--config"), f], "not a config file: a FIFO");
    assert_bad_input(&[os("check-config"), dir.path().as_os_str()], "a directory");
    let sim = [os("sim"), os("--scenario"), f, os("--method"), os("hold")];
    assert_bad_input(&sim, "not a scenario file: a FIFO");
    assert_bad_input(&[os("recover"), f, out.as_os_str()], "not a recording: a FIFO");
    assert!(!out.exists());
    let scenario = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/salad1.toml");
    let replay = [
        os("sim"),
        os("--scenario"),
        scenario.as_os_str(),
        os("--method"),
        os("autonomous"),
        os("--replay"),
        f,
    ];
    assert_bad_input(&replay, "not a recording: a FIFO");
    let cfg = write(
        dir.path(),
        "c.toml",
        &format!("[backend]\nkind = \"sim-touch\"\n[backend.sim_touch]\nscenario = {:?}\n", fifo),
    );
    assert_bad_input(&[os("check-config"), cfg.as_os_str()], "not a scenario file: a FIFO");
}

#[test]
fn recovering_an_empty_file_is_an_error_without_output() {
    let dir = tempfile::tempdir().unwrap();
    let empty = write(dir.path(), "empty.mcap", "");
    let out = dir.path().join("out.mcap");
    assert_bad_input(&[os("recover"), empty.as_os_str(), out.as_os_str()], "nothing to recover");
    let left: Vec<_> =
        std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(left, ["empty.mcap"], "no output, no temporary file");
}

#[test]
fn huge_numbers_nul_prefixes_and_unusable_recording_dirs_are_caught_by_check_config() {
    let dir = tempfile::tempdir().unwrap();
    let file = write(dir.path(), "a-file", "");
    let cases = [
        (
            "[ipc]\npolicy_period_s = 1e300\n",
            "`ipc.policy_period_s` must be within (0, 1], got 1e300",
        ),
        (
            "[loop]\nstats_window_s = 1e300\n",
            "`loop.stats_window_s` must be within (0, 3600], got 1e300",
        ),
        ("[ipc]\nprefix = \"bi\\u0000late/\"\n", "`ipc.prefix` must be"),
        (&format!("[recording]\nstart = true\ndir = {:?}\n", file.join("rec")), "`recording.dir`"),
    ];
    for (i, (text, want)) in cases.iter().enumerate() {
        let path = write(dir.path(), &format!("c{i}.toml"), text);
        assert_bad_input(&[os("check-config"), path.as_os_str()], want);
        assert_bad_input(&[os("run"), os("--config"), path.as_os_str()], want);
    }
    // Not recording from the start: a warning, and the config is otherwise fine.
    let later =
        write(dir.path(), "later.toml", &format!("[recording]\ndir = {:?}\n", file.join("rec")));
    let (code, err) = bilated(&[os("check-config"), later.as_os_str()]);
    assert_eq!(code, Some(0), "{err}");
    assert!(err.starts_with("bilated: warning: ") && err.contains("is not a directory"), "{err}");
}

#[test]
fn a_huge_duration_is_refused_before_anything_starts() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = write(dir.path(), "c.toml", "");
    for d in ["1e300", "inf", "nan", "0", "-1"] {
        let flag = format!("--duration={d}");
        let args = [os("run"), os("--config"), cfg.as_os_str(), os(&flag)];
        assert_bad_input(&args, "--duration must be within (0, 10000000] s");
    }
}
