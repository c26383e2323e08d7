//! Fault: `kill -9` of the daemon mid-run (issue 8), in an iceoryx2 domain of its own so
//! that nothing else can clean up after it (process_lifecycle.rs covers the same fault in
//! the shared domain, where any process may sweep first).
//!
//! Asserted: the killed daemon leaves its nodes and shared memory behind; the next daemon
//! started on the same services cleans every one of them at start (no other process is in
//! the domain) and runs (a client gets states, exit 0); the cut recording recovers up to the
//! last completed chunk: `bilated recover` keeps exactly what the tolerant reader finds,
//! the 1 kHz samples from the first on without a gap, and what is lost is the tail the
//! writer had not yet completed as a chunk (bounded below).

mod common;

use std::process::Command;
use std::time::{Duration, Instant};

use common::{Daemon, IsolatedDomain, LONG};
use ipc::PolicyClient;
use recorder::{ReadMode, inspect_file, read_file, read_file_tolerant};

const CHUNK_BYTES: u64 = 32 * 1024;

#[test]
fn after_kill_9_the_next_daemon_cleans_everything_stale_and_the_file_recovers() {
    let old_dir = tempfile::tempdir().unwrap();
    let domain = IsolatedDomain::new(old_dir.path(), "kill");
    domain.join();
    let work = domain.work.clone();
    let prefix = common::unique_prefix("kill9");
    let extra = format!("[recording.recorder]\nchunk_size_bytes = {CHUNK_BYTES}\n");
    let in_domain = |cmd: &mut Command| {
        cmd.current_dir(&work);
    };
    let mut old = Daemon::start_with(old_dir, prefix.clone(), "hold", &extra, None, &[], in_domain);
    let before = old.wait_for("recorded a while", |s| s.iterations >= 2000);
    old.signal(libc::SIGKILL);
    let exit = old.wait_exit(LONG);
    assert_eq!(exit.status.code(), None, "killed by a signal");
    let stale_nodes = domain.nodes();
    let stale_shm = domain.shm();
    // The daemon's control and loop nodes (the test's own control clients have ended).
    assert!(stale_nodes.len() >= 2, "stale nodes left behind: {stale_nodes:?}");
    assert!(stale_shm.len() >= 3, "stale shared memory left behind: {stale_shm:?}");

    // The next daemon on the same services, in the same domain.
    let new_dir = tempfile::tempdir().unwrap();
    let mut new = Daemon::start_with(new_dir, prefix, "hold", "", None, &[], in_domain);
    let client = PolicyClient::open(&new.prefix, LONG).expect("services of the new daemon");
    let start = Instant::now();
    while client.latest_state().is_none() {
        assert!(start.elapsed() < LONG, "no state from the new daemon");
        std::thread::sleep(Duration::from_millis(5));
    }
    let status = new.wait_for("new daemon running", |s| s.iterations >= 100);
    assert_eq!(status.state_publish_failures, 0);
    for node in &stale_nodes {
        assert!(!node.exists(), "stale node {} still there", node.display());
    }
    let now = domain.shm();
    let left: Vec<_> = stale_shm
        .iter()
        .filter(|p| now.contains(p) && !p.to_string_lossy().ends_with("global_mgmt"))
        .collect();
    assert!(left.is_empty(), "stale shared memory still there: {left:?}");
    drop(client);
    new.signal(libc::SIGTERM);
    let exit = new.wait_exit(LONG);
    assert!(exit.status.success(), "{}", exit.stderr);

    // The cut file: every completed chunk recovers, nothing else is invented.
    let cut = old.recordings()[0].clone();
    assert!(read_file(&cut).is_err(), "a killed daemon leaves a cut file");
    let tolerant = read_file_tolerant(&cut).unwrap();
    let inspected = inspect_file(&cut, ReadMode::Tolerant).unwrap();
    let out = old.dir.path().join("recovered.mcap");
    let done = Command::new(env!("CARGO_BIN_EXE_bilated"))
        .arg("recover")
        .arg(&cut)
        .arg(&out)
        .output()
        .unwrap();
    assert!(done.status.success(), "{}", String::from_utf8_lossy(&done.stderr));
    let recovered = read_file(&out).expect("the recovered file is valid");
    assert_eq!(recovered.total_messages(), tolerant.total_messages());
    assert_eq!(recovered.total_messages(), inspected.total_messages());
    let slave = &recovered.slave;
    for w in slave.windows(2) {
        assert_eq!(w[1].t_ns - w[0].t_ns, 1_000_000, "no gap in the recovered samples");
    }
    // Lost: samples after the last completed chunk. A 32 KiB chunk holds ≈ 100 ms of
    // samples here; the writer thread wakes every few ms, so at most about two chunks' worth
    // trail the loop. Bound: the recovery reaches within 1 s of the last status seen alive.
    let last = slave.last().expect("samples recovered").t_ns;
    let lag_ms = before.time_ns.saturating_sub(last) / 1_000_000;
    assert!(lag_ms < 1000, "recovered samples end {lag_ms} ms before the kill");
    eprintln!(
        "faults_daemon_kill: {} stale nodes and {} shared-memory objects cleaned by the next start; {} samples recovered, ending {lag_ms} ms before the last status seen alive",
        stale_nodes.len(),
        stale_shm.iter().filter(|p| !p.to_string_lossy().ends_with("global_mgmt")).count(),
        slave.len()
    );
}
