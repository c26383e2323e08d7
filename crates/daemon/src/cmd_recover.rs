//! `bilated recover IN OUT`: copies every complete chunk of a cut recording into a new, valid
//! MCAP (recorder's `recover`), prints what it kept; exit 2 with one line on a bad input.

use std::path::PathBuf;
use std::process::ExitCode;

use recorder::RecoverError;

/// Arguments of `recover`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The cut or damaged recording.
    input: PathBuf,
    /// The recovered file (must not exist).
    output: PathBuf,
}

pub fn main(args: Args) -> ExitCode {
    match recorder::recover(&args.input, &args.output) {
        Ok(r) => {
            let cut = match (r.truncated_at, &r.stop_cause) {
                (Some(at), Some(why)) => format!(", input cut at byte {at} ({why})"),
                (Some(at), None) => format!(", input cut at byte {at}"),
                _ => String::new(),
            };
            println!(
                "{}: kept {} messages in {} chunks ({} metadata, {} attachments){cut}",
                r.output.display(),
                r.messages_kept,
                r.chunks_kept,
                r.metadata_kept,
                r.attachments_kept
            );
            ExitCode::SUCCESS
        }
        Err(
            e @ (RecoverError::Input(_)
            | RecoverError::Empty { .. }
            | RecoverError::OutputExists { .. }),
        ) => crate::fail(crate::EXIT_BAD_INPUT, e),
        Err(e) => crate::fail(1, e),
    }
}
