//! Issue test 5: SIGTERM mid-run exits 0 with a complete, valid MCAP (and systemd heard
//! READY=1, WATCHDOG=1 while the loop ran, STOPPING=1); `kill -9` leaves stale shared memory
//! and a cut file, a restarted daemon on the same services starts cleanly and serves clients,
//! and `bilated recover` turns the cut file into a valid one.

mod common;

use std::os::unix::net::UnixDatagram;
use std::process::Command;
use std::time::{Duration, Instant};

use common::{Daemon, KHZ_TOPICS, LONG};
use ipc::PolicyClient;
use recorder::read_file;

#[test]
fn sigterm_exits_zero_with_a_complete_recording_and_systemd_notifications() {
    let dir = tempfile::tempdir().unwrap();
    let socket_path = dir.path().join("notify.sock");
    let socket = UnixDatagram::bind(&socket_path).unwrap();
    socket.set_read_timeout(Some(Duration::from_millis(100))).unwrap();
    let env = [
        ("NOTIFY_SOCKET", socket_path.display().to_string()),
        ("WATCHDOG_USEC", "200000".to_string()),
    ];
    let prefix = common::unique_prefix("sigterm");
    let mut d = Daemon::start_in(dir, prefix, "hold", "", None, &env);
    d.wait_for("loop running", |s| s.iterations >= 800);
    d.signal(libc::SIGTERM);
    let exit = d.wait_exit(LONG);
    assert_eq!(exit.status.code(), Some(0), "{}", exit.stderr);
    let iterations = exit.summary()["iterations"].as_u64().unwrap();
    assert!(iterations >= 800);

    let rec = read_file(&d.recordings()[0]).expect("complete and valid after SIGTERM");
    assert!(rec.reports[0].complete);
    for topic in KHZ_TOPICS {
        assert_eq!(
            rec.message_count(topic) as u64,
            iterations,
            "{topic}: every iteration recorded"
        );
    }
    let run = rec.run.as_ref().expect("bilate.run metadata");
    assert_eq!((run.mode.as_str(), run.period_s), ("hold", 0.001));
    assert!(run.config_toml.contains(&d.prefix), "resolved config attached");

    let mut messages = Vec::new();
    let mut buf = [0u8; 256];
    while let Ok(n) = socket.recv(&mut buf) {
        messages.push(String::from_utf8_lossy(&buf[..n]).into_owned());
    }
    assert!(messages.first().is_some_and(|m| m.starts_with("READY=1")), "{messages:?}");
    assert!(messages.iter().any(|m| m == "WATCHDOG=1"), "{messages:?}");
    assert_eq!(messages.last().map(String::as_str), Some("STOPPING=1"));
}

#[test]
fn after_kill_9_a_new_daemon_starts_cleanly_and_the_old_file_is_recoverable() {
    let chunks = "[recording.recorder]\nchunk_size_bytes = 32768\n";
    let mut old = Daemon::start("kill9", "autonomous", chunks, None);
    let _client = common::rust_client(&old.prefix);
    old.wait_for("recorded a while", |s| s.iterations >= 1500 && s.commands_accepted >= 10);
    old.signal(libc::SIGKILL);
    let exit = old.wait_exit(LONG);
    assert_eq!(exit.status.code(), None, "killed by a signal");
    let cut = old.recordings()[0].clone();
    assert!(read_file(&cut).is_err(), "a killed daemon leaves a cut file");

    // Same services, same directory: the stale nodes of the killed daemon are swept and the
    // new one serves a client.
    let dir = tempfile::tempdir().unwrap();
    let mut new = Daemon::start_in(dir, old.prefix.clone(), "hold", "", None, &[]);
    let client = PolicyClient::open(&new.prefix, LONG).expect("services of the new daemon");
    let start = Instant::now();
    while client.latest_state().is_none() {
        assert!(start.elapsed() < LONG, "no state from the new daemon");
        std::thread::sleep(Duration::from_millis(5));
    }
    let status = new.wait_for("new daemon running", |s| s.iterations >= 100);
    assert_eq!(status.state_publish_failures, 0);
    new.signal(libc::SIGTERM);
    let exit = new.wait_exit(LONG);
    assert!(exit.status.success(), "{}", exit.stderr);
    // (Whether this daemon or another process swept the killed daemon's nodes depends on who
    // looked first — clients and parallel tests sweep too — so only the outcome is asserted.)
    assert!(exit.summary()["stale_nodes_removed"].is_u64());

    let out = old.dir.path().join("recovered.mcap");
    let recover = Command::new(env!("CARGO_BIN_EXE_bilated"))
        .arg("recover")
        .arg(&cut)
        .arg(&out)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&recover.stdout);
    assert!(recover.status.success(), "{}", String::from_utf8_lossy(&recover.stderr));
    let rec = read_file(&out).expect("the recovered file is valid");
    let kept: u64 =
        stdout.split("kept ").nth(1).and_then(|s| s.split(' ').next()).unwrap().parse().unwrap();
    assert_eq!(kept, rec.total_messages(), "{stdout}");
    assert!(rec.message_count("/slave/joints") >= 500, "most of the run survived");

    // A missing input: exit 2, one line naming it.
    let missing = old.dir.path().join("missing.mcap");
    let bad = Command::new(env!("CARGO_BIN_EXE_bilated"))
        .arg("recover")
        .arg(&missing)
        .arg(old.dir.path().join("x.mcap"))
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
    let err = String::from_utf8_lossy(&bad.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.starts_with("bilated: error: ") && err.contains("missing.mcap"), "{err}");
}
