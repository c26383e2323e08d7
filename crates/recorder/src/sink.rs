//! [`McapSink`]: the synchronous MCAP writer (encode, chunk, compress, rotate).

use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

use mcap::McapError;

use crate::channel::Topic;
use crate::config::{
    CONFIG_ATTACHMENT, Encoding, RUN_METADATA_NAME, RecorderConfig, RunMetadata,
    SCENARIO_ATTACHMENT, TOML_MEDIA_TYPE,
};
use crate::encode::BodyEncoder;
use crate::mcap_file::{ChunkOptions, McapFile};
use crate::output::{CountingWriter, Opener, file_opener, rotated_path};
use crate::types::Record;

mod reports;
pub use reports::{FileSummary, FinishError, OpenError, Summary, WriteError};

type McapWriter = McapFile<CountingWriter>;

/// One open output file.
struct OpenFile {
    path: PathBuf,
    writer: McapWriter,
    bytes: Arc<AtomicU64>,
    channel_ids: [u16; Topic::COUNT],
    messages: u64,
    first_log_time_ns: Option<u64>,
}

impl OpenFile {
    fn summary(&self, complete: bool) -> FileSummary {
        FileSummary {
            path: self.path.clone(),
            bytes: self.bytes.load(Ordering::Relaxed),
            messages: self.messages,
            complete,
        }
    }
}

/// Synchronous MCAP writer. Every file starts with the `bilate.run` metadata record, the
/// `scenario.toml` and `config.toml` attachments and all channels of [`Topic::ALL`]; then
/// chunks of messages (zstd, [`RecorderConfig::chunk_size_bytes`] uncompressed each); then, on
/// [`finish`](Self::finish) or rotation, the summary section (schemas, channels, chunk and
/// metadata/attachment indexes, statistics, CRCs) and footer.
///
/// Chunks are assembled in memory and reach the output in one write each, so the output file
/// only ever ends on a record boundary or inside the chunk being written.
///
/// Dropping a sink without [`finish`](Self::finish) still closes the file properly (errors are
/// then lost).
pub struct McapSink {
    base_path: PathBuf,
    config: RecorderConfig,
    metadata: RunMetadata,
    metadata_map: BTreeMap<String, String>,
    opener: Opener,
    current: Option<OpenFile>,
    next_index: u32,
    closed: Vec<FileSummary>,
    messages_per_topic: [u64; Topic::COUNT],
    sequences: [u32; Topic::COUNT],
    records: u64,
    encoder: BodyEncoder,
    failure: Option<(PathBuf, String)>,
}

impl McapSink {
    /// Creates the first file at `path` (or `stem-0000.mcap` beside it when rotation is on)
    /// with the default file opener.
    pub fn create(
        path: impl AsRef<Path>,
        config: RecorderConfig,
        metadata: RunMetadata,
    ) -> Result<Self, OpenError> {
        Self::create_with_opener(path, config, metadata, file_opener())
    }

    /// Like [`create`](Self::create), with a custom opener for every file (fault injection,
    /// in-memory outputs).
    pub fn create_with_opener(
        path: impl AsRef<Path>,
        config: RecorderConfig,
        metadata: RunMetadata,
        opener: Opener,
    ) -> Result<Self, OpenError> {
        config.validate()?;
        metadata.validate()?;
        let metadata_map = metadata.to_metadata_map();
        let encoder = BodyEncoder::new(config.encoding);
        let mut sink = Self {
            base_path: path.as_ref().to_path_buf(),
            config,
            metadata,
            metadata_map,
            opener,
            current: None,
            next_index: 0,
            closed: Vec::new(),
            messages_per_topic: [0; Topic::COUNT],
            sequences: [0; Topic::COUNT],
            records: 0,
            encoder,
            failure: None,
        };
        sink.current = Some(sink.open_next()?);
        Ok(sink)
    }

    /// The file currently written (the last file after a failure).
    pub fn current_path(&self) -> Option<&Path> {
        self.current.as_ref().map(|f| f.path.as_path())
    }

    /// The configuration in use.
    pub fn config(&self) -> &RecorderConfig {
        &self.config
    }

    /// Whether a write has failed (then nothing more is written).
    pub fn failed(&self) -> bool {
        self.failure.is_some()
    }

    /// Encodes `record` and appends its message(s), rotating first if the current file is
    /// full. Log and publish time are [`Record::log_time_ns`]; sequence numbers count per
    /// topic over the whole recording (across rotated files).
    pub fn write(&mut self, record: &Record) -> Result<(), WriteError> {
        if let Some((path, cause)) = &self.failure {
            return Err(WriteError::AlreadyFailed { path: path.clone(), cause: cause.clone() });
        }
        let t_ns = record.log_time_ns();
        if self.needs_rotation(t_ns) {
            self.rotate()?;
        }
        let Self { current, encoder, sequences, messages_per_topic, .. } = self;
        let file = current.as_mut().expect("an open file unless failed");
        let result = encoder.for_each_message(record, |topic, body| {
            let i = topic.index();
            file.writer.write_message(file.channel_ids[i], sequences[i], t_ns, t_ns, body)?;
            sequences[i] = sequences[i].wrapping_add(1);
            messages_per_topic[i] += 1;
            file.messages += 1;
            file.first_log_time_ns.get_or_insert(t_ns);
            Ok::<(), McapError>(())
        });
        match result {
            Ok(()) => {
                self.records += 1;
                Ok(())
            }
            Err(source) => {
                let path = file.path.clone();
                self.fail(path.clone(), &source);
                Err(WriteError::Mcap { path, source })
            }
        }
    }

    /// Closes the current file with its summary section and returns what was written.
    pub fn finish(mut self) -> Result<Summary, FinishError> {
        if let Some((path, cause)) = self.failure.clone() {
            return Err(FinishError::EarlierWriteFailed {
                path,
                cause,
                partial: Box::new(self.summary()),
            });
        }
        let file = self.current.take().expect("an open file unless failed");
        let path = file.path.clone();
        match close(file) {
            Ok(done) => {
                self.closed.push(done);
                Ok(self.summary())
            }
            Err((done, CloseError::Mcap(source))) => {
                self.closed.push(done);
                Err(FinishError::Summary { path, source, partial: Box::new(self.summary()) })
            }
            Err((done, CloseError::Flush(source))) => {
                self.closed.push(done);
                Err(FinishError::Flush { path, source, partial: Box::new(self.summary()) })
            }
        }
    }

    /// Stops without writing a summary (after a failure): flushes what the output accepts and
    /// returns what was written. On a healthy sink prefer [`finish`](Self::finish).
    pub fn abandon(mut self) -> Summary {
        if let Some(file) = self.current.take() {
            self.closed.push(salvage(file));
        }
        self.summary()
    }

    /// What was written so far (the current file counts as incomplete until closed).
    pub fn summary(&self) -> Summary {
        let mut files = self.closed.clone();
        if let Some(f) = &self.current {
            files.push(f.summary(false));
        }
        Summary {
            messages_per_topic: Topic::ALL
                .iter()
                .map(|t| (t.name(), self.messages_per_topic[t.index()]))
                .collect(),
            messages: self.messages_per_topic.iter().sum(),
            records: self.records,
            bytes: files.iter().map(|f| f.bytes).sum(),
            files,
        }
    }

    fn needs_rotation(&self, t_ns: u64) -> bool {
        let Some(file) = &self.current else {
            return false;
        };
        if file.messages == 0 {
            return false;
        }
        if let Some(max) = self.config.rotate_max_bytes {
            if file.bytes.load(Ordering::Relaxed) >= max {
                return true;
            }
        }
        if let (Some(max_ns), Some(first)) =
            (self.config.rotate_max_duration_ns(), file.first_log_time_ns)
        {
            if t_ns.saturating_sub(first) >= max_ns {
                return true;
            }
        }
        false
    }

    fn rotate(&mut self) -> Result<(), WriteError> {
        let file = self.current.take().expect("an open file unless failed");
        let path = file.path.clone();
        match close(file) {
            Ok(done) => self.closed.push(done),
            Err((done, err)) => {
                self.closed.push(done);
                let source = match err {
                    CloseError::Mcap(e) => e,
                    CloseError::Flush(e) => McapError::Io(e),
                };
                self.failure = Some((path.clone(), source.to_string()));
                return Err(WriteError::RotateClose { path, source });
            }
        }
        match self.open_next() {
            Ok(f) => {
                self.current = Some(f);
                Ok(())
            }
            Err(e) => {
                let path = rotated_path(&self.base_path, self.next_index.saturating_sub(1));
                self.failure = Some((path, e.to_string()));
                Err(WriteError::RotateOpen(Box::new(e)))
            }
        }
    }

    /// Records the failure and salvages the current file (flush what the output accepts).
    fn fail(&mut self, path: PathBuf, source: &McapError) {
        self.failure = Some((path, source.to_string()));
        if let Some(file) = self.current.take() {
            self.closed.push(salvage(file));
        }
    }

    fn open_next(&mut self) -> Result<OpenFile, OpenError> {
        let path = if self.config.rotates() {
            rotated_path(&self.base_path, self.next_index)
        } else {
            self.base_path.clone()
        };
        self.next_index += 1;
        let out = (self.opener)(&path)
            .map_err(|source| OpenError::Create { path: path.clone(), source })?;
        let (counting, bytes) = CountingWriter::new(out);
        let header = |source| OpenError::Header { path: path.clone(), source };
        let mut writer = McapFile::create(counting, chunk_options(&self.config), LIBRARY)
            .map_err(|e| header(McapError::Io(e)))?;
        let encoding = self.config.encoding;
        write_preamble(&mut writer, &self.metadata, &self.metadata_map, encoding)
            .map_err(|e| header(McapError::Io(e)))
            .map(|channel_ids| OpenFile {
                path: path.clone(),
                writer,
                bytes,
                channel_ids,
                messages: 0,
                first_log_time_ns: None,
            })
    }
}

impl Drop for McapSink {
    /// A sink dropped without [`finish`](McapSink::finish) still closes its file with the
    /// summary section (errors are lost).
    fn drop(&mut self) {
        if let Some(file) = self.current.take() {
            let _ = close(file);
        }
    }
}

/// The header record's library field.
const LIBRARY: &str = concat!("bilate-recorder/", env!("CARGO_PKG_VERSION"));

fn chunk_options(config: &RecorderConfig) -> ChunkOptions {
    ChunkOptions {
        chunk_size_bytes: config.chunk_size_bytes,
        compress: config.compress,
        zstd_level: i32::try_from(config.zstd_level).unwrap_or(i32::MAX),
    }
}

/// Metadata, attachments, schemas and channels; returns the channel id of every topic.
fn write_preamble(
    writer: &mut McapWriter,
    metadata: &RunMetadata,
    map: &BTreeMap<String, String>,
    encoding: Encoding,
) -> std::io::Result<[u16; Topic::COUNT]> {
    writer.write_metadata(RUN_METADATA_NAME, map)?;
    for (name, text) in
        [(SCENARIO_ATTACHMENT, &metadata.scenario_toml), (CONFIG_ATTACHMENT, &metadata.config_toml)]
    {
        writer.attach(name, TOML_MEDIA_TYPE, text.as_bytes())?;
    }
    let mut ids = [0u16; Topic::COUNT];
    for topic in Topic::ALL {
        let (message_encoding, schema_encoding, schema_data) = topic.schema(encoding);
        let schema_id = writer.add_schema(topic.schema_name(), schema_encoding, schema_data)?;
        ids[topic.index()] = writer.add_channel(schema_id, topic.name(), message_encoding)?;
    }
    Ok(ids)
}

enum CloseError {
    Mcap(McapError),
    Flush(std::io::Error),
}

/// Writes the summary section and footer, then flushes. On error the file is salvaged.
fn close(mut file: OpenFile) -> Result<FileSummary, (FileSummary, CloseError)> {
    if let Err(e) = file.writer.finish() {
        return Err((salvage(file), CloseError::Mcap(McapError::Io(e))));
    }
    let summary = file.summary(true);
    let mut out = file.writer.into_inner();
    match out.flush() {
        Ok(()) => Ok(FileSummary { bytes: file.bytes.load(Ordering::Relaxed), ..summary }),
        Err(e) => Err((FileSummary { complete: false, ..summary }, CloseError::Flush(e))),
    }
}

/// Takes the output back from a writer that cannot finish and flushes what it accepts; the
/// chunk in progress (in memory) is lost, everything written before it stays.
fn salvage(file: OpenFile) -> FileSummary {
    let summary = file.summary(false);
    let mut out = file.writer.into_inner();
    let _ = out.flush();
    FileSummary { bytes: file.bytes.load(Ordering::Relaxed), ..summary }
}
