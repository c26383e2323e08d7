//! Who may touch what the daemon creates (docs/security.md).
//!
//! - [`restrict_umask`]: `bilated run` sets its umask to `007` before it creates anything, so
//!   recordings are `0660` and recording directories `0770` (user and group), never readable
//!   or writable by others.
//! - iceoryx2 0.10 sets the modes of its resources itself (`fchmod` after creation, so the
//!   umask does not apply): shared memory `0600`, static service/node files `0400`, their
//!   directories `0750`, sockets `0600` — except the per-domain management segment
//!   (`/dev/shm/<prefix>node.<version>.global_mgmt`, a node counter), which it deliberately
//!   makes `0666`. [`restrict_shared_memory`] takes the world bits off every iceoryx2 object
//!   under the configured prefix in `/dev/shm` that this user owns; an object another user
//!   owns is reported, not touched (only its owner can change it).

use std::os::unix::fs::{MetadataExt, PermissionsExt};
use std::path::{Path, PathBuf};

/// Where POSIX shared memory objects live on Linux.
pub const SHM_DIR: &str = "/dev/shm";

/// Mode bits of "others" (read, write, execute).
const OTHERS: u32 = 0o007;

/// Sets the process umask to `007` (no access for others on anything created from now on).
pub fn restrict_umask() {
    // SAFETY: umask(2) cannot fail; it only changes this process's file creation mask.
    unsafe { libc::umask(0o007) };
}

/// What [`restrict_shared_memory`] found.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct AccessReport {
    /// Objects of this user whose world bits were removed.
    pub narrowed: Vec<PathBuf>,
    /// Objects of another user that others may access (left alone: only the owner may change
    /// them).
    pub foreign_open: Vec<PathBuf>,
}

/// The iceoryx2 prefix of this process's configuration (`iox2_` by default).
pub fn iceoryx2_prefix() -> String {
    iceoryx2::prelude::Config::global_config().global.prefix.to_string()
}

/// Takes the world bits off every entry of `dir` whose name starts with `prefix` and that
/// this user owns.
pub fn restrict_dir(dir: &Path, prefix: &str) -> AccessReport {
    let mut report = AccessReport::default();
    let Ok(entries) = std::fs::read_dir(dir) else { return report };
    // SAFETY: geteuid(2) cannot fail.
    let me = unsafe { libc::geteuid() };
    for entry in entries.flatten() {
        if !entry.file_name().to_string_lossy().starts_with(prefix) {
            continue;
        }
        let path = entry.path();
        // An object removed meanwhile (a node that just went away) is simply skipped.
        let Ok(meta) = std::fs::symlink_metadata(&path) else { continue };
        let mode = meta.mode() & 0o7777;
        if mode & OTHERS == 0 {
            continue;
        }
        if meta.uid() != me {
            report.foreign_open.push(path);
            continue;
        }
        if std::fs::set_permissions(&path, std::fs::Permissions::from_mode(mode & !OTHERS)).is_ok()
        {
            report.narrowed.push(path);
        }
    }
    report
}

/// [`restrict_dir`] on `/dev/shm` with this process's iceoryx2 prefix.
pub fn restrict_shared_memory() -> AccessReport {
    restrict_dir(Path::new(SHM_DIR), &iceoryx2_prefix())
}
