//! The error of loading a model folder: one enum, every variant naming the file.

use std::path::{Path, PathBuf};

/// The bytes of a model file, or the error naming it (absent, not a regular file, unreadable).
pub(crate) fn read_file(path: &Path) -> Result<Vec<u8>, LoadError> {
    use regular_file::{OpenRegularError, read_regular};
    read_regular(path).map_err(|e| match e {
        OpenRegularError::Io(e) if e.kind() == std::io::ErrorKind::NotFound => {
            LoadError::Missing { path: path.to_path_buf() }
        }
        OpenRegularError::Io(source) => LoadError::Io { path: path.to_path_buf(), source },
        OpenRegularError::NotRegular(what) => {
            LoadError::NotRegular { path: path.to_path_buf(), what }
        }
    })
}

/// Why a model folder was refused by [`crate::NativePolicy::load`] / [`crate::ModelHeader::read`].
///
/// Every message is one line and starts with the offending file's path.
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    /// The model folder does not exist.
    #[error("{}: no such model folder", path.display())]
    NoFolder {
        /// The folder.
        path: PathBuf,
    },
    /// `model.json` or `model.safetensors` is absent.
    #[error("{}: missing (not a model folder, or export incomplete)", path.display())]
    Missing {
        /// The absent file.
        path: PathBuf,
    },
    /// The path exists but is not a regular file (a FIFO, a directory, a device): refused
    /// without opening it, so a FIFO cannot block the loader.
    #[error("{}: is {what}, not a regular file", path.display())]
    NotRegular {
        /// The path.
        path: PathBuf,
        /// What it is ("a FIFO", "a directory", …).
        what: &'static str,
    },
    /// The file exists but cannot be read.
    #[error("{}: cannot read ({source})", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// `model.json` is not JSON, or a field has the wrong type.
    #[error("{}: invalid JSON ({message})", path.display())]
    Json {
        /// `model.json`.
        path: PathBuf,
        /// serde_json's description, flattened to one line.
        message: String,
    },
    /// `format` is not `"bilate.lstm"`.
    #[error("{}: format is {found}, expected \"bilate.lstm\"", path.display())]
    Format {
        /// `model.json`.
        path: PathBuf,
        /// The value found (JSON text).
        found: String,
    },
    /// `format_version` is not one this build reads.
    #[error("{}: unknown format_version {found} (this build reads {expected})", path.display())]
    Version {
        /// `model.json`.
        path: PathBuf,
        /// The value found (JSON text).
        found: String,
        /// The version this build reads.
        expected: u32,
    },
    /// A header value out of range or inconsistent (method, dims, normalisation, ...).
    #[error("{}: {message}", path.display())]
    Header {
        /// `model.json`.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// The weights file is not safetensors (a pickle, a zip archive from `torch.save`, garbage).
    #[error("{}: {reason}", path.display())]
    NotSafetensors {
        /// `model.safetensors`.
        path: PathBuf,
        /// What it is instead.
        reason: String,
    },
    /// A tensor the header implies is absent.
    #[error("{}: missing tensor {name:?}", path.display())]
    MissingTensor {
        /// `model.safetensors`.
        path: PathBuf,
        /// Tensor name.
        name: String,
    },
    /// A tensor the header does not imply is present.
    #[error("{}: unexpected tensor {name:?}", path.display())]
    UnexpectedTensor {
        /// `model.safetensors`.
        path: PathBuf,
        /// Tensor name.
        name: String,
    },
    /// A tensor is not float32.
    #[error("{}: tensor {name:?} is {found}, expected F32", path.display())]
    Dtype {
        /// `model.safetensors`.
        path: PathBuf,
        /// Tensor name.
        name: String,
        /// The dtype found.
        found: String,
    },
    /// A tensor's shape disagrees with the dims in model.json.
    #[error(
        "{}: tensor {name:?} has shape {found:?}, expected {expected:?} (from model.json dims)",
        path.display()
    )]
    Shape {
        /// `model.safetensors`.
        path: PathBuf,
        /// Tensor name.
        name: String,
        /// Shape implied by model.json.
        expected: Vec<usize>,
        /// Shape in the file.
        found: Vec<usize>,
    },
    /// A weight is NaN or infinite.
    #[error("{}: tensor {name:?} holds NaN or Inf (element {index})", path.display())]
    NonFinite {
        /// `model.safetensors`.
        path: PathBuf,
        /// Tensor name.
        name: String,
        /// Flat index of the first non-finite element.
        index: usize,
    },
}

/// Collapses whitespace (serde_json and safetensors messages) into one line.
pub(crate) fn one_line(text: impl std::fmt::Display) -> String {
    text.to_string().split_whitespace().collect::<Vec<_>>().join(" ")
}
