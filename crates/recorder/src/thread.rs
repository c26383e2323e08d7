//! [`Recorder`]: the [`McapSink`] on its own thread, fed by a real-time producer
//! ([`RecordSink`]) through a bounded wait-free SPSC ring.
//!
//! The producer side never blocks, never makes a system call and never allocates:
//! [`RecordSink::try_push`] moves the record into a slot allocated when the recorder started,
//! or, when the ring is full (or the writer has stopped), drops it and counts it. Dropping a
//! rejected [`Record::World`]/[`Record::Event`] frees its `Vec`/`String` on the caller's thread;
//! use [`RecordSink::try_push_or_return`] to keep it instead. The writer thread notices new
//! drops after each pass over the ring and writes an [`EventKind::QueueOverflow`] event, so
//! drops are visible in the file, never silent.
//!
//! World samples own two `Vec`s. So that producing them allocates nothing either, the writer
//! hands every written [`WorldSample`] back, emptied, through a second ring
//! ([`RecordSink::spare_world`]); [`Recorder::start`] fills that ring with
//! [`SPARE_WORLDS_PER_QUEUE_RECORD`] × the queue's capacity buffers up front, on the caller's
//! thread.
//!
//! A write error on the writer thread (e.g. ENOSPC) stops writing: the thread salvages the file
//! (everything completed before the error stays readable), sets [`WriterStatus::Failed`], and
//! from then on every push returns `false` at once (nothing waits on a dead writer). Records
//! still queued at that moment are discarded; the failure in the report says so.

use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU8, AtomicU64, Ordering};
use std::thread::{self, JoinHandle};
use std::time::Duration;

use rtrb::{Consumer, Producer, PushError, RingBuffer};
use thiserror::Error;

use crate::config::{RecorderConfig, RunMetadata};
use crate::output::{Opener, file_opener};
use crate::sink::{FinishError, McapSink, OpenError, Summary, WriteError};
use crate::types::{EventKind, EventRecord, Record, WorldSample};

/// How long [`RecordSink::push_blocking`] sleeps between tries while the ring is full.
pub const FULL_QUEUE_SLEEP: Duration = Duration::from_micros(100);

/// Spare world buffers made when the recorder starts, per record of queue capacity: a loop
/// pushes about five records per period, one of them a world sample, so a quarter covers every
/// world sample the queue can hold. The writer returns each buffer after writing it, so the
/// producer runs out only if more worlds are in flight than the queue could ever hold.
pub const SPARE_WORLDS_PER_QUEUE_RECORD: f64 = 0.25;

/// Room for bodies and contacts in each spare world buffer made up front (the serving world
/// has 3 bodies and 6 contacts; a buffer grows once if a world has more and keeps it).
const SPARE_WORLD_BODIES: usize = 4;
const SPARE_WORLD_CONTACTS: usize = 8;

/// State of the writer thread, readable from the producer side.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum WriterStatus {
    /// Writing.
    Running = 0,
    /// A write failed; nothing more is written, pushes return `false`.
    Failed = 1,
    /// [`Recorder::finish`] closed the file; pushes return `false`.
    Finished = 2,
}

impl WriterStatus {
    fn from_u8(v: u8) -> Self {
        match v {
            0 => WriterStatus::Running,
            1 => WriterStatus::Failed,
            _ => WriterStatus::Finished,
        }
    }
}

/// Why the recorder did not start.
#[derive(Debug, Error)]
pub enum StartError {
    /// The first file could not be opened.
    #[error(transparent)]
    Open(#[from] OpenError),
    /// The writer thread could not be spawned.
    #[error("cannot spawn the recorder thread: {0}")]
    Spawn(#[source] std::io::Error),
}

/// Why [`Recorder::finish`] could not even report.
#[derive(Debug, Error)]
pub enum StopError {
    /// The writer thread panicked (a bug); the file may lack its summary — recover it.
    #[error("the recorder thread panicked; recover the file")]
    WriterPanicked,
}

/// A failure the writer thread ran into.
#[derive(Debug, Error)]
pub enum RecorderFailure {
    /// A write failed; the thread stopped writing there.
    #[error(transparent)]
    Write(#[from] WriteError),
    /// Closing the last file failed.
    #[error(transparent)]
    Finish(#[from] FinishError),
}

/// What [`Recorder::finish`] reports.
#[derive(Debug)]
pub struct RecorderReport {
    /// What reached the files (after a failure: what was handed to the writer up to then).
    pub summary: Summary,
    /// Records the producer could not enqueue (queue full or writer stopped).
    pub dropped_records: u64,
    /// Overflow events the writer wrote into the file.
    pub overflow_events: u64,
    /// The writer's failure, if any.
    pub failure: Option<RecorderFailure>,
}

struct Shared {
    status: AtomicU8,
    stop: AtomicBool,
}

impl Shared {
    fn status(&self) -> WriterStatus {
        WriterStatus::from_u8(self.status.load(Ordering::Acquire))
    }
}

/// The producer handle: give it to the real-time loop. `Send`, not `Sync` (single producer).
pub struct RecordSink {
    producer: Producer<Record>,
    spare_worlds: Consumer<WorldSample>,
    shared: Arc<Shared>,
    dropped: Arc<AtomicU64>,
}

impl RecordSink {
    /// An empty world buffer to fill and push as [`Record::World`]: one the writer has
    /// written and handed back, so it already has room and filling it allocates nothing. `None`
    /// only when every buffer is in flight (the writer is more than a queue behind).
    #[inline]
    pub fn spare_world(&mut self) -> Option<WorldSample> {
        self.spare_worlds.pop().ok()
    }

    /// Like [`spare_world`](Self::spare_world), allocating a new buffer when none is spare
    /// (lock-step simulation, where allocating is allowed and losing a sample is not).
    pub fn spare_world_or_new(&mut self) -> WorldSample {
        self.spare_world()
            .unwrap_or_else(|| WorldSample::with_capacity(SPARE_WORLD_BODIES, SPARE_WORLD_CONTACTS))
    }

    /// Enqueues `record` if there is room and the writer is running; otherwise drops it,
    /// counts it and returns `false`. Never blocks, never allocates, no system call.
    #[inline]
    pub fn try_push(&mut self, record: Record) -> bool {
        self.try_push_or_return(record).is_ok()
    }

    /// Like [`try_push`](Self::try_push) but hands a rejected record back (still counted as
    /// dropped), so a heap-owning record is not freed on the caller's thread.
    #[inline]
    // The record comes back by value on purpose: boxing it would allocate on the hot path.
    #[allow(clippy::result_large_err)]
    pub fn try_push_or_return(&mut self, record: Record) -> Result<(), Record> {
        if self.shared.status() != WriterStatus::Running {
            self.dropped.fetch_add(1, Ordering::Relaxed);
            return Err(record);
        }
        match self.producer.push(record) {
            Ok(()) => Ok(()),
            Err(PushError::Full(record)) => {
                self.dropped.fetch_add(1, Ordering::Relaxed);
                Err(record)
            }
        }
    }

    /// Enqueues `record`, spinning briefly, then sleeping [`FULL_QUEUE_SLEEP`] at a time while
    /// the ring is full: for lock-step simulation, where no record may be lost and real time
    /// does not matter. Sleeping rather than yielding leaves the core to the writer thread that
    /// has to drain the ring (on a busy 2-core machine a yielding producer took as much CPU as
    /// the writer and slowed it down). Returns `false`
    /// (and counts the record as dropped) only if the writer has failed or finished, so it never
    /// waits on a dead writer.
    pub fn push_blocking(&mut self, mut record: Record) -> bool {
        let mut spins = 0u32;
        loop {
            if self.shared.status() != WriterStatus::Running {
                self.dropped.fetch_add(1, Ordering::Relaxed);
                return false;
            }
            match self.producer.push(record) {
                Ok(()) => return true,
                Err(PushError::Full(r)) => {
                    record = r;
                    if spins < 64 {
                        std::hint::spin_loop();
                        spins += 1;
                    } else {
                        thread::sleep(FULL_QUEUE_SLEEP);
                    }
                }
            }
        }
    }

    /// Records dropped so far.
    pub fn dropped_records(&self) -> u64 {
        self.dropped.load(Ordering::Relaxed)
    }

    /// Counts a record the producer dropped before pushing it (e.g. a world sample with no
    /// spare buffer), so the writer reports it like one the full queue refused.
    pub fn count_dropped(&mut self) {
        self.dropped.fetch_add(1, Ordering::Relaxed);
    }

    /// A shared handle on the drop counter (e.g. for a stats thread).
    pub fn dropped_counter(&self) -> Arc<AtomicU64> {
        Arc::clone(&self.dropped)
    }

    /// The writer thread's state.
    pub fn status(&self) -> WriterStatus {
        self.shared.status()
    }

    /// Whether the writer thread hit a write error.
    pub fn writer_failed(&self) -> bool {
        self.status() == WriterStatus::Failed
    }

    /// Free slots in the ring right now.
    pub fn free_slots(&self) -> usize {
        self.producer.slots()
    }
}

/// The writer thread's handle. [`finish`](Self::finish) it; dropping it also drains, closes
/// and joins (discarding the report).
pub struct Recorder {
    handle: Option<JoinHandle<RecorderReport>>,
    shared: Arc<Shared>,
    dropped: Arc<AtomicU64>,
}

impl Recorder {
    /// Opens the first file at `path` (on the calling thread, so open errors come back here)
    /// and starts the writer thread. The ring holds [`RecorderConfig::queue_capacity`] records.
    pub fn start(
        path: impl AsRef<Path>,
        config: RecorderConfig,
        metadata: RunMetadata,
    ) -> Result<(Recorder, RecordSink), StartError> {
        Self::start_with_opener(path, config, metadata, file_opener())
    }

    /// Like [`start`](Self::start) with a custom opener (fault injection).
    pub fn start_with_opener(
        path: impl AsRef<Path>,
        config: RecorderConfig,
        metadata: RunMetadata,
        opener: Opener,
    ) -> Result<(Recorder, RecordSink), StartError> {
        let sink = McapSink::create_with_opener(path, config, metadata, opener)?;
        Self::from_sink(sink)
    }

    /// Moves an open sink onto a new writer thread.
    pub fn from_sink(sink: McapSink) -> Result<(Recorder, RecordSink), StartError> {
        let capacity = sink.config().queue_capacity;
        let idle = Duration::from_micros(sink.config().idle_sleep_us.max(1));
        let (producer, consumer) = RingBuffer::new(capacity);
        let (mut spares, spare_worlds) = RingBuffer::new(capacity);
        let prefill = sink
            .config()
            .spare_world_buffers
            .unwrap_or_else(|| (capacity as f64 * SPARE_WORLDS_PER_QUEUE_RECORD).ceil() as usize);
        for _ in 0..prefill.min(capacity) {
            let buffer = WorldSample::with_capacity(SPARE_WORLD_BODIES, SPARE_WORLD_CONTACTS);
            if spares.push(buffer).is_err() {
                break;
            }
        }
        let shared = Arc::new(Shared {
            status: AtomicU8::new(WriterStatus::Running as u8),
            stop: AtomicBool::new(false),
        });
        let dropped = Arc::new(AtomicU64::new(0));
        let worker = Worker {
            sink,
            consumer,
            spares,
            shared: Arc::clone(&shared),
            dropped: Arc::clone(&dropped),
            idle,
        };
        let handle = thread::Builder::new()
            .name("bilate-recorder".into())
            .spawn(move || worker.run())
            .map_err(StartError::Spawn)?;
        Ok((
            Recorder {
                handle: Some(handle),
                shared: Arc::clone(&shared),
                dropped: Arc::clone(&dropped),
            },
            RecordSink { producer, spare_worlds, shared, dropped },
        ))
    }

    /// The writer thread's state.
    pub fn status(&self) -> WriterStatus {
        self.shared.status()
    }

    /// Records dropped so far.
    pub fn dropped_records(&self) -> u64 {
        self.dropped.load(Ordering::Relaxed)
    }

    /// Drains every record already enqueued, closes the file (summary section, footer) and
    /// joins the writer thread. Pushes after this return `false`. After a writer failure it
    /// reports what was written plus the failure instead of erroring.
    pub fn finish(mut self) -> Result<RecorderReport, StopError> {
        self.stop_and_join()
    }

    fn stop_and_join(&mut self) -> Result<RecorderReport, StopError> {
        let handle = self.handle.take().ok_or(StopError::WriterPanicked)?;
        self.shared.stop.store(true, Ordering::Release);
        handle.thread().unpark();
        handle.join().map_err(|_| StopError::WriterPanicked)
    }
}

impl Drop for Recorder {
    fn drop(&mut self) {
        if self.handle.is_some() {
            let _ = self.stop_and_join();
        }
    }
}

struct Worker {
    sink: McapSink,
    consumer: Consumer<Record>,
    /// Written world buffers go back to the producer here (dropped here if it is full).
    spares: Producer<WorldSample>,
    shared: Arc<Shared>,
    dropped: Arc<AtomicU64>,
    idle: Duration,
}

impl Worker {
    fn run(mut self) -> RecorderReport {
        let mut seen_dropped = 0u64;
        let mut overflow_events = 0u64;
        let mut last_t_ns = 0u64;
        let mut failure: Option<RecorderFailure> = None;
        'outer: loop {
            let stopping = self.shared.stop.load(Ordering::Acquire);
            let mut drained = 0usize;
            while let Ok(record) = self.consumer.pop() {
                drained += 1;
                last_t_ns = last_t_ns.max(record.log_time_ns());
                if let Err(e) = self.sink.write(&record) {
                    failure = Some(e.into());
                    break 'outer;
                }
                if let Record::World(mut world) = record {
                    world.clear();
                    let _ = self.spares.push(world);
                }
            }
            let dropped = self.dropped.load(Ordering::Relaxed);
            if dropped > seen_dropped {
                let event = Record::Event(EventRecord {
                    t_ns: last_t_ns,
                    kind: EventKind::QueueOverflow,
                    detail: format!(
                        "recorder queue full: {} records dropped ({} in total)",
                        dropped - seen_dropped,
                        dropped
                    ),
                });
                seen_dropped = dropped;
                if let Err(e) = self.sink.write(&event) {
                    failure = Some(e.into());
                    break;
                }
                overflow_events += 1;
            }
            if stopping && drained == 0 {
                break;
            }
            if drained == 0 {
                thread::park_timeout(self.idle);
            }
        }
        let summary = if failure.is_some() {
            self.shared.status.store(WriterStatus::Failed as u8, Ordering::Release);
            self.sink.abandon()
        } else {
            // Status first: pushes racing with the close are refused and counted.
            self.shared.status.store(WriterStatus::Finished as u8, Ordering::Release);
            match self.sink.finish() {
                Ok(s) => s,
                Err(e) => {
                    let s = e.partial_summary().clone();
                    failure = Some(e.into());
                    s
                }
            }
        };
        if failure.is_some() {
            self.shared.status.store(WriterStatus::Failed as u8, Ordering::Release);
        }
        RecorderReport {
            summary,
            dropped_records: self.dropped.load(Ordering::Relaxed),
            overflow_events,
            failure,
        }
    }
}
