//! The native backend: `policy::NativePolicy`, no Python.

use std::path::Path;

use crate::backend::{Backend, DIMS, StepError};

/// `policy::NativePolicy` as a [`Backend`].
#[derive(Debug, Clone)]
pub struct NativeBackend {
    policy: policy::NativePolicy,
}

impl NativeBackend {
    /// Loads and checks `model/model.json` + `model/model.safetensors`.
    pub fn load(model: &Path) -> Result<Self, policy::LoadError> {
        Ok(Self { policy: policy::NativePolicy::load(model)? })
    }
}

impl Backend for NativeBackend {
    fn method(&self) -> &str {
        self.policy.header().method.name()
    }

    fn reset(&mut self) -> Result<(), StepError> {
        self.policy.reset();
        Ok(())
    }

    fn act(&mut self, slave: &[f64; DIMS]) -> Result<[f64; DIMS], StepError> {
        Ok(self.policy.step(slave))
    }
}
