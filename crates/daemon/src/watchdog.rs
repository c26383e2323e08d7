//! The command gate and staleness watchdog (DESIGN §6). Every received command frame is
//! checked: `Command::validate` (dims, NaN/Inf, ranges), its `seq`/`time_ns` must be one of
//! the last `seq_window` state frames, newer than the last accepted command, of the current
//! episode. Rejected frames are dropped and counted, never applied. The latest accepted
//! command drives the slave while its age — measured from the time of the state it
//! answers (or from the start of the episode, before any command) — is within
//! `hold_after_s`; then the slave holds; beyond `safe_stop_after_s` both devices safe-stop.
//! A fresh command resumes from either.

use bilateral::{
    Command, CommandError, CommandFrame, SafetyLimits, Staleness, StalenessAction, ValidCommand,
};

/// Why a frame was dropped.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Rejection {
    /// NaN/Inf, out of range or wrong dims.
    Invalid(CommandError),
    /// `seq`/`time_ns` match none of the recent state frames.
    UnknownSeq,
    /// `seq` not newer than the last accepted command.
    OldSeq,
    /// Wrong episode.
    Episode,
}

impl Rejection {
    /// Short name for events.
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
}

/// Counters of the gate.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct GateCounters {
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
}

/// Largest `seq_window`.
pub const MAX_SEQ_WINDOW: usize = 64;

#[derive(Debug, Clone, Copy)]
struct Accepted {
    cmd: ValidCommand,
    seq: u64,
    state_time_ns: u64,
    used: bool,
}

/// Gate + staleness rule.
#[derive(Debug, Clone)]
pub struct CommandGate {
    limits: SafetyLimits,
    staleness: Staleness,
    window: usize,
    recent: [(u64, u64); MAX_SEQ_WINDOW],
    recent_len: usize,
    recent_next: usize,
    episode: u32,
    episode_start_ns: u64,
    latest: Option<Accepted>,
    counters: GateCounters,
}

impl CommandGate {
    /// A gate for the given limits and staleness rule, accepting commands that answer one
    /// of the last `seq_window` (1..=64) state frames.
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
            counters: GateCounters::default(),
        }
    }

    /// Counters so far.
    pub fn counters(&self) -> &GateCounters {
        &self.counters
    }

    /// The current episode.
    pub fn episode(&self) -> u32 {
        self.episode
    }

    /// `seq` of the last accepted command.
    pub fn last_seq(&self) -> Option<u64> {
        self.latest.map(|a| a.seq)
    }

    /// Starts a new episode at `now_ns`: forgets the current command.
    pub fn new_episode(&mut self, now_ns: u64) {
        self.episode = self.episode.wrapping_add(1);
        self.episode_start_ns = now_ns;
        self.latest = None;
    }

    /// Notes a published state frame (a command may answer it).
    pub fn note_state(&mut self, seq: u64, time_ns: u64) {
        self.recent[self.recent_next] = (seq, time_ns);
        self.recent_next = (self.recent_next + 1) % self.window;
        self.recent_len = (self.recent_len + 1).min(self.window);
    }

    fn state_time(&self, seq: u64, time_ns: u64) -> Option<u64> {
        self.recent[..self.recent_len]
            .iter()
            .find(|(s, t)| *s == seq && *t == time_ns)
            .map(|(_, t)| *t)
    }

    /// Checks one received frame; accepted ones become the latest command.
    pub fn offer(&mut self, frame: &CommandFrame) -> Result<(), Rejection> {
        self.counters.received += 1;
        let verdict = self.check(frame);
        match verdict {
            Ok((cmd, state_time_ns)) => {
                if let Some(prev) = &self.latest {
                    if !prev.used {
                        self.counters.superseded += 1;
                    }
                }
                self.latest = Some(Accepted { cmd, seq: frame.seq, state_time_ns, used: false });
                self.counters.accepted += 1;
                Ok(())
            }
            Err(r) => {
                match r {
                    Rejection::Invalid(_) => self.counters.dropped_invalid += 1,
                    Rejection::UnknownSeq => self.counters.dropped_unknown_seq += 1,
                    Rejection::OldSeq => self.counters.dropped_old_seq += 1,
                    Rejection::Episode => self.counters.dropped_episode += 1,
                }
                Err(r)
            }
        }
    }

    fn check(&self, frame: &CommandFrame) -> Result<(ValidCommand, u64), Rejection> {
        let cmd = Command::from_frame(frame).validate(&self.limits).map_err(Rejection::Invalid)?;
        if frame.episode != self.episode {
            return Err(Rejection::Episode);
        }
        let t = self.state_time(frame.seq, frame.time_ns).ok_or(Rejection::UnknownSeq)?;
        if self.latest.is_some_and(|a| frame.seq <= a.seq) {
            return Err(Rejection::OldSeq);
        }
        Ok((cmd, t))
    }

    /// What the slave does at `now_ns`, with the command to use when fresh.
    pub fn action(&mut self, now_ns: u64) -> (StalenessAction, Option<ValidCommand>) {
        let since_ns = self.latest.map_or(self.episode_start_ns, |a| a.state_time_ns);
        // Divide (not multiply by 1e-9): an age of exactly 60 ms must compare equal to 0.060.
        let age_s = now_ns.saturating_sub(since_ns) as f64 / 1e9;
        let action = match self.latest {
            Some(_) => self.staleness.action(age_s),
            // Before the first command of an episode the slave holds, then safe-stops.
            None => match self.staleness.action(age_s) {
                StalenessAction::SafeStop => StalenessAction::SafeStop,
                _ => StalenessAction::Hold,
            },
        };
        match (action, &mut self.latest) {
            (StalenessAction::Fresh, Some(a)) => {
                a.used = true;
                (action, Some(a.cmd))
            }
            _ => (action, None),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    fn gate() -> CommandGate {
        let mut g = CommandGate::new(
            SafetyLimits::default(),
            Staleness { hold_after_s: 0.060, safe_stop_after_s: 1.0 },
            4,
        );
        g.new_episode(0);
        g
    }

    fn frame(seq: u64, time_ns: u64, episode: u32) -> CommandFrame {
        let mut cmd = [0.0; 9];
        cmd[..3].copy_from_slice(&[0.1, 0.6, 0.3]);
        CommandFrame { seq, time_ns, episode, dims: 9, cmd }
    }

    #[test]
    fn a_fresh_answer_is_used_then_goes_stale_then_safe_stops() {
        let mut g = gate();
        assert_eq!(g.action(10 * MS).0, StalenessAction::Hold, "no command yet: hold");
        g.note_state(1, 20 * MS);
        g.offer(&frame(1, 20 * MS, 1)).unwrap();
        let (a, c) = g.action(21 * MS);
        assert_eq!(a, StalenessAction::Fresh);
        assert_eq!(c.unwrap().theta()[1], 0.6);
        assert_eq!(g.action(80 * MS).0, StalenessAction::Fresh, "exactly 60 ms old: still fresh");
        assert_eq!(g.action(81 * MS).0, StalenessAction::Hold);
        assert_eq!(g.action(1021 * MS).0, StalenessAction::SafeStop);
        // A new answer resumes.
        g.note_state(2, 1040 * MS);
        g.offer(&frame(2, 1040 * MS, 1)).unwrap();
        assert_eq!(g.action(1041 * MS).0, StalenessAction::Fresh);
    }

    #[test]
    fn bad_frames_are_dropped_counted_and_never_used() {
        let mut g = gate();
        g.note_state(1, 20 * MS);
        let mut nan = frame(1, 20 * MS, 1);
        nan.cmd[4] = f64::NAN;
        let mut far = frame(1, 20 * MS, 1);
        far.cmd[0] = 3.0;
        let mut dims = frame(1, 20 * MS, 1);
        dims.dims = 7;
        for f in [nan, far, dims] {
            assert!(matches!(g.offer(&f), Err(Rejection::Invalid(_))));
        }
        assert_eq!(g.offer(&frame(9, 20 * MS, 1)), Err(Rejection::UnknownSeq));
        assert_eq!(g.offer(&frame(1, 21 * MS, 1)), Err(Rejection::UnknownSeq), "time must match");
        assert_eq!(g.offer(&frame(1, 20 * MS, 0)), Err(Rejection::Episode));
        assert_eq!(g.action(21 * MS), (StalenessAction::Hold, None));
        g.offer(&frame(1, 20 * MS, 1)).unwrap();
        assert_eq!(g.offer(&frame(1, 20 * MS, 1)), Err(Rejection::OldSeq));
        let c = *g.counters();
        assert_eq!((c.received, c.accepted, c.dropped_invalid), (8, 1, 3));
        assert_eq!((c.dropped_unknown_seq, c.dropped_episode, c.dropped_old_seq), (2, 1, 1));
    }

    #[test]
    fn only_the_last_states_of_the_window_can_be_answered() {
        let mut g = gate();
        for seq in 1..=6 {
            g.note_state(seq, seq * 20 * MS);
        }
        assert_eq!(
            g.offer(&frame(2, 40 * MS, 1)),
            Err(Rejection::UnknownSeq),
            "fell out of the window of 4"
        );
        g.offer(&frame(3, 60 * MS, 1)).unwrap();
        g.offer(&frame(5, 100 * MS, 1)).unwrap();
        assert_eq!(g.counters().superseded, 1, "seq 3 was replaced before use");
        assert_eq!(g.last_seq(), Some(5));
    }

    #[test]
    fn a_new_episode_forgets_the_command_and_rejects_old_episode_answers() {
        let mut g = gate();
        g.note_state(1, 20 * MS);
        g.offer(&frame(1, 20 * MS, 1)).unwrap();
        g.new_episode(30 * MS);
        assert_eq!(g.episode(), 2);
        assert_eq!(g.action(31 * MS), (StalenessAction::Hold, None));
        g.note_state(2, 40 * MS);
        assert_eq!(g.offer(&frame(2, 40 * MS, 1)), Err(Rejection::Episode));
    }
}
