//! Access (issue 8, docs/security.md): every resource the daemon creates is readable and
//! writable by its user (and group) only, never by others. The daemon runs in an iceoryx2
//! domain of its own — `config/iceoryx2.toml` in its working directory (iceoryx2's
//! project-local config file) gives it a unique file prefix and a root directory inside the
//! test's temp dir — so every file of that domain is the daemon's (or, after the second
//! check, this test's client's). Checked, with the listing printed:
//!
//! - before any client exists: every shared-memory object (`/dev/shm/<prefix>*`, including
//!   iceoryx2's management segment, which iceoryx2 0.10 creates `0666` and the daemon
//!   narrows to `0660`) and every file and directory under the iceoryx2 root has no
//!   permission bit for others, and all belong to this user;
//! - the same once a client has connected and commands flow;
//! - the recording is `0660` and its directory `0770` (the daemon's umask is `007`).

mod common;

use std::os::unix::fs::{MetadataExt, PermissionsExt};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use bilateral::CommandFrame;
use common::{Daemon, LONG};
use ipc::PolicyClient;

/// Every file and directory under `root` (recursively), and `root` itself.
fn walk(root: &Path, out: &mut Vec<PathBuf>) {
    out.push(root.to_path_buf());
    if let Ok(entries) = std::fs::read_dir(root) {
        for e in entries.flatten() {
            let p = e.path();
            if e.file_type().is_ok_and(|t| t.is_dir()) {
                walk(&p, out);
            } else {
                out.push(p);
            }
        }
    }
}

/// The domain's resources: shared memory under the prefix and the root directory's tree.
fn resources(prefix: &str, root: &Path) -> Vec<PathBuf> {
    let mut out: Vec<PathBuf> = std::fs::read_dir("/dev/shm")
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().starts_with(prefix))
        .map(|e| e.path())
        .collect();
    walk(root, &mut out);
    out.sort();
    out
}

/// Checks the mode and owner of each resource; returns the listing.
fn check(what: &str, paths: &[PathBuf]) -> String {
    // SAFETY: geteuid(2) cannot fail.
    let me = unsafe { libc::geteuid() };
    let mut listing = String::new();
    for p in paths {
        let Ok(meta) = std::fs::symlink_metadata(p) else { continue };
        let mode = meta.permissions().mode() & 0o7777;
        listing.push_str(&format!("  {mode:04o} {}\n", p.display()));
        assert_eq!(mode & 0o007, 0, "{what}: {} is open to others ({mode:04o})", p.display());
        assert_eq!(meta.uid(), me, "{what}: {} belongs to another user", p.display());
    }
    listing
}

#[test]
fn every_resource_of_the_daemon_is_closed_to_other_users() {
    let dir = tempfile::tempdir().unwrap();
    let domain = common::IsolatedDomain::new(dir.path(), "perm");
    domain.join();
    let (root, iox_prefix, work) =
        (domain.root.clone(), domain.prefix.clone(), domain.work.clone());
    let prefix = common::unique_prefix("perm");
    let mut d = Daemon::start_with(dir, prefix, "autonomous", "", None, &[], |cmd| {
        cmd.current_dir(&work);
    });

    // Wait for the daemon's three services, without touching the domain.
    let start = Instant::now();
    let services = root.join("services");
    while std::fs::read_dir(&services).map_or(0, |d| d.count()) < 3 {
        assert!(start.elapsed() < LONG, "the daemon's services never appeared in {root:?}");
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(200));
    let created = resources(&iox_prefix, &root);
    let listing = check("created by the daemon", &created);
    eprintln!("shm_permissions: created by the daemon:\n{listing}");
    let shm: Vec<_> = created.iter().filter(|p| p.starts_with("/dev/shm")).collect();
    assert!(shm.len() >= 3, "shared memory found: {shm:?}");
    let mgmt = created
        .iter()
        .find(|p| p.to_string_lossy().ends_with("global_mgmt"))
        .expect("iceoryx2's management segment");
    let mode = std::fs::metadata(mgmt).unwrap().permissions().mode() & 0o777;
    assert_eq!(mode, 0o660, "narrowed from iceoryx2's 0666");

    // A client connects and commands flow: still nothing open to others.
    let client = PolicyClient::open(&d.prefix, LONG).expect("daemon services");
    let mut answered = 0;
    while answered < 5 {
        assert!(start.elapsed() < LONG, "no states");
        if let Some(s) = client.next_state() {
            let mut f = CommandFrame {
                seq: s.seq,
                time_ns: s.time_ns,
                episode: s.episode,
                dims: 9,
                cmd: [0.0; 9],
            };
            f.cmd[..3].copy_from_slice(&common::TARGET);
            assert!(client.send(&f));
            answered += 1;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    let st = d.wait_for("commands accepted", |s| s.commands_accepted >= 3);
    assert_eq!(st.dropped_total(), 0);
    let all = resources(&iox_prefix, &root);
    let listing = check("with a client", &all);
    assert!(all.len() > created.len(), "the client added resources");
    eprintln!("shm_permissions: with a client connected:\n{listing}");

    let recording = d.recordings()[0].clone();
    let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
    assert_eq!(mode(&recording), 0o660, "{}", recording.display());
    assert_eq!(mode(recording.parent().unwrap()), 0o770);

    drop(client);
    d.signal(libc::SIGTERM);
    let exit = d.wait_exit(LONG);
    assert!(exit.status.success(), "{}", exit.stderr);
}
