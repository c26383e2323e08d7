//! bilate's policy host (DESIGN §5): answers bilated's `state` frames over iceoryx2 shared
//! memory with `command` frames from a trained policy, on one of two backends —
//! `torch` (`bilate.policy.Policy` in CPython embedded through PyO3, one torch thread) or
//! `native` (`policy::NativePolicy`, no Python). A process of its own: the daemon never waits
//! on it. See README.md for how it finds libpython and the venv, and what a systemd unit sets.

pub mod backend;
pub mod bench;
pub mod embed;
pub mod native_backend;
pub mod replay;
pub mod serve;
pub mod signals;
pub mod stats;
pub mod torch_backend;
