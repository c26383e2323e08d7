//! `bilate-policy-host`: serve, bench, replay. Exit codes: 0 success, 2 bad input (one line on
//! stderr, `bilate-policy-host: error: …`), never a panic or a Python traceback.
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use clap::{Parser, Subcommand};
use policy_host::backend::BackendKind;
use policy_host::bench::{BenchConfig, bench};
use policy_host::embed::{one_line, venv_path};
use policy_host::replay::replay;
use policy_host::serve::{ServeConfig, serve};

/// bilate's policy host: answers bilated's state frames with a trained policy.
#[derive(Parser)]
#[command(name = "bilate-policy-host", version)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Answer PREFIXstate frames on PREFIXcommand until SIGTERM/SIGINT (or --max-frames);
    /// then print the counters as one JSON line.
    Serve {
        #[arg(long, value_name = "MODEL_DIR")]
        model: PathBuf,
        #[arg(long, value_enum, default_value = "torch")]
        backend: BackendKind,
        #[arg(long, default_value = "bilate/")]
        prefix: String,
        /// Seconds to wait for the daemon's services.
        #[arg(long, default_value_t = 10.0)]
        connect_timeout_s: f64,
        /// Stop after answering N frames (0: never).
        #[arg(long, default_value_t = 0, value_name = "N")]
        max_frames: u64,
        /// The venv whose packages the torch backend imports (default $VIRTUAL_ENV, else
        /// the venv the binary was built with).
        #[arg(long, value_name = "DIR")]
        venv: Option<PathBuf>,
    },
    /// Time one policy step, torch via PyO3 and native Rust, side by side.
    Bench {
        #[arg(long, value_name = "MODEL_DIR")]
        model: PathBuf,
        #[arg(long, default_value_t = 2000)]
        steps: usize,
        #[arg(long, default_value_t = 200)]
        warmup: usize,
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Print the result as one JSON line only.
        #[arg(long)]
        json: bool,
        #[arg(long, value_name = "DIR")]
        venv: Option<PathBuf>,
    },
    /// Run the policy on states read from stdin (9 numbers a line, or `reset`), printing the
    /// commands.
    Replay {
        #[arg(long, value_name = "MODEL_DIR")]
        model: PathBuf,
        #[arg(long, value_enum, default_value = "torch")]
        backend: BackendKind,
        #[arg(long, value_name = "DIR")]
        venv: Option<PathBuf>,
    },
}

fn fail(message: impl std::fmt::Display) -> ExitCode {
    eprintln!("bilate-policy-host: error: {}", one_line(&message.to_string()));
    ExitCode::from(2)
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) if !e.use_stderr() => {
            let _ = e.print();
            return ExitCode::SUCCESS;
        }
        Err(e) => {
            // clap's message without its usage and "For more information" lines.
            let text = e.render().to_string();
            let keep: Vec<&str> = text
                .lines()
                .filter(|l| !l.starts_with("Usage:") && !l.starts_with("For more information"))
                .collect();
            return fail(keep.join(" ").trim_start_matches("error: "));
        }
    };
    match cli.command {
        Command::Serve { model, backend, prefix, connect_timeout_s, max_frames, venv } => {
            if !(connect_timeout_s.is_finite() && connect_timeout_s >= 0.0) {
                return fail(format!("--connect-timeout-s must be ≥ 0, got {connect_timeout_s}"));
            }
            let config = ServeConfig {
                model,
                backend,
                venv: venv_path(venv.as_deref()),
                connect_timeout: Duration::from_secs_f64(connect_timeout_s),
                max_frames,
                prefix,
            };
            let ready = |method: &str| {
                eprintln!("bilate policy serve: {method} on {}state", config.prefix);
            };
            match serve(&config, ready) {
                Ok(report) => print_json(&report),
                Err(e) => fail(e),
            }
        }
        Command::Bench { model, steps, warmup, seed, json, venv } => {
            let config =
                BenchConfig { model, steps, warmup, seed, venv: venv_path(venv.as_deref()) };
            match bench(&config) {
                Ok(report) => {
                    if !json {
                        print!("{report}");
                    }
                    print_json(&report)
                }
                Err(e) => fail(e),
            }
        }
        Command::Replay { model, backend, venv } => {
            let venv = venv_path(venv.as_deref());
            let stdout = std::io::stdout().lock();
            match replay(backend, &model, venv.as_deref(), std::io::stdin().lock(), stdout) {
                Ok(_) => ExitCode::SUCCESS,
                Err(e) => fail(e),
            }
        }
    }
}

fn print_json(value: &impl serde::Serialize) -> ExitCode {
    let line = serde_json::to_string(value).expect("plain structs serialise");
    let mut out = std::io::stdout().lock();
    let _ = writeln!(out, "{line}");
    let _ = out.flush();
    ExitCode::SUCCESS
}
