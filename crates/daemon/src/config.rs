//! The daemon's TOML configuration: typed tables, every one `deny_unknown_fields`, and a
//! `validate()` whose errors name the offending key (`loop.period_s`, …).
//!
//! ```toml
//! [loop]       period, start mode, autonomous method, statistics window
//! [ipc]        iceoryx2 service prefix, policy period, queue sizes
//! [watchdog]   command staleness (hold / safe stop), accepted sequence window
//! [rt]         SCHED_FIFO priority, mlockall, CPU affinity
//! [recording]  where and whether to record, the recorder's own tunables
//! [controller] bilateral::ControllerConfig (gains, observers, safety limits)
//! [backend]    which device backend (only `sim`) and its world
//! ```

use std::path::{Path, PathBuf};

use bilateral::{ControllerConfig, Method, Mode, Staleness};
use dynamics::{PlantOptions, Vector3};
use recorder::RecorderConfig;
use serde::{Deserialize, Serialize};
use sim_touch::ranges::show;
use thiserror::Error;

pub use crate::config_ranges::{CONFIG_RANGES, MAX_RUN_DURATION_S};

/// The whole daemon configuration (one TOML file).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DaemonConfig {
    /// The control loop.
    #[serde(rename = "loop")]
    pub control: LoopConfig,
    /// Shared-memory services.
    pub ipc: IpcConfig,
    /// Command staleness and frame acceptance.
    pub watchdog: WatchdogConfig,
    /// Real-time scheduling.
    pub rt: RtConfig,
    /// MCAP recording.
    pub recording: RecordingConfig,
    /// The bilateral controller (gains, observers, safety limits).
    pub controller: ControllerConfig,
    /// The device backend.
    pub backend: BackendConfig,
}

/// Operating mode names as written in configs and control requests.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ModeName {
    /// Both devices hold their position.
    Hold,
    /// 4ch bilateral teleoperation.
    #[serde(rename = "teleop-4ch")]
    Teleop4ch,
    /// Position-symmetric teleoperation.
    TeleopPossym,
    /// The slave follows commands from shared memory (`loop.method`).
    Autonomous,
}

impl ModeName {
    /// Every mode, in code order (the code is the index).
    pub const ALL: [ModeName; 4] =
        [ModeName::Hold, ModeName::Teleop4ch, ModeName::TeleopPossym, ModeName::Autonomous];

    /// The controller mode (autonomous with `method`).
    pub fn to_mode(self, method: Method) -> Mode {
        match self {
            ModeName::Hold => Mode::Hold,
            ModeName::Teleop4ch => Mode::Teleop4ch,
            ModeName::TeleopPossym => Mode::TeleopPossym,
            ModeName::Autonomous => Mode::Autonomous(method),
        }
    }

    /// The spelling in configs.
    pub fn name(self) -> &'static str {
        match self {
            ModeName::Hold => "hold",
            ModeName::Teleop4ch => "teleop-4ch",
            ModeName::TeleopPossym => "teleop-possym",
            ModeName::Autonomous => "autonomous",
        }
    }

    /// Parses the config spelling.
    pub fn parse(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|m| m.name() == s)
    }

    /// Code used in control requests (= `Mode::code()` for these four).
    pub fn code(self) -> u32 {
        self as u32
    }

    /// Inverse of [`code`](Self::code).
    pub fn from_code(code: u32) -> Option<Self> {
        Self::ALL.get(code as usize).copied()
    }
}

/// `[loop]`: the control loop.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LoopConfig {
    /// Control period [s] (1 kHz: 0.001). Must equal `controller.observer.period_s`.
    pub period_s: f64,
    /// Mode at start.
    pub mode: ModeName,
    /// Method of the autonomous mode (`sm-4ch`, `ss-4ch`, `sm-wo-force`: `bilateral::Method`'s
    /// own serde names; an unknown one is refused naming it and the accepted ones).
    pub method: Method,
    /// Window of the `/loop_stats` records [s].
    pub stats_window_s: f64,
}

impl Default for LoopConfig {
    fn default() -> Self {
        Self { period_s: 1e-3, mode: ModeName::Hold, method: Method::Sm4ch, stats_window_s: 1.0 }
    }
}

/// `[ipc]`: iceoryx2 services.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IpcConfig {
    /// Prefix of every service name: `<prefix>state`, `<prefix>command`, `<prefix>control`.
    pub prefix: String,
    /// Period of the state frames and of the expected commands [s]; an integer multiple of
    /// `loop.period_s`, from 1 ms up.
    pub policy_period_s: f64,
    /// Command samples the daemon's subscriber buffers; older ones are overwritten (the
    /// loop takes the latest and counts the rest as superseded).
    pub command_buffer: usize,
    /// Most clients (publishers of `command`, subscribers of `state`) at once, dead ones
    /// included until swept.
    pub max_clients: usize,
    /// Run the iceoryx2 ports on an I/O thread (the loop meets it through wait-free rings)
    /// instead of on the loop thread (default false). On the loop thread the ports are
    /// `ipc::LoopService` ports, which allocate nothing once warm, and a round trip costs what
    /// plain iceoryx2 costs; but when a client connects, the loop's next publish opens its
    /// connection (shared-memory syscalls, ~0.3 ms once), and a client flooding commands costs
    /// the loop ≈ 5× the work it costs with the I/O thread (BENCHMARKS.md). The I/O thread
    /// keeps every iceoryx2 call off the loop, at two thread wake-ups per round trip (≈ 20×
    /// plain iceoryx2's p50):
    /// it is woken at once by each state the loop queues and by each command a client
    /// notifies (the `command` event); under a SCHED_FIFO loop it runs one priority below it.
    pub io_thread: bool,
    /// Longest the I/O thread sleeps without being woken [µs]: how late a command from a
    /// client that does not notify the `command` event reaches the loop.
    pub io_poll_us: u64,
}

impl IpcConfig {
    /// The sizes the daemon creates the policy services with.
    pub fn policy_services(&self) -> ipc::PolicyServices {
        ipc::PolicyServices {
            prefix: self.prefix.clone(),
            max_clients: self.max_clients,
            command_buffer: self.command_buffer,
        }
    }
}

impl Default for IpcConfig {
    fn default() -> Self {
        Self {
            prefix: ipc::DEFAULT_PREFIX.into(),
            policy_period_s: 0.020,
            command_buffer: 4,
            max_clients: 8,
            io_thread: false,
            io_poll_us: 100,
        }
    }
}

/// `[watchdog]`: when commands count as stale, and which frames are accepted.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WatchdogConfig {
    /// Command age that puts the slave in hold [s]; default 3 policy periods. The age is
    /// measured from the time of the state frame the command answers.
    pub hold_after_s: Option<f64>,
    /// Command age (silence) that puts both devices in safe stop [s].
    pub safe_stop_after_s: f64,
    /// How many of the most recent state frames a command may answer; older `seq`s are
    /// dropped and counted.
    pub seq_window: usize,
}

impl Default for WatchdogConfig {
    fn default() -> Self {
        Self { hold_after_s: None, safe_stop_after_s: 1.0, seq_window: 8 }
    }
}

impl WatchdogConfig {
    /// The staleness rule for a policy period.
    pub fn staleness(&self, policy_period_s: f64) -> Staleness {
        Staleness {
            hold_after_s: self.hold_after_s.unwrap_or(3.0 * policy_period_s),
            safe_stop_after_s: self.safe_stop_after_s,
        }
    }
}

/// `[rt]`: real-time scheduling of the loop thread. Each part is tried; what is not
/// permitted prints one warning line and the loop runs without it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RtConfig {
    /// Run the loop thread under SCHED_FIFO.
    pub sched_fifo: bool,
    /// SCHED_FIFO priority (1..=99).
    pub priority: i32,
    /// Lock all current and future memory (mlockall) so the loop never page-faults.
    pub lock_memory: bool,
    /// CPUs the loop thread may run on (empty: any).
    pub cpu_affinity: Vec<usize>,
}

impl Default for RtConfig {
    fn default() -> Self {
        Self { sched_fifo: true, priority: 80, lock_memory: true, cpu_affinity: Vec::new() }
    }
}

/// `[recording]`: MCAP files.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RecordingConfig {
    /// Record from the first loop iteration.
    pub start: bool,
    /// Directory of automatically named files (`<file_prefix>-<unix s>-<pid>-<n>.mcap`).
    pub dir: PathBuf,
    /// Stem of automatically named files.
    pub file_prefix: String,
    /// Record the world every this many samples (0: never).
    pub world_every_n: u32,
    /// The recorder's tunables (queue, chunks, rotation).
    pub recorder: RecorderConfig,
}

impl Default for RecordingConfig {
    fn default() -> Self {
        Self {
            start: false,
            dir: PathBuf::from("recordings"),
            file_prefix: "bilated".into(),
            world_every_n: 1,
            recorder: RecorderConfig::default(),
        }
    }
}

/// Which device backend drives the loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum BackendKind {
    /// Two simulated Touch devices in a simulated environment (embedded default).
    Sim,
    /// The simulated serving world of `sim_touch`: spoon, fork, plates, food, the simulated
    /// partner and (in teleoperation) the simulated operator, from a scenario file.
    SimTouch,
}

/// Which world the simulated devices live in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum EnvironmentKind {
    /// No contact; in teleoperation a simulated operator hand moves the master.
    FreeSpace,
}

/// `[backend]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BackendConfig {
    /// The backend (`sim`).
    pub kind: BackendKind,
    /// The simulated devices (`kind = "sim"`).
    pub sim: SimConfig,
    /// The simulated serving world (`kind = "sim-touch"`).
    pub sim_touch: SimTouchConfig,
}

impl Default for BackendConfig {
    fn default() -> Self {
        Self {
            kind: BackendKind::Sim,
            sim: SimConfig::default(),
            sim_touch: SimTouchConfig::default(),
        }
    }
}

/// `[backend.sim_touch]`: a scenario of the serving world.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimTouchConfig {
    /// Scenario file (TOML, see `scenarios/`); relative paths are taken from the working
    /// directory.
    pub scenario: PathBuf,
    /// Seed of the humans' variation and the food placement.
    pub seed: u64,
}

impl Default for SimTouchConfig {
    fn default() -> Self {
        Self { scenario: PathBuf::from("scenarios/salad1.toml"), seed: 0 }
    }
}

/// `[backend.sim]`: the simulated devices and their world.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimConfig {
    /// The world (`free-space`).
    pub environment: EnvironmentKind,
    /// Initial master angles [rad].
    pub master_theta0_rad: [f64; 3],
    /// Initial slave angles [rad].
    pub slave_theta0_rad: [f64; 3],
    /// Non-idealities of both plants (Coulomb friction, quantisation, saturation, …).
    pub plant: PlantOptions,
    /// The simulated operator's hand on the master (teleoperation modes).
    pub operator: OperatorConfig,
}

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            environment: EnvironmentKind::FreeSpace,
            master_theta0_rad: [0.1, 0.6, 0.3],
            slave_theta0_rad: [0.1, 0.6, 0.3],
            plant: PlantOptions::default(),
            operator: OperatorConfig::default(),
        }
    }
}

/// `[backend.sim.operator]`: a hand impedance on the master handle that follows a slow,
/// smooth joint path `θ0 + A (1 − cos 2πt/T)/2` from where the master was when teleoperation
/// began (zero velocity at the start).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OperatorConfig {
    /// Hand stiffness per joint [N m/rad].
    pub stiffness_n_m_rad: [f64; 3],
    /// Hand damping per joint [N m s/rad].
    pub damping_n_m_s: [f64; 3],
    /// Path amplitude A per joint [rad].
    pub amplitude_rad: [f64; 3],
    /// Path period T [s].
    pub path_period_s: f64,
}

impl Default for OperatorConfig {
    fn default() -> Self {
        Self {
            stiffness_n_m_rad: [0.4, 0.4, 0.2],
            damping_n_m_s: [0.01, 0.01, 0.005],
            amplitude_rad: [0.3, 0.2, 0.2],
            path_period_s: 4.0,
        }
    }
}

impl SimConfig {
    /// Initial master angles.
    pub fn theta_m0(&self) -> Vector3<f64> {
        Vector3::from(self.master_theta0_rad)
    }
    /// Initial slave angles.
    pub fn theta_s0(&self) -> Vector3<f64> {
        Vector3::from(self.slave_theta0_rad)
    }
}

/// Largest config file read [bytes]: configs are a few kB; a larger file, or an endless one
/// such as `/dev/zero`, is refused instead of read into memory without end.
pub const MAX_CONFIG_BYTES: u64 = 1 << 20;

/// Why a configuration file was refused. Every message names the file and the key.
#[derive(Debug, Error)]
pub enum ConfigError {
    /// The file cannot be read.
    #[error("{}: cannot read: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The file is larger than [`MAX_CONFIG_BYTES`] (or endless, like `/dev/zero`).
    #[error("{}: not a config file: larger than {max_bytes} bytes", path.display())]
    TooLarge {
        /// The file.
        path: PathBuf,
        /// The limit [bytes].
        max_bytes: u64,
    },
    /// The path is a FIFO, socket, device or directory (refused before opening it).
    #[error("{}: not a config file: {what}", path.display())]
    NotRegular {
        /// The file.
        path: PathBuf,
        /// What it is instead ("a FIFO", …).
        what: &'static str,
    },
    /// The TOML does not parse or does not fit the schema (unknown key, wrong type).
    #[error("{}: {message}", path.display())]
    Parse {
        /// The file.
        path: PathBuf,
        /// One line naming the key.
        message: String,
    },
    /// A value is out of its range.
    #[error("{}: `{key}` {reason}", path.display())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// Dotted key (`loop.period_s`).
        key: String,
        /// What is wrong with it.
        reason: String,
    },
}

/// A value error before the file name is attached.
#[derive(Debug, Clone, PartialEq)]
pub struct InvalidValue {
    /// Dotted key.
    pub key: String,
    /// What is wrong.
    pub reason: String,
}

fn invalid(key: &str, reason: impl Into<String>) -> InvalidValue {
    InvalidValue { key: key.into(), reason: reason.into() }
}

impl DaemonConfig {
    /// Reads (a regular file of at most [`MAX_CONFIG_BYTES`]; a FIFO, socket, device or
    /// directory is refused without blocking), parses and validates a config file.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        use regular_file::{OpenRegularError, open_regular};
        use std::io::Read;
        let read = |source| ConfigError::Read { path: path.to_path_buf(), source };
        let file = open_regular(path).map_err(|e| match e {
            OpenRegularError::Io(source) => read(source),
            OpenRegularError::NotRegular(what) => {
                ConfigError::NotRegular { path: path.to_path_buf(), what }
            }
        })?;
        let mut text = String::new();
        file.take(MAX_CONFIG_BYTES + 1).read_to_string(&mut text).map_err(read)?;
        if text.len() as u64 > MAX_CONFIG_BYTES {
            let path = path.to_path_buf();
            return Err(ConfigError::TooLarge { path, max_bytes: MAX_CONFIG_BYTES });
        }
        Self::parse(&text, path)
    }

    /// Parses and validates TOML text (`path` only names the file in errors).
    pub fn parse(text: &str, path: &Path) -> Result<Self, ConfigError> {
        let config: DaemonConfig = toml::from_str(text).map_err(|e| ConfigError::Parse {
            path: path.to_path_buf(),
            message: describe_toml_error(text, &e),
        })?;
        config.validate().map_err(|e| ConfigError::Invalid {
            path: path.to_path_buf(),
            key: e.key,
            reason: e.reason,
        })?;
        Ok(config)
    }

    /// Checks on the file system (not part of [`validate`](Self::validate), which is pure)
    /// that `recording.dir` can take recordings: it is a writable directory, or it can be
    /// created (its nearest existing ancestor is a writable directory).
    pub fn check_recording_dir(&self) -> Result<(), InvalidValue> {
        let dir = &self.recording.dir;
        let key = "recording.dir";
        let mut at = dir.as_path();
        loop {
            let here = if at.as_os_str().is_empty() { Path::new(".") } else { at };
            match std::fs::metadata(here) {
                Ok(m) if m.is_dir() => {
                    return if writable(here) {
                        Ok(())
                    } else {
                        Err(invalid(
                            key,
                            format!("{}: {} is not writable", dir.display(), here.display()),
                        ))
                    };
                }
                Ok(_) => {
                    let what = format!("{}: {} is not a directory", dir.display(), here.display());
                    return Err(invalid(key, what));
                }
                // Missing, or below a file (ENOTDIR): look at the parent.
                Err(e)
                    if e.kind() == std::io::ErrorKind::NotFound
                        || e.raw_os_error() == Some(libc::ENOTDIR) =>
                {
                    match here.parent() {
                        Some(parent) => at = parent,
                        None => return Err(invalid(key, format!("{}: {e}", dir.display()))),
                    }
                }
                Err(e) => return Err(invalid(key, format!("{}: {e}", dir.display()))),
            }
        }
    }

    /// Policy period in loop periods (≥ 1; validated to be an integer).
    pub fn policy_every_n(&self) -> u64 {
        (self.ipc.policy_period_s / self.control.period_s).round().max(1.0) as u64
    }

    /// The staleness rule in force.
    pub fn staleness(&self) -> Staleness {
        self.watchdog.staleness(self.ipc.policy_period_s)
    }

    /// The resolved configuration as TOML (recorded in every MCAP file).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).unwrap_or_else(|e| format!("# cannot serialise config: {e}\n"))
    }

    /// Checks every value; the error names the key. Every number first against its
    /// documented range ([`CONFIG_RANGES`], docs/ranges.md), then the rules between keys.
    pub fn validate(&self) -> Result<(), InvalidValue> {
        sim_touch::ranges::check_serialized(self, CONFIG_RANGES)
            .map_err(|e| invalid(&e.key, e.reason))?;
        let l = &self.control;
        if l.stats_window_s < l.period_s {
            return Err(invalid("loop.stats_window_s", "must be at least one loop period"));
        }
        let i = &self.ipc;
        if i.prefix.is_empty()
            || i.prefix.len() > 200
            || i.prefix.chars().any(|c| c.is_whitespace() || c.is_control())
        {
            return Err(invalid(
                "ipc.prefix",
                "must be 1..=200 characters without spaces or control characters",
            ));
        }
        if let Err(e) = ipc::ServiceNames::new(&i.prefix).check() {
            return Err(invalid(
                "ipc.prefix",
                format!("gives no valid service name: {:?}", e.source),
            ));
        }
        let ratio = i.policy_period_s / l.period_s;
        if ratio < 1.0 - 1e-9 || (ratio - ratio.round()).abs() > 1e-6 * ratio.max(1.0) {
            return Err(invalid(
                "ipc.policy_period_s",
                format!(
                    "must be an integer multiple of loop.period_s ({} s), got {}",
                    show(l.period_s),
                    show(i.policy_period_s)
                ),
            ));
        }
        let w = &self.watchdog;
        let hold = w.hold_after_s.unwrap_or(3.0 * i.policy_period_s);
        if w.safe_stop_after_s < hold {
            return Err(invalid(
                "watchdog.safe_stop_after_s",
                format!("must be at least watchdog.hold_after_s ({} s)", show(hold)),
            ));
        }
        if self.recording.file_prefix.is_empty()
            || self.recording.file_prefix.contains('/')
            || self.recording.file_prefix.chars().any(char::is_control)
        {
            return Err(invalid("recording.file_prefix", "must be a non-empty file name stem"));
        }
        if self.recording.dir.as_os_str().is_empty()
            || self.recording.dir.as_os_str().as_encoded_bytes().contains(&0)
        {
            return Err(invalid("recording.dir", "must be a non-empty path without NUL"));
        }
        self.recording.recorder.validate().map_err(|e| {
            let text = e.to_string();
            let field = text.split_whitespace().next().unwrap_or("recorder").to_string();
            invalid(
                &format!("recording.{field}"),
                text.trim_start_matches(&field).trim().to_string(),
            )
        })?;
        self.controller.validate().map_err(|e| {
            let text = e.to_string();
            // bilateral's messages start with the key (`controller.gains …`, `observer.… …`).
            let first = text.split_whitespace().next().unwrap_or("controller").to_string();
            let key = if first.starts_with("controller.") {
                first.clone()
            } else if first.starts_with("observer.") {
                format!("controller.{first}")
            } else {
                "controller".to_string()
            };
            invalid(&key, text.trim_start_matches(&first).trim().to_string())
        })?;
        let limits = &self.controller.safety.joint_limits;
        for (key, [lo, hi]) in [
            ("controller.safety.joint_limits.theta1_rad", limits.theta1_rad),
            ("controller.safety.joint_limits.theta2_rad", limits.theta2_rad),
            ("controller.safety.joint_limits.theta32_rad", limits.theta32_rad),
        ] {
            if lo >= hi {
                return Err(invalid(
                    key,
                    format!(
                        "must be [low, high] with low < high, got [{}, {}]",
                        show(lo),
                        show(hi)
                    ),
                ));
            }
        }
        if self.backend.kind == BackendKind::SimTouch {
            if let Err(e) = sim_touch::Scenario::load(&self.backend.sim_touch.scenario) {
                return Err(invalid("backend.sim_touch.scenario", e.to_string()));
            }
        }
        let obs = self.controller.observer.period_s;
        if (obs - l.period_s).abs() > 1e-12 {
            return Err(invalid(
                "controller.observer.period_s",
                format!("({} s) must equal loop.period_s ({} s)", show(obs), show(l.period_s)),
            ));
        }
        let sim = &self.backend.sim;
        for (key, v) in [
            ("backend.sim.master_theta0_rad", sim.master_theta0_rad),
            ("backend.sim.slave_theta0_rad", sim.slave_theta0_rad),
        ] {
            if !self.controller.safety.joint_limits.contains(&Vector3::from(v)) {
                return Err(invalid(key, format!("{v:?} is outside the joint limits")));
            }
        }
        Ok(())
    }
}

/// Whether this process may create files in the directory `dir` (access(2): W_OK | X_OK).
fn writable(dir: &Path) -> bool {
    use std::os::unix::ffi::OsStrExt;
    let Ok(c) = std::ffi::CString::new(dir.as_os_str().as_bytes()) else { return false };
    // SAFETY: `c` is a valid NUL-terminated string that outlives the call.
    unsafe { libc::access(c.as_ptr(), libc::W_OK | libc::X_OK) == 0 }
}

/// One line naming the key of a TOML/serde error: `unknown field `perod_s` in [loop]`, or
/// `` `loop.period_s`: invalid type: … `` (shared with the scenario parser).
pub fn describe_toml_error(text: &str, e: &toml::de::Error) -> String {
    sim_touch::ranges::describe_toml_error(text, e)
}

#[cfg(test)]
mod tests;
