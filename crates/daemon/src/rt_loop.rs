//! The real-time loop: one iteration per control period on an absolute-deadline timer.
//!
//! Each iteration, in order: sleep until `t0 + k·T`; answer control requests from the
//! mailbox; offer received command frames to the [`Arbiter`]; measure both devices; let the
//! arbiter pick the slave command (fresh / hold / safe stop; the loop switches the controller
//! and writes the events of its transitions); one controller step; apply
//! the torques; record the samples; every policy period publish a state frame; statistics.
//! Sample times are `t0 + k·T` (the schedule, not the wake time).
//!
//! Nothing here blocks or allocates after construction: IPC is non-blocking
//! ([`PolicyIo`]), the control thread talks to the loop through wait-free SPSC rings
//! ([`Mailbox`]), recording goes through `RecordSink::try_push`, event text comes from a
//! preallocated pool ([`EventPool`]), histograms are fixed arrays.
//!
//! The control mailbox lives in `rt_loop/mailbox.rs`, what the loop reports (safety events,
//! recorded samples, the status) in `rt_loop/report.rs`; which command drives the slave is
//! `bilateral::Arbiter`'s decision, not the loop's.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

use bilateral::{
    Arbiter, BilateralController, CommandFrame, Flags, Method, Mode, Rejection, StalenessAction,
    StateFrame, StepInput, Transition, ValidCommand,
};
use dynamics::Estimates;
use ipc::{LoopStatus, PolicyIo};
use recorder::{
    CommandFrameRecord, EventKind, EventRecord, Record, RecordSink, StateFrameRecord, WorldSample,
};

use crate::backend::DeviceBackend;
use crate::clock::Clock;
use crate::config::ModeName;
use crate::events::EventPool;
use crate::stats::{TimingStats, TimingSummary};

mod mailbox;
mod report;

use report::Throttle;

pub use mailbox::{LoopReply, LoopRequest, Mailbox, MailboxClient, mailbox};

/// Progress the loop shares with other threads (watchdog pings, readiness).
#[derive(Debug, Default)]
pub struct LoopShared {
    /// Iterations completed.
    pub iterations: AtomicU64,
    /// Set after the first complete iteration.
    pub running: AtomicBool,
    /// Set when the loop has returned.
    pub done: AtomicBool,
}

/// Fixed settings of one loop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoopSettings {
    /// Control period [ns].
    pub period_ns: u64,
    /// A state frame every this many periods.
    pub policy_every_n: u64,
    /// A `/loop_stats` record every this many periods.
    pub stats_every_n: u64,
    /// A `/world` record every this many periods (0: never).
    pub world_every_n: u64,
    /// Mode at start.
    pub mode: ModeName,
    /// Autonomous method at start.
    pub method: Method,
    /// Commands drained per iteration at most.
    pub max_commands_per_iteration: usize,
}

#[derive(Debug, Default, Clone, Copy)]
struct Counters {
    states_published: u64,
    state_publish_failures: u64,
    saturated_periods: u64,
    joint_limit_periods: u64,
    sensor_fault_periods: u64,
}

/// What a finished run reports.
#[derive(Debug, Clone)]
pub struct LoopOutcome {
    /// Iterations run.
    pub iterations: u64,
    /// Timing over the whole run.
    pub stats: TimingSummary,
    /// The final status.
    pub status: LoopStatus,
}

/// The loop and everything it owns.
pub struct RtLoop {
    settings: LoopSettings,
    backend: Box<dyn DeviceBackend>,
    controller: BilateralController,
    arbiter: Arbiter,
    io: Box<dyn PolicyIo>,
    mailbox: Option<Mailbox>,
    events: EventPool,
    sink: Option<RecordSink>,
    /// A recycled world buffer taken from the sink and not yet filled (kept, not freed, when
    /// the backend has no world).
    world_buffer: Option<WorldSample>,
    shared: Arc<LoopShared>,
    selected: ModeName,
    method: Method,
    estop: bool,
    seq: u64,
    k: u64,
    t_ns: u64,
    period_flags: u32,
    last_flags: u32,
    prev_step_flags: u32,
    counters: Counters,
    run_stats: TimingStats,
    window_stats: TimingStats,
    est_m: Estimates,
    est_s: Estimates,
    throttle_sat: Throttle,
    throttle_limit: Throttle,
    throttle_fault: Throttle,
    throttle_drop: Throttle,
}

impl RtLoop {
    /// A loop over these parts. The controller must be in the mode of `settings.mode`.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        settings: LoopSettings,
        mut backend: Box<dyn DeviceBackend>,
        controller: BilateralController,
        arbiter: Arbiter,
        io: Box<dyn PolicyIo>,
        mailbox: Option<Mailbox>,
        events: EventPool,
        sink: Option<RecordSink>,
        shared: Arc<LoopShared>,
    ) -> Self {
        backend.set_mode(settings.mode.to_mode(settings.method));
        Self {
            settings,
            backend,
            controller,
            arbiter,
            io,
            mailbox,
            events,
            sink,
            world_buffer: None,
            shared,
            selected: settings.mode,
            method: settings.method,
            estop: false,
            seq: 0,
            k: 0,
            t_ns: 0,
            period_flags: 0,
            last_flags: 0,
            prev_step_flags: 0,
            counters: Counters::default(),
            run_stats: TimingStats::default(),
            window_stats: TimingStats::default(),
            est_m: Estimates::default(),
            est_s: Estimates::default(),
            throttle_sat: Throttle::default(),
            throttle_limit: Throttle::default(),
            throttle_fault: Throttle::default(),
            throttle_drop: Throttle::default(),
        }
    }

    /// Runs until `stop` is set or `max_iterations` are done. The first deadline is one
    /// period after the call.
    pub fn run<C: Clock>(
        &mut self,
        clock: &mut C,
        stop: &AtomicBool,
        max_iterations: Option<u64>,
    ) -> LoopOutcome {
        let period = self.settings.period_ns;
        let t0 = clock.now_ns() + period;
        if self.selected == ModeName::Autonomous {
            self.arbiter.new_episode(t0);
        }
        let mut k = 0u64;
        while !stop.load(Ordering::Relaxed) && max_iterations.is_none_or(|m| k < m) {
            let deadline = t0 + k * period;
            clock.sleep_until_ns(deadline);
            let wake = clock.now_ns();
            self.k = k;
            self.iterate(deadline);
            let end = clock.now_ns();
            let overrun = end > deadline + period;
            let (wake_ns, work_ns) = (wake.saturating_sub(deadline), end.saturating_sub(wake));
            self.run_stats.record(wake_ns, work_ns, overrun);
            self.window_stats.record(wake_ns, work_ns, overrun);
            if (k + 1) % self.settings.stats_every_n == 0 {
                self.flush_window(deadline);
            }
            k += 1;
            self.shared.iterations.store(k, Ordering::Release);
            if k == 1 {
                self.shared.running.store(true, Ordering::Release);
            }
        }
        if self.window_stats.wakeup.count() > 0 {
            self.flush_window(self.t_ns);
        }
        // Requests that arrived after the last iteration still get an answer.
        self.handle_mailbox(self.t_ns);
        self.shared.done.store(true, Ordering::Release);
        LoopOutcome { iterations: k, stats: self.run_stats.summary(), status: self.status() }
    }

    /// Takes the recording sink (after the run).
    pub fn take_sink(&mut self) -> Option<RecordSink> {
        self.sink.take()
    }

    /// The backend (tests inspect simulated state through it).
    pub fn backend(&self) -> &dyn DeviceBackend {
        self.backend.as_ref()
    }

    /// One control period at sample time `t_ns`.
    fn iterate(&mut self, t_ns: u64) {
        self.t_ns = t_ns;
        self.handle_mailbox(t_ns);
        self.receive_commands(t_ns);
        let (theta_m, theta_s) = self.backend.measure();
        let command = self.command_for(t_ns);
        let out = self.controller.step(StepInput { theta_m, theta_s, command: command.as_ref() });
        self.backend.apply(&out.tau_ref_m, &out.tau_ref_s, self.settings.period_ns as f64 * 1e-9);
        self.est_m = out.est_m;
        self.est_s = out.est_s;
        self.safety_events(t_ns, out.flags);
        self.record_samples(t_ns, &out);
        let mut flags = out.flags;
        if matches!(self.arbiter.state(), Some(StalenessAction::Hold | StalenessAction::SafeStop)) {
            flags |= Flags::STALE_COMMAND;
        }
        self.period_flags |= flags & (Flags::SATURATED | Flags::JOINT_LIMIT | Flags::SENSOR_FAULT);
        self.last_flags = flags | self.period_flags | self.status_flags();
        if self.k % self.settings.policy_every_n == 0 {
            self.publish_state(t_ns);
        }
        let w = self.settings.world_every_n;
        if w > 0 && self.k % w == 0 {
            self.record_world(t_ns);
        }
    }

    /// Records the backend's world into a buffer the recorder recycled: no allocation. With
    /// every buffer in flight (the writer a whole queue behind) the sample is dropped and
    /// counted like a record the full queue refused.
    fn record_world(&mut self, t_ns: u64) {
        let Some(sink) = &mut self.sink else { return };
        let Some(mut world) = self.world_buffer.take().or_else(|| sink.spare_world()) else {
            sink.count_dropped();
            return;
        };
        if !self.backend.world(t_ns, &mut world) {
            self.world_buffer = Some(world);
            return;
        }
        // A refused sample (queue full, counted) keeps its buffer here instead of freeing it.
        if let Err(Record::World(mut refused)) = sink.try_push_or_return(Record::World(world)) {
            refused.clear();
            self.world_buffer = Some(refused);
        }
    }

    fn status_flags(&self) -> u32 {
        let mut f = 0;
        if self.sink.is_some() {
            f |= Flags::RECORDING;
        }
        if self.estop {
            f |= Flags::ESTOP;
        }
        f
    }

    fn push(&mut self, record: Record) {
        // A refused record is counted by the sink (`record_dropped`); only a refused event
        // or world sample frees memory here (rare: the queue is sized for seconds of data).
        if let Some(sink) = &mut self.sink {
            sink.try_push(record);
        }
    }

    fn event(&mut self, t_ns: u64, kind: EventKind, args: std::fmt::Arguments<'_>) {
        if self.sink.is_none() {
            return;
        }
        if let Some(detail) = self.events.format(args) {
            self.push(Record::Event(EventRecord { t_ns, kind, detail }));
        }
    }

    fn switch_controller(&mut self, mode: Mode) {
        self.controller.set_mode(mode);
        self.backend.set_mode(mode);
    }

    fn receive_commands(&mut self, t_ns: u64) {
        for _ in 0..self.settings.max_commands_per_iteration {
            let Some(frame) = self.io.receive_command() else { break };
            // Logged at the time it arrived (the frame's own time is the answered state's).
            self.push(Record::CommandFrame(CommandFrameRecord {
                time_ns: t_ns,
                ..CommandFrameRecord::from(&frame)
            }));
            if self.selected != ModeName::Autonomous || self.estop {
                continue;
            }
            if let Err(why) = self.arbiter.offer(&frame) {
                self.period_flags |= Flags::COMMAND_REJECTED;
                self.dropped_event(t_ns, &frame, why);
            }
        }
    }

    fn dropped_event(&mut self, t_ns: u64, frame: &CommandFrame, why: Rejection) {
        if self.throttle_drop.ready(t_ns) {
            let total = self.arbiter.counters().dropped_total();
            self.event(
                t_ns,
                EventKind::FrameDropped,
                format_args!(
                    "command seq {} dropped: {} ({total} dropped so far)",
                    frame.seq,
                    why.name()
                ),
            );
        }
    }

    fn command_for(&mut self, t_ns: u64) -> Option<ValidCommand> {
        if self.estop || self.selected != ModeName::Autonomous {
            return None;
        }
        let decision = self.arbiter.decide(t_ns);
        if let Some(t) = decision.transition {
            self.transition(t_ns, t);
        }
        decision.command
    }

    /// Switches the controller and writes the events of one arbiter transition.
    fn transition(&mut self, t_ns: u64, t: Transition) {
        if t.leaves_safe_stop() {
            self.switch_controller(Mode::Autonomous(self.method));
        }
        match t {
            Transition::Hold { .. } => {
                self.event(
                    t_ns,
                    EventKind::Stale,
                    format_args!(
                        "hold: command stale (no fresh answer within the hold timeout); slave holds"
                    ),
                );
                self.event(t_ns, EventKind::Hold, format_args!("slave holds: stale command"));
            }
            Transition::SafeStop { .. } => {
                self.switch_controller(Mode::SafeStop);
                self.event(
                    t_ns,
                    EventKind::SafeStop,
                    format_args!("safe stop: no command within the safe-stop timeout"),
                );
            }
            Transition::Fresh { resume: true, .. } => {
                let seq = self.arbiter.last_seq().unwrap_or(0);
                self.event(
                    t_ns,
                    EventKind::Stale,
                    format_args!("fresh: command seq {seq} resumed the slave"),
                );
            }
            Transition::Fresh { resume: false, .. } => {}
        }
    }

    fn publish_state(&mut self, t_ns: u64) {
        self.seq += 1;
        let frame = StateFrame::from_estimates(
            self.seq,
            t_ns,
            self.arbiter.episode(),
            self.controller.mode().code(),
            self.last_flags,
            &self.est_s,
            &self.est_m,
        );
        self.period_flags = 0;
        if self.io.publish_state(&frame) {
            self.counters.states_published += 1;
        } else {
            self.counters.state_publish_failures += 1;
        }
        self.arbiter.note_state(frame.seq, frame.time_ns);
        self.push(Record::StateFrame(StateFrameRecord::from(&frame)));
    }

    fn flush_window(&mut self, t_ns: u64) {
        let record = self.window_stats.to_record(t_ns);
        self.push(Record::LoopStats(record));
        self.window_stats.clear();
    }
}
