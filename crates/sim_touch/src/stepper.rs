//! A lock-step trial that can be paused at every policy period: `Trial::advance` runs 1 ms
//! periods until the policy is due a state frame (or the trial ends), the caller computes the
//! command however it likes (one policy, or one batched call over many trials), and
//! `Trial::answer` queues it with the emulated latency. `run_trial` is this loop with one
//! `Policy`; [`crate::batch::run_batch`] steps N trials together for one batched policy call.
//!
//! The period order (identical to what `run_trial` always did, so trajectories are bit-equal):
//! humans act → due commands arrive → control → state frame to the policy (every policy
//! period) → physics → judge and sink. A command answering the frame of period k arrives at
//! period k + max(latency, 1), so it is never needed before the next `advance`.
//!
//! Arriving commands go through the daemon's [`Arbiter`] (DESIGN §1: one control system): the
//! same acceptance checks (validity, episode, seq window) and the same fresh → hold → safe
//! stop rule by command age, with the daemon's default timeouts (hold beyond 60 ms, safe
//! stop beyond 1 s). A policy that answers on time (latency ≤ 40 ms at the default 20 ms
//! period) is always fresh; a late or silent one holds and then safe-stops exactly as under
//! `bilated run`. Under shared control a stale policy leaves plain 4ch (no safe stop: the
//! operator drives).

use std::collections::VecDeque;

use bilateral::{
    Arbiter, BilateralController, CommandFrame, ControllerConfig, Flags, Mode, Rejection,
    Staleness, StalenessAction, StateFrame, StepInput, StepOutput, Transition, arbiter,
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

/// 64-bit FNV-1a over the trajectory, one step per 64-bit word (a double's bits) instead of
/// per byte: eight times fewer dependent multiplications, about 4 % of a trial (BENCHMARKS.md,
/// Simulated trial). Each step (xor, then multiply by the odd prime) is a bijection of the
/// state, so a change in any one value always changes the hash.
#[derive(Debug, Clone, Copy)]
struct Fnv(u64);

impl Fnv {
    fn add(&mut self, v: &Vector3<f64>) {
        for x in v.iter() {
            self.0 = (self.0 ^ x.to_bits()).wrapping_mul(0x0000_0100_0000_01B3);
        }
    }
}

/// Sample time [ns] of a time [s] (what state frames carry).
fn time_ns(t_s: f64) -> u64 {
    (t_s * 1e9).round() as u64
}

/// The daemon's default window of answerable states (`watchdog.seq_window`), widened to cover
/// the emulated latency (a policy run every period with 20 ms latency answers the 21st-newest).
fn seq_window(every: u64, latency: u64) -> usize {
    (latency.div_ceil(every) as usize + 1).clamp(8, arbiter::MAX_SEQ_WINDOW)
}

/// The trial's frames carry episode 0.
fn frame_of(seq: u64, t_s: f64, out: &StepOutput, mode: Mode) -> StateFrame {
    StateFrame::from_estimates(seq, time_ns(t_s), 0, mode.code(), out.flags, &out.est_s, &out.est_m)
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
    /// Which command drives the slave; `None` without a policy.
    arbiter: Option<Arbiter>,
    /// The period whose state frame awaits an answer.
    asked_at: Option<u64>,
    seq: u64,
    peak_food_n: f64,
    peak_spoon_n: f64,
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
        let policy_every = timing.map(|t| ((t.period_s / PERIOD_S).round() as u64).max(1));
        let latency = timing.map_or(0, |t| (t.latency_s / PERIOD_S).round() as u64).max(1);
        let arbiter = policy_every.map(|every| {
            let window = seq_window(every, latency);
            let mut a = Arbiter::new(controller.safety, Staleness::default(), window);
            a.begin_episode(0, 0); // the trial's frames carry episode 0
            a
        });
        Ok(Self {
            scene,
            ctl,
            mode,
            judge: Judge::new(WorldGeometry::new(&scenario.world)),
            hash: Fnv(0xCBF2_9CE4_8422_2325),
            n: (scenario.duration_s / PERIOD_S).round() as u64,
            k: 0,
            policy_every,
            latency,
            pending: VecDeque::new(),
            arbiter,
            asked_at: None,
            seq: 0,
            peak_food_n: 0.0,
            peak_spoon_n: 0.0,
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

    /// The command arbiter (its counters and state); `None` without a policy.
    pub fn arbiter(&self) -> Option<&Arbiter> {
        self.arbiter.as_ref()
    }

    /// Runs periods until one sends the policy a state frame (returned; that period is
    /// complete) or the trial ends (`None`). A frame may go unanswered: the arbiter then
    /// treats the policy as silent (the last command goes stale: hold, then safe stop).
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
        self.answer_after(command, self.latency);
    }

    /// Like [`Trial::answer`], but this answer arrives `latency_s` after its state (rounded to
    /// whole periods, at least one) instead of after the timing's latency: a late answer.
    pub fn answer_late(&mut self, command: CommandFrame, latency_s: f64) {
        let periods = (latency_s / PERIOD_S).round();
        self.answer_after(command, if periods >= 1.0 { periods as u64 } else { 1 });
    }

    fn answer_after(&mut self, command: CommandFrame, latency: u64) {
        if let Some(k) = self.asked_at.take() {
            let due = k + latency;
            let at = self.pending.partition_point(|(d, _)| *d <= due);
            self.pending.insert(at, (due, command));
        }
    }

    /// One 1 ms period; the state frame if the policy was due one.
    fn period<'s>(&mut self, mut sink: Option<&mut (dyn TrialSink + 's)>) -> Option<StateFrame> {
        let k = self.k;
        let t_s = k as f64 * PERIOD_S;
        // 1. The humans perceive and act (their hands are physics inside the world).
        self.scene.humans_act(PERIOD_S);
        // 2. A command computed `latency` ago arrives now; the arbiter picks the command.
        let mut arrived = None;
        while self.pending.front().is_some_and(|(due, _)| *due <= k) {
            let (_, frame) = self.pending.pop_front().expect("checked");
            let verdict = self.arbiter.as_mut().map(|a| a.offer(&frame));
            if let (Some(Err(why)), Some(s)) = (verdict, sink.as_deref_mut()) {
                let detail = match why {
                    Rejection::Invalid(e) => e.to_string(),
                    other => other.name().to_owned(),
                };
                s.event(t_s, "frame_dropped", &detail);
            }
            arrived = Some(frame);
        }
        let command = match self.arbiter.as_mut().map(|a| a.decide(time_ns(t_s))) {
            Some(decision) => {
                if let Some(t) = decision.transition {
                    self.transition(t_s, t, sink.as_deref_mut());
                }
                decision.command
            }
            None => None,
        };
        // 3. Control.
        let (theta_m, theta_s) = self.scene.world.measure();
        let out = self.ctl.step(StepInput { theta_m, theta_s, command: command.as_ref() });
        // 4. The policy sees the state every policy period.
        let state_frame = match self.policy_every {
            Some(every) if k % every == 0 => {
                let mut frame = frame_of(self.seq, t_s, &out, self.ctl.mode());
                let safe_stop = self.arbiter.as_ref().and_then(Arbiter::state)
                    == Some(StalenessAction::SafeStop);
                if safe_stop && matches!(self.mode, Mode::Autonomous(_)) {
                    frame.flags |= Flags::STALE_COMMAND; // as the daemon's (hold sets it already)
                }
                if let Some(a) = &mut self.arbiter {
                    a.note_state(frame.seq, frame.time_ns);
                }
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

    /// What an arbiter transition does to the controller, and its events (the daemon's).
    fn transition<'s>(&mut self, t_s: f64, t: Transition, sink: Option<&mut (dyn TrialSink + 's)>) {
        let Mode::Autonomous(method) = self.mode else {
            return; // shared control: a stale policy only leaves plain 4ch
        };
        if t.leaves_safe_stop() {
            self.ctl.set_mode(Mode::Autonomous(method));
        }
        if matches!(t, Transition::SafeStop { .. }) {
            self.ctl.set_mode(Mode::SafeStop);
        }
        let Some(s) = sink else { return };
        match t {
            Transition::Hold { .. } => {
                let why =
                    "hold: command stale (no fresh answer within the hold timeout); slave holds";
                s.event(t_s, "stale", why);
                s.event(t_s, "hold", "slave holds: stale command");
            }
            Transition::SafeStop { .. } => {
                s.event(t_s, "safe_stop", "safe stop: no command within the safe-stop timeout");
            }
            Transition::Fresh { resume: true, .. } => {
                let seq = self.arbiter.as_ref().and_then(Arbiter::last_seq).unwrap_or(0);
                s.event(t_s, "stale", &format!("fresh: command seq {seq} resumed the slave"));
            }
            Transition::Fresh { resume: false, .. } => {}
        }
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
            rejected_commands: self.arbiter.as_ref().map_or(0, |a| a.counters().dropped_total()),
            partner_transport_s: self.scene.partner_transport_s(),
        }
    }
}
