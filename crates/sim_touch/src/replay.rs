//! Replaying a recorded master trajectory as the slave's command (diagnostics: it validates
//! the pipeline and shows what the control structure alone tolerates).

use bilateral::{CommandFrame, StateFrame};

use crate::trial::{Policy, Sample, TrialSink};

/// Collects the master's response (θ, θ̇, τres) every `every` samples of a trial.
#[derive(Debug, Clone, Default)]
pub struct MasterRecorder {
    every: u64,
    k: u64,
    /// Recorded master 9-vectors, one per policy period.
    pub frames: Vec<[f64; 9]>,
}

impl MasterRecorder {
    /// Records one frame every `period_s` of a 1 ms trial.
    pub fn new(period_s: f64) -> Self {
        Self { every: ((period_s / 1e-3).round() as u64).max(1), k: 0, frames: Vec::new() }
    }
}

impl TrialSink for MasterRecorder {
    fn sample(&mut self, s: &Sample<'_>) {
        if self.k % self.every == 0 {
            self.frames.push(bilateral::nine_of(&s.step.est_m));
        }
        self.k += 1;
    }

    fn event(&mut self, _t_s: f64, _kind: &str, _detail: &str) {}
}

/// Policy-period frames from 1 ms frames: frame k is the mean of the 1 ms frames
/// `every·k … every·k + every − 1`, the command that reproduces their effect when frame k is
/// held over exactly those periods (issue 14, rung 2: a 20 ms replay of these serves what a
/// replay of the point samples `frames_1ms[every·k]` drops). The last frame averages what is
/// left.
pub fn hold_means(frames_1ms: &[[f64; 9]], every: usize) -> Vec<[f64; 9]> {
    frames_1ms
        .chunks(every.max(1))
        .map(|w| {
            let mut m = [0.0; 9];
            for f in w {
                for (a, b) in m.iter_mut().zip(f) {
                    *a += b;
                }
            }
            m.map(|v| v / w.len() as f64)
        })
        .collect()
}

/// A policy that ignores the state and plays back recorded master frames, optionally at a
/// different speed (`speed` < 1 plays slower).
#[derive(Debug, Clone)]
pub struct ReplayPolicy {
    frames: Vec<[f64; 9]>,
    speed: f64,
    dims: u32,
    calls: u64,
}

impl ReplayPolicy {
    /// Plays `frames` (one per policy period) at `speed`; `dims` 9 or 6.
    pub fn new(frames: Vec<[f64; 9]>, speed: f64, dims: u32) -> Self {
        Self { frames, speed, dims, calls: 0 }
    }
}

impl Policy for ReplayPolicy {
    fn reset(&mut self) {
        self.calls = 0;
    }

    fn command(&mut self, state: &StateFrame) -> CommandFrame {
        // The frame due `horizon` later: the recorded master one policy period ahead.
        let pos = (self.calls as f64 + 1.0) * self.speed;
        self.calls += 1;
        let last = self.frames.len().saturating_sub(1);
        let i = (pos.floor() as usize).min(last);
        let j = (i + 1).min(last);
        let a = pos - pos.floor();
        let mut cmd = [0.0; 9];
        for (k, c) in cmd.iter_mut().enumerate() {
            *c = (1.0 - a) * self.frames[i][k] + a * self.frames[j][k];
        }
        CommandFrame {
            seq: state.seq,
            time_ns: state.time_ns,
            episode: state.episode,
            dims: self.dims,
            cmd,
        }
    }
}
