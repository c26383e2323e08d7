//! One control system (DESIGN §1, issue 16): the daemon's loop and the lock-step trial use the
//! same `bilateral::Arbiter`, so the same late and silent policy makes both hold and
//! safe-stop in the same periods. One script of answers (on time, invalid, late, silent, late
//! during a safe stop, on time again, silent) runs through `RtLoop` with its simulated backend
//! on the fake clock and through `sim_touch::Trial`; what drove the slave in every 1 ms
//! period (the controller's command source), the transition events, the state frames' mode
//! and `STALE_COMMAND` bit and the arbiter's counters must be equal — and what the contract
//! (`docs/ipc-contract.md`) says they are. No wall time.

#[path = "common/rig.rs"]
mod rig;

use std::cell::RefCell;
use std::rc::Rc;
use std::sync::atomic::AtomicBool;

use bilateral::{CommandFrame, ControllerConfig, Flags, Method, StateFrame};
use daemon::clock::FakeClock;
use daemon::config::ModeName;
use ipc::PolicyIo;
use recorder::{EventKind, Recorder, RecorderConfig, RunMetadata, read_file};
use sim_touch::{DriveSpec, PolicyTiming, Sample, Scenario, Trial, TrialSink};

const MS: u64 = 1_000_000;
/// Periods run on both paths (3 s).
const PERIODS: u64 = 3000;

/// How the policy answers state frame `n` (0-based, one every 20 ms).
#[derive(Debug, Clone, Copy)]
enum Answer {
    /// A valid command arriving this many ms after the state.
    After(u64),
    /// A command with a NaN, arriving this many ms after the state.
    Invalid(u64),
    /// No answer.
    Never,
}

fn script(n: u64) -> Answer {
    match n {
        5 => Answer::Invalid(20),
        0..10 => Answer::After(20),   // on time
        10..15 => Answer::After(70),  // late: accepted, too old to use
        15..80 => Answer::Never,      // silent
        80..85 => Answer::After(100), // late during the safe stop
        85..95 => Answer::After(5),   // on time again (overtakes 81..84: old seq)
        _ => Answer::Never,           // silent to the end
    }
}

/// The command answering `state`: hold the slave where it is.
fn command(state: &StateFrame, invalid: bool) -> CommandFrame {
    let mut cmd = [0.0; 9];
    cmd[..3].copy_from_slice(&state.slave[..3]);
    if invalid {
        cmd[4] = f64::NAN;
    }
    CommandFrame { seq: state.seq, time_ns: state.time_ns, episode: state.episode, dims: 9, cmd }
}

/// `script` as the daemon's client: answers arrive at their time on the rig's fake clock.
struct LateClient {
    clock: FakeClock,
    n: u64,
    due: Vec<(u64, CommandFrame)>,
    published: Rc<RefCell<Vec<StateFrame>>>,
}

impl PolicyIo for LateClient {
    fn publish_state(&mut self, frame: &StateFrame) -> bool {
        self.published.borrow_mut().push(*frame);
        let (ms, invalid) = match script(self.n) {
            Answer::After(ms) => (ms, false),
            Answer::Invalid(ms) => (ms, true),
            Answer::Never => (0, false),
        };
        if ms > 0 {
            let at = frame.time_ns + ms * MS;
            let i = self.due.partition_point(|(d, _)| *d <= at);
            self.due.insert(i, (at, command(frame, invalid)));
        }
        self.n += 1;
        true
    }

    fn receive_command(&mut self) -> Option<CommandFrame> {
        let now = self.clock.get_ns();
        (self.due.first().is_some_and(|(d, _)| *d <= now)).then(|| self.due.remove(0).1)
    }
}

/// What both paths are compared on.
#[derive(Debug, PartialEq)]
struct Trace {
    /// (first period, command source) of each run of equal sources.
    runs: Vec<(u64, &'static str)>,
    /// (period, kind) of the stale / hold / safe-stop events.
    events: Vec<(u64, &'static str)>,
    /// (mode, STALE_COMMAND set) of each state frame.
    frames: Vec<(u32, bool)>,
    /// received, accepted, superseded, invalid, episode, unknown seq, old seq.
    commands: [u64; 7],
    /// stale holds, safe stops, resumes.
    transitions: [u64; 3],
}

fn runs(sources: impl IntoIterator<Item = (u64, &'static str)>) -> Vec<(u64, &'static str)> {
    let mut out: Vec<(u64, &'static str)> = Vec::new();
    for (k, s) in sources {
        if out.last().is_none_or(|(_, last)| *last != s) {
            out.push((k, s));
        }
    }
    out
}

fn transition_event(kind: EventKind) -> bool {
    matches!(kind, EventKind::Stale | EventKind::Hold | EventKind::SafeStop)
}

fn frames(published: &[StateFrame]) -> Vec<(u32, bool)> {
    published.iter().map(|f| (f.mode, f.flags & Flags::STALE_COMMAND != 0)).collect()
}

fn daemon_path() -> Trace {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("late.mcap");
    let config = RecorderConfig { queue_capacity: 1 << 16, ..RecorderConfig::default() };
    let (recorder, sink) = Recorder::start(&path, config, RunMetadata::default()).unwrap();
    let published = Rc::new(RefCell::new(Vec::new()));
    let client = |clock: &FakeClock| {
        let io = LateClient {
            clock: clock.clone(),
            n: 0,
            due: Vec::new(),
            published: Rc::clone(&published),
        };
        Some(Box::new(io) as Box<dyn PolicyIo>)
    };
    let mode = ModeName::Autonomous;
    let mut r = rig::rig_on_clock(mode, [0.0; 3], Some(sink), None, client, |_| (), |b| b);
    let s = r.rt.run(&mut r.clock, &AtomicBool::new(false), Some(PERIODS)).status;
    assert_eq!(s.record_dropped, 0, "every period recorded");
    drop(r.rt.take_sink());
    recorder.finish().unwrap();
    let rec = read_file(&path).unwrap();
    let published = published.borrow();
    let t0 = published[0].time_ns;
    let k = |t_ns: u64| (t_ns - t0) / MS;
    Trace {
        runs: runs(rec.commands.iter().map(|c| (k(c.t_ns), c.source.name()))),
        events: rec
            .events
            .iter()
            .filter(|e| transition_event(e.kind))
            .map(|e| (k(e.t_ns), e.kind.as_str()))
            .collect(),
        frames: frames(&published),
        commands: [
            s.commands_received,
            s.commands_accepted,
            s.commands_superseded,
            s.dropped_invalid,
            s.dropped_episode,
            s.dropped_unknown_seq,
            s.dropped_old_seq,
        ],
        transitions: [s.stale_holds, s.stale_safe_stops, s.resumes],
    }
}

/// The trial's samples and events.
#[derive(Default)]
struct Collect {
    sources: Vec<(u64, &'static str)>,
    events: Vec<(u64, &'static str)>,
}

fn period(t_s: f64) -> u64 {
    (t_s * 1e3).round() as u64
}

impl TrialSink for Collect {
    fn sample(&mut self, sample: &Sample<'_>) {
        self.sources.push((period(sample.t_s), sample.step.applied.source.name()));
    }

    fn event(&mut self, t_s: f64, kind: &str, _detail: &str) {
        let kind = match kind {
            "stale" => EventKind::Stale,
            "hold" => EventKind::Hold,
            "safe_stop" => EventKind::SafeStop,
            _ => return,
        };
        self.events.push((period(t_s), kind.as_str()));
    }
}

fn trial_path() -> Trace {
    let scenario = Scenario::from_toml(
        "name = \"pasta\"\nduration_s = 3.0\n[food]\nname = \"pasta\"\n",
        "test",
    )
    .expect("valid scenario");
    let drive = DriveSpec::Autonomous { method: Method::Sm4ch, timing: PolicyTiming::default() };
    let mut trial = Trial::new(&scenario, drive, 1, &ControllerConfig::default()).unwrap();
    let mut sink = Collect::default();
    let mut published = Vec::new();
    while let Some(frame) = trial.advance(Some(&mut sink)) {
        published.push(frame);
        match script(frame.seq) {
            Answer::After(ms) => trial.answer_late(command(&frame, false), ms as f64 * 1e-3),
            Answer::Invalid(ms) => trial.answer_late(command(&frame, true), ms as f64 * 1e-3),
            Answer::Never => {}
        }
    }
    assert_eq!(trial.periods_run(), PERIODS);
    let c = *trial.arbiter().expect("a policy drive has an arbiter").counters();
    let summary = trial.finish(None);
    assert_eq!(summary.rejected_commands, c.dropped_total());
    Trace {
        runs: runs(sink.sources),
        events: sink.events,
        frames: frames(&published),
        commands: [
            c.received,
            c.accepted,
            c.superseded,
            c.dropped_invalid,
            c.dropped_episode,
            c.dropped_unknown_seq,
            c.dropped_old_seq,
        ],
        transitions: [c.stale_holds, c.stale_safe_stops, c.resumes],
    }
}

#[test]
fn a_late_and_silent_policy_holds_and_safe_stops_alike_in_the_daemon_and_the_trial() {
    let daemon = daemon_path();
    let trial = trial_path();
    assert_eq!(daemon, trial, "the daemon and the lock-step trial disagree");
    // And both do what the contract says (hold beyond 60 ms, safe stop beyond 1 s).
    let expected_runs = [
        (0, "hold"),         // no command yet this episode
        (20, "policy"),      // frame 0's answer, 20 ms old
        (241, "hold"),       // frame 9's answer (180 ms) is 61 ms old; 10..14 arrive 70 ms old
        (1281, "safe_stop"), // frame 14's answer (280 ms) is 1001 ms old
        (1700, "hold"),      // frame 80's answer: accepted 100 ms old, during the safe stop
        (1705, "policy"),    // frame 85's answer, 5 ms old: resumes
        (1941, "hold"),      // frame 94's answer (1880 ms) is 61 ms old
        (2881, "safe_stop"), // and 1001 ms old
    ];
    assert_eq!(trial.runs, expected_runs);
    let kinds: Vec<&str> = trial.events.iter().map(|(_, k)| *k).collect();
    assert_eq!(
        kinds,
        ["stale", "hold", "safe_stop", "stale", "hold", "stale", "stale", "hold", "safe_stop"]
    );
    assert_eq!(trial.frames.len(), 150);
    assert_eq!(trial.frames[0], (3, true), "an episode starts stale");
    assert_eq!(trial.frames[65], (4, true), "1300 ms: safe stop");
    assert_eq!(trial.frames[86], (3, false), "1720 ms: fresh");
    // 30 answers: 1 invalid, 4 overtaken (old seq); 6 accepted ones were never used.
    assert_eq!(trial.commands, [30, 25, 6, 1, 0, 0, 4]);
    assert_eq!(trial.transitions, [3, 2, 1]);
}
