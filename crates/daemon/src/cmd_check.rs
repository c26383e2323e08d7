//! `bilated check-config FILE`: parse and validate; exit 0 and print `ok`, or exit 2 with one
//! line naming the file and the key.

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
