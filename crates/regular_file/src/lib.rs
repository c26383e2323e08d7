//! Opening input files without blocking: only regular files are opened. A FIFO without a
//! writer blocks `open(2)` forever, a socket or device may never end; they are refused from
//! their metadata before opening, and the open itself is non-blocking in case the path was
//! swapped in between (checked again on the opened file). Every loader of the workspace opens
//! its inputs through this: scenarios (`sim_touch`), daemon configs, recordings (`recorder`)
//! and model folders (`policy`).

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

/// The whole content of `path` if it is a regular file ([`open_regular`], then read).
pub fn read_regular(path: &Path) -> Result<Vec<u8>, OpenRegularError> {
    use std::io::Read;
    let mut file = open_regular(path)?;
    let mut data = Vec::new();
    file.read_to_end(&mut data).map_err(OpenRegularError::Io)?;
    Ok(data)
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
        let dir = std::env::temp_dir().join(format!("regular-file-fifo-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let fifo = dir.join("in.mcap");
        let made = std::process::Command::new("mkfifo").arg(&fifo).status().unwrap();
        assert!(made.success());
        assert_eq!(kind(fifo.to_str().unwrap()), "a FIFO", "refused without blocking");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
