//! `daemon`: the library behind `bilated`, the real-time process of bilate. It owns the 1 kHz
//! loop on an absolute-deadline timer ([`rt_loop`]), the injected clock ([`clock`]), the
//! typed TOML configuration ([`config`]), the iceoryx2 services and their payloads ([`ipc`],
//! [`control`]), timing statistics ([`stats`]), systemd
//! notification ([`notify`]), real-time set-up ([`rt`]), signal handling ([`signals`]) and
//! the device backends ([`backend`]), file and shared-memory access ([`access`]); the subcommands live in `cmd_*` modules of the binary.

pub mod access;
pub mod backend;
pub mod backend_touch;
pub mod clock;
pub mod config;
mod config_ranges;
pub mod control;
pub mod events;
pub mod ipc;
pub mod notify;
pub mod rt;
pub mod rt_loop;
pub mod signals;
pub mod stats;
pub mod supervisor;
