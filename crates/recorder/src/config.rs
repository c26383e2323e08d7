//! Recorder tunables ([`RecorderConfig`]) and the file's self-description ([`RunMetadata`]).

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Name of the metadata record that describes the run.
pub const RUN_METADATA_NAME: &str = "bilate.run";
/// Attachment holding the resolved scenario.
pub const SCENARIO_ATTACHMENT: &str = "scenario.toml";
/// Attachment holding the resolved configuration.
pub const CONFIG_ATTACHMENT: &str = "config.toml";
/// Media type of both attachments.
pub const TOML_MEDIA_TYPE: &str = "application/toml";
/// Keys of the `bilate.run` metadata record, in the order the spec lists them.
pub const RUN_METADATA_KEYS: [&str; 6] =
    ["seed", "method", "mode", "scenario_name", "code_version", "period_s"];

/// How message bodies are encoded.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Encoding {
    /// Protobuf messages, schemas as embedded `FileDescriptorSet`s (`foxglove.JointStates` for
    /// joints). The default.
    #[default]
    Protobuf,
    /// The JSON messages and JSON schemas of files written before protobuf (kept so tests and
    /// tools can still write that format; readers read both).
    Json,
}

/// How the recorder writes files. Deserializable from a `[recorder]` TOML table; every field
/// has a default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RecorderConfig {
    /// Message encoding: `protobuf` (default) or `json` (the legacy format).
    pub encoding: Encoding,
    /// Target uncompressed chunk size [bytes]; a chunk is compressed and written once it grows
    /// past this. Default 128 KiB: compressing a smaller chunk stops the writer for less time,
    /// so a lock-step trial waits less for it (BENCHMARKS.md, Recording: 1.24× the unrecorded
    /// trial with 1 MiB chunks, 1.10–1.13× with 128 KiB) for 1 % more file. A crash loses at most the
    /// chunk in progress (≈ 0.12 s of a simulated trial).
    pub chunk_size_bytes: u64,
    /// Compress chunks with zstd (default true). Off only for debugging.
    pub compress: bool,
    /// zstd level; 0 = zstd's default (3). Default 1, the fastest: a 7 s trial is 1.88 MB at
    /// level 1 and 1.87 MB at level 3, and the writer thread spends half as long compressing.
    pub zstd_level: u32,
    /// Start a new file once the current one holds this many bytes [bytes]. Files can exceed
    /// it by one compressed chunk plus the summary. `None` (default): no size rotation.
    pub rotate_max_bytes: Option<u64>,
    /// Start a new file once a record's log time is this far past the file's first message
    /// [s]. `None` (default): no time rotation.
    pub rotate_max_duration_s: Option<f64>,
    /// Capacity of the producer → writer queue [records] (threaded recorder only). Default
    /// 16384: about 3 s of a 1 kHz loop that pushes 5 records per sample.
    pub queue_capacity: usize,
    /// How long the writer thread sleeps when the queue is empty [µs]. Default 1000.
    pub idle_sleep_us: u64,
    /// Empty `/world` buffers made when the recorder starts (threaded recorder only; see
    /// `RecordSink::spare_world`). `None` (default): a quarter of `queue_capacity`, enough for
    /// every world sample the queue can hold. A producer that records its world as
    /// `PackedWorldSample`s needs none: a lock-step trial sets 0 and so does not make 1024
    /// buffers (≈ 190 page faults, 0.3 ms) before its first sample.
    pub spare_world_buffers: Option<usize>,
}

impl Default for RecorderConfig {
    fn default() -> Self {
        Self {
            encoding: Encoding::Protobuf,
            chunk_size_bytes: 128 * 1024,
            compress: true,
            zstd_level: 1,
            rotate_max_bytes: None,
            rotate_max_duration_s: None,
            queue_capacity: 16 * 1024,
            idle_sleep_us: 1000,
            spare_world_buffers: None,
        }
    }
}

/// Largest `chunk_size_bytes`: a chunk is held in memory until it is full, and readers
/// (ours refuses chunks above 256 MiB uncompressed) must hold it too.
pub const MAX_CHUNK_SIZE_BYTES: u64 = 64 * 1024 * 1024;
/// Largest `queue_capacity` [records]: the ring is allocated in full when recording starts
/// (a record slot is a few hundred bytes).
pub const MAX_QUEUE_CAPACITY: usize = 1 << 20;

/// A [`RecorderConfig`] or [`RunMetadata`] value that cannot work.
#[derive(Debug, Error, PartialEq)]
pub enum ConfigError {
    /// `chunk_size_bytes` is 0.
    #[error("recorder.chunk_size_bytes must be > 0")]
    ZeroChunkSize,
    /// `chunk_size_bytes` is above [`MAX_CHUNK_SIZE_BYTES`].
    #[error("recorder.chunk_size_bytes must be at most {MAX_CHUNK_SIZE_BYTES}, got {0}")]
    ChunkTooLarge(u64),
    /// `queue_capacity` is above [`MAX_QUEUE_CAPACITY`].
    #[error("recorder.queue_capacity must be at most {MAX_QUEUE_CAPACITY}, got {0}")]
    QueueTooLarge(usize),
    /// `rotate_max_bytes` is 0.
    #[error("recorder.rotate_max_bytes must be > 0 when set")]
    ZeroRotateBytes,
    /// `rotate_max_duration_s` is not a positive finite number.
    #[error("recorder.rotate_max_duration_s must be a positive finite number of seconds, got {0}")]
    BadRotateDuration(f64),
    /// `queue_capacity` is below 2.
    #[error("recorder.queue_capacity must be >= 2, got {0}")]
    QueueTooSmall(usize),
    /// `zstd_level` is outside 0..=22.
    #[error("recorder.zstd_level must be in 0..=22, got {0}")]
    BadZstdLevel(u32),
    /// More spare world buffers than the queue holds records (they could never all be used).
    #[error(
        "recorder.spare_world_buffers must be at most recorder.queue_capacity ({queue}), got {spares}"
    )]
    TooManySpareWorlds {
        /// The configured spare buffers.
        spares: usize,
        /// The queue's capacity.
        queue: usize,
    },
    /// An `extra` metadata key collides with a standard `bilate.run` key.
    #[error("run metadata extra key `{0}` collides with a standard bilate.run key")]
    ReservedMetadataKey(String),
}

impl RecorderConfig {
    /// Checks every field; the sink and the recorder call this before opening a file.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if self.chunk_size_bytes == 0 {
            return Err(ConfigError::ZeroChunkSize);
        }
        if self.chunk_size_bytes > MAX_CHUNK_SIZE_BYTES {
            return Err(ConfigError::ChunkTooLarge(self.chunk_size_bytes));
        }
        if self.rotate_max_bytes == Some(0) {
            return Err(ConfigError::ZeroRotateBytes);
        }
        if let Some(d) = self.rotate_max_duration_s {
            if !(d.is_finite() && d > 0.0) {
                return Err(ConfigError::BadRotateDuration(d));
            }
        }
        if self.queue_capacity < 2 {
            return Err(ConfigError::QueueTooSmall(self.queue_capacity));
        }
        if self.queue_capacity > MAX_QUEUE_CAPACITY {
            return Err(ConfigError::QueueTooLarge(self.queue_capacity));
        }
        if self.zstd_level > 22 {
            return Err(ConfigError::BadZstdLevel(self.zstd_level));
        }
        if let Some(n) = self.spare_world_buffers
            && n > self.queue_capacity
        {
            return Err(ConfigError::TooManySpareWorlds { spares: n, queue: self.queue_capacity });
        }
        Ok(())
    }

    /// Whether any rotation is on (then files are named `stem-0000.mcap`, `stem-0001.mcap`, …).
    pub fn rotates(&self) -> bool {
        self.rotate_max_bytes.is_some() || self.rotate_max_duration_s.is_some()
    }

    /// `rotate_max_duration_s` in [ns].
    pub(crate) fn rotate_max_duration_ns(&self) -> Option<u64> {
        self.rotate_max_duration_s.map(|s| (s * 1e9).round() as u64)
    }
}

/// What the file says about the run: the `bilate.run` metadata record plus the
/// `scenario.toml` and `config.toml` attachments. Written at the start of every file
/// (again in every rotated file).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RunMetadata {
    /// The trial's seed.
    pub seed: u64,
    /// Control/collection method (`4ch`, `possym`, `sm-4ch`, …).
    pub method: String,
    /// Run mode (`teleop`, `autonomous`, …).
    pub mode: String,
    /// Scenario name.
    pub scenario_name: String,
    /// Code version (git describe or crate version).
    pub code_version: String,
    /// Control period [s].
    pub period_s: f64,
    /// The resolved scenario (TOML text), attachment `scenario.toml`.
    pub scenario_toml: String,
    /// The resolved configuration (TOML text), attachment `config.toml`.
    pub config_toml: String,
    /// More `bilate.run` entries (keys must differ from [`RUN_METADATA_KEYS`]).
    pub extra: BTreeMap<String, String>,
}

impl RunMetadata {
    /// Checks that `extra` keys don't shadow standard keys.
    pub fn validate(&self) -> Result<(), ConfigError> {
        match self.extra.keys().find(|k| RUN_METADATA_KEYS.contains(&k.as_str())) {
            Some(k) => Err(ConfigError::ReservedMetadataKey(k.clone())),
            None => Ok(()),
        }
    }

    /// The `bilate.run` metadata map. Numbers are decimal text (`period_s` as the shortest
    /// round-trip decimal, so it parses back bit-identically).
    pub fn to_metadata_map(&self) -> BTreeMap<String, String> {
        let mut m = self.extra.clone();
        m.insert("seed".into(), self.seed.to_string());
        m.insert("method".into(), self.method.clone());
        m.insert("mode".into(), self.mode.clone());
        m.insert("scenario_name".into(), self.scenario_name.clone());
        m.insert("code_version".into(), self.code_version.clone());
        let mut b = zmij::Buffer::new();
        m.insert("period_s".into(), b.format(self.period_s).to_owned());
        m
    }

    /// Rebuilds run metadata from a `bilate.run` map and the two attachment texts. Missing
    /// keys read as empty/zero; `None` when `seed` or `period_s` are present but not numbers.
    pub fn from_parts(
        map: &BTreeMap<String, String>,
        scenario_toml: String,
        config_toml: String,
    ) -> Option<Self> {
        let text = |k: &str| map.get(k).cloned().unwrap_or_default();
        let seed = match map.get("seed") {
            Some(s) => s.parse().ok()?,
            None => 0,
        };
        let period_s = match map.get("period_s") {
            Some(s) => s.parse().ok()?,
            None => 0.0,
        };
        let extra = map
            .iter()
            .filter(|(k, _)| !RUN_METADATA_KEYS.contains(&k.as_str()))
            .map(|(k, v)| (k.clone(), v.clone()))
            .collect();
        Some(Self {
            seed,
            method: text("method"),
            mode: text("mode"),
            scenario_name: text("scenario_name"),
            code_version: text("code_version"),
            period_s,
            scenario_toml,
            config_toml,
            extra,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The defaults validate, and each bad value is named by its own error.
    #[test]
    fn validation_names_the_bad_field() {
        assert_eq!(RecorderConfig::default().validate(), Ok(()));
        let bad = |f: fn(&mut RecorderConfig)| {
            let mut c = RecorderConfig::default();
            f(&mut c);
            c.validate().unwrap_err()
        };
        assert_eq!(bad(|c| c.chunk_size_bytes = 0), ConfigError::ZeroChunkSize);
        assert_eq!(bad(|c| c.rotate_max_bytes = Some(0)), ConfigError::ZeroRotateBytes);
        assert!(matches!(
            bad(|c| c.rotate_max_duration_s = Some(f64::NAN)),
            ConfigError::BadRotateDuration(_)
        ));
        assert_eq!(bad(|c| c.queue_capacity = 1), ConfigError::QueueTooSmall(1));
        assert_eq!(bad(|c| c.zstd_level = 23), ConfigError::BadZstdLevel(23));
        assert_eq!(
            bad(|c| c.spare_world_buffers = Some(c.queue_capacity + 1)),
            ConfigError::TooManySpareWorlds { spares: 16385, queue: 16384 }
        );
    }

    /// A `[recorder]` table deserializes with defaults for what it omits and rejects unknown
    /// keys, naming them.
    #[test]
    fn config_deserializes_with_defaults_and_denies_unknown_keys() {
        let c: RecorderConfig =
            serde_json::from_str(r#"{"chunk_size_bytes": 4096, "rotate_max_duration_s": 60.0}"#)
                .unwrap();
        assert_eq!(c.chunk_size_bytes, 4096);
        assert_eq!(c.rotate_max_duration_s, Some(60.0));
        assert_eq!(c.queue_capacity, RecorderConfig::default().queue_capacity);
        let err = serde_json::from_str::<RecorderConfig>(r#"{"chunk_size": 1}"#).unwrap_err();
        assert!(err.to_string().contains("chunk_size"), "{err}");
    }

    /// Metadata survives the map round trip exactly, `extra` included.
    #[test]
    fn run_metadata_round_trips_through_the_map() {
        let m = RunMetadata {
            seed: u64::MAX,
            method: "4ch".into(),
            mode: "teleop".into(),
            scenario_name: "salad1".into(),
            code_version: "0.1.0".into(),
            period_s: 0.001,
            scenario_toml: "a = 1\n".into(),
            config_toml: "b = 2\n".into(),
            extra: [("host".to_string(), "sim".to_string())].into(),
        };
        let map = m.to_metadata_map();
        assert_eq!(map["period_s"], "0.001");
        let back =
            RunMetadata::from_parts(&map, m.scenario_toml.clone(), m.config_toml.clone()).unwrap();
        assert_eq!(back, m);
        let mut clash = m.clone();
        clash.extra.insert("seed".into(), "1".into());
        assert_eq!(clash.validate(), Err(ConfigError::ReservedMetadataKey("seed".into())));
    }
}
