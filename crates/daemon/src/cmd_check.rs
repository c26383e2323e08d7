//! `bilated check-config FILE`: parse and validate; exit 0 and print `ok`, or exit 2 with one
//! line naming the file and the key. A `recording.dir` that cannot take recordings is an
//! error with `recording.start = true`, else a warning.

use std::path::PathBuf;
use std::process::ExitCode;

use daemon::config::DaemonConfig;

/// Arguments of `check-config`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The TOML configuration file.
    file: PathBuf,
}

pub fn main(args: Args) -> ExitCode {
    match DaemonConfig::load(&args.file) {
        Ok(config) => {
            if let Err(e) = config.check_recording_dir() {
                let line = format!("{}: `{}` {}", args.file.display(), e.key, e.reason);
                if config.recording.start {
                    return crate::fail(crate::EXIT_BAD_INPUT, line);
                }
                eprintln!("bilated: warning: {line}; recording on request will fail");
            }
            println!(
                "{}: ok (mode {}, period {} s, policy period {} s, services under {:?})",
                args.file.display(),
                config.control.mode.name(),
                config.control.period_s,
                config.ipc.policy_period_s,
                config.ipc.prefix
            );
            ExitCode::SUCCESS
        }
        Err(e) => crate::fail(crate::EXIT_BAD_INPUT, e),
    }
}
