//! `daemon`: the library behind `bilated`, the real-time process of bilate. It owns the 1 kHz
//! loop on an absolute-deadline timer ([`rt_loop`]), the injected clock ([`clock`]), the
//! typed TOML configuration ([`config`]), the policy services' I/O thread ([`io_thread`]),
//! timing statistics ([`stats`]), systemd notification
//! ([`notify`]), real-time set-up ([`rt`]), signal handling ([`signals`]), the device
//! backends ([`backend`]) and file and shared-memory access ([`access`]); the subcommands
//! live in `cmd_*` modules of the binary. The iceoryx2 services, their ports and payloads
//! are the `ipc` crate's (the contract the daemon shares with its clients).

pub mod access;
pub mod backend;
pub mod backend_touch;
pub mod clock;
pub mod config;
mod config_ranges;
pub mod events;
pub mod io_thread;
pub mod notify;
pub mod rt;
pub mod rt_loop;
pub mod signals;
pub mod stats;
pub mod supervisor;
