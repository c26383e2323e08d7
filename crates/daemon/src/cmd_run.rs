//! `bilated run --config FILE [--duration S]`: the daemon. Exit 0 after SIGTERM/SIGINT or the
//! duration (MCAP flushed and closed), 2 on a bad config (before anything starts), 1 when
//! set-up fails. On exit it prints one JSON object on stdout (final status with the loop
//! statistics and counters, the recordings closed) and the same for a person on stderr.

use std::path::PathBuf;
use std::process::ExitCode;

use daemon::config::{DaemonConfig, MAX_RUN_DURATION_S};
use daemon::supervisor::{self, RunOptions};
use sim_touch::ranges::show;

/// Arguments of `run`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The TOML configuration file.
    #[arg(long)]
    config: PathBuf,
    /// Stop after this many seconds of loop time (duration / period iterations).
    #[arg(long, value_name = "S")]
    duration: Option<f64>,
}

pub fn main(args: Args) -> ExitCode {
    let config = match DaemonConfig::load(&args.config) {
        Ok(c) => c,
        Err(e) => return crate::fail(crate::EXIT_BAD_INPUT, e),
    };
    if let Some(d) = args.duration {
        if !(d.is_finite() && d > 0.0 && d <= MAX_RUN_DURATION_S) {
            return crate::fail(
                crate::EXIT_BAD_INPUT,
                format!(
                    "--duration must be within (0, {}] s, got {}",
                    show(MAX_RUN_DURATION_S),
                    show(d)
                ),
            );
        }
    }
    if let Err(e) = config.check_recording_dir() {
        let line = format!("{}: `{}` {}", args.config.display(), e.key, e.reason);
        if config.recording.start {
            return crate::fail(crate::EXIT_BAD_INPUT, line);
        }
        eprintln!("bilated: warning: {line}; recording on request will fail");
    }
    // Before anything is created: recordings 0660, directories 0770 (docs/security.md).
    daemon::access::restrict_umask();
    if let Err(e) = daemon::signals::install() {
        return crate::fail(1, format!("cannot install signal handlers: {e}"));
    }
    let options = RunOptions { duration_s: args.duration };
    eprintln!(
        "bilated: {} mode {}, period {} s, services under {:?}",
        args.config.display(),
        config.control.mode.name(),
        config.control.period_s,
        config.ipc.prefix
    );
    let report = match supervisor::run(&config, &options, daemon::signals::stop_flag()) {
        Ok(r) => r,
        Err(e) => return crate::fail(1, e),
    };
    let s = &report.outcome.status;
    eprintln!("bilated: loop stats: {}", report.outcome.stats.describe());
    eprintln!(
        "bilated: frames: states={} commands received={} accepted={} superseded={} dropped={} (invalid={} unknown_seq={} old_seq={} episode={}) stale_holds={} safe_stops={} resumes={}",
        s.states_published,
        s.commands_received,
        s.commands_accepted,
        s.commands_superseded,
        s.dropped_total(),
        s.dropped_invalid,
        s.dropped_unknown_seq,
        s.dropped_old_seq,
        s.dropped_episode,
        s.stale_holds,
        s.stale_safe_stops,
        s.resumes
    );
    let recordings: Vec<_> = report
        .recordings
        .iter()
        .map(|r| {
            serde_json::json!({
                "path": r.path,
                "messages": r.report.as_ref().map(|x| x.summary.messages),
                "dropped_records": r.report.as_ref().map(|x| x.dropped_records),
                "complete": r.report.as_ref().is_some_and(|x| x.failure.is_none()),
                "failure": r.report.as_ref().and_then(|x| x.failure.as_ref()).map(|f| supervisor::error_chain(f)),
            })
        })
        .collect();
    let summary = serde_json::json!({
        "iterations": report.outcome.iterations,
        "status": s,
        "recordings": recordings,
        "stale_nodes_removed": report.sweep.cleaned,
        "sched_fifo": report.rt.fifo,
        "memory_locked": report.rt.memory_locked,
    });
    println!("{summary}");
    for r in &report.recordings {
        match &r.report {
            Some(rep) => eprintln!(
                "bilated: recording {}: {} messages, {} records dropped{}",
                r.path.display(),
                rep.summary.messages,
                rep.dropped_records,
                rep.failure
                    .as_ref()
                    .map(|f| format!(", writer failed: {}", supervisor::error_chain(f)))
                    .unwrap_or_default()
            ),
            None => eprintln!(
                "bilated: recording {}: the writer thread panicked; recover the file",
                r.path.display()
            ),
        }
    }
    ExitCode::SUCCESS
}
