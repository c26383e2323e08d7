//! Fault: the recorder's disk fills up mid-run (issue 8). The real daemon records into a
//! directory on a filesystem that runs full: a 256 KiB tmpfs mounted for the test when the
//! test may mount (root, as in CI), so writes fail with ENOSPC exactly as on a full disk;
//! otherwise the daemon runs under `RLIMIT_FSIZE` = 1 MiB (its iceoryx2 segments need
//! ≈ 0.5 MiB) with SIGXFSZ ignored, so the same writes fail with EFBIG. Either way the recorder's own write-error path runs, unmodified.
//!
//! Asserted: the loop keeps running (iterations go on long after the failure, the daemon
//! exits 0 on SIGTERM); recording stops with a clear event (one `bilated: error: recording …
//! stopped: …` line naming the file and the OS error, `recording_failures` = 1 and
//! `recording` = 0 in the status, the failure in the JSON summary); nothing already written
//! is lost (the file holds every sample from the first on without a gap, `bilated recover`
//! keeps exactly those, and what is missing is at most the chunk being written when the disk
//! filled).

mod common;

use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::Command;

use common::{Daemon, LONG};
use recorder::{read_file, read_file_tolerant};

/// Size of the tmpfs.
const LIMIT_BYTES: u64 = 256 * 1024;
/// `RLIMIT_FSIZE` of the fallback: more than the largest iceoryx2 segment the daemon creates.
const RLIMIT_BYTES: u64 = 1024 * 1024;
const CHUNK_BYTES: u64 = 16 * 1024;

/// A tmpfs of [`LIMIT_BYTES`] on `dir`, unmounted on drop.
struct SmallFs(PathBuf);

impl SmallFs {
    fn mount(dir: &Path) -> Option<Self> {
        std::fs::create_dir_all(dir).ok()?;
        let ok = Command::new("mount")
            .args(["-t", "tmpfs", "-o", &format!("size={LIMIT_BYTES}")])
            .arg("bilate-test")
            .arg(dir)
            .stderr(std::process::Stdio::null())
            .status()
            .is_ok_and(|s| s.success());
        ok.then(|| Self(dir.to_path_buf()))
    }
}

impl Drop for SmallFs {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg("-l").arg(&self.0).status();
    }
}

#[test]
fn a_full_disk_stops_the_recording_cleanly_and_the_loop_goes_on() {
    let dir = tempfile::tempdir().unwrap();
    let rec_dir = dir.path().join("rec");
    // BILATE_DISK_FULL=rlimit forces the fallback (to check it where mounting works).
    let force_rlimit = std::env::var("BILATE_DISK_FULL").is_ok_and(|v| v == "rlimit");
    let fs = if force_rlimit { None } else { SmallFs::mount(&rec_dir) };
    let how = if fs.is_some() { "tmpfs (ENOSPC)" } else { "RLIMIT_FSIZE (EFBIG)" };
    eprintln!("faults_disk_full: the recording filesystem fills up via {how}");
    let limit_fsize = fs.is_none();
    let extra = format!("[recording.recorder]\nchunk_size_bytes = {CHUNK_BYTES}\n");
    let prefix = common::unique_prefix("diskfull");
    let mut d = Daemon::start_with(dir, prefix, "hold", &extra, None, &[], |cmd| {
        if limit_fsize {
            // SAFETY: only async-signal-safe calls (setrlimit, signal) between fork and exec.
            unsafe {
                cmd.pre_exec(|| {
                    let lim = libc::rlimit { rlim_cur: RLIMIT_BYTES, rlim_max: RLIMIT_BYTES };
                    if libc::setrlimit(libc::RLIMIT_FSIZE, &lim) != 0 {
                        return Err(std::io::Error::last_os_error());
                    }
                    libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
                    Ok(())
                });
            }
        }
    });
    let failed = d.wait_for("the recording to fail", |s| s.recording_failures >= 1);
    assert_eq!(failed.recording, 0, "the failed recording was stopped");
    let later = d.wait_for("the loop to go on", |s| s.iterations >= failed.iterations + 2000);
    assert_eq!((later.recording_failures, later.mode), (1, failed.mode));
    d.signal(libc::SIGTERM);
    let exit = d.wait_exit(LONG);
    assert!(exit.status.success(), "{}", exit.stderr);
    assert_eq!(exit.status_u64("recording_failures"), 1);

    let lines: Vec<_> =
        exit.stderr.lines().filter(|l| l.starts_with("bilated: error: recording")).collect();
    assert_eq!(lines.len(), 1, "one clear line: {}", exit.stderr);
    let cause = if limit_fsize { "File too large" } else { "No space left on device" };
    assert!(lines[0].contains("stopped") && lines[0].contains(cause), "{}", lines[0]);
    let summary = exit.summary();
    let recording = &summary["recordings"][0];
    assert!(recording["failure"].as_str().is_some_and(|f| f.contains(cause)), "{recording}");
    assert_eq!(recording["complete"], false);
    let handed_to_writer = recording["messages"].as_u64().unwrap();

    let file = d.recordings()[0].clone();
    let limit = if limit_fsize { RLIMIT_BYTES } else { LIMIT_BYTES };
    assert!(std::fs::metadata(&file).unwrap().len() <= limit);
    assert!(read_file(&file).is_err(), "the file was cut by the full disk");
    let rec = read_file_tolerant(&file).expect("what was written is readable");
    let slave = &rec.slave;
    assert!(slave.len() >= 500, "seconds of samples survived: {}", slave.len());
    for w in slave.windows(2) {
        assert_eq!(w[1].t_ns - w[0].t_ns, 1_000_000, "no gap in the surviving samples");
    }

    let out = d.dir.path().join("recovered.mcap");
    let report = recorder::recover(&file, &out).expect("recover");
    let recovered = read_file(&out).expect("a valid file");
    assert_eq!(recovered.total_messages(), rec.total_messages());
    assert_eq!(report.messages_kept, rec.total_messages());
    // What the writer had been handed but could not complete is the chunk in progress.
    let per_chunk = report.messages_kept / report.chunks_kept.max(1);
    let lost = handed_to_writer - report.messages_kept;
    assert!(lost <= 2 * per_chunk, "lost {lost} messages, {per_chunk} per chunk");
    eprintln!(
        "faults_disk_full: {} messages kept in {} chunks, {lost} lost with the chunk in progress, loop ran {} iterations past the failure",
        report.messages_kept,
        report.chunks_kept,
        later.iterations - failed.iterations
    );
    drop(fs);
}
