//! Native LSTM policy for bilate: reads the model folder that `bilate train` exports
//! (`model.json` + `model.safetensors`, schema in this crate's README and in
//! `python/train/bilate/export.py`), checks it as the Python loader does, and runs it one
//! 20 ms step at a time with the recurrent state carried ([`NativePolicy::step`]), without
//! allocating. It computes the same commands as `bilate.policy.Policy` (torch) to < 1e-5
//! (test `tests/parity.rs`).
//!
//! ```no_run
//! let mut policy = policy::NativePolicy::load("models/sm-4ch")?;
//! policy.reset();
//! let command: [f64; 9] = policy.step(&[0.0; 9]);
//! # Ok::<(), policy::LoadError>(())
//! ```

pub mod error;
pub mod header;
pub mod native;
pub mod synthetic;
mod weights;

pub use error::LoadError;
pub use header::{Method, ModelHeader, Normalizer, Target};
pub use native::{FULL_DIMS, NativePolicy};
