//! Opening input files without blocking: only regular files are opened. A FIFO without a
//! writer blocks `open(2)` forever, a socket or device may never end; they are refused from
//! their metadata before opening, and the open itself is non-blocking in case the path was
//! swapped in between (checked again on the opened file). The daemon's config loader uses
//! this too; the recorder keeps its own copy (it does not depend on this crate).

use std::fs::{File, FileType, OpenOptions};
use std::io;
use std::os::unix::fs::{FileTypeExt, OpenOptionsExt};
use std::path::Path;

/// `O_NONBLOCK` (std does not export it; the value differs between platforms).
#[cfg(target_os = "linux")]
const O_NONBLOCK: i32 = 0o4000;
#[cfg(target_os = "macos")]
const O_NONBLOCK: i32 = 0x4;
#[cfg(not(any(target_os = "linux", target_os = "macos")))]
const O_NONBLOCK: i32 = 0;

/// Why [`open_regular`] did not open a file.
#[derive(Debug)]
pub enum OpenRegularError {
    /// It does not exist, may not be read, …
    Io(io::Error),
    /// It exists but is not a regular file: "a directory", "a FIFO", "a socket", ….
    NotRegular(&'static str),
}

/// What kind of non-regular file `t` is (`None`: a regular file).
pub fn non_regular_kind(t: FileType) -> Option<&'static str> {
    if t.is_file() {
        None
    } else if t.is_dir() {
        Some("a directory")
    } else if t.is_fifo() {
        Some("a FIFO")
    } else if t.is_socket() {
        Some("a socket")
    } else if t.is_char_device() {
        Some("a character device")
    } else if t.is_block_device() {
        Some("a block device")
    } else {
        Some("not a regular file")
    }
}

/// Opens `path` (symbolic links followed) for reading if it is a regular file.
pub fn open_regular(path: &Path) -> Result<File, OpenRegularError> {
    let meta = std::fs::metadata(path).map_err(OpenRegularError::Io)?;
    if let Some(what) = non_regular_kind(meta.file_type()) {
        return Err(OpenRegularError::NotRegular(what));
    }
    let file = OpenOptions::new()
        .read(true)
        .custom_flags(O_NONBLOCK)
        .open(path)
        .map_err(OpenRegularError::Io)?;
    let meta = file.metadata().map_err(OpenRegularError::Io)?;
    match non_regular_kind(meta.file_type()) {
        Some(what) => Err(OpenRegularError::NotRegular(what)),
        None => Ok(file),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_regular_files_open() {
        let kind = |p: &str| match open_regular(Path::new(p)) {
            Err(OpenRegularError::NotRegular(what)) => what,
            Ok(_) => "opened",
            Err(OpenRegularError::Io(_)) => "io error",
        };
        assert_eq!(kind("/dev/null"), "a character device");
        assert_eq!(kind("/"), "a directory");
        assert_eq!(kind("/nonexistent/x"), "io error");
        assert_eq!(kind(concat!(env!("CARGO_MANIFEST_DIR"), "/Cargo.toml")), "opened");
    }
}
