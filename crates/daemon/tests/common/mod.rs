//! Shared helpers of the process tests: start the real `bilated` with a config of its own
//! (unique iceoryx2 prefix, its own temp dir), talk to it over the control service, start
//! the example clients, read its recording. Waits are bounded and generous; no test asserts
//! a wall-clock time.
#![allow(dead_code)]

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use ipc::{ControlClient, ControlRequest, LoopStatus, RequestKind};

pub const LONG: Duration = Duration::from_secs(60);
/// Timeout of one control request inside a polling loop.
pub const SHORT: Duration = Duration::from_secs(2);
pub const TARGET: [f64; 3] = [0.2, 0.7, 0.4];
pub const TARGET_ARG: &str = "0.2,0.7,0.4";

/// A service prefix no other test (or earlier run) uses.
pub fn unique_prefix(tag: &str) -> String {
    let nanos =
        std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap().subsec_nanos();
    format!("bt-{tag}-{}-{nanos}/", std::process::id())
}

/// The repository root.
pub fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").canonicalize().unwrap()
}

/// A config: `mode`, services under `prefix`, recording into `dir/rec` from the start, no
/// real-time privileges (tests share two cores) unless `extra` has an `[rt]` table of its
/// own, plus `extra` tables; `extra`'s lines `ipc.KEY = …` go into the `[ipc]` table.
pub fn config_text(prefix: &str, dir: &Path, mode: &str, extra: &str) -> String {
    let (mut ipc, mut rest) = (String::new(), String::new());
    for line in extra.lines() {
        let (to, line) = match line.strip_prefix("ipc.") {
            Some(key) => (&mut ipc, key),
            None => (&mut rest, line),
        };
        to.push_str(line);
        to.push('\n');
    }
    let extra = rest;
    let rt = if extra.contains("[rt]") {
        ""
    } else {
        "[rt]\nsched_fifo = false\nlock_memory = false\n\n"
    };
    format!(
        "[loop]\nmode = \"{mode}\"\n\n[ipc]\nprefix = \"{prefix}\"\n{ipc}\n{rt}\
         [recording]\nstart = true\ndir = \"{}\"\n\n{extra}\n",
        dir.join("rec").display()
    )
}

pub struct Daemon {
    pub child: Option<Child>,
    pub dir: tempfile::TempDir,
    pub prefix: String,
    pub config: PathBuf,
}

pub struct Exit {
    pub status: ExitStatus,
    pub stdout: String,
    pub stderr: String,
}

impl Exit {
    /// The JSON summary `bilated run` prints on exit.
    pub fn summary(&self) -> serde_json::Value {
        let line = self.stdout.lines().rev().find(|l| l.starts_with('{')).unwrap_or_else(|| {
            panic!("no JSON summary on stdout: {:?}\nstderr: {}", self.stdout, self.stderr)
        });
        serde_json::from_str(line).unwrap()
    }

    pub fn status_u64(&self, key: &str) -> u64 {
        self.summary()["status"][key].as_u64().unwrap_or_else(|| panic!("no status.{key}"))
    }
}

impl Daemon {
    /// Starts `bilated run` on a config (`mode`, `extra`), optionally with `--duration`.
    pub fn start(tag: &str, mode: &str, extra: &str, duration_s: Option<f64>) -> Self {
        let dir = tempfile::tempdir().unwrap();
        let prefix = unique_prefix(tag);
        Self::start_in(dir, prefix, mode, extra, duration_s, &[])
    }

    pub fn start_in(
        dir: tempfile::TempDir,
        prefix: String,
        mode: &str,
        extra: &str,
        duration_s: Option<f64>,
        env: &[(&str, String)],
    ) -> Self {
        Self::start_with(dir, prefix, mode, extra, duration_s, env, |_| {})
    }

    /// Like [`start_in`](Self::start_in), with `customize` applied to the command last (a
    /// working directory, a `pre_exec` hook).
    pub fn start_with(
        dir: tempfile::TempDir,
        prefix: String,
        mode: &str,
        extra: &str,
        duration_s: Option<f64>,
        env: &[(&str, String)],
        customize: impl FnOnce(&mut Command),
    ) -> Self {
        let config = dir.path().join(format!("bilated-{}.toml", std::process::id()));
        std::fs::write(&config, config_text(&prefix, dir.path(), mode, extra)).unwrap();
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_bilated"));
        cmd.arg("run").arg("--config").arg(&config);
        if let Some(d) = duration_s {
            cmd.arg("--duration").arg(d.to_string());
        }
        for (k, v) in env {
            cmd.env(k, v);
        }
        customize(&mut cmd);
        let child =
            cmd.stdin(Stdio::null()).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap();
        Self { child: Some(child), dir, prefix, config }
    }

    pub fn pid(&self) -> i32 {
        self.child.as_ref().unwrap().id() as i32
    }

    pub fn signal(&self, sig: i32) {
        // SAFETY: plain kill(2) on our own child.
        unsafe { libc::kill(self.pid(), sig) };
    }

    /// Waits (bounded) for the process to exit and collects its output.
    pub fn wait_exit(&mut self, timeout: Duration) -> Exit {
        let mut child = self.child.take().expect("already waited");
        let start = Instant::now();
        let status = loop {
            if let Some(s) = child.try_wait().unwrap() {
                break s;
            }
            if start.elapsed() > timeout {
                let _ = child.kill();
                let _ = child.wait();
                let mut err = String::new();
                child.stderr.take().unwrap().read_to_string(&mut err).ok();
                panic!("bilated did not exit within {timeout:?}; stderr:\n{err}");
            }
            std::thread::sleep(Duration::from_millis(20));
        };
        let (mut out, mut err) = (String::new(), String::new());
        child.stdout.take().unwrap().read_to_string(&mut out).unwrap();
        child.stderr.take().unwrap().read_to_string(&mut err).unwrap();
        Exit { status, stdout: out, stderr: err }
    }

    pub fn control(&self) -> ControlClient {
        ControlClient::open(&self.prefix, LONG).expect("control service")
    }

    pub fn request(&self, request: &ControlRequest) -> ipc::ControlResponse {
        let client = self.control();
        let start = Instant::now();
        loop {
            match client.request(request, SHORT) {
                Ok(r) => return r,
                Err(e) => assert!(start.elapsed() < LONG, "no control answer: {e:?}"),
            }
        }
    }

    pub fn status(&self) -> LoopStatus {
        self.request(&ControlRequest::new(RequestKind::Status, 0, 0)).status
    }

    /// Polls the status until `pred` holds (bounded by [`LONG`]).
    pub fn wait_for(&self, what: &str, pred: impl Fn(&LoopStatus) -> bool) -> LoopStatus {
        let client = self.control();
        let start = Instant::now();
        loop {
            // A request sent before the daemon's control server is up is never answered:
            // ask with a short timeout and ask again (a loaded machine starts slowly).
            match client.request(&ControlRequest::new(RequestKind::Status, 0, 0), SHORT) {
                Ok(r) if pred(&r.status) => return r.status,
                Ok(r) => assert!(
                    start.elapsed() < LONG,
                    "timed out waiting for {what}; last status {:?}",
                    r.status
                ),
                Err(e) => {
                    assert!(start.elapsed() < LONG, "no status while waiting for {what}: {e:?}")
                }
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    /// The recording files in `dir/rec`.
    pub fn recordings(&self) -> Vec<PathBuf> {
        let mut v: Vec<_> = std::fs::read_dir(self.dir.path().join("rec"))
            .map(|d| {
                d.map(|e| e.unwrap().path())
                    .filter(|p| p.extension().is_some_and(|e| e == "mcap"))
                    .collect()
            })
            .unwrap_or_default();
        v.sort();
        v
    }
}

impl Drop for Daemon {
    fn drop(&mut self) {
        if let Some(mut c) = self.child.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// A child process killed on drop.
pub struct Client(pub Child);

impl Drop for Client {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// The example client binary (built by `cargo test` with the examples; built here if not).
pub fn example_client() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    let profile_dir = exe.parent().unwrap().parent().unwrap();
    let path = profile_dir.join("examples").join("client");
    if !path.exists() {
        let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
        // The profile this test was built in (`target/<profile>/deps/…`), so the client lands
        // beside it: a `--release` test run needs a release client.
        let release = profile_dir.file_name().is_some_and(|n| n == "release");
        let ok = Command::new(cargo)
            .args(["build", "-p", "daemon", "--example", "client"])
            .args(release.then_some("--release"))
            .status()
            .map(|s| s.success())
            .unwrap_or(false);
        assert!(ok && path.exists(), "cannot build the example client at {}", path.display());
    }
    path
}

/// Starts the Rust example client commanding [`TARGET`].
pub fn rust_client(prefix: &str) -> Client {
    let child = Command::new(example_client())
        .args(["--prefix", prefix, "--target", TARGET_ARG])
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    Client(child)
}

/// The venv's Python, if the venv exists.
pub fn venv_python() -> Option<PathBuf> {
    let p = repo_root().join(".venv/bin/python");
    p.exists().then_some(p)
}

/// Starts the Python example client commanding [`TARGET`].
pub fn python_client(python: &Path, prefix: &str) -> Client {
    let root = repo_root();
    let child = Command::new(python)
        .arg(root.join("python/train/examples/client.py"))
        .args(["--prefix", prefix, "--target", TARGET_ARG])
        .current_dir(&root)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::inherit())
        .spawn()
        .unwrap();
    Client(child)
}

/// The 1 kHz channels.
pub const KHZ_TOPICS: [&str; 5] =
    ["/master/joints", "/slave/joints", "/master/torques", "/slave/torques", "/slave/command"];

/// An iceoryx2 domain of its own under `dir`: `dir/work/config/iceoryx2.toml` (iceoryx2's
/// project-local config file, read from the working directory) with a unique file prefix and
/// root directory `dir/iox2`. A daemon started with `dir/work` as its working directory
/// lives in it; [`IsolatedDomain::join`] puts this process in it too (before any node).
pub struct IsolatedDomain {
    /// Working directory for processes of the domain.
    pub work: PathBuf,
    /// iceoryx2's root directory (nodes/, services/).
    pub root: PathBuf,
    /// iceoryx2's file prefix (shared memory is `/dev/shm/<prefix>…`).
    pub prefix: String,
    config: PathBuf,
}

impl IsolatedDomain {
    pub fn new(dir: &Path, tag: &str) -> Self {
        let work = dir.join("work");
        let root = dir.join("iox2");
        std::fs::create_dir_all(work.join("config")).unwrap();
        let prefix = format!("bt{tag}{}_", std::process::id());
        let config = work.join("config/iceoryx2.toml");
        let text =
            format!("[global]\nroot-path = \"{}/\"\nprefix = \"{prefix}\"\n", root.display());
        std::fs::write(&config, text).unwrap();
        Self { work, root, prefix, config }
    }

    /// Puts this process in the domain (call before any node exists). Its nodes never clean
    /// up dead nodes, so whatever is cleaned in the domain was cleaned by the daemon.
    pub fn join(&self) {
        use iceoryx2::prelude::{Config, FilePath, SemanticString};
        let mine = self.config.with_file_name("iceoryx2-test-process.toml");
        let text = std::fs::read_to_string(&self.config).unwrap()
            + "\n[global.node]\ncleanup-dead-nodes-on-creation = false\ncleanup-dead-nodes-on-destruction = false\n";
        std::fs::write(&mine, text).unwrap();
        let path = FilePath::new(mine.to_str().unwrap().as_bytes()).unwrap();
        Config::setup_global_config_from_file(&path).expect("iceoryx2 config");
    }

    /// The shared-memory objects of the domain.
    pub fn shm(&self) -> Vec<PathBuf> {
        let mut v: Vec<PathBuf> = std::fs::read_dir("/dev/shm")
            .unwrap()
            .flatten()
            .filter(|e| e.file_name().to_string_lossy().starts_with(&self.prefix))
            .map(|e| e.path())
            .collect();
        v.sort();
        v
    }

    /// The node directories of the domain.
    pub fn nodes(&self) -> Vec<PathBuf> {
        let mut v: Vec<PathBuf> = std::fs::read_dir(self.root.join("nodes"))
            .map(|d| d.flatten().map(|e| e.path()).filter(|p| p.is_dir()).collect())
            .unwrap_or_default();
        v.sort();
        v
    }
}

impl Drop for IsolatedDomain {
    fn drop(&mut self) {
        // The management segment outlives every process of a domain by design.
        for p in self.shm() {
            let _ = std::fs::remove_file(p);
        }
    }
}
