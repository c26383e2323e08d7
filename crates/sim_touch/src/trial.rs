//! Lock-step trials: the world, the controller and either the simulated operator
//! (teleoperation), a policy (autonomous, with its 20 ms latency emulated), or nobody
//! (hold), advanced together one 1 ms period at a time with no wall clock.

use bilateral::{
    BilateralController, Command, CommandFrame, ControllerConfig, ControllerConfigError, Method,
    Mode, StateFrame, StepInput, StepOutput, ValidCommand,
};
use dynamics::Vector3;
use serde::Serialize;
use thiserror::Error;

use crate::{
    geometry::WorldGeometry,
    judge::{Judge, JudgeInput, Verdict},
    scenario::Scenario,
    scene::Scene,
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
    /// FNV-1a hash of the trajectory (both devices' angles, food position, every 1 ms).
    pub hash: u64,
    /// 1 ms samples simulated.
    pub samples: u64,
    /// Policy commands rejected by validation.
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

/// 64-bit FNV-1a.
#[derive(Debug, Clone, Copy)]
struct Fnv(u64);

impl Fnv {
    fn add(&mut self, v: &Vector3<f64>) {
        for x in v.iter() {
            for b in x.to_bits().to_le_bytes() {
                self.0 = (self.0 ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01B3);
            }
        }
    }
}

fn frame_of(seq: u64, t_s: f64, episode: u32, out: &StepOutput, mode: Mode) -> StateFrame {
    let pack = |e: &dynamics::Estimates| {
        let mut v = [0.0; 9];
        for i in 0..3 {
            v[i] = e.theta[i];
            v[3 + i] = e.dtheta[i];
            v[6 + i] = e.tau_res[i];
        }
        v
    };
    StateFrame {
        seq,
        time_ns: (t_s * 1e9).round() as u64,
        episode,
        mode: mode.code(),
        flags: out.flags,
        reserved: 0,
        slave: pack(&out.est_s),
        master: pack(&out.est_m),
    }
}

/// Runs one trial of `scenario` with `seed`, lock-step, as fast as the machine goes.
pub fn run_trial(
    scenario: &Scenario,
    drive: Drive<'_>,
    seed: u64,
    controller: &ControllerConfig,
    mut sink: Option<&mut dyn TrialSink>,
) -> Result<TrialSummary, TrialError> {
    let geo = WorldGeometry::new(&scenario.world);
    let mode = match &drive {
        Drive::Teleop(m @ (Mode::Teleop4ch | Mode::TeleopPossym)) => *m,
        Drive::Teleop(m) => return Err(TrialError::NotTeleop(*m)),
        Drive::Autonomous { method, .. } => Mode::Autonomous(*method),
        Drive::Shared { .. } => Mode::Teleop4ch,
        Drive::Hold => Mode::Hold,
    };
    let teleop = matches!(drive, Drive::Teleop(_) | Drive::Shared { .. });
    let mut scene = Scene::new(scenario, seed, teleop).map_err(|e| TrialError::Unreachable(e.0))?;
    let (theta_m, theta_s) = scene.world.measure();
    let mut ctl = BilateralController::new(*controller, mode, theta_m, theta_s)?;
    ctl.warm_start_gravity();
    let (mut policy, timing) = match drive {
        Drive::Autonomous { policy, timing, .. } => (Some(policy), timing),
        Drive::Shared { policy, timing, beta } => {
            ctl.set_shared(Some(beta));
            (Some(policy), timing)
        }
        _ => (None, PolicyTiming::default()),
    };
    if let Some(p) = policy.as_deref_mut() {
        p.reset();
    }
    let mut judge = Judge::new(geo);
    let mut hash = Fnv(0xCBF2_9CE4_8422_2325);
    let n = (scenario.duration_s / PERIOD_S).round() as u64;
    let policy_every = ((timing.period_s / PERIOD_S).round() as u64).max(1);
    let latency = (timing.latency_s / PERIOD_S).round() as u64;
    let mut pending: std::collections::VecDeque<(u64, CommandFrame)> = Default::default();
    let mut active: Option<ValidCommand> = None;
    let (mut peak_food, mut peak_spoon, mut rejected, mut seq) = (0.0f64, 0.0f64, 0u64, 0u64);
    let mut phases = scene.phases();
    let mut last: Option<(PeriodReport, StepOutput)> = None;

    for k in 0..n {
        let t_s = k as f64 * PERIOD_S;
        // 1. The humans perceive and act (their hands are physics inside the world).
        scene.humans_act(PERIOD_S);
        // 2. A command that was computed `latency` ago takes effect now.
        let mut arrived = None;
        while pending.front().is_some_and(|(due, _)| *due <= k) {
            let (_, frame) = pending.pop_front().expect("checked");
            match Command::from_frame(&frame).validate(&controller.safety) {
                Ok(c) => active = Some(c),
                Err(e) => {
                    rejected += 1;
                    if let Some(s) = sink.as_deref_mut() {
                        s.event(t_s, "frame_dropped", &e.to_string());
                    }
                }
            }
            arrived = Some(frame);
        }
        // 3. Control.
        let (theta_m, theta_s) = scene.world.measure();
        let out = ctl.step(StepInput { theta_m, theta_s, command: active.as_ref() });
        // 4. The policy sees the state every policy period.
        let mut state_frame = None;
        if let Some(p) = policy.as_deref_mut() {
            if k % policy_every == 0 {
                let frame = frame_of(seq, t_s, 0, &out, mode);
                seq += 1;
                let cmd = p.command(&frame);
                pending.push_back((k + latency.max(1), cmd));
                state_frame = Some(frame);
            }
        }
        // 5. Physics.
        let report = scene.step(&out.tau_ref_m, &out.tau_ref_s, PERIOD_S);
        let world = &scene.world;
        hash.add(&world.master.theta);
        hash.add(&world.slave.theta);
        hash.add(&world.food.p);
        peak_food = peak_food.max(report.contacts.food_total_n);
        peak_spoon = peak_spoon.max(report.contacts.spoon_plate_n);
        let (spoon, _) = world.spoon();
        judge.observe(&JudgeInput {
            t_s: world.t_s,
            report: &report,
            food_p: world.food.p,
            food_v: world.food.v,
            spoon,
            slave_dtheta1: world.slave.dtheta[0],
            crushed_at_s: world.crushed_at_s,
        });
        if let Some(s) = sink.as_deref_mut() {
            let now = scene.phases();
            if now.0 != phases.0 {
                if let Some(p) = now.0 {
                    s.event(t_s, "phase", &format!("operator:{}", p.name()));
                }
            }
            if now.1 != phases.1 {
                s.event(t_s, "phase", &format!("partner:{}", now.1.name()));
            }
            phases = now;
            s.sample(&Sample {
                t_s,
                step: &out,
                report: &report,
                world: &scene.world,
                state_frame: state_frame.as_ref(),
                command_frame: arrived.as_ref(),
            });
        }
        last = Some((report, out));
    }
    let (report, _) = last.expect("a trial has at least one period");
    let world = &scene.world;
    let (spoon, _) = world.spoon();
    let verdict = judge.verdict(&JudgeInput {
        t_s: world.t_s,
        report: &report,
        food_p: world.food.p,
        food_v: world.food.v,
        spoon,
        slave_dtheta1: world.slave.dtheta[0],
        crushed_at_s: world.crushed_at_s,
    });
    if let Some(s) = sink {
        let detail = match verdict.reason {
            None => "success".to_owned(),
            Some(r) => format!("{} at {:.3} s", r.name(), verdict.time_s),
        };
        s.event(world.t_s, "verdict", &detail);
    }
    Ok(TrialSummary {
        verdict,
        peak_food_force_n: peak_food,
        peak_spoon_plate_n: peak_spoon,
        hash: hash.0,
        samples: n,
        rejected_commands: rejected,
        partner_transport_s: scene.partner_transport_s(),
    })
}
