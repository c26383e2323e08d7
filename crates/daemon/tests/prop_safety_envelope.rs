//! The safety envelope as a property (issue 8): the real loop (`RtLoop`, `Arbiter`,
//! controller, simulated devices) on a fake clock, driven by a random policy script — per
//! state frame a good answer (any pose in and near the joint range, velocities and torques up
//! to their bounds), a bad one (NaN, ±Inf, huge, wrong dims, unknown seq, stale time, wrong
//! episode, an old seq), a late answer to an earlier state, or silence (up to 1.6 s). For
//! every period of every script:
//!
//! - the torque sent to each motor is finite and never exceeds the saturation limit;
//! - the slave stays inside its joint range, within the give of the mechanical end stops
//!   (stated below; the simulated devices are the experiment's realistic ones);
//! - staleness is exact: each state frame carries `STALE_COMMAND` exactly when the last
//!   accepted command answers a state older than the hold timeout (60 ms), and the controller
//!   is in safe stop exactly when that age exceeds the safe-stop timeout (1 s) — so a stale
//!   command always leads to hold within the timeout, and only a stale one does;
//! - no bad frame is ever accepted (the gate's counters match the script's).
//!
//! Fixed seed and case count (`BILATE_FUZZ_CASES` overrides the count), no persistence files.

#[path = "common/rig.rs"]
mod rig;

use std::cell::{Cell, RefCell};
use std::collections::VecDeque;
use std::rc::Rc;
use std::sync::atomic::AtomicBool;
use std::sync::{Arc, Mutex};

use bilateral::{CommandFrame, Flags, SafetyLimits, StateFrame};
use daemon::backend::DeviceBackend;
use daemon::config::ModeName;
use dynamics::{JointLimits, Vector3};
use ipc::PolicyIo;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed, TestRunner};

/// Case count in CI; `BILATE_FUZZ_CASES` overrides it.
const CASES: u32 = 64;
const MS: u64 = 1_000_000;
const HOLD_AFTER_NS: u64 = 60 * MS;
const SAFE_STOP_AFTER_NS: u64 = 1000 * MS;
/// `bilateral::Mode::SafeStop.code()`.
const SAFE_STOP_MODE: u32 = 4;
/// How far past a joint limit the slave may get [rad]. Commands are clamped into the joint
/// range, but a legal velocity command (up to 20 rad/s) can carry the joint past it; the
/// mechanical end stops (simulated as 20 N m/rad springs with 0.2 N m s damping) stop it:
/// 0.13 rad in the worst of the 64 CI scripts, 0.18 rad in the worst of 2000 (`make fuzz`;
/// the figure is printed). An empirical bound, not a derived one. Without end stops (the
/// ideal plant) nothing in software keeps the slave in range: see RELIABILITY.md.
const END_STOP_GIVE_RAD: f64 = 0.3;

fn config() -> Config {
    let env = std::env::var("BILATE_FUZZ_CASES").ok().and_then(|v| v.parse().ok());
    let cases = env.unwrap_or(CASES);
    Config { cases, rng_seed: RngSeed::Fixed(9), failure_persistence: None, ..Config::default() }
}

#[derive(Debug, Clone, Copy)]
enum Bad {
    NaN(usize),
    Inf(usize),
    Huge(usize),
    Dims(u32),
    UnknownSeq,
    StaleTime,
    Episode,
}

/// What the script does with one state frame.
#[derive(Debug, Clone)]
enum Answer {
    Good([f64; 9]),
    Bad(Bad),
    /// Answer the state `k` frames back (accepted if still in the gate's window of 8 and
    /// newer than the last accepted one).
    Late(usize, [f64; 9]),
    /// No answer to this and the next `n - 1` states.
    Silent(usize),
}

fn good_cmd() -> impl Strategy<Value = [f64; 9]> {
    // Angles up to 0.15 rad beyond the joint range (clamped by the gate), velocities and
    // torques up to their bounds (20 rad/s, 1 N m).
    (
        (-1.13..1.13f64, -0.15..1.9f64, -0.9..3.1f64),
        proptest::array::uniform3(-20.0..20.0f64),
        proptest::array::uniform3(-1.0..1.0f64),
    )
        .prop_map(|((a, b, c), v, t)| {
            // Keep θ3 − θ2 (against the clamped θ2) within 0.15 rad of its range, so the
            // command is accepted (the gate's margin is 0.2 rad).
            let bc = b.clamp(0.0, 1.75);
            let c = c.clamp(bc - 0.81 - 0.15, bc + 1.25 + 0.15);
            [a, b, c, v[0], v[1], v[2], t[0], t[1], t[2]]
        })
}

fn answer() -> impl Strategy<Value = Answer> {
    let bad = prop_oneof![
        (0usize..9).prop_map(Bad::NaN),
        (0usize..9).prop_map(Bad::Inf),
        (0usize..9).prop_map(Bad::Huge),
        prop_oneof![Just(0u32), Just(7), Just(u32::MAX)].prop_map(Bad::Dims),
        Just(Bad::UnknownSeq),
        Just(Bad::StaleTime),
        Just(Bad::Episode),
    ];
    prop_oneof![
        10 => good_cmd().prop_map(Answer::Good),
        4 => bad.prop_map(Answer::Bad),
        2 => (1usize..12, good_cmd()).prop_map(|(k, c)| Answer::Late(k, c)),
        3 => prop_oneof![1usize..5, 5usize..80].prop_map(Answer::Silent),
    ]
}

/// The script's view of the run, shared with the test.
#[derive(Default)]
struct Log {
    states: Vec<StateFrame>,
    /// Frames sent that the gate must refuse.
    sent_bad: u64,
    /// Frames sent that the gate must accept.
    sent_accepted: u64,
    /// Time of the state answered by the last command the gate must have accepted, as of
    /// each published state (before the answer to it).
    last_accepted_state_ns: Vec<Option<u64>>,
}

struct ScriptIo {
    script: VecDeque<Answer>,
    silent_left: usize,
    queue: VecDeque<CommandFrame>,
    log: Rc<RefCell<Log>>,
    last_accepted_seq: Option<u64>,
    last_accepted_ns: Option<u64>,
}

impl ScriptIo {
    fn frame(state: &StateFrame, cmd: [f64; 9]) -> CommandFrame {
        CommandFrame {
            seq: state.seq,
            time_ns: state.time_ns,
            episode: state.episode,
            dims: 9,
            cmd,
        }
    }
}

impl PolicyIo for ScriptIo {
    fn publish_state(&mut self, state: &StateFrame) -> bool {
        let log_rc = Rc::clone(&self.log);
        let mut log = log_rc.borrow_mut();
        log.states.push(*state);
        log.last_accepted_state_ns.push(self.last_accepted_ns);
        if self.silent_left > 0 {
            self.silent_left -= 1;
            return true;
        }
        let Some(answer) = self.script.pop_front() else { return true };
        let accept = |io: &mut Self, log: &mut Log, f: CommandFrame| {
            io.last_accepted_seq = Some(f.seq);
            io.last_accepted_ns = Some(f.time_ns);
            log.sent_accepted += 1;
            io.queue.push_back(f);
        };
        match answer {
            Answer::Good(cmd) => accept(self, &mut log, Self::frame(state, cmd)),
            Answer::Late(k, cmd) => {
                let n = log.states.len();
                if k < n {
                    let earlier = log.states[n - 1 - k];
                    let f = Self::frame(&earlier, cmd);
                    // The gate remembers the last 8 states and wants a newer seq.
                    let in_window = k < 8;
                    let newer = self.last_accepted_seq.is_none_or(|s| f.seq > s);
                    if in_window && newer && earlier.episode == state.episode {
                        accept(self, &mut log, f);
                    } else {
                        log.sent_bad += 1;
                        self.queue.push_back(f);
                    }
                }
            }
            Answer::Bad(kind) => {
                let mut f = Self::frame(state, [0.1, 0.6, 0.3, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
                match kind {
                    Bad::NaN(i) => f.cmd[i] = f64::NAN,
                    Bad::Inf(i) => {
                        f.cmd[i] = if i % 2 == 0 { f64::INFINITY } else { -f64::INFINITY }
                    }
                    Bad::Huge(i) => f.cmd[i] = 1e300,
                    Bad::Dims(d) => f.dims = d,
                    Bad::UnknownSeq => f.seq += 1_000,
                    Bad::StaleTime => f.time_ns -= 1,
                    Bad::Episode => f.episode += 1,
                }
                log.sent_bad += 1;
                self.queue.push_back(f);
            }
            Answer::Silent(n) => self.silent_left = n - 1,
        }
        true
    }

    fn receive_command(&mut self) -> Option<CommandFrame> {
        self.queue.pop_front()
    }
}

/// Wraps the simulated devices and checks every torque and every slave reading.
struct Probe {
    inner: Box<dyn DeviceBackend>,
    limits: SafetyLimits,
    joints: JointLimits,
    /// (largest motor torque [N m], largest joint-limit excess [rad]) so far.
    worst: Arc<Mutex<(f64, f64)>>,
    violation: Arc<Mutex<Option<String>>>,
}

impl DeviceBackend for Probe {
    fn measure(&mut self) -> (Vector3<f64>, Vector3<f64>) {
        let (m, s) = self.inner.measure();
        let v = self.joints.violation(&s).amax();
        let mut worst = self.worst.lock().unwrap();
        worst.1 = worst.1.max(v);
        let mut violation = self.violation.lock().unwrap();
        if v > END_STOP_GIVE_RAD && violation.is_none() {
            *violation = Some(format!("slave {s:?} is {v} rad past a limit"));
        }
        (m, s)
    }
    fn apply(&mut self, tau_m: &Vector3<f64>, tau_s: &Vector3<f64>, period_s: f64) {
        for tau in [tau_m, tau_s] {
            let mut worst = self.worst.lock().unwrap();
            worst.0 = worst.0.max(tau.amax());
            let ok = tau.iter().all(|t| t.is_finite()) && tau.amax() <= self.limits.tau_max_n_m;
            let mut violation = self.violation.lock().unwrap();
            if !ok && violation.is_none() {
                *violation = Some(format!("motor torque {tau:?}"));
            }
        }
        self.inner.apply(tau_m, tau_s, period_s);
    }
    fn world(&mut self, t_ns: u64, out: &mut recorder::WorldSample) -> bool {
        self.inner.world(t_ns, out)
    }
    fn set_mode(&mut self, mode: bilateral::Mode) {
        self.inner.set_mode(mode)
    }
    fn name(&self) -> &'static str {
        "probe"
    }
}

fn run_script(script: Vec<Answer>, worst: &Arc<Mutex<(f64, f64)>>) -> Result<(), TestCaseError> {
    let log = Rc::new(RefCell::new(Log::default()));
    let states: usize = script.iter().map(|a| if let Answer::Silent(n) = a { *n } else { 1 }).sum();
    let io = ScriptIo {
        script: script.into(),
        silent_left: 0,
        queue: VecDeque::new(),
        log: Rc::clone(&log),
        last_accepted_seq: None,
        last_accepted_ns: None,
    };
    let violation = Arc::new(Mutex::new(None));
    let probe_violation = Arc::clone(&violation);
    let probe_worst = Arc::clone(worst);
    let mut r = rig::rig_with_backend(
        ModeName::Autonomous,
        [0.0; 3],
        None,
        None,
        Some(Box::new(io)),
        // The devices as the experiment simulates them: friction, parameter error, encoder
        // quantisation, motor saturation and mechanical end stops.
        |config| config.backend.sim.plant = dynamics::PlantOptions::realistic(),
        move |inner| {
            Box::new(Probe {
                inner,
                limits: SafetyLimits::default(),
                joints: JointLimits::TOUCH,
                worst: probe_worst,
                violation: probe_violation,
            })
        },
    );
    // One state per 20 periods, plus a second of silence at the end.
    let iterations = (states as u64 + 50) * 20;
    let out = r.rt.run(&mut r.clock, &AtomicBool::new(false), Some(iterations));
    if let Some(v) = violation.lock().unwrap().as_ref() {
        return Err(TestCaseError::fail(v.clone()));
    }
    let log = log.borrow();
    let episode_start = log.states[0].time_ns;
    for (i, state) in log.states.iter().enumerate() {
        let since = log.last_accepted_state_ns[i].unwrap_or(episode_start);
        let age = state.time_ns - since;
        let stale = log.last_accepted_state_ns[i].is_none() || age > HOLD_AFTER_NS;
        let flagged = state.flags & Flags::STALE_COMMAND != 0;
        prop_assert_eq!(flagged, stale, "state {} (age {} ms)", state.seq, age / MS);
        let safe_stop = age > SAFE_STOP_AFTER_NS;
        prop_assert_eq!(state.mode == SAFE_STOP_MODE, safe_stop, "state {} mode", state.seq);
    }
    let s = out.status;
    prop_assert_eq!(s.commands_accepted, log.sent_accepted, "{:?}", s);
    prop_assert_eq!(s.dropped_total(), log.sent_bad, "{:?}", s);
    Ok(())
}

#[test]
fn random_command_sequences_stay_in_the_envelope() {
    let mut runner = TestRunner::new(config());
    let worst = Arc::new(Mutex::new((0.0f64, 0.0f64)));
    let periods = Cell::new(0u64);
    let result = runner.run(&proptest::collection::vec(answer(), 10..90), |script| {
        let states: usize =
            script.iter().map(|a| if let Answer::Silent(n) = a { *n } else { 1 }).sum();
        periods.set(periods.get() + (states as u64 + 50) * 20);
        run_script(script, &worst)
    });
    let (tau, give) = *worst.lock().unwrap();
    eprintln!(
        "prop_safety_envelope: {} periods; largest motor torque {tau:.4} N m (limit {}), largest joint-limit excess {give:.4} rad",
        periods.get(),
        SafetyLimits::default().tau_max_n_m
    );
    if let Err(e) = result {
        panic!("{e}");
    }
}
