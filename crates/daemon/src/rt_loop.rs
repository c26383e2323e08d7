//! The real-time loop: one iteration per control period on an absolute-deadline timer.
//!
//! Each iteration, in order: sleep until `t0 + k·T`; answer control requests from the
//! mailbox; drain received command frames through the [`CommandGate`]; measure both
//! devices; pick the slave command (fresh / hold / safe stop); one controller step; apply
//! the torques; record the samples; every policy period publish a state frame; statistics.
//! Sample times are `t0 + k·T` (the schedule, not the wake time).
//!
//! Nothing here blocks or allocates after construction: IPC is non-blocking
//! ([`PolicyIo`]), the control thread talks to the loop through wait-free SPSC rings
//! ([`Mailbox`]), recording goes through `RecordSink::try_push`, event text comes from a
//! preallocated pool ([`EventPool`]), histograms are fixed arrays.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

use bilateral::{
    BilateralController, CommandFrame, Flags, Method, Mode, StalenessAction, StateFrame, StepInput,
    StepOutput, ValidCommand,
};
use dynamics::Estimates;
use ipc::{CommandState, ControlError, LoopStatus, PolicyIo};
use recorder::{
    CommandFrameRecord, CommandSample, CommandSource, Device, DeviceSample, EventKind, EventRecord,
    Record, RecordSink, StateFrameRecord,
};
use rtrb::{Consumer, Producer, RingBuffer};

use crate::backend::DeviceBackend;
use crate::clock::Clock;
use crate::config::{ModeName, method_code};
use crate::events::EventPool;
use crate::stats::{TimingStats, TimingSummary};
use crate::watchdog::{CommandGate, Rejection};

/// A request from the control thread.
pub enum LoopRequest {
    /// Status only.
    Status,
    /// Change mode.
    SetMode(ModeName, Method),
    /// Latch the emergency stop.
    EStop,
    /// Clear the emergency stop (devices hold).
    ResetEstop,
    /// Start recording into this sink; `detail` becomes the `recording` event.
    Attach {
        /// The recorder's producer end.
        sink: RecordSink,
        /// Event text (formatted off the loop thread).
        detail: String,
    },
    /// Stop recording: the sink comes back in the reply.
    Detach,
}

/// The loop's answer to one [`LoopRequest`].
pub struct LoopReply {
    /// Outcome.
    pub error: ControlError,
    /// Status after handling the request.
    pub status: LoopStatus,
    /// The detached sink (`Detach`), or a sink refused by `Attach`.
    pub sink: Option<RecordSink>,
}

/// The loop's end of the control mailbox.
pub struct Mailbox {
    requests: Consumer<LoopRequest>,
    replies: Producer<LoopReply>,
}

/// The control thread's end.
pub struct MailboxClient {
    /// Requests to the loop.
    pub requests: Producer<LoopRequest>,
    /// Replies, one per request, in order.
    pub replies: Consumer<LoopReply>,
}

/// A mailbox pair.
pub fn mailbox() -> (Mailbox, MailboxClient) {
    let (req_p, req_c) = RingBuffer::new(8);
    let (rep_p, rep_c) = RingBuffer::new(8);
    (Mailbox { requests: req_c, replies: rep_p }, MailboxClient { requests: req_p, replies: rep_c })
}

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

/// Minimum spacing of repeated events of one kind [ns].
const EVENT_SPACING_NS: u64 = 100_000_000;

#[derive(Debug, Default, Clone, Copy)]
struct Counters {
    states_published: u64,
    state_publish_failures: u64,
    stale_holds: u64,
    stale_safe_stops: u64,
    resumes: u64,
    saturated_periods: u64,
    joint_limit_periods: u64,
    sensor_fault_periods: u64,
}

/// Spacing of one kind of repeated event.
#[derive(Debug, Default, Clone, Copy)]
struct Throttle {
    last_ns: Option<u64>,
}

impl Throttle {
    fn ready(&mut self, t_ns: u64) -> bool {
        let ok = self.last_ns.is_none_or(|l| t_ns >= l + EVENT_SPACING_NS);
        if ok {
            self.last_ns = Some(t_ns);
        }
        ok
    }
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
    gate: CommandGate,
    io: Box<dyn PolicyIo>,
    mailbox: Option<Mailbox>,
    events: EventPool,
    sink: Option<RecordSink>,
    shared: Arc<LoopShared>,
    selected: ModeName,
    method: Method,
    estop: bool,
    command_state: CommandState,
    fresh_in_episode: bool,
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

fn source(s: bilateral::CommandSource) -> CommandSource {
    match s {
        bilateral::CommandSource::Master => CommandSource::Master,
        bilateral::CommandSource::Policy => CommandSource::Policy,
        bilateral::CommandSource::Hold => CommandSource::Hold,
        bilateral::CommandSource::SafeStop => CommandSource::SafeStop,
        bilateral::CommandSource::None => CommandSource::None,
    }
}

fn nine(e: &Estimates) -> [f64; 9] {
    let mut v = [0.0; 9];
    v[..3].copy_from_slice(e.theta.as_slice());
    v[3..6].copy_from_slice(e.dtheta.as_slice());
    v[6..].copy_from_slice(e.tau_res.as_slice());
    v
}

fn mode_text(mode: ModeName, method: Method) -> (&'static str, &'static str) {
    (mode.name(), if mode == ModeName::Autonomous { method.name() } else { "" })
}

impl RtLoop {
    /// A loop over these parts. The controller must be in the mode of `settings.mode`.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        settings: LoopSettings,
        mut backend: Box<dyn DeviceBackend>,
        controller: BilateralController,
        gate: CommandGate,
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
            gate,
            io,
            mailbox,
            events,
            sink,
            shared,
            selected: settings.mode,
            method: settings.method,
            estop: false,
            command_state: CommandState::Unused,
            fresh_in_episode: false,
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
            self.gate.new_episode(t0);
            self.command_state = CommandState::Hold;
            self.fresh_in_episode = false;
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
        if matches!(self.command_state, CommandState::Hold | CommandState::SafeStop) {
            flags |= Flags::STALE_COMMAND;
        }
        self.period_flags |= flags & (Flags::SATURATED | Flags::JOINT_LIMIT | Flags::SENSOR_FAULT);
        self.last_flags = flags | self.period_flags | self.status_flags();
        if self.k % self.settings.policy_every_n == 0 {
            self.publish_state(t_ns);
        }
        let w = self.settings.world_every_n;
        if w > 0 && self.k % w == 0 && self.sink.is_some() {
            if let Some(world) = self.backend.world(t_ns) {
                self.push(Record::World(world));
            }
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

    fn handle_mailbox(&mut self, t_ns: u64) {
        let Some(mut mb) = self.mailbox.take() else { return };
        while let Ok(request) = mb.requests.pop() {
            let mut sink_back = None;
            let error = match request {
                LoopRequest::Status => ControlError::None,
                LoopRequest::SetMode(mode, method) => self.set_mode(t_ns, mode, method),
                LoopRequest::EStop => {
                    if !self.estop {
                        self.estop = true;
                        self.switch_controller(Mode::SafeStop);
                        self.event(
                            t_ns,
                            EventKind::SafeStop,
                            format_args!("emergency stop latched"),
                        );
                    }
                    ControlError::None
                }
                LoopRequest::ResetEstop => {
                    if self.estop {
                        self.estop = false;
                        self.selected = ModeName::Hold;
                        self.command_state = CommandState::Unused;
                        self.switch_controller(Mode::Hold);
                        self.event(
                            t_ns,
                            EventKind::Hold,
                            format_args!("emergency stop reset: both devices hold"),
                        );
                    }
                    ControlError::None
                }
                LoopRequest::Attach { sink, detail } => {
                    if self.sink.is_some() {
                        sink_back = Some(sink);
                        ControlError::AlreadyRecording
                    } else {
                        self.sink = Some(sink);
                        self.push(Record::Event(EventRecord {
                            t_ns,
                            kind: EventKind::Recording,
                            detail,
                        }));
                        ControlError::None
                    }
                }
                LoopRequest::Detach => {
                    if self.sink.is_some() {
                        self.event(t_ns, EventKind::Recording, format_args!("recording stopped"));
                        sink_back = self.sink.take();
                        ControlError::None
                    } else {
                        ControlError::NotRecording
                    }
                }
            };
            let status = self.status();
            if mb.replies.push(LoopReply { error, status, sink: sink_back }).is_err() {
                // The control thread always drains replies; a full ring means it is gone.
            }
        }
        self.mailbox = Some(mb);
    }

    fn switch_controller(&mut self, mode: Mode) {
        self.controller.set_mode(mode);
        self.backend.set_mode(mode);
    }

    fn set_mode(&mut self, t_ns: u64, mode: ModeName, method: Method) -> ControlError {
        if self.estop {
            return ControlError::EstopLatched;
        }
        let (from, from_m) = mode_text(self.selected, self.method);
        let (to, to_m) = mode_text(mode, method);
        self.selected = mode;
        self.method = method;
        self.switch_controller(mode.to_mode(method));
        if mode == ModeName::Autonomous {
            self.gate.new_episode(t_ns);
            self.command_state = CommandState::Hold;
            self.fresh_in_episode = false;
        } else {
            self.command_state = CommandState::Unused;
        }
        let episode = self.gate.episode();
        self.event(
            t_ns,
            EventKind::Phase,
            format_args!("mode {from} {from_m} -> {to} {to_m} (episode {episode})"),
        );
        ControlError::None
    }

    fn receive_commands(&mut self, t_ns: u64) {
        for _ in 0..self.settings.max_commands_per_iteration {
            let Some(frame) = self.io.receive_command() else { break };
            self.push(Record::CommandFrame(CommandFrameRecord {
                seq: frame.seq,
                time_ns: t_ns,
                episode: frame.episode,
                dims: frame.dims,
                cmd: frame.cmd,
            }));
            if self.selected != ModeName::Autonomous || self.estop {
                continue;
            }
            if let Err(why) = self.gate.offer(&frame) {
                self.period_flags |= Flags::COMMAND_REJECTED;
                self.dropped_event(t_ns, &frame, why);
            }
        }
    }

    fn dropped_event(&mut self, t_ns: u64, frame: &CommandFrame, why: Rejection) {
        if self.throttle_drop.ready(t_ns) {
            let c = *self.gate.counters();
            let total =
                c.dropped_invalid + c.dropped_unknown_seq + c.dropped_old_seq + c.dropped_episode;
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
        let (action, command) = self.gate.action(t_ns);
        let next = match action {
            StalenessAction::Fresh => CommandState::Fresh,
            StalenessAction::Hold => CommandState::Hold,
            StalenessAction::SafeStop => CommandState::SafeStop,
        };
        let prev = self.command_state;
        if next != prev {
            self.command_state = next;
            let autonomous = Mode::Autonomous(self.method);
            match next {
                CommandState::Hold => {
                    self.counters.stale_holds += 1;
                    if prev == CommandState::SafeStop {
                        self.switch_controller(autonomous);
                    }
                    self.event(t_ns, EventKind::Stale, format_args!("hold: command stale (no fresh answer within the hold timeout); slave holds"));
                    self.event(t_ns, EventKind::Hold, format_args!("slave holds: stale command"));
                }
                CommandState::SafeStop => {
                    self.counters.stale_safe_stops += 1;
                    self.switch_controller(Mode::SafeStop);
                    self.event(
                        t_ns,
                        EventKind::SafeStop,
                        format_args!("safe stop: no command within the safe-stop timeout"),
                    );
                }
                CommandState::Fresh => {
                    if prev == CommandState::SafeStop {
                        self.switch_controller(autonomous);
                    }
                    if self.fresh_in_episode {
                        self.counters.resumes += 1;
                        let seq = self.gate.last_seq().unwrap_or(0);
                        self.event(
                            t_ns,
                            EventKind::Stale,
                            format_args!("fresh: command seq {seq} resumed the slave"),
                        );
                    }
                    self.fresh_in_episode = true;
                }
                CommandState::Unused => {}
            }
        }
        command
    }

    fn safety_events(&mut self, t_ns: u64, flags: u32) {
        let rising = flags & !self.prev_step_flags;
        self.prev_step_flags = flags;
        if flags & Flags::SATURATED != 0 {
            self.counters.saturated_periods += 1;
            if rising & Flags::SATURATED != 0 && self.throttle_sat.ready(t_ns) {
                let n = self.counters.saturated_periods;
                self.event(
                    t_ns,
                    EventKind::Saturation,
                    format_args!("torque saturated ({n} periods so far)"),
                );
            }
        }
        if flags & Flags::JOINT_LIMIT != 0 {
            self.counters.joint_limit_periods += 1;
            if rising & Flags::JOINT_LIMIT != 0 && self.throttle_limit.ready(t_ns) {
                let n = self.counters.joint_limit_periods;
                self.event(
                    t_ns,
                    EventKind::JointLimit,
                    format_args!("joint limit reached or command clamped ({n} periods so far)"),
                );
            }
        }
        if flags & Flags::SENSOR_FAULT != 0 {
            self.counters.sensor_fault_periods += 1;
            if rising & Flags::SENSOR_FAULT != 0 && self.throttle_fault.ready(t_ns) {
                let n = self.counters.sensor_fault_periods;
                self.event(
                    t_ns,
                    EventKind::SafeStop,
                    format_args!(
                        "sensor fault: non-finite reading, torque zeroed ({n} periods so far)"
                    ),
                );
            }
        }
    }

    fn record_samples(&mut self, t_ns: u64, out: &StepOutput) {
        if self.sink.is_none() {
            return;
        }
        let device = |device, e: &Estimates, tau: &dynamics::Vector3<f64>| DeviceSample {
            t_ns,
            device,
            theta: e.theta.into(),
            dtheta: e.dtheta.into(),
            tau_res: e.tau_res.into(),
            tau_ref: (*tau).into(),
            tau_dis: e.tau_dis.into(),
            tau_motor: (*tau).into(),
        };
        self.push(Record::Device(device(Device::Master, &out.est_m, &out.tau_ref_m)));
        self.push(Record::Device(device(Device::Slave, &out.est_s, &out.tau_ref_s)));
        let a = &out.applied;
        self.push(Record::Command(CommandSample {
            t_ns,
            source: source(a.source),
            theta: a.theta.into(),
            dtheta: a.dtheta.into(),
            tau: a.tau.into(),
        }));
    }

    fn publish_state(&mut self, t_ns: u64) {
        self.seq += 1;
        let frame = StateFrame {
            seq: self.seq,
            time_ns: t_ns,
            episode: self.gate.episode(),
            mode: self.controller.mode().code(),
            flags: self.last_flags,
            reserved: 0,
            slave: nine(&self.est_s),
            master: nine(&self.est_m),
        };
        self.period_flags = 0;
        if self.io.publish_state(&frame) {
            self.counters.states_published += 1;
        } else {
            self.counters.state_publish_failures += 1;
        }
        self.gate.note_state(frame.seq, frame.time_ns);
        self.push(Record::StateFrame(StateFrameRecord {
            seq: frame.seq,
            time_ns: frame.time_ns,
            episode: frame.episode,
            mode: frame.mode,
            flags: frame.flags,
            slave: frame.slave,
            master: frame.master,
        }));
    }

    fn flush_window(&mut self, t_ns: u64) {
        let record = self.window_stats.to_record(t_ns);
        self.push(Record::LoopStats(record));
        self.window_stats.clear();
    }

    /// A status snapshot now.
    pub fn status(&self) -> LoopStatus {
        let c = self.gate.counters();
        let w = self.run_stats.wakeup.summary();
        let d = self.run_stats.work.summary();
        LoopStatus {
            iterations: self.shared.iterations.load(Ordering::Relaxed),
            time_ns: self.t_ns,
            mode: self.controller.mode().code(),
            selected_mode: self.selected.code(),
            method: method_code(self.method),
            flags: self.last_flags,
            command_state: self.command_state as u32,
            estop: u32::from(self.estop),
            recording: u32::from(self.sink.is_some()),
            episode: self.gate.episode(),
            states_published: self.counters.states_published,
            state_publish_failures: self.counters.state_publish_failures,
            last_state_seq: self.seq,
            commands_received: c.received,
            commands_accepted: c.accepted,
            commands_superseded: c.superseded,
            commands_overflowed: self.io.commands_overflowed(),
            dropped_invalid: c.dropped_invalid,
            dropped_unknown_seq: c.dropped_unknown_seq,
            dropped_old_seq: c.dropped_old_seq,
            dropped_episode: c.dropped_episode,
            last_command_seq: self.gate.last_seq().unwrap_or(0),
            stale_holds: self.counters.stale_holds,
            stale_safe_stops: self.counters.stale_safe_stops,
            resumes: self.counters.resumes,
            saturated_periods: self.counters.saturated_periods,
            joint_limit_periods: self.counters.joint_limit_periods,
            sensor_fault_periods: self.counters.sensor_fault_periods,
            record_dropped: self.sink.as_ref().map_or(0, |s| s.dropped_records()),
            recording_failures: 0,
            events_dropped: self.events.dropped(),
            overruns: self.run_stats.overruns,
            wakeup_p50_ns: w.p50_ns,
            wakeup_p99_ns: w.p99_ns,
            wakeup_max_ns: w.max_ns,
            work_p50_ns: d.p50_ns,
            work_p99_ns: d.p99_ns,
            work_max_ns: d.max_ns,
            slave_theta: self.est_s.theta.into(),
            master_theta: self.est_m.theta.into(),
        }
    }
}
