//! One trial written to one MCAP file (feature `record`), the way `bilated sim` and
//! `bilate_sim` (`run_trial`, `run_batch`) write it: the run's self-description
//! ([`trial_metadata`]) in the file, the bytes written to `OUT.partial` while the trial runs,
//! and renamed to `OUT` only once the recording is complete, so `OUT` never names a
//! half-written file. An existing `OUT` is never overwritten.

use std::path::{Path, PathBuf};

use recorder::{RecorderFailure, RunMetadata, StartError, StopError};
use thiserror::Error;

use crate::{Scenario, record::McapTrialSink, trial::PERIOD_S};

/// Why a trial recording could not start or complete. The messages are `bilated sim`'s.
#[derive(Debug, Error)]
pub enum RecordError {
    /// The output file exists (or another trial of the same batch writes it).
    #[error("{}: exists; not overwriting", .0.display())]
    Exists(PathBuf),
    /// The recorder could not start (the temporary file could not be created).
    #[error(transparent)]
    Start(#[from] StartError),
    /// Records were lost or the writer failed; the temporary file is left as it is.
    #[error(
        "{}: recording incomplete ({lost} records lost, failure: {failure:?}); left as {}",
        out.display(),
        partial.display()
    )]
    Incomplete {
        /// The file that was not written.
        out: PathBuf,
        /// What was written instead.
        partial: PathBuf,
        /// Records that never reached the file.
        lost: u64,
        /// The writer's failure, if it failed.
        failure: Option<Box<RecorderFailure>>,
    },
    /// The writer thread panicked; the temporary file is left as it is.
    #[error("{}: {source}", partial.display())]
    Stop {
        /// The temporary file.
        partial: PathBuf,
        /// What went wrong.
        source: StopError,
    },
    /// The complete recording could not be renamed to its name; it is left as `partial`.
    #[error("{}: {source}", out.display())]
    Rename {
        /// The file that was not written.
        out: PathBuf,
        /// The complete recording.
        partial: PathBuf,
        /// What went wrong.
        source: std::io::Error,
    },
}

impl RecordError {
    /// The temporary file the failed recording left behind, if any.
    pub fn partial(&self) -> Option<&Path> {
        match self {
            RecordError::Exists(_) | RecordError::Start(_) => None,
            RecordError::Incomplete { partial, .. }
            | RecordError::Stop { partial, .. }
            | RecordError::Rename { partial, .. } => Some(partial),
        }
    }
}

/// The self-description of a lock-step trial's recording: `method` and `mode` both name the
/// drive, `config_toml` is the caller's resolved configuration (attachment `config.toml`).
pub fn trial_metadata(
    scenario: &Scenario,
    seed: u64,
    drive: &str,
    config_toml: String,
) -> RunMetadata {
    RunMetadata {
        seed,
        method: drive.to_owned(),
        mode: drive.to_owned(),
        scenario_name: scenario.name.clone(),
        code_version: env!("CARGO_PKG_VERSION").to_owned(),
        period_s: PERIOD_S,
        scenario_toml: scenario.to_toml(),
        config_toml,
        extra: Default::default(),
    }
}

/// Where a recording of `out` is written until it is complete: `OUT.partial`.
pub fn partial_path(out: &Path) -> PathBuf {
    let mut p = out.as_os_str().to_owned();
    p.push(".partial");
    PathBuf::from(p)
}

/// A trial being recorded to `out` (see the module docstring). Hand [`sink`](Self::sink)
/// to the trial, then [`finish`](Self::finish) or [`discard`](Self::discard).
pub struct TrialRecording {
    sink: McapTrialSink,
    out: PathBuf,
    partial: PathBuf,
}

impl TrialRecording {
    /// Starts recording to `out` (refused if it exists) with the run's `metadata`.
    pub fn create(out: &Path, metadata: RunMetadata) -> Result<Self, RecordError> {
        if out.exists() {
            return Err(RecordError::Exists(out.to_owned()));
        }
        let partial = partial_path(out);
        let sink = McapTrialSink::create(&partial, metadata)?;
        Ok(Self { sink, out: out.to_owned(), partial })
    }

    /// The file this recording becomes.
    pub fn out(&self) -> &Path {
        &self.out
    }

    /// The trial's sink.
    pub fn sink(&mut self) -> &mut McapTrialSink {
        &mut self.sink
    }

    /// Closes the file and, if every record reached it, renames it to `out`. Otherwise the
    /// temporary file stays (the error names it: `bilated recover` can salvage it).
    pub fn finish(self) -> Result<(), RecordError> {
        let Self { sink, out, partial } = self;
        match sink.finish() {
            Ok((report, 0)) if report.failure.is_none() && report.dropped_records == 0 => {
                std::fs::rename(&partial, &out).map_err(|source| RecordError::Rename {
                    out,
                    partial,
                    source,
                })
            }
            Ok((report, lost)) => Err(RecordError::Incomplete {
                out,
                partial,
                lost: lost + report.dropped_records,
                failure: report.failure.map(Box::new),
            }),
            Err(source) => Err(RecordError::Stop { partial, source }),
        }
    }

    /// Stops the writer and removes the temporary file: nothing of this trial is left.
    pub fn discard(self) {
        let Self { sink, partial, .. } = self;
        drop(sink);
        let _ = std::fs::remove_file(partial);
    }
}
