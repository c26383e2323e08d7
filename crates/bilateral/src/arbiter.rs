//! The command arbiter (DESIGN §1, §6): which policy command drives the slave, as one pure
//! state machine shared by the daemon (`daemon::rt_loop`) and the lock-step trial
//! (`sim_touch::stepper`), so both treat a late or silent policy alike.
//!
//! Inputs are explicit — the state frames published ([`Arbiter::note_state`]), the command
//! frames received ([`Arbiter::offer`]), the sample time of each control period
//! ([`Arbiter::decide`]) — and the outcome comes back as values: an accepted frame or its
//! [`Rejection`] (with the [`DropCounter`] it is counted in), and each period's
//! [`Decision`] with the [`Transition`] it made, if any. No clock, I/O or allocation; the
//! caller switches the controller's mode and writes events.
//!
//! Acceptance, in this order (the first failure decides the counter): `Command::validate`
//! (dims, NaN/Inf, ranges); the current episode; the (`seq`, `time_ns`) pair of one of the
//! last `seq_window` state frames; a `seq` newer than the last accepted command's. The
//! latest accepted command drives the slave while its age — from the time of the state it
//! answers, or from the start of the episode before any command — is within `hold_after_s`
//! (inclusive); then the slave holds; beyond `safe_stop_after_s` both devices safe-stop. A
//! fresh command resumes from either. A late command still in the window is accepted (and
//! counted so) although it may be too old to use. `docs/ipc-contract.md` is the contract.

use crate::{
    command::{Command, CommandError, ValidCommand},
    frames::CommandFrame,
    safety::{SafetyLimits, Staleness, StalenessAction},
};

/// Largest `seq_window`.
pub const MAX_SEQ_WINDOW: usize = 64;

/// Why a command frame was dropped.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Rejection {
    /// NaN/Inf, out of range or wrong dims.
    Invalid(CommandError),
    /// Wrong episode.
    Episode,
    /// `seq`/`time_ns` match none of the recent state frames.
    UnknownSeq,
    /// `seq` not newer than the last accepted command.
    OldSeq,
}

impl Rejection {
    /// Short name for events (`frame_dropped`).
    pub fn name(&self) -> &'static str {
        match self {
            Rejection::Invalid(CommandError::NonFinite { .. }) => "non-finite",
            Rejection::Invalid(CommandError::OutOfRange { .. }) => "out of range",
            Rejection::Invalid(CommandError::WrongDims(_)) => "wrong dims",
            Rejection::UnknownSeq => "unknown seq",
            Rejection::OldSeq => "old seq",
            Rejection::Episode => "wrong episode",
        }
    }

    /// The counter the frame is counted in.
    pub fn counter(&self) -> DropCounter {
        match self {
            Rejection::Invalid(_) => DropCounter::Invalid,
            Rejection::Episode => DropCounter::Episode,
            Rejection::UnknownSeq => DropCounter::UnknownSeq,
            Rejection::OldSeq => DropCounter::OldSeq,
        }
    }
}

/// The four drop counters, one per acceptance check.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DropCounter {
    /// `dropped_invalid`.
    Invalid,
    /// `dropped_episode`.
    Episode,
    /// `dropped_unknown_seq`.
    UnknownSeq,
    /// `dropped_old_seq`.
    OldSeq,
}

impl DropCounter {
    /// The counter's field name (in [`Counters`] and the daemon's `LoopStatus`).
    pub fn name(self) -> &'static str {
        match self {
            DropCounter::Invalid => "dropped_invalid",
            DropCounter::Episode => "dropped_episode",
            DropCounter::UnknownSeq => "dropped_unknown_seq",
            DropCounter::OldSeq => "dropped_old_seq",
        }
    }
}

/// What the arbiter counted (since it was made; episodes do not reset them).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Counters {
    /// Frames offered.
    pub received: u64,
    /// Frames accepted.
    pub accepted: u64,
    /// Accepted frames replaced by a newer one before any period used them.
    pub superseded: u64,
    /// Dropped by `Command::validate`.
    pub dropped_invalid: u64,
    /// Dropped: unknown seq/time.
    pub dropped_unknown_seq: u64,
    /// Dropped: not newer than the last accepted.
    pub dropped_old_seq: u64,
    /// Dropped: wrong episode.
    pub dropped_episode: u64,
    /// Transitions into hold (not the hold at the start of an episode).
    pub stale_holds: u64,
    /// Transitions into safe stop.
    pub stale_safe_stops: u64,
    /// Returns to a fresh command after hold or safe stop (not an episode's first).
    pub resumes: u64,
}

impl Counters {
    /// The sum of the four drop counters.
    pub fn dropped_total(&self) -> u64 {
        self.dropped_invalid
            + self.dropped_unknown_seq
            + self.dropped_old_seq
            + self.dropped_episode
    }

    /// The drop counter `which`.
    pub fn dropped(&self, which: DropCounter) -> u64 {
        match which {
            DropCounter::Invalid => self.dropped_invalid,
            DropCounter::Episode => self.dropped_episode,
            DropCounter::UnknownSeq => self.dropped_unknown_seq,
            DropCounter::OldSeq => self.dropped_old_seq,
        }
    }

    fn count_drop(&mut self, which: DropCounter) {
        match which {
            DropCounter::Invalid => self.dropped_invalid += 1,
            DropCounter::Episode => self.dropped_episode += 1,
            DropCounter::UnknownSeq => self.dropped_unknown_seq += 1,
            DropCounter::OldSeq => self.dropped_old_seq += 1,
        }
    }
}

/// An accepted frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Accepted {
    /// The previously accepted command was replaced before any period used it.
    pub superseded: bool,
}

/// A change of what drives the slave, made by [`Arbiter::decide`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Transition {
    /// No fresh command any more (the command went stale, or a late one arrived during a
    /// safe stop): the slave holds. Counted in `stale_holds`.
    Hold {
        /// The state before.
        from: StalenessAction,
    },
    /// Silence beyond `safe_stop_after_s`: both devices safe-stop. Counted in
    /// `stale_safe_stops`.
    SafeStop {
        /// The state before.
        from: StalenessAction,
    },
    /// A fresh command drives the slave.
    Fresh {
        /// The state before.
        from: StalenessAction,
        /// Not the episode's first fresh command (then counted in `resumes`).
        resume: bool,
    },
}

impl Transition {
    /// The state before.
    pub fn from(&self) -> StalenessAction {
        match *self {
            Transition::Hold { from } | Transition::SafeStop { from } => from,
            Transition::Fresh { from, .. } => from,
        }
    }

    /// The state after.
    pub fn to(&self) -> StalenessAction {
        match self {
            Transition::Hold { .. } => StalenessAction::Hold,
            Transition::SafeStop { .. } => StalenessAction::SafeStop,
            Transition::Fresh { .. } => StalenessAction::Fresh,
        }
    }

    /// The controller must leave safe stop (re-enter the autonomous mode).
    pub fn leaves_safe_stop(&self) -> bool {
        self.from() == StalenessAction::SafeStop && self.to() != StalenessAction::SafeStop
    }
}

/// What the slave does in one control period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Decision {
    /// Fresh (use `command`), hold, or safe stop.
    pub action: StalenessAction,
    /// The command to use: `Some` exactly when `action` is fresh.
    pub command: Option<ValidCommand>,
    /// The transition this period made, if any.
    pub transition: Option<Transition>,
}

#[derive(Debug, Clone, Copy)]
struct Latest {
    cmd: ValidCommand,
    seq: u64,
    state_time_ns: u64,
    used: bool,
}

/// The command arbiter (see the module docs).
#[derive(Debug, Clone)]
pub struct Arbiter {
    limits: SafetyLimits,
    staleness: Staleness,
    window: usize,
    recent: [(u64, u64); MAX_SEQ_WINDOW],
    recent_len: usize,
    recent_next: usize,
    episode: u32,
    episode_start_ns: u64,
    latest: Option<Latest>,
    state: Option<StalenessAction>,
    fresh_in_episode: bool,
    counters: Counters,
}

impl Arbiter {
    /// An arbiter for the given limits and staleness rule, accepting commands that answer
    /// one of the last `seq_window` (clamped to 1..=64) state frames. No episode runs yet.
    pub fn new(limits: SafetyLimits, staleness: Staleness, seq_window: usize) -> Self {
        Self {
            limits,
            staleness,
            window: seq_window.clamp(1, MAX_SEQ_WINDOW),
            recent: [(0, 0); MAX_SEQ_WINDOW],
            recent_len: 0,
            recent_next: 0,
            episode: 0,
            episode_start_ns: 0,
            latest: None,
            state: None,
            fresh_in_episode: false,
            counters: Counters::default(),
        }
    }

    /// Counters so far.
    pub fn counters(&self) -> &Counters {
        &self.counters
    }

    /// The current episode (0 before the first).
    pub fn episode(&self) -> u32 {
        self.episode
    }

    /// `seq` of the last accepted command (kept after an episode ends, forgotten when the
    /// next one begins).
    pub fn last_seq(&self) -> Option<u64> {
        self.latest.map(|a| a.seq)
    }

    /// The state of the running episode; `None` when none runs.
    pub fn state(&self) -> Option<StalenessAction> {
        self.state
    }

    /// Begins the next episode (number + 1) at `now_ns`.
    pub fn new_episode(&mut self, now_ns: u64) {
        self.begin_episode(self.episode.wrapping_add(1), now_ns);
    }

    /// Begins episode `episode` at `now_ns`: forgets the command and starts in hold. The
    /// window of recent states is kept.
    pub fn begin_episode(&mut self, episode: u32, now_ns: u64) {
        self.episode = episode;
        self.episode_start_ns = now_ns;
        self.latest = None;
        self.state = Some(StalenessAction::Hold);
        self.fresh_in_episode = false;
    }

    /// Ends the episode (the operator left the autonomous mode): no state until the next
    /// begins. The episode number and the last command's `seq` stay readable.
    pub fn end_episode(&mut self) {
        self.state = None;
    }

    /// Notes a published state frame (a command may answer it).
    pub fn note_state(&mut self, seq: u64, time_ns: u64) {
        self.recent[self.recent_next] = (seq, time_ns);
        self.recent_next = (self.recent_next + 1) % self.window;
        self.recent_len = (self.recent_len + 1).min(self.window);
    }

    /// Checks one received frame; an accepted one becomes the latest command.
    pub fn offer(&mut self, frame: &CommandFrame) -> Result<Accepted, Rejection> {
        self.counters.received += 1;
        match self.check(frame) {
            Ok((cmd, state_time_ns)) => {
                let superseded = self.latest.is_some_and(|prev| !prev.used);
                if superseded {
                    self.counters.superseded += 1;
                }
                self.latest = Some(Latest { cmd, seq: frame.seq, state_time_ns, used: false });
                self.counters.accepted += 1;
                Ok(Accepted { superseded })
            }
            Err(r) => {
                self.counters.count_drop(r.counter());
                Err(r)
            }
        }
    }

    fn check(&self, frame: &CommandFrame) -> Result<(ValidCommand, u64), Rejection> {
        let cmd = Command::from_frame(frame).validate(&self.limits).map_err(Rejection::Invalid)?;
        if frame.episode != self.episode {
            return Err(Rejection::Episode);
        }
        let t = self.recent[..self.recent_len]
            .iter()
            .find(|(s, t)| *s == frame.seq && *t == frame.time_ns)
            .map(|(_, t)| *t)
            .ok_or(Rejection::UnknownSeq)?;
        if self.latest.is_some_and(|a| frame.seq <= a.seq) {
            return Err(Rejection::OldSeq);
        }
        Ok((cmd, t))
    }

    /// What the slave does in the control period at `now_ns`, and the transition into it.
    /// Outside an episode: hold, no command, no transition.
    pub fn decide(&mut self, now_ns: u64) -> Decision {
        let Some(prev) = self.state else {
            return Decision { action: StalenessAction::Hold, command: None, transition: None };
        };
        let since_ns = self.latest.map_or(self.episode_start_ns, |a| a.state_time_ns);
        // Divide (not multiply by 1e-9): an age of exactly 60 ms must compare equal to 0.060.
        let age_s = now_ns.saturating_sub(since_ns) as f64 / 1e9;
        let action = match (self.latest, self.staleness.action(age_s)) {
            // Before the first command of an episode the slave holds, then safe-stops.
            (None, StalenessAction::Fresh) => StalenessAction::Hold,
            (_, a) => a,
        };
        let transition = (action != prev).then(|| self.enter(prev, action));
        let command = match (action, &mut self.latest) {
            (StalenessAction::Fresh, Some(a)) => {
                a.used = true;
                Some(a.cmd)
            }
            _ => None,
        };
        Decision { action, command, transition }
    }

    fn enter(&mut self, from: StalenessAction, to: StalenessAction) -> Transition {
        self.state = Some(to);
        match to {
            StalenessAction::Hold => {
                self.counters.stale_holds += 1;
                Transition::Hold { from }
            }
            StalenessAction::SafeStop => {
                self.counters.stale_safe_stops += 1;
                Transition::SafeStop { from }
            }
            StalenessAction::Fresh => {
                let resume = self.fresh_in_episode;
                if resume {
                    self.counters.resumes += 1;
                }
                self.fresh_in_episode = true;
                Transition::Fresh { from, resume }
            }
        }
    }
}
