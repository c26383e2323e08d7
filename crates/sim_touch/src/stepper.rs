//! A lock-step trial that can be paused at every policy period: `Trial::advance` runs 1 ms
//! periods until the policy is due a state frame (or the trial ends), the caller computes the
//! command however it likes (one policy, or one batched call over many trials), and
//! `Trial::answer` queues it with the emulated latency. `run_trial` is this loop with one
//! `Policy`; `py_bridge::run_batch` steps N trials together for one batched policy call.
//!
//! The period order (identical to what `run_trial` always did, so trajectories are bit-equal):
//! humans act → due commands take effect → control → state frame to the policy (every policy
//! period) → physics → judge and sink. A command answering the frame of period k takes effect
//! at period k + max(latency, 1), so it is never needed before the next `advance`.

use std::collections::VecDeque;

use bilateral::{
    BilateralController, Command, CommandFrame, ControllerConfig, Mode, SafetyLimits, StateFrame,
    StepInput, StepOutput, ValidCommand,
};
use dynamics::Vector3;

use crate::{
    geometry::WorldGeometry,
    judge::{Judge, JudgeInput},
    operator::OperatorPhase,
    partner::PartnerPhase,
    scenario::Scenario,
    scene::Scene,
    trial::{Drive, PERIOD_S, PolicyTiming, Sample, TrialError, TrialSink, TrialSummary},
    world::{PeriodReport, World},
};

/// Who drives the slave, without the policy object (the caller answers the frames).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DriveSpec {
    /// The simulated operator on the master under a teleoperation mode.
    Teleop(Mode),
    /// A policy commands the slave under `method`'s autonomous law.
    Autonomous {
        /// The method.
        method: bilateral::Method,
        /// The policy's period and latency.
        timing: PolicyTiming,
    },
    /// The operator under 4ch, the slave's command mixed `beta` master, 1 − `beta` policy.
    Shared {
        /// The policy's period and latency.
        timing: PolicyTiming,
        /// The operator's share, in [0, 1].
        beta: f64,
    },
    /// Nobody: both devices hold.
    Hold,
}

impl<'a> Drive<'a> {
    /// The drive without its policy, and the policy.
    pub fn split(self) -> (DriveSpec, Option<&'a mut dyn crate::trial::Policy>) {
        match self {
            Drive::Teleop(m) => (DriveSpec::Teleop(m), None),
            Drive::Autonomous { method, policy, timing } => {
                (DriveSpec::Autonomous { method, timing }, Some(policy))
            }
            Drive::Shared { policy, timing, beta } => {
                (DriveSpec::Shared { timing, beta }, Some(policy))
            }
            Drive::Hold => (DriveSpec::Hold, None),
        }
    }
}

/// 64-bit FNV-1a over the trajectory.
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

fn frame_of(seq: u64, t_s: f64, out: &StepOutput, mode: Mode) -> StateFrame {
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
        episode: 0,
        mode: mode.code(),
        flags: out.flags,
        reserved: 0,
        slave: pack(&out.est_s),
        master: pack(&out.est_m),
    }
}

fn judge_input<'a>(world: &World, report: &'a PeriodReport) -> JudgeInput<'a> {
    let (spoon, _) = world.spoon();
    JudgeInput {
        t_s: world.t_s,
        report,
        food_p: world.food.p,
        food_v: world.food.v,
        spoon,
        slave_dtheta1: world.slave.dtheta[0],
        crushed_at_s: world.crushed_at_s,
    }
}

/// One trial in progress (see the module docstring).
pub struct Trial {
    scene: Scene,
    ctl: BilateralController,
    safety: SafetyLimits,
    mode: Mode,
    judge: Judge,
    hash: Fnv,
    /// Periods in the trial, and the next one to run.
    n: u64,
    k: u64,
    /// Policy period and latency in 1 ms periods; `None` without a policy.
    policy_every: Option<u64>,
    latency: u64,
    pending: VecDeque<(u64, CommandFrame)>,
    active: Option<ValidCommand>,
    /// The period whose state frame awaits an answer.
    asked_at: Option<u64>,
    seq: u64,
    peak_food_n: f64,
    peak_spoon_n: f64,
    rejected: u64,
    phases: (Option<OperatorPhase>, PartnerPhase),
    last_report: Option<PeriodReport>,
}

impl Trial {
    /// Sets up `scenario` with `seed` under `drive` (period 0 not yet run).
    pub fn new(
        scenario: &Scenario,
        drive: DriveSpec,
        seed: u64,
        controller: &ControllerConfig,
    ) -> Result<Self, TrialError> {
        let (mode, timing) = match drive {
            DriveSpec::Teleop(m @ (Mode::Teleop4ch | Mode::TeleopPossym)) => (m, None),
            DriveSpec::Teleop(m) => return Err(TrialError::NotTeleop(m)),
            DriveSpec::Autonomous { method, timing } => (Mode::Autonomous(method), Some(timing)),
            DriveSpec::Shared { timing, .. } => (Mode::Teleop4ch, Some(timing)),
            DriveSpec::Hold => (Mode::Hold, None),
        };
        let teleop = matches!(drive, DriveSpec::Teleop(_) | DriveSpec::Shared { .. });
        let mut scene =
            Scene::new(scenario, seed, teleop).map_err(|e| TrialError::Unreachable(e.0))?;
        scene.set_operator_feels_force(mode != Mode::TeleopPossym);
        let (theta_m, theta_s) = scene.world.measure();
        let mut ctl = BilateralController::new(*controller, mode, theta_m, theta_s)?;
        ctl.warm_start_gravity();
        if let DriveSpec::Shared { beta, .. } = drive {
            ctl.set_shared(Some(beta));
        }
        let phases = scene.phases();
        Ok(Self {
            scene,
            ctl,
            safety: controller.safety,
            mode,
            judge: Judge::new(WorldGeometry::new(&scenario.world)),
            hash: Fnv(0xCBF2_9CE4_8422_2325),
            n: (scenario.duration_s / PERIOD_S).round() as u64,
            k: 0,
            policy_every: timing.map(|t| ((t.period_s / PERIOD_S).round() as u64).max(1)),
            latency: timing.map_or(0, |t| (t.latency_s / PERIOD_S).round() as u64).max(1),
            pending: VecDeque::new(),
            active: None,
            asked_at: None,
            seq: 0,
            peak_food_n: 0.0,
            peak_spoon_n: 0.0,
            rejected: 0,
            phases,
            last_report: None,
        })
    }

    /// Whether every period has run.
    pub fn is_done(&self) -> bool {
        self.k >= self.n
    }

    /// 1 ms periods run so far.
    pub fn periods_run(&self) -> u64 {
        self.k
    }

    /// Runs periods until one sends the policy a state frame (returned; that period is
    /// complete) or the trial ends (`None`). An unanswered frame is simply never answered
    /// (the slave keeps its last valid command, as under a silent policy).
    pub fn advance<'s>(
        &mut self,
        mut sink: Option<&mut (dyn TrialSink + 's)>,
    ) -> Option<StateFrame> {
        self.asked_at = None;
        while self.k < self.n {
            let frame = self.period(sink.as_deref_mut());
            if frame.is_some() {
                return frame;
            }
        }
        None
    }

    /// The command answering the last frame `advance` returned; it takes effect after the
    /// emulated latency. Ignored when no frame awaits an answer.
    pub fn answer(&mut self, command: CommandFrame) {
        if let Some(k) = self.asked_at.take() {
            self.pending.push_back((k + self.latency, command));
        }
    }

    /// One 1 ms period; the state frame if the policy was due one.
    fn period<'s>(&mut self, mut sink: Option<&mut (dyn TrialSink + 's)>) -> Option<StateFrame> {
        let k = self.k;
        let t_s = k as f64 * PERIOD_S;
        // 1. The humans perceive and act (their hands are physics inside the world).
        self.scene.humans_act(PERIOD_S);
        // 2. A command computed `latency` ago takes effect now.
        let mut arrived = None;
        while self.pending.front().is_some_and(|(due, _)| *due <= k) {
            let (_, frame) = self.pending.pop_front().expect("checked");
            match Command::from_frame(&frame).validate(&self.safety) {
                Ok(c) => self.active = Some(c),
                Err(e) => {
                    self.rejected += 1;
                    if let Some(s) = sink.as_deref_mut() {
                        s.event(t_s, "frame_dropped", &e.to_string());
                    }
                }
            }
            arrived = Some(frame);
        }
        // 3. Control.
        let (theta_m, theta_s) = self.scene.world.measure();
        let out = self.ctl.step(StepInput { theta_m, theta_s, command: self.active.as_ref() });
        // 4. The policy sees the state every policy period.
        let state_frame = match self.policy_every {
            Some(every) if k % every == 0 => {
                let frame = frame_of(self.seq, t_s, &out, self.mode);
                self.seq += 1;
                self.asked_at = Some(k);
                Some(frame)
            }
            _ => None,
        };
        // 5. Physics, the judge, the sink.
        let report = self.scene.step(&out.tau_ref_m, &out.tau_ref_s, PERIOD_S);
        let world = &self.scene.world;
        self.hash.add(&world.master.theta);
        self.hash.add(&world.slave.theta);
        self.hash.add(&world.food.p);
        self.peak_food_n = self.peak_food_n.max(report.contacts.food_total_n);
        self.peak_spoon_n = self.peak_spoon_n.max(report.contacts.spoon_plate_n);
        self.judge.observe(&judge_input(world, &report), PERIOD_S);
        if let Some(s) = sink {
            let now = self.scene.phases();
            if now.0 != self.phases.0 {
                if let Some(p) = now.0 {
                    s.event(t_s, "phase", &format!("operator:{}", p.name()));
                }
            }
            if now.1 != self.phases.1 {
                s.event(t_s, "phase", &format!("partner:{}", now.1.name()));
            }
            self.phases = now;
            s.sample(&Sample {
                t_s,
                step: &out,
                report: &report,
                world: &self.scene.world,
                state_frame: state_frame.as_ref(),
                command_frame: arrived.as_ref(),
            });
        }
        self.last_report = Some(report);
        self.k += 1;
        state_frame
    }

    /// Runs what is left (without a policy's answers) and returns the judge's verdict and the
    /// trial's figures; the sink gets the verdict event.
    pub fn finish<'s>(mut self, mut sink: Option<&mut (dyn TrialSink + 's)>) -> TrialSummary {
        while self.advance(sink.as_deref_mut()).is_some() {}
        let world = &self.scene.world;
        let report = self.last_report.as_ref().expect("a trial has at least one period");
        let verdict = self.judge.verdict(&judge_input(world, report));
        if let Some(s) = sink {
            let detail = match verdict.reason {
                None => "success".to_owned(),
                Some(r) => format!("{} at {:.3} s", r.name(), verdict.time_s),
            };
            s.event(world.t_s, "verdict", &detail);
        }
        TrialSummary {
            verdict,
            peak_food_force_n: self.peak_food_n,
            peak_spoon_plate_n: self.peak_spoon_n,
            hash: self.hash.0,
            samples: self.n,
            rejected_commands: self.rejected,
            partner_transport_s: self.scene.partner_transport_s(),
        }
    }
}
