//! N lock-step trials stepped together (feature `record`): every trial is advanced to its
//! next policy period (the trials split over worker threads), then one [`BatchPolicy`] call
//! answers all of them — one batched network call per policy period instead of N. Each trial
//! is independent and seeded, so the results do not depend on the thread count or on the
//! batch: trial i gives what `run_trial` gives for it alone, bit for bit.
//!
//! Recordings (one [`TrialRecording`] per trial that asks for one) are all or nothing while
//! the batch runs: when a trial cannot be set up or the policy fails, every file of the batch
//! is discarded. At the end, a recording that cannot be completed is discarded alone (the
//! others are kept) and the batch reports it.

use std::path::PathBuf;

use bilateral::{CommandFrame, ControllerConfig, StateFrame};
use recorder::RunMetadata;
use thiserror::Error;

use crate::{
    Policy, Scenario, TrialSink, TrialSummary,
    recording::{RecordError, TrialRecording},
    stepper::{DriveSpec, Trial},
    trial::TrialError,
};

/// One trial of a batch.
#[derive(Debug, Clone)]
pub struct BatchTrial<'a> {
    /// Its scenario.
    pub scenario: &'a Scenario,
    /// Its seed.
    pub seed: u64,
    /// Record it to this file with this metadata ([`TrialRecording`]); `None`: not recorded.
    pub record: Option<RecordTo>,
}

/// Where and how a trial of a batch is recorded.
#[derive(Debug, Clone)]
pub struct RecordTo {
    /// The output file (refused if it exists or another trial of the batch writes it).
    pub out: PathBuf,
    /// The run's self-description in the file (`recording::trial_metadata`).
    pub metadata: RunMetadata,
}

/// Why a batch failed.
#[derive(Debug, Error)]
pub enum BatchError<E> {
    /// Trial `index` could not be set up.
    #[error("trial {index} (scenario {scenario}): {source}")]
    Trial {
        /// Its place in the batch.
        index: usize,
        /// Its scenario's name.
        scenario: String,
        /// Why.
        #[source]
        source: TrialError,
    },
    /// Trial `index`'s recording could not start or complete.
    #[error("trial {index}: {source}")]
    Record {
        /// Its place in the batch.
        index: usize,
        /// Why.
        #[source]
        source: RecordError,
    },
    /// The batch policy failed (its own error).
    #[error("batch policy: {0}")]
    Policy(E),
}

/// Answers the trials of a batch once per policy period.
pub trait BatchPolicy {
    /// What a failing answer reports (it ends the batch).
    type Error;
    /// Answers this period's state frames with [`Round::answer`]. A frame left unanswered is
    /// a silent policy for that trial (the arbiter holds, then safe-stops).
    fn answer(&mut self, round: &mut Round<'_>) -> Result<(), Self::Error>;
}

/// No policy (teleoperation, hold): the trials never ask for one.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoPolicy;

impl BatchPolicy for NoPolicy {
    type Error = std::convert::Infallible;
    fn answer(&mut self, _: &mut Round<'_>) -> Result<(), Self::Error> {
        Ok(())
    }
}

/// One [`Policy`] per trial, each called only for its own trial's frames.
pub struct PerTrial<P>(Vec<P>);

impl<P: Policy> PerTrial<P> {
    /// The policies, in trial order, each reset for a new episode (as `run_trial` does).
    pub fn new(mut policies: Vec<P>) -> Self {
        for p in &mut policies {
            p.reset();
        }
        Self(policies)
    }

    /// The policies back.
    pub fn into_inner(self) -> Vec<P> {
        self.0
    }
}

impl<P: Policy> BatchPolicy for PerTrial<P> {
    type Error = std::convert::Infallible;
    fn answer(&mut self, round: &mut Round<'_>) -> Result<(), Self::Error> {
        for (i, p) in self.0.iter_mut().enumerate().take(round.len()) {
            if let Some(frame) = round.frame(i) {
                let command = p.command(frame);
                round.answer(i, command);
            }
        }
        Ok(())
    }
}

/// One trial in progress.
struct Slot {
    trial: Trial,
    recording: Option<TrialRecording>,
    /// The frame awaiting an answer this period, and the last slave state sent (a trial
    /// that has ended repeats it).
    frame: Option<StateFrame>,
    last_slave: [f64; 9],
}

/// One policy period of a batch: what each trial awaits an answer to.
pub struct Round<'a> {
    slots: &'a mut [Slot],
}

impl Round<'_> {
    /// Trials in the batch (ended ones included).
    pub fn len(&self) -> usize {
        self.slots.len()
    }

    /// Whether the batch is empty (it never is while it runs).
    pub fn is_empty(&self) -> bool {
        self.slots.is_empty()
    }

    /// Trial `i`'s slave 9-vector of this period; a trial that has ended repeats its last.
    pub fn slave(&self, i: usize) -> &[f64; 9] {
        &self.slots[i].last_slave
    }

    /// Every trial's [`slave`](Self::slave), in trial order.
    pub fn slaves(&self) -> impl ExactSizeIterator<Item = &[f64; 9]> {
        self.slots.iter().map(|s| &s.last_slave)
    }

    /// The state frame trial `i` awaits an answer to; `None` once it has ended or answered.
    pub fn frame(&self, i: usize) -> Option<&StateFrame> {
        self.slots[i].frame.as_ref()
    }

    /// Answers trial `i`'s frame (taking effect after the emulated latency). Ignored when it
    /// awaits none (it has ended, or was answered this period already).
    pub fn answer(&mut self, i: usize, command: CommandFrame) {
        let s = &mut self.slots[i];
        if s.frame.take().is_some() {
            s.trial.answer(command);
        }
    }
}

/// Threads that step `trials` trials when asked for `threads` (0: one per core): never more
/// than the trials; 1 means the calling thread alone.
pub fn worker_threads(trials: usize, threads: usize) -> usize {
    let threads = resolve(threads);
    if threads <= 1 || trials <= 1 {
        return 1;
    }
    trials.div_ceil(chunk_len(trials, threads))
}

fn resolve(threads: usize) -> usize {
    match threads {
        0 => std::thread::available_parallelism().map_or(1, |t| t.get()),
        t => t,
    }
}

fn chunk_len(items: usize, threads: usize) -> usize {
    items.div_ceil(threads.max(1)).max(1)
}

/// Calls `f` on every item, the items split in contiguous chunks over
/// [`worker_threads`]`(items.len(), threads)` scoped threads.
pub fn for_each_chunked<T: Send>(items: &mut [T], threads: usize, f: impl Fn(&mut T) + Sync) {
    let threads = resolve(threads);
    if threads <= 1 || items.len() <= 1 {
        items.iter_mut().for_each(f);
        return;
    }
    let per = chunk_len(items.len(), threads);
    let f = &f;
    std::thread::scope(|scope| {
        for chunk in items.chunks_mut(per) {
            scope.spawn(move || chunk.iter_mut().for_each(f));
        }
    });
}

/// Advances every unfinished trial to its next policy frame.
fn advance_all(slots: &mut [Slot], threads: usize) {
    for_each_chunked(slots, threads, |s| {
        if s.trial.is_done() {
            s.frame = None;
            return;
        }
        s.frame = s.trial.advance(s.recording.as_mut().map(|r| r.sink() as &mut dyn TrialSink));
        if let Some(f) = &s.frame {
            s.last_slave = f.slave;
        }
    });
}

/// Removes every recording of a batch that failed.
fn discard(slots: Vec<Slot>) {
    for s in slots {
        if let Some(r) = s.recording {
            r.discard();
        }
    }
}

/// Runs `trials` under `drive` stepped together, `policy` answering every policy period,
/// over `threads` threads (0: one per core; see [`worker_threads`]), and returns their
/// summaries in trial order. See the module docstring for what happens to the recordings
/// when something fails.
pub fn run_batch<P: BatchPolicy + ?Sized>(
    trials: &[BatchTrial<'_>],
    drive: DriveSpec,
    controller: &ControllerConfig,
    threads: usize,
    policy: &mut P,
) -> Result<Vec<TrialSummary>, BatchError<P::Error>> {
    let mut slots: Vec<Slot> = Vec::with_capacity(trials.len());
    for (index, t) in trials.iter().enumerate() {
        let recording = match &t.record {
            None => None,
            Some(r) => {
                let taken = slots
                    .iter()
                    .any(|s| s.recording.as_ref().is_some_and(|earlier| earlier.out() == r.out));
                let started = if taken {
                    Err(RecordError::Exists(r.out.clone()))
                } else {
                    TrialRecording::create(&r.out, r.metadata.clone())
                };
                match started {
                    Ok(rec) => Some(rec),
                    Err(source) => {
                        discard(slots);
                        return Err(BatchError::Record { index, source });
                    }
                }
            }
        };
        let trial = match Trial::new(t.scenario, drive, t.seed, controller) {
            Ok(trial) => trial,
            Err(source) => {
                if let Some(r) = recording {
                    r.discard();
                }
                discard(slots);
                let scenario = t.scenario.name.clone();
                return Err(BatchError::Trial { index, scenario, source });
            }
        };
        slots.push(Slot { trial, recording, frame: None, last_slave: [0.0; 9] });
    }
    loop {
        advance_all(&mut slots, threads);
        if slots.iter().all(|s| s.frame.is_none()) {
            break;
        }
        if let Err(e) = policy.answer(&mut Round { slots: &mut slots }) {
            discard(slots);
            return Err(BatchError::Policy(e));
        }
    }
    let mut summaries = Vec::with_capacity(slots.len());
    let mut recordings = Vec::with_capacity(slots.len());
    for mut s in slots {
        summaries
            .push(s.trial.finish(s.recording.as_mut().map(|r| r.sink() as &mut dyn TrialSink)));
        recordings.push(s.recording);
    }
    let mut failure = None;
    for (index, recording) in recordings.into_iter().enumerate() {
        let Some(recording) = recording else { continue };
        if let Err(source) = recording.finish() {
            if let Some(partial) = source.partial() {
                let _ = std::fs::remove_file(partial);
            }
            failure.get_or_insert(BatchError::Record { index, source });
        }
    }
    match failure {
        Some(e) => Err(e),
        None => Ok(summaries),
    }
}

#[cfg(test)]
mod tests;
