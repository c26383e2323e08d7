//! `dynamics`: the pure model of one 3-DoF Touch haptic device (Sasagawa et al. 2020,
//! Table I) — identified parameters, the plant with sub-stepped integration under
//! zero-order-hold torque, forward kinematics with a tool and base pose, joint limits,
//! and the discrete observers (pseudo-derivative, DOB, RFOB); beside them the workspace's
//! bit-reproducible numerics: `math` (transcendental functions) and `rng` (SplitMix64).
//!
//! No clock, file, thread or IPC: state goes in, state comes out.

pub mod filters;
pub mod kinematics;
pub mod limits;
pub mod math;
pub mod observer;
pub mod params;
pub mod plant;
pub mod rng;

pub use nalgebra::{Matrix3, Vector3};

pub use filters::{LowPass3, PseudoDerivative3};
pub use kinematics::{ArmFrame, Geometry, ToolFrame, ToolOffset};
pub use limits::JointLimits;
pub use observer::{Estimates, Observer, ObserverConfig, ObserverConfigError};
pub use params::{DeviceParams, GravityExpansion};
pub use plant::{PeriodContext, Plant, PlantOptions, PlantState, PlantStep};
pub use rng::SplitMix64;
