//! Lock-step trials: the world, the controller and either the simulated operator
//! (teleoperation), a policy (autonomous, with its 20 ms latency emulated), or nobody
//! (hold), advanced together one 1 ms period at a time with no wall clock.

use bilateral::{
    CommandFrame, ControllerConfig, ControllerConfigError, Method, Mode, StateFrame, StepOutput,
};
use serde::Serialize;
use thiserror::Error;

use crate::{
    judge::Verdict,
    scenario::Scenario,
    stepper::Trial,
    world::{PeriodReport, World},
};

/// Control period of the lock-step simulation [s].
pub const PERIOD_S: f64 = 1e-3;

/// A policy for autonomous trials: one command frame per state frame.
pub trait Policy {
    /// A new episode begins: forget the recurrent state.
    fn reset(&mut self);
    /// The command answering `state`.
    fn command(&mut self, state: &StateFrame) -> CommandFrame;
}

/// When the policy runs and how late its answers take effect.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PolicyTiming {
    /// Period between state frames [s] (the paper: 20 ms).
    pub period_s: f64,
    /// Delay from a state to its command taking effect [s] (the paper: 20 ms).
    pub latency_s: f64,
}

impl Default for PolicyTiming {
    fn default() -> Self {
        Self { period_s: 0.02, latency_s: 0.02 }
    }
}

/// Who drives the slave.
pub enum Drive<'a> {
    /// The simulated operator on the master under `Mode::Teleop4ch` or `Mode::TeleopPossym`.
    Teleop(Mode),
    /// A policy commands the slave.
    Autonomous {
        /// The method (maps the command onto the law).
        method: Method,
        /// The policy.
        policy: &'a mut dyn Policy,
        /// Its timing.
        timing: PolicyTiming,
    },
    /// Shared control (beyond the paper; DAgger-style data collection): the simulated
    /// operator on the master under 4ch, and the slave's command mixed from the master
    /// (share `beta`) and a policy's SM-4CH command (share 1 − `beta`), the policy run with
    /// `timing` as in autonomous trials. The recorded master is the operator's answer to
    /// the states the policy leads into (`BilateralController::set_shared`).
    Shared {
        /// The policy.
        policy: &'a mut dyn Policy,
        /// Its timing.
        timing: PolicyTiming,
        /// The operator's share of the slave's command, in [0, 1].
        beta: f64,
    },
    /// Nobody: both devices hold their start pose.
    Hold,
}

/// Everything one 1 ms sample holds, for recording.
pub struct Sample<'a> {
    /// Time [s].
    pub t_s: f64,
    /// Controller output of this period.
    pub step: &'a StepOutput,
    /// World report of this period.
    pub report: &'a PeriodReport,
    /// The world after the period.
    pub world: &'a World,
    /// The state frame sent to the policy this period, if any.
    pub state_frame: Option<&'a StateFrame>,
    /// The command frame that arrived (took effect) this period, if any.
    pub command_frame: Option<&'a CommandFrame>,
}

/// Receives a trial's samples and events (e.g. an MCAP writer).
pub trait TrialSink {
    /// One 1 ms sample.
    fn sample(&mut self, sample: &Sample<'_>);
    /// An event (`kind`: phase, verdict, command_rejected, …).
    fn event(&mut self, t_s: f64, kind: &str, detail: &str);
}

/// The outcome of one trial.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TrialSummary {
    /// The judge's verdict.
    #[serde(flatten)]
    pub verdict: Verdict,
    /// Largest total normal force on the food [N].
    pub peak_food_force_n: f64,
    /// Largest spoon–plate force [N].
    pub peak_spoon_plate_n: f64,
    /// FNV-1a hash of the trajectory (both devices' angles, food position, every 1 ms), one
    /// step per double (since 2026-12-24; before, per byte).
    pub hash: u64,
    /// 1 ms samples simulated.
    pub samples: u64,
    /// Policy commands the arbiter dropped (invalid, wrong episode, unknown or old seq).
    pub rejected_commands: u64,
    /// The partner's transport duration in this trial [s].
    pub partner_transport_s: f64,
}

/// Why a trial could not run.
#[derive(Debug, Error)]
pub enum TrialError {
    /// The controller configuration is invalid.
    #[error(transparent)]
    Controller(#[from] ControllerConfigError),
    /// A teleoperation drive was given a non-teleoperation mode.
    #[error("teleoperation needs mode teleop-4ch or teleop-possym, got {0:?}")]
    NotTeleop(Mode),
    /// The start pose is out of the arm's reach.
    #[error("the start pose of scenario '{0}' is out of reach")]
    Unreachable(String),
}

/// Runs one trial of `scenario` with `seed`, lock-step, as fast as the machine goes
/// (`stepper::Trial` driven by one `Policy`).
pub fn run_trial(
    scenario: &Scenario,
    drive: Drive<'_>,
    seed: u64,
    controller: &ControllerConfig,
    mut sink: Option<&mut dyn TrialSink>,
) -> Result<TrialSummary, TrialError> {
    let (spec, policy) = drive.split();
    let mut trial = Trial::new(scenario, spec, seed, controller)?;
    if let Some(p) = policy {
        p.reset();
        while let Some(frame) = trial.advance(sink.as_deref_mut()) {
            trial.answer(p.command(&frame));
        }
    }
    Ok(trial.finish(sink))
}
