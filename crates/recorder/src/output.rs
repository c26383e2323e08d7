//! Where the bytes go: file naming under rotation, the opener that creates each file, and a
//! byte-counting wrapper.

use std::fs::File;
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

/// Opens the output for one file path. The default ([`file_opener`]) creates (truncates) a
/// file; tests inject writers that fail after N bytes. The writer is used unbuffered: every
/// completed chunk reaches it in one `write_all`, so a crash loses at most the chunk in
/// progress, and small records (indexes, summary) cost one call each.
pub type Opener = Box<dyn FnMut(&Path) -> io::Result<Box<dyn Write + Send>> + Send>;

/// The default opener: `File::create` (an existing file is truncated).
pub fn file_opener() -> Opener {
    Box::new(|path: &Path| Ok(Box::new(File::create(path)?) as Box<dyn Write + Send>))
}

/// Path of file `index` of a rotated recording: `dir/stem.mcap` → `dir/stem-0003.mcap`.
pub fn rotated_path(path: &Path, index: u32) -> PathBuf {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "recording".to_owned());
    let ext = path
        .extension()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "mcap".to_owned());
    path.with_file_name(format!("{stem}-{index:04}.{ext}"))
}

/// Counts bytes accepted by the inner writer into a shared counter (the MCAP writer owns this
/// wrapper, the sink reads the counter for size rotation and the summary).
pub(crate) struct CountingWriter {
    inner: Box<dyn Write + Send>,
    written: Arc<AtomicU64>,
}

impl CountingWriter {
    pub(crate) fn new(inner: Box<dyn Write + Send>) -> (Self, Arc<AtomicU64>) {
        let written = Arc::new(AtomicU64::new(0));
        (Self { inner, written: Arc::clone(&written) }, written)
    }
}

impl Write for CountingWriter {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.written.fetch_add(n as u64, Ordering::Relaxed);
        Ok(n)
    }

    fn flush(&mut self) -> io::Result<()> {
        self.inner.flush()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rotated names keep the directory, stem and extension and number files from 0000.
    #[test]
    fn rotated_names() {
        assert_eq!(
            rotated_path(Path::new("/d/trial.mcap"), 0),
            PathBuf::from("/d/trial-0000.mcap")
        );
        assert_eq!(rotated_path(Path::new("run"), 12), PathBuf::from("run-0012.mcap"));
    }
}
