//! `sim_touch`: the simulated serving world of bilate — both Touch devices, the spoon on
//! the slave, the partner's fork, plates and food as physical bodies, the operator and
//! partner as hand impedances with plans and delays, the success judge, scenarios, and the
//! lock-step trial runner.

#[cfg(feature = "record")]
pub mod batch;
pub mod contact;
pub mod food;
pub mod geometry;
pub mod judge;
pub mod observe;
pub mod operator;
pub mod partner;
pub mod ranges;
#[cfg(feature = "record")]
pub mod record;
#[cfg(feature = "record")]
pub mod recording;
pub mod replay;
pub mod rng;
pub mod scenario;
mod scenario_ranges;
pub mod scene;
pub mod stepper;
pub mod trial;
pub mod world;

pub use food::FoodParams;
pub use judge::{Failure, Verdict};
pub use replay::{MasterRecorder, ReplayPolicy};
pub use scenario::{Scenario, ScenarioError};
pub use scene::Scene;
pub use stepper::{DriveSpec, Trial};
pub use trial::{Drive, Policy, PolicyTiming, Sample, TrialSink, TrialSummary, run_trial};
pub use world::World;
