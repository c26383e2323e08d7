//! `bilated ctl …`: one control request to a running daemon; prints the answer as one JSON
//! object (`ok`, `error`, `text`, `status`). Exit 0 on success, 1 when the daemon refused or
//! did not answer, 2 on bad arguments.

use std::process::ExitCode;
use std::time::Duration;

use bilateral::Method;
use daemon::config::ModeName;
use ipc::{ControlClient, ControlRequest, RequestKind};

/// Arguments of `ctl`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Service prefix of the daemon.
    #[arg(long, default_value = ipc::DEFAULT_PREFIX)]
    prefix: String,
    /// How long to wait for the daemon [s].
    #[arg(long, default_value_t = 3.0)]
    timeout_s: f64,
    #[command(subcommand)]
    request: Request,
}

#[derive(Debug, clap::Subcommand)]
enum Request {
    /// Loop statistics and counters.
    Status,
    /// Change mode: hold, teleop-4ch, teleop-possym, autonomous.
    Mode {
        /// The mode.
        mode: String,
        /// Method for autonomous: sm-4ch, ss-4ch, sm-wo-force.
        #[arg(long, default_value = "sm-4ch")]
        method: String,
    },
    /// Latch the emergency stop (safe stop until reset-estop).
    Estop,
    /// Clear the emergency stop; both devices hold.
    ResetEstop,
    /// Start recording (to PATH, or an automatic name in recording.dir).
    RecordStart {
        /// The MCAP file.
        path: Option<String>,
    },
    /// Stop recording.
    RecordStop,
}

pub fn main(args: Args) -> ExitCode {
    let request = match &args.request {
        Request::Status => ControlRequest::new(RequestKind::Status, 0, 0),
        Request::Mode { mode, method } => {
            let Some(m) = ModeName::parse(mode) else {
                return crate::fail(crate::EXIT_BAD_INPUT, format!("unknown mode `{mode}`"));
            };
            let me = match method.parse::<Method>() {
                Ok(me) => me,
                Err(e) => return crate::fail(crate::EXIT_BAD_INPUT, e),
            };
            ControlRequest::new(RequestKind::SetMode, m.code(), me.code())
        }
        Request::Estop => ControlRequest::new(RequestKind::EStop, 0, 0),
        Request::ResetEstop => ControlRequest::new(RequestKind::ResetEstop, 0, 0),
        Request::RecordStart { path } => {
            ControlRequest::with_text(RequestKind::StartRecording, path.as_deref().unwrap_or(""))
        }
        Request::RecordStop => ControlRequest::new(RequestKind::StopRecording, 0, 0),
    };
    let timeout = Duration::from_secs_f64(args.timeout_s.max(0.01));
    let client = match ControlClient::open(&args.prefix, timeout) {
        Ok(c) => c,
        Err(e) => return crate::fail(1, e),
    };
    match client.request(&request, timeout) {
        Ok(r) => {
            let out = serde_json::json!({ "ok": r.ok == 1, "error": r.error, "text": r.text(), "status": r.status });
            println!("{out}");
            if r.ok == 1 { ExitCode::SUCCESS } else { ExitCode::from(1) }
        }
        Err(e) => crate::fail(1, e),
    }
}
