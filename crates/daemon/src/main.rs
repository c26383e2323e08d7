//! `bilated`: the real-time daemon of bilate. One file per subcommand (`cmd_*.rs`); adding
//! one is a module, a variant of [`Command`] and a match arm.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod cmd_check;
mod cmd_ctl;
mod cmd_recover;
mod cmd_run;
mod cmd_sim;

/// The bilate daemon: 1 kHz bilateral control of the (simulated) Touch devices, shared-memory
/// state/command services for policies, MCAP recording.
#[derive(Debug, Parser)]
#[command(name = "bilated", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run the real-time loop (until SIGTERM/SIGINT or --duration).
    Run(cmd_run::Args),
    /// Check a configuration file; exit 2 with one line naming the key on error.
    CheckConfig(cmd_check::Args),
    /// Rewrite a cut MCAP recording (e.g. after a crash) as a valid file.
    Recover(cmd_recover::Args),
    /// One lock-step trial of the simulated world (no wall clock); JSON summary with --json.
    Sim(cmd_sim::Args),
    /// Talk to a running daemon over its control service (status, mode, e-stop, recording).
    Ctl(cmd_ctl::Args),
}

/// Exit code for bad input (config, file, arguments).
pub const EXIT_BAD_INPUT: u8 = 2;

/// Prints `bilated: error: …` (one line) and returns the exit code.
pub fn fail(code: u8, message: impl std::fmt::Display) -> ExitCode {
    let text = message.to_string();
    eprintln!("bilated: error: {}", text.lines().next().unwrap_or(""));
    ExitCode::from(code)
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Run(args) => cmd_run::main(args),
        Command::CheckConfig(args) => cmd_check::main(args),
        Command::Recover(args) => cmd_recover::main(args),
        Command::Ctl(args) => cmd_ctl::main(args),
        Command::Sim(args) => cmd_sim::main(args),
    }
}
