//! [`recover`]: rewrite what survives of a cut or damaged recording as a new, valid MCAP.

use std::borrow::Cow;
use std::collections::BTreeSet;
use std::fs::{self, File};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use mcap::{Attachment, Compression, McapError, WriteOptions};
use serde::Serialize;
use thiserror::Error;

use crate::read::{ReadError, classify, open_scan};
use crate::scan::Item;

/// What [`recover`] kept.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct RecoverReport {
    /// The recovered file.
    pub output: PathBuf,
    /// Messages copied.
    pub messages_kept: u64,
    /// Complete chunks whose messages were copied.
    pub chunks_kept: u64,
    /// Metadata records copied.
    pub metadata_kept: u64,
    /// Attachments copied.
    pub attachments_kept: u64,
    /// Size of the input [bytes].
    pub input_bytes: u64,
    /// Bytes of the input read [bytes].
    pub bytes_read: u64,
    /// Where the input stopped being usable (start of the first bad or incomplete record, or
    /// the end of an input without a footer); `None` when the input was complete.
    pub truncated_at: Option<u64>,
    /// Why it stopped there.
    pub stop_cause: Option<String>,
    /// Size of the recovered file [bytes].
    pub output_bytes: u64,
}

/// Why [`recover`] failed. The output path is then left untouched.
#[derive(Debug, Error)]
pub enum RecoverError {
    /// The input cannot be read or is not MCAP.
    #[error(transparent)]
    Input(#[from] ReadError),
    /// The input is empty or shorter than the MCAP magic: nothing to recover (no output is
    /// written).
    #[error("{}: nothing to recover: {bytes} bytes, not even the MCAP magic", path.display())]
    Empty {
        /// The input.
        path: PathBuf,
        /// Its size [bytes].
        bytes: u64,
    },
    /// The output already exists (recovery never overwrites).
    #[error("{}: already exists; recovery does not overwrite", path.display())]
    OutputExists {
        /// The output path.
        path: PathBuf,
    },
    /// Creating, writing or renaming the output failed.
    #[error("{}: cannot write the recovered file: {source}", path.display())]
    OutputIo {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The MCAP writer rejected the recovered content.
    #[error("{}: cannot write the recovered file: {source}", path.display())]
    OutputMcap {
        /// The file.
        path: PathBuf,
        /// The MCAP error.
        source: McapError,
    },
}

/// Copies every message of every complete chunk of `input` (and every metadata record and
/// attachment before the first bad record) into a new MCAP at `output`, with chunk CRCs,
/// message/chunk/attachment/metadata indexes, statistics and summary. Channel and schema ids
/// are kept; channels that lost all their messages are still declared. Works on intact files
/// too (a plain copy). The output is written under a temporary name beside it and renamed
/// when complete, so `output` never holds a half-written file.
pub fn recover(
    input: impl AsRef<Path>,
    output: impl AsRef<Path>,
) -> Result<RecoverReport, RecoverError> {
    let (input, output) = (input.as_ref(), output.as_ref());
    if output.exists() {
        return Err(RecoverError::OutputExists { path: output.to_path_buf() });
    }
    let (mut scan, input_bytes) = open_scan(input, false)?;
    if input_bytes < mcap::MAGIC.len() as u64 {
        return Err(RecoverError::Empty { path: input.to_path_buf(), bytes: input_bytes });
    }
    let tmp = temp_path(output);
    let out_io = |source| RecoverError::OutputIo { path: output.to_path_buf(), source };
    let out_mcap = |source| RecoverError::OutputMcap { path: output.to_path_buf(), source };
    let file = File::create(&tmp).map_err(out_io)?;
    let result = (|| {
        let mut writer = WriteOptions::new()
            .compression(Some(Compression::Zstd))
            .compression_threads(0)
            .create(BufWriter::new(file))
            .map_err(out_mcap)?;
        let mut report = RecoverReport {
            output: output.to_path_buf(),
            messages_kept: 0,
            chunks_kept: 0,
            metadata_kept: 0,
            attachments_kept: 0,
            input_bytes,
            bytes_read: 0,
            truncated_at: None,
            stop_cause: None,
            output_bytes: 0,
        };
        let mut written_channels = BTreeSet::new();
        loop {
            match scan.next_item() {
                Ok(None) => break,
                Ok(Some(Item::Metadata(m))) => {
                    writer.write_metadata(&m).map_err(out_mcap)?;
                    report.metadata_kept += 1;
                }
                Ok(Some(Item::Attachment(a))) => {
                    writer
                        .attach(&Attachment {
                            log_time: a.log_time_ns,
                            create_time: a.create_time_ns,
                            name: a.name,
                            media_type: a.media_type,
                            data: Cow::Owned(a.data),
                        })
                        .map_err(out_mcap)?;
                    report.attachments_kept += 1;
                }
                Ok(Some(Item::Messages { in_chunk, messages })) => {
                    report.chunks_kept += u64::from(in_chunk);
                    for m in &messages {
                        writer.write(m).map_err(out_mcap)?;
                        written_channels.insert(m.channel.id);
                    }
                    report.messages_kept += messages.len() as u64;
                }
                Ok(Some(Item::Statistics(_))) => {}
                Err(e) => {
                    report.stop_cause = Some(classify(input, e, false)?);
                    report.truncated_at = Some(scan.good_end().max(mcap::MAGIC.len() as u64));
                    break;
                }
            }
        }
        if !scan.saw_footer() && report.truncated_at.is_none() {
            report.truncated_at = Some(scan.good_end().max(mcap::MAGIC.len() as u64));
            report.stop_cause = Some("file ends without a footer".into());
        }
        // Declare the channels (and their schemas) that lost every message.
        for ch in scan.channels() {
            if written_channels.contains(&ch.id) {
                continue;
            }
            let schema_id = match &ch.schema {
                Some(s) => writer
                    .add_schema_with_id(s.id, &s.name, &s.encoding, &s.data)
                    .map_err(out_mcap)?,
                None => 0,
            };
            writer
                .add_channel_with_id(
                    ch.id,
                    schema_id,
                    &ch.topic,
                    &ch.message_encoding,
                    &ch.metadata,
                )
                .map_err(out_mcap)?;
        }
        writer.finish().map_err(out_mcap)?;
        let mut out = writer.into_inner();
        out.flush().map_err(out_io)?;
        let file = out.into_inner().map_err(|e| out_io(e.into_error()))?;
        file.sync_all().map_err(out_io)?;
        report.output_bytes = file.metadata().map_err(out_io)?.len();
        report.bytes_read = scan.bytes_read();
        Ok(report)
    })();
    match result {
        Ok(report) => {
            fs::rename(&tmp, output).map_err(out_io)?;
            Ok(report)
        }
        Err(e) => {
            let _ = fs::remove_file(&tmp);
            Err(e)
        }
    }
}

/// `dir/out.mcap` → `dir/.out.mcap.recovering`.
fn temp_path(output: &Path) -> PathBuf {
    let name = output
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "recovered.mcap".into());
    output.with_file_name(format!(".{name}.recovering"))
}
