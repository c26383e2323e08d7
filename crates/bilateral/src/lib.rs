//! `bilateral`: the control side of bilate, pure. Position (PD) and force (P) controllers
//! with `Cp = J/2 (Kp + Kd s)`, `Cf = Kf/2`; the 4ch and position-symmetric bilateral laws;
//! the autonomous slave law for SM-4CH, SS-4CH and SM-w/o-Force; DOB or model
//! compensation; safety limits (torque saturation, joint limits, NaN/Inf and range
//! rejection, command staleness); the command arbiter (which policy command drives the slave:
//! acceptance, fresh → hold → safe stop by age); and the fixed-size frames that cross shared
//! memory.
//!
//! One controller serves teleoperation, autonomous runs, the lock-step simulator and the
//! daemon (the paper's point 3); one arbiter decides for both the lock-step simulator and the
//! daemon what a late or silent policy leads to. No clock, file, thread or IPC.

pub mod arbiter;
pub mod command;
pub mod controller;
pub mod frames;
pub mod gains;
pub mod laws;
pub mod mode;
pub mod safety;

pub use arbiter::{Arbiter, Decision, Rejection, Transition};
pub use command::{Command, CommandError, CommandSource, ValidCommand};
pub use controller::{
    AppliedCommand, BilateralController, ControllerConfig, ControllerConfigError, StepInput,
    StepOutput,
};
pub use frames::{CommandFrame, Flags, StateFrame, nine, nine_of};
pub use gains::Gains;
pub use mode::{Method, Mode, UnknownMethod};
pub use safety::{SafetyLimits, Staleness, StalenessAction};
